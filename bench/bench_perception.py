"""Perceived-motion error benchmark (issue 15): what the perceived error costs next to the drive.

On the Shuttle sample (``shuttle_approach_landing.csv``, standard set, ``vms``), in one process
after a warm-up, interleaved, ``--repeats`` times (default 30): the drive (``mc.drive``, full
histories, the denominator of the ratio), and the perceived-motion error of that drive
(``motioncore.perception.perceived_error``)

* uncached: the denominators Σ V(A*)² computed as well (the vestibular models run on the desired
  signals too: what ``mc.evaluate`` does for one drive);
* cached: the denominators given (a trajectory's constant: what an optimiser with the perceived
  objective does for every candidate after the first).

Ratios are of the medians (and of the minima); the machine is shared and absolute times wander,
the ratio in the same process wanders less.  Target: perceived (uncached) <= 0.5 x the drive.

Run: .venv/bin/python bench/bench_perception.py [--repeats N] [--out bench/results/perception.json]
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

ROOT = Path(__file__).resolve().parents[1]
TRAJ = ROOT / "sample_trajectories" / "shuttle_approach_landing.csv"
START = ROOT / "sample_trajectories" / "shuttle_standard.json"
TARGET = 0.5


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "perception.json"))
    args = ap.parse_args()
    import numpy as np

    import motioncore as mc
    from motioncore.perception import DEFAULT_PERCEPTION, perceived_denominators, perceived_error

    traj = mc.read_trajectory(str(TRAJ))
    ps = mc.load_parameter_set(str(START))
    sim = mc.load_simulator("vms")
    w = mc.parse_weights(None)
    dt = 1.0 / sim.rate_hz
    res = mc.drive(traj, ps, sim)  # warm-up: numba caches
    denom = perceived_denominators(res.desired, dt)
    ref = perceived_error(res.desired, res.produced, dt, w)
    assert perceived_error(res.desired, res.produced, dt, w, denom=denom).error == ref.error
    t_drive: list[float] = []
    t_unc: list[float] = []
    t_cac: list[float] = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = mc.drive(traj, ps, sim)
        t_drive.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        perceived_error(res.desired, res.produced, dt, w)
        t_unc.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        perceived_error(res.desired, res.produced, dt, w, denom=denom)
        t_cac.append(time.perf_counter() - t0)

    def stats(v: list[float]) -> dict[str, float]:
        return {"min_s": min(v), "median_s": statistics.median(v)}

    d, u, c = stats(t_drive), stats(t_unc), stats(t_cac)
    out = {"trajectory": TRAJ.name, "samples": int(res.desired.shape[0]), "rate_hz": sim.rate_hz,
           "repeats": args.repeats, "drive": d, "perceived_uncached": u, "perceived_cached": c,
           "ratio_uncached_median": u["median_s"] / d["median_s"], "ratio_cached_median": c["median_s"] / d["median_s"],
           "ratio_uncached_min": u["min_s"] / d["min_s"], "ratio_cached_min": c["min_s"] / d["min_s"],
           "target_ratio": TARGET, "perceived_error": ref.error, "dead_zone": DEFAULT_PERCEPTION.dead_zone,
           "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
                       "platform": platform.platform()}}
    out["meets_target"] = out["ratio_uncached_median"] <= TARGET
    print(f"drive: median {d['median_s'] * 1e3:.2f} ms (min {d['min_s'] * 1e3:.2f}); perceived error uncached: "
          f"median {u['median_s'] * 1e3:.2f} ms = {out['ratio_uncached_median']:.2f} x the drive (min ratio "
          f"{out['ratio_uncached_min']:.2f}); cached denominators: median {c['median_s'] * 1e3:.2f} ms = "
          f"{out['ratio_cached_median']:.2f} x (target <= {TARGET:g} x)")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
