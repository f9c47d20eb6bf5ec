"""The ``motiontune`` command line (product spec section 5; optimize-batch and --workers: issue 12).

Exit status 0 on success, 2 on bad input with a one-line message on stderr; never a traceback
for a user error.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import math
import os
import re
import shlex
import sys
import time
from collections.abc import Sequence
from typing import Any

__all__ = ["main"]


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def _load_simulator(name: str) -> Any:
    """The simulator named on the command line (a shipped name or a JSON path); bad input is a UsageError."""
    import motioncore as mc

    try:
        return mc.load_simulator(name)
    except (ValueError, OSError) as e:
        raise UsageError(f"simulator: {e}") from None


def _load_params(path: str, what: str) -> Any:
    """The parameter set at ``path`` (product section 4, or an optimiser's output); bad input is a UsageError
    naming ``what`` (params, start)."""
    from .param_meta import load_parameter_set

    try:
        return load_parameter_set(path)
    except (ValueError, OSError) as e:
        raise UsageError(f"{what}: {e}") from None


def _load_inputs(args: argparse.Namespace) -> tuple[Any, Any]:
    import motioncore as mc

    mapping = getattr(args, "mapping", None)
    try:
        traj = mc.read_trajectory(args.trajectory, mapping=mapping, **_bounds(args))
    except (ValueError, OSError) as e:
        raise UsageError(f"trajectory {args.trajectory}: {e}") from None
    sim = _load_simulator(args.simulator)
    return traj, sim


UNIT_SYSTEMS = ("si", "paper")
FIDELITY_LEVELS = ("high", "medium", "low")


def _rms_units(units: str) -> dict[str, str]:
    from motioncore.units import AXES, ROTATIONAL

    if units == "paper":
        return {a: ("deg/s^2" if a in ROTATIONAL else "ft/s^2") for a in AXES}
    return {a: ("rad/s^2" if a in ROTATIONAL else "m/s^2") for a in AXES}


def _metrics_out(md: dict[str, Any], units: str) -> dict[str, Any]:
    """A metrics dict (``Metrics.to_dict()``) in the unit system asked for: only ``rms`` carries a
    unit (travel, travel_tail and final_offset are fractions of the limit, E_MC is a pure number)."""
    from motioncore.units import ROTATIONAL, unit_factor

    d = dict(md)
    if units == "paper":
        d["rms"] = {a: v / unit_factor("deg/s^2" if a in ROTATIONAL else "ft/s^2",
                                       "angacc" if a in ROTATIONAL else "accel")
                    for a, v in md["rms"].items()}
    u = dict(d.get("units") or {})
    u["rms"] = _rms_units(units)
    if units == "paper" and isinstance(md.get("perceived"), dict):  # sensed: specific force and angular rate
        def paper(vals: dict[str, float]) -> dict[str, float]:
            return {a: (v / unit_factor("deg/s", "rate") if a in ROTATIONAL else v / unit_factor("ft/s^2", "accel"))
                    for a, v in vals.items()}

        per = dict(md["perceived"])
        pu = dict(u.get("perceived") or {})
        for key in ("rms", "thresholds"):
            if isinstance(per.get(key), dict):
                per[key] = paper(per[key])
                pu[key] = {a: ("deg/s" if a in ROTATIONAL else "ft/s^2") for a in per[key]}
        d["perceived"] = per
        u["perceived"] = pu
    d["units"] = u
    return d


def _json_line(obj: Any) -> str:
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


def _write_drive_csv(res: Any, path: str, units: str) -> None:
    """Time, desired and produced pilot-station accelerations and cab position for the six axes, every
    header labelled with its unit (``units``: paper = ft/s^2, deg/s^2, ft, deg; si = m/s^2, rad/s^2, m,
    rad); the rows of the settling tail follow the run's, marked ``in_tail = 1`` (desired = rest).

    For a hexapod simulator the cab columns are the platform centroid's displacement from neutral and its
    3-2-1 angles (converted from the drive's centre of rotation); then at each step the smallest distance
    of any leg to a length limit (``min leg margin [m]``, as % of the full stroke ``min leg margin [%]``,
    negative beyond a limit) and that leg's number (``min margin leg [1-6]``); last ``leg1 [m]`` ..
    ``leg6 [m]``, the actuator lengths.  Metres in both unit systems (strokes are specified in metres)."""
    import numpy as np

    from motioncore.hexapod import centroid_displacement
    from motioncore.units import AXES, DEG, FT, G0, ROTATIONAL

    paper = units == "paper"
    nt = res.tail_time.size
    rest = np.zeros((nt, 6))
    rest[:, 2] = -G0
    time = np.r_[res.time, res.tail_time]
    desired = np.vstack([res.desired, rest])
    produced = np.vstack([res.produced, res.tail_produced])
    position = np.vstack([res.position, res.tail_position])
    geo = res.simulator.hexapod
    if geo is not None:
        position = centroid_displacement(geo, position)
    head = ["time [s]", "in_tail [0/1]"]
    cols = [time, np.r_[np.zeros(res.time.size), np.ones(nt)]]
    for kind, arr in (("desired", desired), ("produced", produced)):
        for i, a in enumerate(AXES):
            rot = a in ROTATIONAL
            unit = ("deg/s^2" if rot else "ft/s^2") if paper else ("rad/s^2" if rot else "m/s^2")
            scale = (1 / DEG if rot else 1 / FT) if paper else 1.0
            if a == "heave":
                head.append(f"{kind}_heave_plus_g [{unit}]")
                cols.append((arr[:, i] + G0) * scale)
            else:
                head.append(f"{kind}_{a} [{unit}]")
                cols.append(arr[:, i] * scale)
    for i, a in enumerate(AXES):
        rot = a in ROTATIONAL
        unit = ("deg" if rot else "ft") if paper else ("rad" if rot else "m")
        head.append(f"cab_{a} [{unit}]")
        cols.append(position[:, i] * ((1 / DEG if rot else 1 / FT) if paper else 1.0))
    if geo is not None:
        run, rest_m = res.leg_margin(), res.leg_margin(tail=True)
        head += ["min leg margin [m]", "min leg margin [%]", "min margin leg [1-6]"]
        cols += [np.r_[run.margin_m, rest_m.margin_m], np.r_[run.margin_pct, rest_m.margin_pct],
                 np.r_[run.leg, rest_m.leg]]
        legs = np.vstack([res.leg_length, res.tail_leg_length])
        for i in range(6):
            head.append(f"leg{i + 1} [m]")
            cols.append(legs[:, i])
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(",".join(head) + "\n")
            np.savetxt(f, np.column_stack(cols), delimiter=",", fmt="%.9g")
    except OSError as e:
        raise UsageError(f"cannot write {path}: {e.strerror}") from None


def cmd_drive(args: argparse.Namespace) -> int:
    import motioncore as mc


    traj, sim = _load_inputs(args)
    params = _load_params(args.params, "params")
    if args.pure_filter:
        sim = sim.pure_filter()
    try:
        res = mc.drive(traj, params, sim)
    except ValueError as e:  # e.g. the set's tilt / initial position do not fit this simulator
        raise UsageError(f"params: {e}") from None
    from motioncore.perception import PerceptionConfig

    m = mc.evaluate(res, perception=PerceptionConfig().with_otolith(args.otolith))
    if args.out:
        _write_drive_csv(res, args.out, args.units)
    print(_json_line(_metrics_out(m.to_dict(), args.units)))
    return 0


def _omct_out(d: dict[str, Any], units: str) -> dict[str, Any]:
    """The OMCT JSON with the input amplitudes in the unit system asked for (gains are ratios: tests
    1-6 dimensionless, 7-8 g/rad, 9-10 rad/g, whatever the units; phases in degrees)."""
    from motioncore.units import DEG, FT

    if units != "paper":
        return d
    out = dict(d)
    tests = []
    for t in d["tests"]:
        t = dict(t)
        rad = t["amplitude_unit"] == "rad"
        t["amplitude"] = [a / (DEG if rad else FT) for a in t["amplitude"]]
        t["amplitude_unit"] = "deg" if rad else "ft/s^2"
        tests.append(t)
    out["tests"] = tests
    return out


def _write_omct_csv(d: dict[str, Any], path: str) -> None:
    """One row per test and frequency, every header with its unit."""
    head = ["test", "name", "frequency [rad/s]", "gain", "gain_unit", "phase [deg]", "amplitude", "amplitude_unit",
            "nonlinear [0/1]", "in_band [1/0/empty]", "distortion [-]", "nonlinear_reasons"]
    rows = [",".join(head)]
    for t in d["tests"]:
        inb = t["in_band"] or [None] * len(t["gain"])
        for k, w in enumerate(t["frequencies_rad_s"]):
            ib = "" if inb[k] is None else str(int(inb[k]))
            rows.append(",".join([str(t["number"]), t["name"], f"{w:.6g}", f"{t['gain'][k]:.9g}", t["gain_unit"],
                                  f"{t['phase_deg'][k]:.9g}", f"{t['amplitude'][k]:.9g}", t["amplitude_unit"],
                                  str(int(t["nonlinear"][k])), ib, f"{t['distortion'][k]:.6g}",
                                  '"' + "; ".join(t["nonlinear_reasons"][k]) + '"']))
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write("\n".join(rows) + "\n")
    except OSError as e:
        raise UsageError(f"cannot write {path}: {e.strerror}") from None


def cmd_omct(args: argparse.Namespace) -> int:
    from motioncore.omct import OmctSettings, amplitudes_from_json, load_criteria, omct


    sim = _load_simulator(args.simulator)
    params = _load_params(args.params, "params")
    criteria = None
    if args.criteria:
        try:
            criteria = load_criteria(args.criteria)
        except (ValueError, OSError) as e:
            raise UsageError(f"criteria: {e}") from None
    amplitudes: dict[int, tuple[float, ...]] = {}
    if args.amplitudes:
        try:
            with open(args.amplitudes, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise UsageError(f"amplitudes {args.amplitudes}: {e.strerror}") from None
        try:
            amplitudes = amplitudes_from_json(json.loads(text))
        except json.JSONDecodeError as e:
            raise UsageError(f"amplitudes {args.amplitudes}: invalid JSON ({e.msg} at line {e.lineno} "
                             f"column {e.colno})") from None
        except ValueError as e:
            raise UsageError(f"{args.amplitudes}: {e}") from None
    if args.pure_filter:
        sim = sim.pure_filter()
    try:
        settings = OmctSettings(rotational_input=args.rotational_input, amplitudes=amplitudes)
        res = omct(params, sim, settings=settings, criteria=criteria)
    except ValueError as e:  # e.g. the set's tilt does not fit this simulator
        raise UsageError(f"params: {e}") from None
    d = _omct_out(res.to_dict(), args.units)
    if args.out:
        _write_omct_csv(d, args.out)
    print(_json_line(d))
    return 0


def _parse_min_fidelity(text: str | None) -> dict[str, str] | None:
    """``surge=medium,pitch=high`` -> {"surge": "medium", "pitch": "high"}."""
    from motioncore.units import AXES

    if text is None or not text.strip():
        return None
    out: dict[str, str] = {}
    for part in text.split(","):
        if not part.strip():
            continue
        axis, sep, level = part.partition("=")
        axis, level = axis.strip().lower(), level.strip().lower()
        if not sep or not axis or not level:
            raise UsageError(f"--min-fidelity: {part.strip()!r} is not AXIS=LEVEL (e.g. surge=medium,pitch=high)")
        if axis not in AXES:
            raise UsageError(f"--min-fidelity: unknown axis {axis!r}; axes are {', '.join(AXES)}")
        if level not in FIDELITY_LEVELS:
            raise UsageError(f"--min-fidelity: {axis}={level!r}: the level must be one of {', '.join(FIDELITY_LEVELS)}")
        if axis in out:
            raise UsageError(f"--min-fidelity: axis {axis!r} given twice")
        out[axis] = level
    return out or None


def _command_line(argv: Sequence[str] | None) -> str:
    return shlex.join(["motiontune", *(sys.argv[1:] if argv is None else list(argv))])


def _open_store(data_dir: str, must_exist: bool = True) -> Any:
    """The data dir's store, opened directly (no server needed; SQLite WAL lets a running server and
    this command share the file)."""
    from pathlib import Path

    from .store import DB_FILENAME, StorageUnavailable, Store

    if must_exist and not (Path(data_dir) / DB_FILENAME).is_file():
        raise UsageError(f"--data-dir {data_dir}: no motiontune store there (start `motiontune serve --data-dir "
                         f"{data_dir}` once, or create a group into it)")
    try:
        return Store(data_dir).open()
    except (StorageUnavailable, OSError) as e:
        raise UsageError(f"--data-dir {data_dir}: {e}") from None


def _store_errors(fn: Any, *a: Any) -> Any:
    """Run a store call, a refusal (unknown name, bad member) as a one-line usage error."""
    from .apierror import ApiError
    from .store import NotFound

    try:
        return fn(*a)
    except ApiError as e:
        raise UsageError(e.detail) from None
    except NotFound as e:
        raise UsageError(str(e)) from None


def _group_targets(args: argparse.Namespace) -> tuple[list[Any], dict[str, Any], list[tuple[str, Any]], dict[str, Any]]:
    """``--group``: (tuning members, member_names / member_weights, held-out (name, trajectory), {id, name})."""
    store = _open_store(args.data_dir)
    try:
        g = _store_errors(store.find_group, args.group)
        tuning = [m for m in g["members"] if not m["held_out"]]
        trajs = [store.load_trajectory(m["trajectory"]) for m in tuning]
        held = [(m["name"], store.load_trajectory(m["trajectory"])) for m in g["members"] if m["held_out"]]
    finally:
        store.close()
    kw = {"member_names": [m["name"] for m in tuning], "member_weights": [m["weight"] for m in tuning]}
    return trajs, kw, held, {"id": g["id"], "name": g["name"]}


_OPTION_FLAGS = {"margin": "--margin", "seed": "--seed", "population": "--population",
                 "generations": "--generations", "no_worse_tolerance": "--per-axis-tolerance",
                 "min_fidelity": "--min-fidelity", "cue_floor": "--cue-floor", "cvar_level": "--cvar-level",
                 "tol": "--tol", "stall_generations": "--stall-generations", "no_worse": "--no-per-axis"}


def _options(args: argparse.Namespace, **fields: Any) -> Any:
    """The :class:`motioncore.options.OptimizeOptions` of a command's arguments (only those it has),
    with ``fields`` over them; a refused value is a UsageError naming the flag."""
    from motioncore.options import OptimizeOptions

    kw: dict[str, Any] = {}
    for name in ("margin", "seed", "method", "population", "generations", "tol", "stall_generations",
                 "tune_tilt", "tune_initial_position", "objective", "keep_cues", "cue_floor", "cvar_level"):
        if getattr(args, name, None) is not None:
            kw[name] = getattr(args, name)
    if getattr(args, "per_axis", None) is False:
        kw["no_worse"] = False
    if getattr(args, "per_axis_tolerance", None) is not None:
        kw["no_worse_tolerance"] = args.per_axis_tolerance
    if getattr(args, "robust", None) is not None:
        kw["robust"] = args.robust
    kw.update(fields)
    try:
        return OptimizeOptions(**kw)
    except ValueError as e:
        msg = str(e)
        field = msg.split(" ", 1)[0].split(":", 1)[0].split(".", 1)[0]
        flag = _OPTION_FLAGS.get(field)
        raise UsageError(f"{flag}: {msg}" if flag else msg) from None


def _add_search_options(p: argparse.ArgumentParser, generations: bool = True) -> None:
    """The optimiser's cue rule and convergence options, the same on optimize, tradeoff and optimize-batch
    (defaults: motioncore.options.OptimizeOptions)."""
    from motioncore.options import OptimizeOptions

    d = OptimizeOptions()
    p.add_argument("--cue-floor", type=_finite, default=None, metavar="F",
                   help=f"keep every cue: per axis the result's Sinacori gain K = |H(j1)| >= F x the start set's "
                        f"(default {d.cue_floor:g}; in (0, 1])")
    p.add_argument("--no-keep-cues", dest="keep_cues", action="store_false",
                   help="let an axis' cue fall below --cue-floor x its start K (the result still lists such axes "
                        "in cues_lost)")
    p.add_argument("--population", type=int, default=None,
                   help=f"differential-evolution population (default {d.population})")
    if generations:
        p.add_argument("--generations", type=int, default=None,
                       help=f"differential-evolution generation cap (default {d.generations}; the search stops "
                            f"by its convergence criterion first)")
    p.add_argument("--tol", type=_finite, default=None,
                   help=f"convergence: stop when the best E_MC improved by <= TOL (relative) over "
                        f"--stall-generations generations (default {d.tol:g})")
    p.add_argument("--stall-generations", type=int, default=None, metavar="K",
                   help=f"convergence: K of --tol (default {d.stall_generations})")


def cmd_optimize(args: argparse.Namespace) -> int:
    import motioncore as mc


    min_fidelity = _parse_min_fidelity(args.min_fidelity)
    opts = _options(args, min_fidelity=min_fidelity or {}, robust=args.robust or "mean")
    if args.group is None and not args.trajectory:
        raise UsageError("optimize: give a trajectory CSV (or several), or --group NAME --data-dir DIR")
    if args.group is not None and args.trajectory:
        raise UsageError("optimize: give trajectory CSVs or --group NAME, not both")
    group_kw: dict[str, Any] = {}
    held_out: list[tuple[str, Any]] = []
    group: dict[str, Any] | None = None
    if args.group is not None:
        trajs, group_kw, held_out, group = _group_targets(args)
        sim = _load_simulator(args.simulator)
        family = True
    else:
        files = list(args.trajectory)
        if len(files) > 1 and len(set(files)) != len(files):
            raise UsageError("optimize: a trajectory is given twice (each member of a family once)")
        trajs = []
        for path in files:
            args.trajectory = path
            traj, sim = _load_inputs(args)
            trajs.append(traj)
        args.trajectory = files
        family = len(trajs) > 1
    if args.robust is not None and not family:
        raise UsageError("--robust needs two or more trajectories (a family to tune one set on) or --group")
    start = None
    if args.start:
        start = _load_params(args.start, "start")
    try:
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None

    dask_kw = _optimize_dask_kwargs(args, n_members=len(trajs))
    last = [0.0]

    def progress(p: dict[str, Any]) -> None:
        now = time.monotonic()
        if now - last[0] < 0.1 and not p.get("final"):
            return
        last[0] = now
        frac = float(p.get("fraction", 0.0))
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        label = "E_MC" if args.objective == "emc" else "perceived"
        sys.stderr.write(f"\r[{bar}] it {p['iteration']:4d}  evals {p['evaluations']:6d}  "
                         f"best {label} {p['best_emc']:.5g}  worst constraint {p['worst_constraint']:+.3g}")
        sys.stderr.flush()

    try:
        res = mc.optimize(trajs if family else trajs[0], sim, start=start, weights=weights, options=opts,
                          progress=progress, command=args.command_line, **group_kw, **dask_kw)
    except ValueError as e:  # an option the core refuses (e.g. a start set that does not fit the simulator)
        sys.stderr.write("\n")
        raise UsageError(f"optimize: {e}") from None
    sys.stderr.write("\n")
    d = res.to_dict()
    held_report = _held_out_report(held_out, res.params, sim, weights, opts.margin, args.units)
    rule = d.get("rules", {}).get("no_worse", {})
    if rule:
        state = "on" if rule.get("active") else "off"
        why = str(rule.get("reason", "")).removeprefix(state).strip(" ()")
        sys.stderr.write(f"per-axis rule (no worse than the start set): {state}{f' ({why})' if why else ''}\n")
    if res.at_bounds:
        sys.stderr.write(f"warning: at a search bound (widen the bound or check the set): "
                         f"{', '.join(res.at_bounds)}\n")
    if res.cues_lost:
        sys.stderr.write(f"warning: cues lost (Sinacori K below {opts.cue_floor:g} x the start set's"
                         f"{'' if opts.keep_cues else '; --no-keep-cues'}): {', '.join(res.cues_lost)}\n")
    if res.status != "converged":
        sys.stderr.write(f"{res.status}: {res.message}\n")
    best = dict(d["params"])
    best["schema_version"] = d["schema_version"]
    best["provenance"] = d["provenance"]
    try:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump(best, f, indent=2)
            f.write("\n")
    except OSError as e:
        raise UsageError(f"cannot write {args.out}: {e.strerror}") from None
    # product spec section 5: the metric fields of `drive` at the top, then params, evaluations,
    # iterations, wall_s, seed, start; then everything else of the optimiser's result as it is
    out = _optimize_json(d, args.units)
    if group is not None:
        out["group"] = group
        out["held_out"] = held_report
        out["held_out_feasible"] = all(h["feasible"] for h in held_report) if held_report else None
        out["held_out_within_limits"] = (all(h["feasible_at_limits"] for h in held_report)
                                         if held_report else None)
        for h in held_report:
            sys.stderr.write(f"held out {h['name']}: E_MC {h['emc']:.4g}, max travel {h['max_travel']:.3f}, "
                             f"{'feasible' if h['feasible'] else 'INFEASIBLE: ' + '; '.join(h['violations'])}\n")
    print(_json_line(out))
    return 0 if res.feasible and all(h["feasible"] for h in held_report) else 1


def _held_out_report(held_out: list[tuple[str, Any]], params: Any, sim: Any, weights: Any,
                     margin: float, units: str) -> list[dict[str, Any]]:
    """Each held-out member driven with the result (rms in ``units``, as the rest of the output)."""
    from .groups import member_report

    return [_metrics_out({"name": name, "held_out": True, **member_report(traj, params, sim, weights, margin)}, units)
            for name, traj in held_out]


def cmd_group(args: argparse.Namespace) -> int:
    """``motiontune group list|show|create|delete``: the store's trajectory groups, without a server."""
    import motioncore as mc

    if args.group_cmd == "create":
        held = list(args.held_out or [])
        if not args.trajectories and not held:
            raise UsageError("group create: give the member CSVs")
        if not args.trajectories:
            raise UsageError("group create: at least one member must not be held out (the tuning members)")
        new = []
        for path, is_held in [(p, False) for p in args.trajectories] + [(p, True) for p in held]:
            try:
                traj = mc.read_trajectory(path, mapping=args.mapping, **_bounds(args))
            except (ValueError, OSError) as e:
                raise UsageError(f"trajectory {path}: {e}") from None
            new.append((traj, os.path.basename(path), is_held))
        store = _open_store(args.data_dir, must_exist=False)
        try:
            gid = _store_errors(store.add_group, args.name, args.description, [], "user", new)
            print(_json_line(store.get_group(gid)))
        finally:
            store.close()
        return 0
    store = _open_store(args.data_dir)
    try:
        if args.group_cmd == "list":
            for g in store.list_groups():
                print(_json_line({k: g[k] for k in ("id", "name", "description", "origin", "n_tuning", "n_held_out")}))
        elif args.group_cmd == "show":
            print(_json_line(_store_errors(store.find_group, args.name)))
        else:  # delete
            g = _store_errors(store.find_group, args.name)
            gone = _store_errors(store.delete_group, g["id"], args.with_trajectories)
            print(_json_line({"deleted": g["id"], "name": g["name"], "trajectories_deleted": gone}))
    finally:
        store.close()
    return 0


def cmd_tradeoff(args: argparse.Namespace) -> int:
    from pathlib import Path

    import motioncore as mc
    from motioncore.tradeoff import parse_margins, tradeoff


    opts = _options(args)
    try:
        margins = parse_margins(args.margins)
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None
    traj, sim = _load_inputs(args)
    start = _load_params(args.start, "start")
    last = [0.0]

    def progress(p: dict[str, Any]) -> None:
        now = time.monotonic()
        if now - last[0] < 0.2 and not p.get("final"):
            return
        last[0] = now
        frac = float(p.get("fraction", 0.0))
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        m = p.get("margin")
        sys.stderr.write(f"\r[{bar}] point {min(int(p.get('point', 0)) + 1, len(margins))}/{len(margins)}"
                         + (f"  margin {m:g}" if m is not None else "") + f"  evals {int(p.get('evaluations', 0)):6d}")
        sys.stderr.flush()

    try:
        res = tradeoff(traj, sim, start, margins, weights=weights, options=opts, progress=progress,
                       per_axis=args.per_axis_mode, command=args.command_line)
    except ValueError as e:
        sys.stderr.write("\n")
        raise UsageError(f"tradeoff: {e}") from None
    sys.stderr.write("\n")
    if res.rule_switch is not None:
        sys.stderr.write(f"note: the per-axis rule turns on at margin {res.rule_switch:g}, where the start set first "
                         f"fits; E_MC may step up there (--per-axis off gives the pure margin cost)\n")
    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / "tradeoff.csv").write_text(res.csv(), encoding="utf-8")
            for p in res.points:
                (out / f"params_{p.margin:g}.json").write_text(json.dumps(p.params.to_dict(), indent=2) + "\n",
                                                              encoding="utf-8")
        except OSError as e:
            raise UsageError(f"cannot write to {out}: {e.strerror}") from None
    print(_json_line(res.to_dict()))
    return 0 if all(p.feasible for p in res.points) else 1


def cmd_fidelity(args: argparse.Namespace) -> int:
    from motioncore import fidelity

    try:
        if args.fid_cmd == "boundary":
            print(json.dumps(fidelity.boundary_gain(args.omega, axis=args.axis, level=args.level)))
        else:
            print(json.dumps(fidelity.classify(args.gain, args.omega, axis=args.axis)))
    except ValueError as e:
        raise UsageError(str(e)) from None
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from .serve import serve

    token = args.token
    if args.token_file is not None:
        if token is not None:
            raise UsageError("give --token or --token-file, not both")
        try:
            with open(args.token_file, encoding="utf-8") as f:
                token = f.readline().rstrip("\r\n")
        except (OSError, UnicodeDecodeError) as e:
            raise UsageError(f"--token-file {args.token_file}: cannot read it ({e})") from None
        if not token:
            raise UsageError(f"--token-file {args.token_file}: its first line is empty")
    hosts = tuple(h.strip() for h in ",".join(args.allow_host or []).split(",") if h.strip())
    return serve(host=args.host, port=args.port, data_dir=args.data_dir, token=token,
                 viewer_port=args.viewer_port, allowed_hosts=hosts, dask_scheduler=args.dask_scheduler,
                 dask_connect_timeout=args.dask_connect_timeout, max_accel_g=args.max_accel_g,
                 max_angular_accel_deg_s2=args.max_angular_accel_deg_s2, token_file=args.token_file)


# --- Dask: --workers / --scheduler, optimize-batch (issue 12) --------------------------------------------


def _add_dask_options(p: argparse.ArgumentParser, what: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"start a local Dask cluster of N worker processes (127.0.0.1, no dashboard) {what}")
    g.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="use an existing Dask cluster, e.g. tcp://HOST:8786 (workers with the same environment)")
    p.add_argument("--connect-timeout", type=_finite, default=10.0, metavar="S",
                   help="seconds to reach --scheduler and find a worker there (default 10)")


def _dask_client(args: argparse.Namespace, warm: bool = True) -> Any:
    """The Dask client of --workers / --scheduler (None without them), closed when the command ends;
    ``warm``: warm the workers' numba kernels (False when a DaskExecutor, which warms them itself, follows)."""
    workers, scheduler = getattr(args, "workers", None), getattr(args, "scheduler", None)
    if workers is None and scheduler is None:
        return None
    if workers is not None and workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    if args.connect_timeout <= 0:
        raise UsageError(f"--connect-timeout must be > 0, got {args.connect_timeout}")
    if scheduler is not None and "://" not in scheduler:
        raise UsageError(f"--scheduler: {scheduler!r} is not an address like tcp://HOST:8786")
    try:
        from motioncore.distributed import cluster

        return args.cleanup.enter_context(cluster(workers, scheduler, timeout=args.connect_timeout, warm=warm))
    except ImportError as e:
        raise UsageError(f"--workers/--scheduler: {e}") from None
    except ConnectionError as e:
        raise UsageError(f"--scheduler: {e}") from None
    except (OSError, TimeoutError) as e:
        raise UsageError(f"--scheduler {scheduler}: no workers answered within {args.connect_timeout:g} s "
                         f"({type(e).__name__}: {e})" if scheduler else f"--workers: {e}") from None


def _optimize_dask_kwargs(args: argparse.Namespace, n_members: int) -> dict[str, Any]:
    """``optimize``'s executor keyword for --workers / --scheduler ({} without them)."""
    if getattr(args, "workers", None) is None and getattr(args, "scheduler", None) is None:
        return {}
    if n_members < 2:
        raise UsageError("--workers/--scheduler on optimize spread a family's members x population over a "
                         "cluster: give several trajectories (one trajectory runs in process; many separate "
                         "ones: optimize-batch)")
    from motioncore.distributed import DaskExecutor

    return {"executor": DaskExecutor(_dask_client(args, warm=False))}


def _optimize_json(d: dict[str, Any], units: str) -> dict[str, Any]:
    """What ``optimize`` prints, from ``OptimizationResult.to_dict()``: the metric fields of ``drive`` at
    the top, then params, evaluations, iterations, wall_s, seed, start; then the rest as it is."""
    metrics = _metrics_out(d["metrics"], units)
    start_m = _metrics_out(d["start_metrics"], units)
    out: dict[str, Any] = {k: v for k, v in metrics.items() if k != "units"}
    out.update({k: v for k, v in d.items() if k not in ("units",)})
    out["metrics"] = metrics
    out["start_metrics"] = start_m
    out["start"] = start_m
    out["members"] = [{**m, "rms": _metrics_out({"rms": m["rms"]}, units)["rms"]} for m in d.get("members", [])]
    out["units"] = {**metrics["units"], **{k: v for k, v in d.get("units", {}).items() if k != "metrics"},
                    "metrics": "see metrics.units"}
    return out


def _batch_inputs(source: str) -> list[str]:
    """The trajectory CSVs of optimize-batch's DIR_OR_GROUP, sorted by name."""
    if not os.path.isdir(source):
        what = "does not exist" if not os.path.exists(source) else "is not a directory"
        raise UsageError(f"optimize-batch: {source} {what} (give a directory of trajectory CSVs, or a group's "
                         "name with --data-dir DIR)")
    files = sorted(os.path.join(source, f) for f in os.listdir(source)
                   if f.lower().endswith(".csv") and os.path.isfile(os.path.join(source, f)))
    if not files:
        raise UsageError(f"optimize-batch: no trajectory CSVs (*.csv) in {source}")
    return files


def _batch_group(ref: str, data_dir: str) -> tuple[dict[str, Any], list[dict[str, Any]], list[Any]]:
    """optimize-batch's DIR_OR_GROUP as a group (name or id) of the store in ``data_dir``: ({id, name},
    every member -- tuning and held out, in the group's order --, their trajectories from the store)."""
    from .store import NotFound

    store = _open_store(data_dir)
    try:
        try:
            g = store.find_group(ref)
        except NotFound:
            names = ", ".join(repr(x["name"]) for x in store.list_groups()) or "none"
            raise UsageError(f"optimize-batch: {ref} is not a directory, nor a group in --data-dir {data_dir} "
                             f"(its groups: {names})") from None
        members = list(g["members"])
        if not members:
            raise UsageError(f"optimize-batch: group {g['name']!r} has no members")
        trajs = [store.load_trajectory(m["trajectory"]) for m in members]
    finally:
        store.close()
    return {"id": g["id"], "name": g["name"]}, members, trajs


def _batch_stems(names: list[str]) -> list[str]:
    """File stems for a group's members: the member names made file-safe, made unique (``_2``, ``_3`` ...)."""
    out: list[str] = []
    for n in names:
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", n).strip("._") or "member"
        base, k = stem, 2
        while stem in out or stem == "summary":
            stem, k = f"{base}_{k}", k + 1
        out.append(stem)
    return out


BATCH_COLUMNS = ("name", "file", "result", "status", "feasible", "emc_start", "emc_best", "emc_change",
                 "travel_max_start", "travel_max", "evaluations", "wall_s", "error")


def _travel_max(md: dict[str, Any]) -> float:
    vals = [float(v) for key in ("travel", "travel_tail") for v in (md.get(key) or {}).values()]
    return max(vals) if vals else float("nan")


def cmd_optimize_batch(args: argparse.Namespace) -> int:
    import csv

    import motioncore as mc
    from motioncore.distributed import optimize_many


    opts = _options(args)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    group: dict[str, Any] | None = None
    members: list[dict[str, Any]] = []
    if args.data_dir is not None and not os.path.isdir(args.source):
        group, members, trajs = _batch_group(args.source, args.data_dir)
        files = [str(m["trajectory"]) for m in members]  # the "file" column: the store's trajectory id
        stems = _batch_stems([str(m["name"]) for m in members])
    else:
        files = _batch_inputs(args.source)
        trajs = []
        for path in files:  # read every input first: a bad file stops the batch before any work is done
            try:
                trajs.append(mc.read_trajectory(path, **_bounds(args)))
            except (ValueError, OSError) as e:
                raise UsageError(f"trajectory {path}: {e}") from None
        stems = [os.path.splitext(os.path.basename(f))[0] for f in files]
    sim = _load_simulator(args.simulator)
    start = None
    if args.start:
        start = _load_params(args.start, "start")
    try:
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {args.out}: {e.strerror}") from None

    t0 = time.perf_counter()
    client = _dask_client(args)
    where = ("in process" if client is None else
             f"on {len(client.scheduler_info().get('workers', {}))} Dask worker(s) at {client.scheduler.address}")
    sys.stderr.write(f"optimize-batch: {len(trajs)} trajectories {where}\n")
    done = [0]

    def on_done(i: int, item: Any) -> None:
        done[0] += 1
        if item.error is not None:
            line = f"error: {item.error}"
        else:
            r = item.result
            line = (f"E_MC {r.start_metrics.emc:.5g} -> {r.metrics.emc:.5g}, "
                    f"{'feasible' if r.feasible else 'NOT feasible'}, {r.status}")
        sys.stderr.write(f"[{done[0]}/{len(trajs)}] {stems[i]}: {line} ({item.wall_s:.1f} s)\n")
        sys.stderr.flush()

    items = optimize_many(trajs, sim, start, client=client, on_done=on_done, weights=weights, options=opts,
                          command=args.command_line)
    rows: list[dict[str, Any]] = []
    for path, stem, item in zip(files, stems, items, strict=True):
        row: dict[str, Any] = {"name": item.name, "file": path, "result": None, "status": "error",
                               "feasible": False, "emc_start": None, "emc_best": None, "emc_change": None,
                               "travel_max_start": None, "travel_max": None, "evaluations": None,
                               "wall_s": round(item.wall_s, 3), "error": item.error}
        if item.result is not None:
            d = item.result.to_dict()
            out = _optimize_json(d, args.units)
            target = os.path.join(args.out, stem + ".json")
            try:
                with open(target, "w", encoding="utf-8") as f:
                    f.write(_json_line(out) + "\n")
            except OSError as e:
                raise UsageError(f"cannot write {target}: {e.strerror}") from None
            emc0, emc1 = float(d["start_metrics"]["emc"]), float(d["metrics"]["emc"])
            row.update({"result": stem + ".json", "status": d["status"], "feasible": bool(d["feasible"]),
                        "emc_start": emc0, "emc_best": emc1,
                        "emc_change": (emc1 - emc0) / emc0 if emc0 else None,
                        "travel_max_start": _travel_max(d["start_metrics"]), "travel_max": _travel_max(d["metrics"]),
                        "evaluations": d["evaluations"]})
        if group is not None:  # a group's member: its store id and whether the group holds it out
            m = members[len(rows)]
            row.update({"trajectory": m["trajectory"], "held_out": bool(m["held_out"])})
        rows.append(row)
    wall = time.perf_counter() - t0
    summary = {"trajectories": rows, "count": len(rows), "feasible": sum(1 for r in rows if r["feasible"]),
               "errors": sum(1 for r in rows if r["error"]), "simulator": sim.name, "margin": opts.margin,
               "seed": opts.seed, "population": opts.population, "generations": opts.generations,
               "options": opts.to_dict(),
               "executor": ("in-process" if client is None else
                            {"workers": args.workers, "scheduler": args.scheduler}),
               "wall_s": round(wall, 3), "command": args.command_line,
               **({"group": group} if group is not None else {}),
               "units": {"emc_start": "E_MC (dimensionless)", "emc_best": "E_MC (dimensionless)",
                         "emc_change": "fraction of emc_start",
                         "travel_max": "largest travel (run or settling tail) over the axes, fraction of the limit",
                         "travel_max_start": "the same for the start set", "wall_s": "s"}}
    try:
        with open(os.path.join(args.out, "summary.json"), "w", encoding="utf-8") as f:
            f.write(_json_line(summary) + "\n")
        with open(os.path.join(args.out, "summary.csv"), "w", encoding="utf-8", newline="") as f:
            w = csv.DictWriter(f, fieldnames=BATCH_COLUMNS)
            w.writeheader()
            for r in rows:
                w.writerow({k: ("" if r[k] is None else r[k]) for k in BATCH_COLUMNS})
    except OSError as e:
        raise UsageError(f"cannot write the summary in {args.out}: {e.strerror}") from None
    print(_json_line(summary))  # what summary.json holds, as every command prints one JSON object
    sys.stderr.write(f"optimize-batch: {summary['feasible']}/{len(rows)} feasible, {summary['errors']} errors, "
                     f"{wall:.1f} s; results in {args.out}\n")
    return 0 if summary["feasible"] == len(rows) else 1


def _add_optimize_batch_parser(sub: Any) -> None:
    b = sub.add_parser("optimize-batch", help="tune every trajectory of a directory on its own; a summary table")
    b.add_argument("source", metavar="DIR_OR_GROUP",
                   help="a directory of trajectory CSVs (docs/formats.md), or a group's name or id in --data-dir "
                        "(every member, tuning and held out, tuned on its own)")
    b.add_argument("--out", required=True, metavar="DIR",
                   help="write one result JSON per trajectory (what optimize prints) and summary.csv / .json here")
    b.add_argument("--simulator", default="vms",
                   help=f"shipped name ({_shipped_simulators()}) or a simulator JSON (default vms)")
    b.add_argument("--start", default=None, help="starting parameter set JSON (default the paper's illustrative set)")
    b.add_argument("--weights", default=None, help="E_MC weights, e.g. surge=10,sway=1 (default the paper's)")
    b.add_argument("--margin", type=_finite, default=None, help="fraction of each travel limit allowed (default 1.0)")
    b.add_argument("--seed", type=int, default=None, help="random seed for every trajectory (default 0)")
    _add_search_options(b)
    b.add_argument("--units", choices=UNIT_SYSTEMS, default="paper", help="units of the RMS figures in the JSONs (default paper)")
    b.add_argument("--data-dir", default=None,
                   help="the store that holds trajectory groups (for a group name; default none: DIR_OR_GROUP is a directory)")
    _add_dask_options(b, "(one task per trajectory)")
    _add_bound_options(b, "a trajectory")
    b.set_defaults(func=cmd_optimize_batch)


def _finite(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{s!r} is not finite")
    return v


@functools.cache
def _shipped_simulators() -> str:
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


def _positive(s: str) -> float:
    v = _finite(s)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{s!r} is not > 0")
    return v


def _add_bound_options(p: argparse.ArgumentParser, what: str) -> None:
    """The physical bounds a trajectory is checked against (product section 3; domain [R] defaults)."""
    p.add_argument("--max-accel-g", type=_positive, default=None, metavar="G",
                   help=f"refuse {what} whose |specific force| exceeds G g, naming the row and column "
                        "(default 100, or MOTIONTUNE_MAX_ACCEL_G)")
    p.add_argument("--max-angular-accel-deg-s2", type=_positive, default=None, metavar="A",
                   help=f"refuse {what} whose |angular acceleration| (also of a differentiated rate) exceeds A "
                        "deg/s^2 (default 10000, or MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2)")


def _bounds(args: argparse.Namespace) -> dict[str, Any]:
    """``max_accel_g`` / ``max_angular_accel_deg_s2`` for the readers: the options, else the environment,
    else the library's defaults."""
    from motioncore.trajectory import MAX_ACCEL_G, MAX_ANGULAR_ACCEL_DEG_S2

    from .services import bound_setting

    try:
        return {"max_accel_g": bound_setting(getattr(args, "max_accel_g", None), "MOTIONTUNE_MAX_ACCEL_G",
                                             MAX_ACCEL_G),
                "max_angular_accel_deg_s2": bound_setting(getattr(args, "max_angular_accel_deg_s2", None),
                                                          "MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2",
                                                          MAX_ANGULAR_ACCEL_DEG_S2)}
    except ValueError as e:
        raise UsageError(str(e)) from None


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="motiontune", description="Motion-cueing parameter tuning for flight simulators.")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)

    s = sub.add_parser("serve", help="start the API, the dashboard and the 3D viewer")
    s.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1, loopback only)")
    s.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    s.add_argument("--data-dir", default="data", help="directory of the SQLite store (default ./data)")
    s.add_argument("--token", default=None, help="access token (or MOTIONTUNE_TOKEN, or --token-file, which keep "
                                                 "it out of ps); required off loopback, at least 16 characters there")
    s.add_argument("--token-file", default=None, help="read the access token from the first line of this file")
    s.add_argument("--allow-host", action="append", default=None, metavar="NAME",
                   help="a host name the server may be reached by besides its address and localhost (repeatable, "
                        "or comma-separated; also MOTIONTUNE_ALLOWED_HOSTS)")
    s.add_argument("--viewer-port", type=int, default=0, help="3D viewer port (default 0: a free one)")
    s.add_argument("--dask-scheduler", default=None, metavar="ADDR",
                   help="a Dask scheduler, e.g. tcp://HOST:8786 (or MOTIONTUNE_DASK_SCHEDULER): group optimise jobs "
                        "evaluate their members on that cluster (workers with the same environment)")
    s.add_argument("--dask-connect-timeout", type=_finite, default=10.0, metavar="S",
                   help="seconds a group job waits to reach --dask-scheduler and find a worker (default 10)")
    _add_bound_options(s, "uploads")
    s.set_defaults(func=cmd_serve)
    from .live.cli import register as _register_live
    _register_live(sub)                                  # live, base-emulator (server/live/cli.py)

    for name in ("drive", "optimize"):
        d = sub.add_parser(name, help=("drive a trajectory with a parameter set and print its metrics"
                                       if name == "drive" else "find the best parameter set under the travel limits"))
        if name == "drive":
            d.add_argument("trajectory", help="trajectory CSV (product section 3), or a foreign log with --mapping")
        else:
            d.add_argument("trajectory", nargs="*",
                           help="trajectory CSV (product section 3), or a foreign log with --mapping; two or more: "
                                "a family, one set tuned for all of them (--robust); none with --group")
        d.add_argument("--simulator", default="vms",
                       help=f"shipped name ({_shipped_simulators()}) or a simulator JSON (default vms)")
        _add_bound_options(d, "a trajectory")
        d.add_argument("--mapping", default=None, help="column mapping of a foreign log: jsbsim | flightgear | MAP.json "
                                                      "(default: the canonical CSV)")
        d.add_argument("--units", choices=UNIT_SYSTEMS, default="paper",
                       help="units of the printed RMS errors and of the --out CSV: paper (ft/s^2, deg/s^2, ft, deg; "
                            "default, as the input CSVs and the dashboard) or si (m/s^2, rad/s^2, m, rad); travel "
                            "figures are fractions of the limit either way")
        if name == "drive":
            d.add_argument("--params", required=True, help="parameter set JSON (product section 4)")
            d.add_argument("--pure-filter", action="store_true",
                           help="tilt, coordination, limiter and pilot offset off: each axis is exactly the paper's filter")
            d.add_argument("--out", default=None, help="write the time histories (run, then settling tail) to this CSV")
            d.add_argument("--otolith", choices=("young_meiry", "telban_cardullo"), default="young_meiry",
                           help="otolith model of the perceived error (docs/perception.md; default young_meiry)")
            d.set_defaults(func=cmd_drive)
        else:
            d.add_argument("--start", default=None,
                           help="starting parameter set JSON (default: the paper's illustrative G 0.75, Omega 0.3 rad/s)")
            d.add_argument("--weights", default=None,
                           help="E_MC weights, e.g. surge=10,sway=1 (default the paper's: 10,1,10,1,5,1)")
            d.add_argument("--margin", type=_finite, default=None,
                           help="fraction of each travel limit allowed, run and settling tail (default 1.0; 0.85 in practice)")
            d.add_argument("--seed", type=int, default=None, help="random seed (default 0; same seed, same answer)")
            d.add_argument("--method", choices=("global", "local"), default="global",
                           help="global: differential evolution + polish (default); local: trust-constr from the "
                                "start set, the paper's kind of method")
            d.add_argument("--no-per-axis", dest="per_axis", action="store_false",
                           help="turn off the default per-axis rule: no axis' RMS error worse than the start set's "
                                "(on by default when the start set is feasible)")
            d.add_argument("--per-axis-tolerance", type=_finite, default=None, metavar="X",
                           help="allow each axis' RMS up to (1 + X) x the start set's (default 0)")
            d.add_argument("--min-fidelity", default=None, metavar="AXIS=LEVEL,...",
                           help="least fidelity class per axis, e.g. surge=medium,pitch=high (default none)")
            d.add_argument("--no-tune-tilt", dest="tune_tilt", action="store_false",
                           help="keep the simulator's residual-tilt settings (tuned by default)")
            d.add_argument("--tune-initial-position", action="store_true",
                           help="also tune the cab's initial position per translational axis")
            d.add_argument("--objective", choices=("emc", "perceived"), default="emc",
                           help="what is minimised: emc (the paper's acceleration error, default) or perceived (the "
                                "same form on what the otolith and canal models sense; about 3x slower)")
            d.add_argument("--group", default=None, metavar="NAME",
                           help="tune one set for the tuning members of this group in the store of --data-dir "
                                "(weighted by the group's member weights); the held-out members are driven with "
                                "the result and reported under held_out")
            d.add_argument("--data-dir", default="data", help="the store holding --group (default ./data)")
            d.add_argument("--robust", choices=("mean", "worst", "cvar"), default=None,
                           help="a family (two or more trajectories, or --group): minimise the mean of the members' "
                                "E_MC (default), the worst, or the CVaR (mean of the worst 1 - --cvar-level share); "
                                "the travel limits hold on every member (docs/robust.md)")
            d.add_argument("--cvar-level", type=_finite, default=None, metavar="A",
                           help="CVaR level in (0, 1) for --robust cvar (default 0.8: the worst 20 %%)")
            d.add_argument("--out", required=True, help="write the best parameter set (with provenance) to this JSON")
            _add_search_options(d)
            _add_dask_options(d, "for a family (several trajectories): members x population evaluations")
            d.set_defaults(func=cmd_optimize)
    _add_optimize_batch_parser(sub)

    g = sub.add_parser("group", help="trajectory groups in a store: list, show, create, delete (no server needed)")
    gs = g.add_subparsers(dest="group_cmd", required=True, parser_class=_Parser)
    gl = gs.add_parser("list", help="one JSON line per group")
    gsh = gs.add_parser("show", help="a group and its members as JSON")
    gsh.add_argument("name", help="group name (or id)")
    gc = gs.add_parser("create", help="upload the CSVs as trajectories and make them a group")
    gc.add_argument("name", help="group name (unique in the store)")
    gc.add_argument("trajectories", nargs="*", metavar="CSV", help="the tuning members")
    gc.add_argument("--held-out", nargs="+", action="extend", default=None, metavar="CSV",
                    help="members reported after tuning, never tuned on")
    gc.add_argument("--description", default="", help="free text (default empty)")
    gc.add_argument("--mapping", default=None, help="column mapping of foreign logs: jsbsim | flightgear | MAP.json")
    _add_bound_options(gc, "a member")
    gd = gs.add_parser("delete", help="delete a group (its trajectories stay unless --with-trajectories)")
    gd.add_argument("name", help="group name (or id)")
    gd.add_argument("--with-trajectories", action="store_true",
                    help="also delete the members that are in no other group")
    for sp in (gl, gsh, gc, gd):
        sp.add_argument("--data-dir", default="data", help="directory of the SQLite store (default ./data)")
    g.set_defaults(func=cmd_group)

    t = sub.add_parser("tradeoff", help="the fidelity-margin curve: the optimum at a sweep of travel margins")
    t.add_argument("trajectory", help="trajectory CSV (product section 3), or a foreign log with --mapping")
    t.add_argument("--start", required=True, help="the user's parameter set JSON (start and per-axis reference)")
    t.add_argument("--simulator", default="vms", help=f"shipped name ({_shipped_simulators()}) or a simulator JSON "
                                                     "(default vms)")
    t.add_argument("--mapping", default=None,
                   help="column mapping of a foreign log: jsbsim | flightgear | MAP.json (default: the canonical CSV)")
    t.add_argument("--margins", default="0.6:1.0:0.05",
                   help="start:stop:step (stop included) or a comma list of fractions of the travel limits "
                        "(default 0.6:1.0:0.05)")
    t.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    t.add_argument("--weights", default=None, help="E_MC weights, e.g. surge=10,sway=1 (default the paper's)")
    t.add_argument("--objective", choices=("emc", "perceived"), default="emc",
                   help="what each optimum minimises (default emc); both are reported")
    t.add_argument("--per-axis", dest="per_axis_mode", choices=("optimizer", "off"), default="optimizer",
                   help="optimizer: the per-axis rule where the start set fits the margin, as `optimize` (default); "
                        "off: the pure cost of the margin")
    t.add_argument("--out", default=None, metavar="DIR",
                   help="also write DIR/tradeoff.csv (one row per margin) and DIR/params_<margin>.json")
    _add_search_options(t)
    _add_bound_options(t, "a trajectory")
    t.set_defaults(func=cmd_tradeoff)

    o = sub.add_parser("omct", help="Objective Motion Cueing Test: the ten frequency responses of a parameter set")
    o.add_argument("--params", required=True, help="parameter set JSON (product section 4)")
    o.add_argument("--simulator", default="vms", help=f"shipped name ({_shipped_simulators()}) or a simulator JSON (default vms)")
    o.add_argument("--criteria", default=None,
                   help="criterion bands: a JSON file (docs/omct.md) or a shipped name (example-illustrative, an "
                        "invented illustration, not ICAO); default none (in_band null)")
    o.add_argument("--amplitudes", default=None, metavar="FILE",
                   help="input amplitude table, JSON {\"<test 1..10>\": [12 values, one per frequency]} as the API's "
                        "\"amplitudes\", always SI whatever --units (rad for tests 1-3, 7-8; m/s^2 of specific force "
                        "for 4-6, 9-10; docs/omct.md); tests left out keep the defaults (default: min(1 deg, "
                        "(10 deg/s^2)/w^2) rotational, 0.05 g * min(1, (w/2)^2) translational)")
    o.add_argument("--out", default=None, help="also write one CSV row per test and frequency to this file")
    o.add_argument("--pure-filter", action="store_true",
                   help="tilt, coordination, limiter and pilot offset off: tests 1-6 are then the paper's filter H(jw)")
    o.add_argument("--rotational-input", choices=("trim", "gravity"), default="trim",
                   help="rotational tests: trim keeps the specific force at (0, 0, -g) (default, ICAO's reading); "
                        "gravity feeds the gravity component the aircraft's attitude implies")
    o.add_argument("--units", choices=UNIT_SYSTEMS, default="paper",
                   help="units of the printed input amplitudes: paper (deg, ft/s^2; default) or si (rad, m/s^2); "
                        "gains are ratios (tests 7-8 g/rad, 9-10 rad/g) and phases degrees either way")
    o.set_defaults(func=cmd_omct)

    f = sub.add_parser("fidelity", help="modified-Sinacori boundaries and classes in (G, Omega) space")
    fs = f.add_subparsers(dest="fid_cmd", required=True, parser_class=_Parser)
    b = fs.add_parser("boundary", help="the gain on a boundary at a washout frequency (null beyond its end)")
    b.add_argument("--axis", choices=("translation", "rotation"), required=True, help="kind of axis")
    b.add_argument("--level", choices=("high", "medium"), required=True,
                   help="high = the high/medium boundary, medium = the medium/low one")
    b.add_argument("--omega", type=_finite, required=True, help="washout frequency Omega, rad/s")
    c = fs.add_parser("classify", help="the fidelity class of a (G, Omega) point")
    c.add_argument("--axis", choices=("translation", "rotation"), required=True, help="kind of axis")
    c.add_argument("--gain", type=_finite, required=True, help="attenuation gain G (dimensionless)")
    c.add_argument("--omega", type=_finite, required=True, help="washout frequency Omega, rad/s")
    f.set_defaults(func=cmd_fidelity)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.command_line = _command_line(argv)
        with contextlib.ExitStack() as cleanup:  # a Dask cluster started for the command closes with it
            args.cleanup = cleanup
            return int(args.func(args))
    except UsageError as e:
        sys.stderr.write(str(e).splitlines()[0] + "\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except BrokenPipeError:  # stdout closed early (e.g. `| head`): not an error worth a traceback
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - keep the interpreter's final flush quiet
        except OSError:
            pass
        return 141


if __name__ == "__main__":
    raise SystemExit(main())
