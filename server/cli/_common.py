"""What every ``motiontune`` command shares: the usage error, the loaders of the command line's
inputs, the unit system of the output, strict JSON, the trajectory bounds and the store opened directly."""

from __future__ import annotations

import argparse
import functools
import json
import math
import shlex
import sys
from collections.abc import Sequence
from typing import Any


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def load_simulator(name: str) -> Any:
    """The simulator named on the command line (a shipped name or a JSON path); bad input is a UsageError."""
    import motioncore as mc

    try:
        return mc.load_simulator(name)
    except (ValueError, OSError) as e:
        raise UsageError(f"simulator: {e}") from None


def load_params(path: str, what: str) -> Any:
    """The parameter set at ``path`` (product section 4, or an optimiser's output); bad input is a UsageError
    naming ``what`` (params, start)."""
    import motioncore as mc

    try:
        return mc.load_parameter_set(path)
    except (ValueError, OSError) as e:
        raise UsageError(f"{what}: {e}") from None


def load_inputs(args: argparse.Namespace) -> tuple[Any, Any]:
    import motioncore as mc

    mapping = getattr(args, "mapping", None)
    try:
        traj = mc.read_trajectory(args.trajectory, mapping=mapping, **trajectory_bounds(args))
    except (ValueError, OSError) as e:
        raise UsageError(f"trajectory {args.trajectory}: {e}") from None
    sim = load_simulator(args.simulator)
    return traj, sim


FIDELITY_LEVELS = ("high", "medium", "low")


def rms_units(units: str) -> dict[str, str]:
    """The unit of each axis' RMS acceleration error in the unit system ``units`` (motioncore.units)."""
    from motioncore.units import AXES, axis_unit

    return {a: axis_unit(units, a) for a in AXES}


def metrics_out(md: dict[str, Any], units: str) -> dict[str, Any]:
    """A metrics dict (``Metrics.to_dict()``) in the unit system asked for: only ``rms`` carries a
    unit (travel, travel_tail and final_offset are fractions of the limit, E_MC is a pure number); the
    perceived error's rms and thresholds are specific force and angular rate."""
    from motioncore.units import ROTATIONAL, axis_unit, from_si

    def kind(a: str, rotational: str) -> str:
        return rotational if a in ROTATIONAL else "accel"

    d = dict(md)
    if units != "si":
        d["rms"] = {a: from_si(v, kind(a, "angacc"), units) for a, v in md["rms"].items()}
    u = dict(d.get("units") or {})
    u["rms"] = rms_units(units)
    if units != "si" and isinstance(md.get("perceived"), dict):  # sensed: specific force and angular rate
        per = dict(md["perceived"])
        pu = dict(u.get("perceived") or {})
        for key in ("rms", "thresholds"):
            if isinstance(per.get(key), dict):
                per[key] = {a: from_si(v, kind(a, "rate"), units) for a, v in per[key].items()}
                pu[key] = {a: axis_unit(units, a, rotational="rate") for a in per[key]}
        d["perceived"] = per
        u["perceived"] = pu
    d["units"] = u
    return d


def json_line(obj: Any) -> str:
    """One JSON object; non-finite numbers (e.g. the neutral tolerance of a simulator without a
    settling tail) become null, as in the HTTP API, so that the output is strict JSON."""

    def fin(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: fin(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [fin(v) for v in x]
        if isinstance(x, float) and not math.isfinite(x):
            return None
        return x

    return json.dumps(fin(obj), allow_nan=False)


def add_input_options(d: argparse.ArgumentParser) -> None:
    """drive's and optimize's --simulator, bounds, --mapping and --units."""
    from motioncore.units import UNIT_SYSTEMS

    d.add_argument("--simulator", default="vms",
                   help=f"shipped name ({shipped_simulators()}) or a simulator JSON (default vms)")
    add_bound_options(d, "a trajectory")
    d.add_argument("--mapping", default=None, help="column mapping of a foreign log: jsbsim | flightgear | MAP.json "
                                                  "(default: the canonical CSV)")
    d.add_argument("--units", choices=UNIT_SYSTEMS, default="paper",
                   help="units of the printed RMS errors and of the --out CSV: paper (ft/s^2, deg/s^2, ft, deg; "
                        "default, as the input CSVs and the dashboard) or si (m/s^2, rad/s^2, m, rad); travel "
                        "figures are fractions of the limit either way")


def command_line(argv: Sequence[str] | None) -> str:
    return shlex.join(["motiontune", *(sys.argv[1:] if argv is None else list(argv))])


def open_store(data_dir: str, must_exist: bool = True) -> Any:
    """The data dir's store, opened directly (no server needed; SQLite WAL lets a running server and
    this command share the file)."""
    from pathlib import Path

    from ..store import DB_FILENAME, StorageUnavailable, Store

    if must_exist and not (Path(data_dir) / DB_FILENAME).is_file():
        raise UsageError(f"--data-dir {data_dir}: no motiontune store there (start `motiontune serve --data-dir "
                         f"{data_dir}` once, or create a group into it)")
    try:
        return Store(data_dir).open()
    except (StorageUnavailable, OSError) as e:
        raise UsageError(f"--data-dir {data_dir}: {e}") from None


def store_errors(fn: Any, *a: Any) -> Any:
    """Run a store call, a refusal (unknown name, bad member) as a one-line usage error."""
    from ..apierror import ApiError
    from ..store import StoreError

    try:
        return fn(*a)
    except ApiError as e:
        raise UsageError(e.detail) from None
    except StoreError as e:
        raise UsageError(str(e)) from None


def finite(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{s!r} is not finite")
    return v


@functools.cache
def shipped_simulators() -> str:
    """The shipped simulator names, from motioncore's data directory (without importing motioncore: the
    parser stays quick), e.g. ``hexapod, hexapod-ffs, vms``."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.find_spec("motioncore")
    names: list[str] = []
    for loc in (spec.submodule_search_locations or []) if spec is not None else []:
        data = Path(loc) / "data"
        if data.is_dir():
            names += [p.name[: -len(".sim.json")] for p in data.iterdir() if p.name.endswith(".sim.json")]
    return ", ".join(sorted(set(names))) or "none found"


def positive(s: str) -> float:
    v = finite(s)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{s!r} is not > 0")
    return v


def add_bound_options(p: argparse.ArgumentParser, what: str) -> None:
    """The physical bounds a trajectory is checked against (product section 3; domain [R] defaults)."""
    p.add_argument("--max-accel-g", type=positive, default=None, metavar="G",
                   help=f"refuse {what} whose |specific force| exceeds G g, naming the row and column "
                        "(default 100, or MOTIONTUNE_MAX_ACCEL_G)")
    p.add_argument("--max-angular-accel-deg-s2", type=positive, default=None, metavar="A",
                   help=f"refuse {what} whose |angular acceleration| (also of a differentiated rate) exceeds A "
                        "deg/s^2 (default 10000, or MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2)")


def trajectory_bounds(args: argparse.Namespace) -> dict[str, Any]:
    """``max_accel_g`` / ``max_angular_accel_deg_s2`` for the readers: the options, else the environment,
    else the library's defaults."""
    from motioncore.trajectory import MAX_ACCEL_G, MAX_ANGULAR_ACCEL_DEG_S2

    from ..settings import bound_setting

    try:
        return {"max_accel_g": bound_setting(getattr(args, "max_accel_g", None), "MOTIONTUNE_MAX_ACCEL_G",
                                             MAX_ACCEL_G),
                "max_angular_accel_deg_s2": bound_setting(getattr(args, "max_angular_accel_deg_s2", None),
                                                          "MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2",
                                                          MAX_ANGULAR_ACCEL_DEG_S2)}
    except ValueError as e:
        raise UsageError(str(e)) from None
