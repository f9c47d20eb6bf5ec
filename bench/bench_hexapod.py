"""Hexapod benchmark (issue 11).  Prints and saves bench/results/hexapod.json.

Side by side in one process, interleaved, many repeats, min and median (a shared 2-core VM: absolute
times wander; the ratios are what count):

1. **drive + kinematics vs the drive alone**, 10,000 steps (100 s at 100 Hz, no settling tail): ``mc.drive``
   on the shipped ``hexapod`` (leg length, rate and acceleration computed in the compiled kernel and
   stored) against ``mc.drive`` on the same simulator without its geometry (the yardstick).  Also the
   alternative of a separate pass: the drive alone, then ``hexapod.leg_kinematics`` (numpy, vectorised)
   over its histories.  Target: kernel legs <= 1.5 x the drive alone.
2. **the optimiser's batch**: ``drive_batch`` of 40 sets on the B737 sample (50 s + 30 s tail), legs vs box.
3. **a hexapod optimisation of a JSBSim sample** (B737 crosswind take-off, flown in JSBSim), default
   ``mc.optimize`` (global, tilt tuned, seed 0, start = the paper's illustrative set), after a warm-up,
   3 repeats, beside the same optimisation with the per-axis box (the geometry removed) and beside the
   yardstick of bench/bench_optimize.py (vms, Shuttle, the standard start set, margin 1), whose wall time
   on a quiet machine is recorded in bench/results/optimize.json: the hexapod's wall time scaled by
   (recorded yardstick / yardstick now) estimates it on a quiet machine.  Target <= 3 s.

Run: .venv/bin/python bench/bench_hexapod.py
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import motioncore as mc  # noqa: E402
from motioncore import hexapod as hx  # noqa: E402
from motioncore.drive import drive_batch  # noqa: E402

B737 = str(ROOT / "sample_trajectories" / "b737_crosswind_takeoff.csv")


def stats(xs: list[float]) -> dict[str, float]:
    return {"min_ms": 1e3 * min(xs), "median_ms": 1e3 * statistics.median(xs)}


def interleaved(fns: dict[str, Any], repeats: int) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {k: [] for k in fns}
    for f in fns.values():
        f()  # warm-up (numba cache, allocator)
    for _ in range(repeats):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            out[k].append(time.perf_counter() - t0)
    return out


def main() -> None:
    res: dict[str, Any] = {"machine": os.uname().machine, "load_average_at_start": os.getloadavg()}
    hexa = mc.load_simulator("hexapod")
    assert hexa.hexapod is not None
    box = replace(hexa, hexapod=None)

    # 1. drive + kinematics on 10k steps ------------------------------------------------------
    rng = np.random.default_rng(0)
    t = np.arange(10_000) / 100.0
    acc = np.zeros((t.size, 6))
    acc[:, 2] = -mc.G0
    for j, amp in enumerate((1.5, 1.0, 1.0, 0.2, 0.2, 0.1)):
        for w in (0.3, 1.1, 2.7):
            acc[:, j] += amp / 3 * np.sin(w * t + rng.uniform(0, 6.3))
    traj = mc.Trajectory(t, acc, name="bench-10k")
    ps = mc.ParameterSet.uniform(0.5, 1.0)
    hx10, box10 = replace(hexa, settling_tail_s=0.0), replace(box, settling_tail_s=0.0)

    def separate_pass() -> None:
        r = mc.drive(traj, ps, box10)
        hx.leg_kinematics(hexa.hexapod, r.position, r.velocity, r.acceleration)  # type: ignore[arg-type]

    runs = interleaved({"drive_alone": lambda: mc.drive(traj, ps, box10),
                        "drive_with_kernel_legs": lambda: mc.drive(traj, ps, hx10),
                        "drive_then_numpy_legs": separate_pass}, 200)
    d = {k: stats(v) for k, v in runs.items()}
    d["ratio_kernel_legs_min"] = min(runs["drive_with_kernel_legs"]) / min(runs["drive_alone"])
    d["ratio_kernel_legs_median"] = (statistics.median(runs["drive_with_kernel_legs"])
                                     / statistics.median(runs["drive_alone"]))
    d["ratio_numpy_pass_min"] = min(runs["drive_then_numpy_legs"]) / min(runs["drive_alone"])
    d["ratio_numpy_pass_median"] = (statistics.median(runs["drive_then_numpy_legs"])
                                    / statistics.median(runs["drive_alone"]))
    d["target_ratio"] = 1.5
    res["drive_10k_steps"] = d
    print("drive 10k:", json.dumps(d, indent=1))

    # 2. the optimiser's batch ----------------------------------------------------------------
    b737 = mc.read_trajectory(B737)
    vec = np.column_stack([rng.uniform(0.1, 1.0, (40, 6)), np.exp(rng.uniform(np.log(0.05), np.log(3.0), (40, 6)))])
    runs = interleaved({"batch_box": lambda: drive_batch(b737, vec, box),
                        "batch_legs": lambda: drive_batch(b737, vec, hexa)}, 30)
    b = {k: stats(v) for k, v in runs.items()}
    b["ratio_min"] = min(runs["batch_legs"]) / min(runs["batch_box"])
    b["ratio_median"] = statistics.median(runs["batch_legs"]) / statistics.median(runs["batch_box"])
    res["batch_40_sets_b737"] = b
    print("batch:", json.dumps(b, indent=1))

    # 3. a hexapod optimisation of a JSBSim sample ---------------------------------------------
    mc.optimize(b737, hexa, seed=99, generations=1)   # warm-up: numba cache, threads, scipy import
    mc.optimize(b737, box, seed=99, generations=1)
    shuttle = mc.read_trajectory(ROOT / "sample_trajectories" / "shuttle_approach_landing.csv")
    standard = mc.load_parameter_set(ROOT / "sample_trajectories" / "shuttle_standard.json")
    vms = mc.load_simulator("vms")
    opt: dict[str, Any] = {}
    walls: dict[str, list[float]] = {"legs": [], "box": [], "yardstick_vms_shuttle": []}
    last: dict[str, Any] = {}
    for _ in range(3):
        for name, sim in (("legs", hexa), ("box", box)):
            t0 = time.perf_counter()
            r = mc.optimize(b737, sim, seed=0)
            walls[name].append(time.perf_counter() - t0)
            last[name] = r
        t0 = time.perf_counter()
        mc.optimize(shuttle, vms, start=standard, seed=0)
        walls["yardstick_vms_shuttle"].append(time.perf_counter() - t0)
    recorded = json.loads((ROOT / "bench" / "results" / "optimize.json").read_text())["1.0"]["wall_s_min"]
    opt["yardstick_vms_shuttle"] = {"wall_s": walls["yardstick_vms_shuttle"], "recorded_quiet_wall_s_min": recorded}
    opt["legs_wall_s_min_scaled_to_quiet_machine"] = (min(walls["legs"]) * recorded
                                                      / min(walls["yardstick_vms_shuttle"]))
    for name, r in last.items():
        on_legs = mc.evaluate(mc.drive(b737, r.params, hexa))
        assert on_legs.legs is not None
        opt[name] = {"wall_s_min": min(walls[name]), "wall_s_median": statistics.median(walls[name]),
                     "wall_s": walls[name], "evaluations": r.evaluations, "status": r.status, "emc": r.metrics.emc,
                     "feasible_own_constraints": r.feasible, "feasible_in_leg_space": on_legs.feasible,
                     "max_leg_stroke_use": max(max(on_legs.legs["stroke"].values()),
                                               max(on_legs.legs["stroke_tail"].values())),
                     "binding": on_legs.legs["binding"]}
    opt["target_wall_s"] = 3.0
    opt["wall_ratio_legs_over_box_min"] = min(walls["legs"]) / min(walls["box"])
    res["optimize_b737_hexapod"] = opt
    res["load_average_at_end"] = os.getloadavg()
    res["note"] = ("shared 2-core VM with other jobs running (see load averages): absolute times wander by 2x and "
                   "more; the side-by-side ratios are the figures to read")
    print("optimize:", json.dumps(opt, indent=1))
    out = ROOT / "bench" / "results" / "hexapod.json"
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
