"""Speed of the default optimisation against issue 21's targets, measured side by side with a yardstick.

In one process, after a warm-up (numba cache loaded, threads started), alternating so that every
figure sees the same machine load:

* **yardstick**: one batch drive of 40 fixed parameter sets over the whole Shuttle run and its 30 s
  tail (``drive_batch``, no cut-off) — the optimiser's own kernel, so ``optimise / yardstick`` is the
  search's cost in 40-set generations, which does not depend on the load;
* **optimise**: ``mc.optimize`` of the Shuttle from the standard set, margin 1.0, seed 0, the defaults
  (keep_cues, the convergence criterion, multi-start polish), in process;
* **cli**: the same as a ``motiontune optimize`` process (interpreter start, imports, numba cache load,
  the search, the JSON), wall time of the whole process;
* **robust** (``--robust``): ``mc.optimize`` of the committed family's 8 tuning members, robust mean.

Each: min and median of ``--repeats``; the drive steps the search ran (``convergence.drive_steps``:
a load-independent work count, as an instruction count would be) and the cut-off's saved share.
``estimate_quiet_s`` = (optimise / yardstick, min over repeats) x the yardstick's quiet-machine time
``--quiet-yardstick-ms`` (default: the figure of bench/results/drive.json's 64-set batch, 1.26 ms per
set: 40 sets = 50 ms), i.e. what the search would take on an idle machine.  Targets (issue 21): 2 s in
process, 4 s as a CLI process, 10 s robust.  Prints and saves bench/results/speed.json.

Run: .venv/bin/python bench/bench_speed.py [--repeats 3] [--robust] [--cli]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
TRAJ = ROOT / "sample_trajectories" / "shuttle_approach_landing.csv"
START = ROOT / "sample_trajectories" / "shuttle_standard.json"
FAMILY = ROOT / "sample_trajectories" / "families" / "shuttle_approach"
TARGETS = {"in_process_s": 2.0, "cli_s": 4.0, "robust_s": 10.0}


def stats(xs: list[float]) -> dict[str, Any]:
    return {"min": min(xs), "median": statistics.median(xs), "all": xs}


def main() -> None:
    from runinfo import loadavg, run_info

    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--robust", action="store_true", help="also the 8-member robust family")
    ap.add_argument("--cli", action="store_true", help="also the CLI process")
    ap.add_argument("--quiet-yardstick-ms", type=float, default=40 * 1.261, help="the yardstick on an idle machine")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "speed.json"))
    a = ap.parse_args()
    load0 = loadavg()

    import motioncore as mc
    from motioncore.drive import drive_batch

    traj = mc.read_trajectory(str(TRAJ))
    start = mc.load_parameter_set(str(START))
    sim = mc.load_simulator("vms")
    rng = np.random.default_rng(0)
    vecs = np.column_stack([rng.uniform(0.2, 1.0, (40, 6)), rng.uniform(0.1, 2.0, (40, 6))])

    def yardstick() -> float:
        t0 = time.perf_counter()
        drive_batch(traj, vecs, sim)
        return time.perf_counter() - t0

    t0 = time.perf_counter()
    mc.optimize(traj, sim, start=start, seed=99, generations=1)  # warm-up
    warm = time.perf_counter() - t0
    for _ in range(3):
        yardstick()

    members = []
    if a.robust:
        from motioncore.trajectory import read_trajectory

        members = [read_trajectory(str(p)) for p in sorted(FAMILY.glob("m0*.csv"))][:8]

    out: dict[str, Any] = {"warmup_s": warm, "targets": TARGETS}
    runs: dict[str, list[float]] = {"yardstick": [], "optimise": [], "cli": [], "robust": [], "ratio": [],
                                    "cli_ratio": [], "robust_ratio": []}
    last: dict[str, Any] = {}
    exe = str(Path(sys.executable).with_name("motiontune"))
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.repeats + (1 if a.cli else 0)):
            y0 = yardstick()
            t0 = time.perf_counter()
            r = mc.optimize(traj, sim, start=start, margin=1.0, seed=0)
            w = time.perf_counter() - t0
            y1 = yardstick()
            ys = 0.5 * (y0 + y1)
            if i < a.repeats:
                runs["yardstick"].append(ys)
                runs["optimise"].append(w)
                runs["ratio"].append(w / ys)
            last["optimise"] = {"emc": r.metrics.emc, "status": r.status, "evaluations": r.evaluations,
                                "drive_steps": r.convergence.get("drive_steps"),
                                "cut_saved": r.convergence.get("cut_off", {}).get("saved"),
                                "generations": r.convergence.get("generations"), "cues_lost": list(r.cues_lost)}
            if a.cli:
                t0 = time.perf_counter()
                p = subprocess.run([exe, "optimize", str(TRAJ), "--start", str(START), "--margin", "1",
                                    "--out", str(Path(d) / "best.json")], capture_output=True, text=True, cwd=ROOT)
                wc = time.perf_counter() - t0
                y2 = yardstick()
                if i > 0:  # the first CLI run is the warm-up (page cache, numba cache files)
                    runs["cli"].append(wc)
                    runs["cli_ratio"].append(wc / (0.5 * (y1 + y2)))
                last["cli"] = {"returncode": p.returncode}
            if a.robust and i < a.repeats:
                t0 = time.perf_counter()
                rr = mc.optimize(members, sim, robust="mean", seed=0)
                wr = time.perf_counter() - t0
                y3 = yardstick()
                runs["robust"].append(wr)
                runs["robust_ratio"].append(wr / (0.5 * (y1 + y3)))
                last["robust"] = {"objective": rr.metrics.emc, "status": rr.status, "evaluations": rr.evaluations,
                                  "drive_steps": rr.convergence.get("drive_steps"),
                                  "cut_saved": rr.convergence.get("cut_off", {}).get("saved"),
                                  "generations": rr.convergence.get("generations")}
            print(f"repeat {i}: yardstick {ys * 1e3:.1f} ms, optimise {w:.2f} s ({w / ys:.1f} yardsticks)"
                  + (f", cli {runs['cli'][-1]:.2f} s" if a.cli and i > 0 else "")
                  + (f", robust {runs['robust'][-1]:.2f} s" if a.robust and i < a.repeats else ""), flush=True)
    q = a.quiet_yardstick_ms / 1e3
    for k, v in runs.items():
        if v:
            out[k] = stats(v)
    out["last"] = last
    out["quiet_yardstick_s"] = q
    out["estimate_quiet_s"] = {"in_process": min(runs["ratio"]) * q,
                               "cli": min(runs["cli_ratio"]) * q if runs["cli_ratio"] else None,
                               "robust": min(runs["robust_ratio"]) * q if runs["robust_ratio"] else None}
    out["cpus"] = os.cpu_count()
    out["run"] = run_info(ROOT, load0)
    print(json.dumps({k: out[k] for k in ("estimate_quiet_s", "last")}, indent=2))
    Path(a.out).parent.mkdir(exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
