"""The ``motiontune`` command line (product spec section 5).

Exit status 0 on success, 2 on bad input with a one-line message on stderr; never a traceback
for a user error.
"""

from __future__ import annotations

import argparse
import json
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


def _load_inputs(args: argparse.Namespace) -> tuple[Any, Any]:
    import motioncore as mc

    mapping = getattr(args, "mapping", None)
    try:
        traj = mc.read_trajectory(args.trajectory, mapping=mapping)
    except (ValueError, OSError) as e:
        raise UsageError(f"trajectory {args.trajectory}: {e}") from None
    try:
        sim = mc.load_simulator(args.simulator)
    except (ValueError, OSError) as e:
        raise UsageError(f"simulator: {e}") from None
    return traj, sim


def _metrics_json(m: Any) -> dict[str, Any]:
    return {"emc": m.emc, "rms": m.rms, "travel": m.travel, "feasible": m.feasible}


def _write_drive_csv(res: Any, path: str) -> None:
    import numpy as np

    from motioncore.units import AXES, ROTATIONAL, TRANSLATIONAL

    head = ["time [s]"]
    cols = [res.time]
    for kind, arr in (("desired", res.desired), ("produced", res.produced)):
        for i, a in enumerate(AXES):
            if a == "heave":
                head.append(f"{kind}_heave_plus_g [m/s^2]")
                cols.append(arr[:, i] + 9.80665)
            else:
                head.append(f"{kind}_{a} [{'m/s^2' if a in TRANSLATIONAL else 'rad/s^2'}]")
                cols.append(arr[:, i])
    for i, a in enumerate(AXES):
        head.append(f"cab_{a} [{'m' if a not in ROTATIONAL else 'rad'}]")
        cols.append(res.position[:, i])
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(",".join(head) + "\n")
            np.savetxt(f, np.column_stack(cols), delimiter=",", fmt="%.9g")
    except OSError as e:
        raise UsageError(f"cannot write {path}: {e.strerror}") from None


def cmd_drive(args: argparse.Namespace) -> int:
    import motioncore as mc

    traj, sim = _load_inputs(args)
    try:
        params = mc.load_parameter_set(args.params)
    except ValueError as e:
        raise UsageError(f"params: {e}") from None
    if args.pure_filter:
        sim = sim.pure_filter()
    res = mc.drive(traj, params, sim)
    m = mc.evaluate(res)
    if args.out:
        _write_drive_csv(res, args.out)
    print(json.dumps(_metrics_json(m)))
    return 0


def cmd_optimize(args: argparse.Namespace) -> int:
    import motioncore as mc

    traj, sim = _load_inputs(args)
    start = None
    if args.start:
        try:
            start = mc.load_parameter_set(args.start)
        except ValueError as e:
            raise UsageError(f"start: {e}") from None
    try:
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if not (0 < args.margin <= 1):
        raise UsageError(f"--margin must be in (0, 1], got {args.margin}")

    last = [0.0]

    def progress(p: dict[str, Any]) -> None:
        now = time.monotonic()
        if now - last[0] < 0.1 and not p.get("final"):
            return
        last[0] = now
        frac = float(p.get("fraction", 0.0))
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        sys.stderr.write(f"\r[{bar}] it {p['iteration']:4d}  evals {p['evaluations']:6d}  "
                         f"best E_MC {p['best_emc']:.5g}  worst constraint {p['worst_constraint']:+.3g}")
        sys.stderr.flush()

    res = mc.optimize(traj, sim, start=start, weights=weights, margin=args.margin, seed=args.seed,
                      progress=progress, extended=args.extended)
    sys.stderr.write("\n")
    try:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump(res.params.to_dict(), f, indent=2)
    except OSError as e:
        raise UsageError(f"cannot write {args.out}: {e.strerror}") from None
    out = _metrics_json(res.metrics)
    out.update({"params": res.params.to_dict(), "evaluations": res.evaluations, "iterations": res.iterations,
                "wall_s": res.wall_s, "seed": res.seed, "start": _metrics_json(res.start_metrics),
                "message": res.message})
    print(json.dumps(out))
    return 0 if res.metrics.feasible else 1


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
    from .app import serve

    return serve(host=args.host, port=args.port, data_dir=args.data_dir, token=args.token,
                 viewer_port=args.viewer_port)


def _finite(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"{s!r} is not finite")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="motiontune", description="Motion-cueing parameter tuning for flight simulators.")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)

    s = sub.add_parser("serve", help="start the API, the dashboard and the 3D viewer")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8000)
    s.add_argument("--data-dir", default="data")
    s.add_argument("--token", default=None, help="access token (or MOTIONTUNE_TOKEN); required off loopback")
    s.add_argument("--viewer-port", type=int, default=0, help="3D viewer port (0 picks a free one)")
    s.set_defaults(func=cmd_serve)

    for name in ("drive", "optimize"):
        d = sub.add_parser(name)
        d.add_argument("trajectory")
        d.add_argument("--simulator", default="vms")
        d.add_argument("--mapping", default=None, help="jsbsim | flightgear | MAP.json")
        if name == "drive":
            d.add_argument("--params", required=True)
            d.add_argument("--pure-filter", action="store_true")
            d.add_argument("--out", default=None)
            d.set_defaults(func=cmd_drive)
        else:
            d.add_argument("--start", default=None)
            d.add_argument("--weights", default=None)
            d.add_argument("--margin", type=_finite, default=1.0)
            d.add_argument("--seed", type=int, default=0)
            d.add_argument("--extended", action="store_true",
                           help="also optimise the residual-tilt parameters")
            d.add_argument("--out", required=True)
            d.set_defaults(func=cmd_optimize)

    f = sub.add_parser("fidelity")
    fs = f.add_subparsers(dest="fid_cmd", required=True, parser_class=_Parser)
    b = fs.add_parser("boundary")
    b.add_argument("--axis", choices=("translation", "rotation"), required=True)
    b.add_argument("--level", choices=("high", "medium"), required=True)
    b.add_argument("--omega", type=_finite, required=True)
    c = fs.add_parser("classify")
    c.add_argument("--axis", choices=("translation", "rotation"), required=True)
    c.add_argument("--gain", type=_finite, required=True)
    c.add_argument("--omega", type=_finite, required=True)
    f.set_defaults(func=cmd_fidelity)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except UsageError as e:
        sys.stderr.write(str(e).splitlines()[0] + "\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
