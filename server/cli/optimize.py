"""``motiontune optimize``: one trajectory, a family (--robust) or a store's group (--group) tuned; the
best set written with its provenance, the result printed."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from ._common import (
    UsageError,
    add_input_options,
    finite,
    json_line,
    load_inputs,
    load_params,
    load_simulator,
    metrics_out,
    open_store,
    store_errors,
)
from ._search import (
    add_dask_options,
    add_search_options,
    add_tuning_inputs,
    optimize_dask_kwargs,
    optimize_json,
    options_from_args,
    parse_min_fidelity,
)


def register(sub: Any) -> None:
    d = sub.add_parser("optimize", help="find the best parameter set under the travel limits")
    d.add_argument("trajectory", nargs="*",
                   help="trajectory CSV (docs/formats.md), or a foreign log with --mapping; two or more: "
                        "a family, one set tuned for all of them (--robust); none with --group")
    add_input_options(d)
    add_tuning_inputs(d)
    d.add_argument("--seed", type=int, default=None, help="random seed (default 0; same seed, same answer)")
    d.add_argument("--method", choices=("global", "local"), default="global",
                   help="global: differential evolution + polish (default); local: trust-constr from the "
                        "start set, the paper's kind of method")
    d.add_argument("--no-per-axis", dest="per_axis", action="store_false",
                   help="turn off the default per-axis rule: no axis' RMS error worse than the start set's "
                        "(on by default when the start set is feasible)")
    d.add_argument("--per-axis-tolerance", type=finite, default=None, metavar="X",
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
    d.add_argument("--cvar-level", type=finite, default=None, metavar="A",
                   help="CVaR level in (0, 1) for --robust cvar (default 0.8: the worst 20 %%)")
    d.add_argument("--out", required=True, help="write the best parameter set (with provenance) to this JSON")
    add_search_options(d)
    add_dask_options(d, "for a family (several trajectories): members x population evaluations")
    d.set_defaults(func=cmd_optimize)


def _group_targets(args: argparse.Namespace) -> tuple[list[Any], dict[str, Any], list[tuple[str, Any]], dict[str, Any]]:
    """``--group``: (tuning members, member_names / member_weights, held-out (name, trajectory), {id, name})."""
    store = open_store(args.data_dir)
    try:
        g = store_errors(store.find_group, args.group)
        tuning = [m for m in g["members"] if not m["held_out"]]
        trajs = [store.load_trajectory(m["trajectory"]) for m in tuning]
        held = [(m["name"], store.load_trajectory(m["trajectory"])) for m in g["members"] if m["held_out"]]
    finally:
        store.close()
    kw = {"member_names": [m["name"] for m in tuning], "member_weights": [m["weight"] for m in tuning]}
    return trajs, kw, held, {"id": g["id"], "name": g["name"]}


def cmd_optimize(args: argparse.Namespace) -> int:
    import motioncore as mc


    min_fidelity = parse_min_fidelity(args.min_fidelity)
    opts = options_from_args(args, min_fidelity=min_fidelity or {}, robust=args.robust or "mean")
    if args.group is None and not args.trajectory:
        raise UsageError("optimize: give a trajectory CSV (or several), or --group NAME --data-dir DIR")
    if args.group is not None and args.trajectory:
        raise UsageError("optimize: give trajectory CSVs or --group NAME, not both")
    group_kw: dict[str, Any] = {}
    held_out: list[tuple[str, Any]] = []
    group: dict[str, Any] | None = None
    if args.group is not None:
        trajs, group_kw, held_out, group = _group_targets(args)
        sim = load_simulator(args.simulator)
        family = True
    else:
        files = list(args.trajectory)
        if len(files) > 1 and len(set(files)) != len(files):
            raise UsageError("optimize: a trajectory is given twice (each member of a family once)")
        trajs = []
        for path in files:
            args.trajectory = path
            traj, sim = load_inputs(args)
            trajs.append(traj)
        args.trajectory = files
        family = len(trajs) > 1
    if args.robust is not None and not family:
        raise UsageError("--robust needs two or more trajectories (a family to tune one set on) or --group")
    start = None
    if args.start:
        start = load_params(args.start, "start")
    try:
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None

    dask_kw = optimize_dask_kwargs(args, n_members=len(trajs))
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
    out = optimize_json(d, args.units)
    if group is not None:
        out["group"] = group
        out["held_out"] = held_report
        out["held_out_feasible"] = all(h["feasible"] for h in held_report) if held_report else None
        out["held_out_within_limits"] = (all(h["feasible_at_limits"] for h in held_report)
                                         if held_report else None)
        for h in held_report:
            sys.stderr.write(f"held out {h['name']}: E_MC {h['emc']:.4g}, max travel {h['max_travel']:.3f}, "
                             f"{'feasible' if h['feasible'] else 'INFEASIBLE: ' + '; '.join(h['violations'])}\n")
    print(json_line(out))
    return 0 if res.feasible and all(h["feasible"] for h in held_report) else 1


def _held_out_report(held_out: list[tuple[str, Any]], params: Any, sim: Any, weights: Any,
                     margin: float, units: str) -> list[dict[str, Any]]:
    """Each held-out member driven with the result (rms in ``units``, as the rest of the output)."""
    from motioncore.reports import member_report

    return [metrics_out({"name": name, "held_out": True, **member_report(traj, params, sim, weights, margin)}, units)
            for name, traj in held_out]
