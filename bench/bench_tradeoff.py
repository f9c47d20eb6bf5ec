"""Trade-off sweep benchmark (issue 15): the 9-margin fidelity-margin curve on the Shuttle.

``motioncore.tradeoff.tradeoff`` on ``shuttle_approach_landing.csv`` from ``shuttle_standard.json``,
margins 0.6:1.0:0.05, per-axis rule as the optimiser (the CLI's default), seed 0, measured in one
process after a warm-up (numba caches loaded, threads started, scipy imported), ``--repeats`` times
(default 3): min and median wall.  Yardstick, in the same process and interleaved with the sweeps:
one default optimisation (``mc.optimize``, global, margin 1.0) — the machine is shared and absolute
times wander, the ratio sweep / optimisation wanders less.  Also per margin: E_MC, feasibility, the
method used and the evaluations, and whether the curve is monotone within each regime of the rule.
Target: sweep <= 10 s (min) after warm-up.

Run: .venv/bin/python bench/bench_tradeoff.py [--repeats N] [--out bench/results/tradeoff.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TRAJ = ROOT / "sample_trajectories" / "shuttle_approach_landing.csv"
START = ROOT / "sample_trajectories" / "shuttle_standard.json"
TARGET_S = 10.0


def monotone(points: list[dict[str, Any]], tol: float = 1e-9) -> bool:
    """Never a better E_MC at a smaller margin, within each regime of the per-axis rule."""
    for a, b in zip(points, points[1:], strict=False):
        if a["per_axis_rule"] == b["per_axis_rule"] and a["feasible"] and b["feasible"] and b["emc"] > a["emc"] + tol:
            return False
    return True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "tradeoff.json"))
    args = ap.parse_args()
    import motioncore as mc
    from motioncore.tradeoff import parse_margins, tradeoff

    traj = mc.read_trajectory(str(TRAJ))
    start = mc.load_parameter_set(str(START))
    sim = mc.load_simulator("vms")
    margins = parse_margins("0.6:1.0:0.05")
    t0 = time.perf_counter()
    mc.optimize(traj, sim, start=start, seed=99, generations=1)  # warm-up: numba caches, threads, scipy
    tradeoff(traj, sim, start, [0.9, 0.85], seed=99, generations=2)
    warm_s = time.perf_counter() - t0
    sweeps: list[float] = []
    yard: list[float] = []
    res = None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        mc.optimize(traj, sim, start=start, margin=1.0, seed=0)
        yard.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        res = tradeoff(traj, sim, start, margins, seed=0)
        sweeps.append(time.perf_counter() - t0)
    assert res is not None
    d = res.to_dict()
    pts = [{"margin": p["margin"], "emc": p["emc"], "perceived": p["perceived"], "feasible": p["feasible"],
            "method": p["method"], "evaluations": p["evaluations"], "wall_s": p["wall_s"],
            "raw_emc": p["raw_emc"], "adopted_from": p["adopted_from"], "per_axis_rule": p["per_axis_rule"],
            "status": p["status"]} for p in d["points"]]
    out = {"trajectory": TRAJ.name, "start": START.name, "margins": margins, "repeats": args.repeats,
           "warmup_s": warm_s, "sweep_wall_s": sweeps, "sweep_wall_s_min": min(sweeps),
           "sweep_wall_s_median": statistics.median(sweeps), "yardstick_optimize_s": yard,
           "yardstick_optimize_s_min": min(yard), "yardstick_optimize_s_median": statistics.median(yard),
           "ratio_sweep_to_optimize_median": statistics.median(sweeps) / statistics.median(yard),
           "evaluations": d["evaluations"], "rule_switch": d["rule_switch"], "monotone_within_regimes": monotone(pts),
           "target_s": TARGET_S, "meets_target": min(sweeps) <= TARGET_S, "points": pts,
           "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()}}
    print(f"sweep of {len(margins)} margins: min {min(sweeps):.2f} s, median {statistics.median(sweeps):.2f} s "
          f"(target <= {TARGET_S:g} s); one optimisation: min {min(yard):.2f} s, median {statistics.median(yard):.2f} s; "
          f"ratio {out['ratio_sweep_to_optimize_median']:.2f}; {d['evaluations']} evaluations; "
          f"monotone within regimes: {out['monotone_within_regimes']}")
    for p in pts:
        print(f"  margin {p['margin']:.2f}  E_MC {p['emc']:.4f}  {p['method']:6s}  evals {p['evaluations']:5d}  "
              f"{p['wall_s']:.2f} s  {'rule' if p['per_axis_rule'] else '    '}  {p['status']}"
              + (f"  adopted from {p['adopted_from']:g}" if p["adopted_from"] is not None else ""))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
