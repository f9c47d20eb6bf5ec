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

Run: .venv/bin/python bench/bench_hexapod.py            (measure; records the git commit and the load average)
     .venv/bin/python bench/bench_hexapod.py --table    (print the docs/hexapod.md 'Figures' table from the JSON)
     .venv/bin/python bench/bench_hexapod.py --write-docs   (write it into docs/hexapod.md between its markers)
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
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


def git_commit() -> dict[str, Any]:
    """The commit measured and whether the tree had uncommitted changes (None: not a git checkout)."""
    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": git("rev-parse", "HEAD"), "dirty": None if status is None else bool(status)}


def _fmt_load(v: Any) -> str:
    return "/".join(f"{x:.1f}" for x in v) if v else "not recorded"


def table(res: dict[str, Any]) -> str:
    """The 'Figures' table of docs/hexapod.md, from a saved result (bench/results/hexapod.json)."""
    d, b, o = res["drive_10k_steps"], res["batch_40_sets_b737"], res["optimize_b737_hexapod"]
    legs, box, y = o["legs"], o["box"], o["yardstick_vms_shuttle"]
    g = res.get("git") or {}
    commit = (g["commit"][:10] if g.get("commit") else "not recorded") + (" (uncommitted changes)" if g.get("dirty") else "")
    load = res.get("load_average") or {}
    walls = ", ".join(f"{v:.2f}" for v in legs["wall_s"])
    rows = [
        f"Commit {commit}; machine {res.get('machine', '?')}; load average (1/5/15 min) at start "
        f"{_fmt_load(res.get('load_average_at_start'))}, at the end {_fmt_load(res.get('load_average_at_end'))}"
        + ("; per phase " + ", ".join(f"{k} {_fmt_load(v)}" for k, v in load.items()) if load else "") + ".",
        "",
        "| what | measured | target |",
        "|---|---|---|",
        f"| drive + leg kinematics (kernel), 10,000 steps, vs the drive alone, min / median ratio | "
        f"{d['ratio_kernel_legs_min']:.2f} × / {d['ratio_kernel_legs_median']:.2f} × | ≤ {d['target_ratio']:g} × |",
        f"| drive alone, then `hexapod.leg_kinematics` (numpy), min / median ratio | "
        f"{d['ratio_numpy_pass_min']:.1f} × / {d['ratio_numpy_pass_median']:.1f} × | — |",
        f"| optimiser batch, 40 sets, B737, legs vs box, min / median ratio | "
        f"{b['ratio_min']:.2f} × / {b['ratio_median']:.2f} × | — |",
        f"| hexapod optimisation of the B737 JSBSim sample ({legs['evaluations']:,} drives) after a warm-up, "
        f"{len(legs['wall_s'])} repeats, min / median (all) | {legs['wall_s_min']:.2f} / {legs['wall_s_median']:.2f} s "
        f"({walls}) | ≤ {o['target_wall_s']:g} s |",
        f"| … the same with the per-axis box, min / median | {box['wall_s_min']:.2f} / {box['wall_s_median']:.2f} s | |",
        f"| … the vms Shuttle yardstick (bench_optimize.py; {y['recorded_quiet_wall_s_min']:.2f} s recorded on a "
        f"quiet machine), min | {min(y['wall_s']):.2f} s | |",
        f"| hexapod optimisation scaled to a quiet machine (min × recorded / yardstick min) | "
        f"{o['legs_wall_s_min_scaled_to_quiet_machine']:.2f} s | ≤ {o['target_wall_s']:g} s |",
        f"| re-driven on the hexapod: legs optimum / box optimum feasible in leg space, max stroke use | "
        f"{legs['feasible_in_leg_space']} / {box['feasible_in_leg_space']}, "
        f"{legs['max_leg_stroke_use']:.3f} / {box['max_leg_stroke_use']:.3f} | |",
    ]
    return "\n".join(rows)


DOC = ROOT / "docs" / "hexapod.md"
BEGIN = "<!-- figures: begin (written by bench/bench_hexapod.py --write-docs from bench/results/hexapod.json) -->"
END = "<!-- figures: end -->"


def write_docs(res: dict[str, Any]) -> None:
    """Replace the block between BEGIN and END in docs/hexapod.md by :func:`table` of ``res``."""
    text = DOC.read_text(encoding="utf-8")
    i, j = text.index(BEGIN) + len(BEGIN), text.index(END)
    DOC.write_text(text[:i] + "\n" + table(res) + "\n" + text[j:], encoding="utf-8")


def main() -> None:
    if "--table" in sys.argv[1:] or "--write-docs" in sys.argv[1:]:
        saved = json.loads((ROOT / "bench" / "results" / "hexapod.json").read_text())
        if "--write-docs" in sys.argv[1:]:
            write_docs(saved)
            print(f"wrote the figures into {DOC}")
        else:
            print(table(saved))
        return
    res: dict[str, Any] = {"machine": os.uname().machine, "git": git_commit(), "load_average_at_start": os.getloadavg(),
                           "load_average": {}}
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
    res["load_average"]["after_drive_10k"] = os.getloadavg()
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
    res["load_average"]["after_batch"] = os.getloadavg()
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
    res["load_average"]["after_optimize"] = os.getloadavg()
    res["load_average_at_end"] = os.getloadavg()
    res["note"] = ("shared 2-core VM with other jobs running (see load averages): absolute times wander by 2x and "
                   "more; the side-by-side ratios are the figures to read")
    print("optimize:", json.dumps(opt, indent=1))
    out = ROOT / "bench" / "results" / "hexapod.json"
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
