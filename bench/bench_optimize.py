"""Optimiser benchmark on the Shuttle sample (issue: the optimiser).  Prints and saves
bench/results/optimize.json.

* wall time, evaluations and E_MC of the default optimisation (margin 1.0 and 0.85, start = the
  standard set, seed 0), measured in a fresh process after a short warm-up run (numba cache loaded, threads started);
* peak memory (max RSS of that process);
* the optimality gap against a long global search: differential evolution with 4x the population
  and 3 restarts, at least 20,000 evaluations, plus the same polish; gap = (E_default - E_long) / E_long.
Targets: <= 5 s (aim <= 2 s) wall, <= 300 MB, gap <= 1 %.

Run: .venv/bin/python bench/bench_optimize.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

TRAJ = "sample_trajectories/shuttle_approach_landing.csv"
START = "sample_trajectories/shuttle_standard.json"

CHILD = r"""
import json, resource, sys, time
import motioncore as mc
traj = mc.read_trajectory(sys.argv[1]); start = mc.load_parameter_set(sys.argv[2]); sim = mc.load_simulator("vms")
mc.drive(traj, start, sim)
from motioncore.drive import drive_batch
drive_batch(traj, start.vector()[None, :], sim)   # load the compiled kernels (cache) before timing
t0 = time.perf_counter()
mc.optimize(traj, sim, start=start, seed=99, generations=1)  # warm-up: threads, scipy.optimize import
first_call_extra_s = time.perf_counter() - t0
out = {}
for margin in (1.0, 0.85):
    t0 = time.perf_counter()
    r = mc.optimize(traj, sim, start=start, margin=margin, seed=0)
    out[str(margin)] = {"wall_s": time.perf_counter() - t0, "evaluations": r.evaluations, "iterations": r.iterations,
                        "emc": r.metrics.emc, "start_emc": r.start_metrics.emc, "feasible": r.feasible,
                        "params": r.params.vector().tolist()}
out["warmup_call_s"] = first_call_extra_s
out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def long_search(margin: float) -> dict[str, float]:
    import motioncore as mc

    traj = mc.read_trajectory(TRAJ)
    sim = mc.load_simulator("vms")
    start = mc.load_parameter_set(START)
    best = None
    evals = 0
    t0 = time.perf_counter()
    for seed in (101, 102, 103):
        r = mc.optimize(traj, sim, start=start, margin=margin, seed=seed, population=160, generations=60)
        evals += r.evaluations
        if r.feasible and (best is None or r.metrics.emc < best.metrics.emc):
            best = r
    assert best is not None
    return {"emc": best.metrics.emc, "evaluations": evals, "wall_s": time.perf_counter() - t0}


def main() -> None:
    env = dict(os.environ)
    p = subprocess.run([sys.executable, "-c", CHILD, TRAJ, START], capture_output=True, text=True, check=True, env=env)
    res = json.loads(p.stdout)
    for margin in (1.0, 0.85):
        ref = long_search(margin)
        d = res[str(margin)]
        d["long_search"] = ref
        d["optimality_gap"] = (d["emc"] - ref["emc"]) / ref["emc"]
    res["cpu_count"] = os.cpu_count()
    res["targets"] = {"wall_s": 5.0, "aim_wall_s": 2.0, "peak_rss_mb": 300, "optimality_gap": 0.01}
    print(json.dumps(res, indent=2))
    out = Path(__file__).parent / "results" / "optimize.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
