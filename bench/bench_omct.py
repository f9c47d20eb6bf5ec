"""OMCT benchmark (issue 13).  Prints and saves bench/results/omct.json.

The full Objective Motion Cueing Test (10 tests x 12 frequencies; 72 distinct drive runs, about 1.06 M
drive steps at 100 Hz with the default settings) of the standard Shuttle set, on the ``vms`` and
``hexapod`` simulators, and in pure-filter mode: wall time of ``motioncore.omct.omct`` after a warm-up
(numba compile and cache load excluded), min and median of repeats.  Side by side, in the same
process, a yardstick: the plain drive (``motioncore.drive``, full histories) over the same total
number of steps, as one long trajectory; the ratio shows what the OMCT adds around the drive (input
synthesis, per-step sin/cos projections, the fits).  Also the compiled batch call alone.
Target: <= 1 s for all 120 points on this machine.

Run: .venv/bin/python bench/bench_omct.py [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import motioncore as mc
from motioncore import omct as om


def stats(ms: list[float]) -> dict[str, float]:
    return {"min_ms": min(ms), "median_ms": statistics.median(ms)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    ps = mc.load_parameter_set("sample_trajectories/shuttle_standard.json")
    out: dict[str, object] = {"machine": platform.machine(), "python": sys.version.split()[0],
                              "repeat": args.repeat, "params": ps.name, "points": 120}
    many = sys.modules["motioncore.drive._many"]
    orig = many.run_sines
    kernel_ms: list[float] = []

    def timed_kernel(*a):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        orig(*a)
        kernel_ms.append((time.perf_counter() - t0) * 1e3)

    for name, sim in (("vms", mc.load_simulator("vms")), ("hexapod", mc.load_simulator("hexapod")),
                      ("vms_pure_filter", mc.load_simulator("vms").pure_filter())):
        res = om.omct(ps, sim)  # warm-up (compile / cache load)
        om.omct(ps, sim)
        steps = res.steps
        # yardstick: the plain drive over as many steps, one trajectory, no settling tail
        ysim = mc.Simulator(**{**sim.__dict__, "settling_tail_s": 0.0})
        t = np.arange(steps) / sim.rate_hz
        a = np.zeros((steps, 6))
        a[:, 2] = -mc.G0
        a[:, 0] = 0.1 * np.sin(0.7 * t)
        a[:, 4] = 0.01 * np.sin(1.3 * t)
        traj = mc.Trajectory(t, a, "yardstick")
        mc.drive(traj, ps, ysim)
        omct_ms, yard_ms = [], []
        kernel_ms.clear()
        many.run_sines = timed_kernel
        try:
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                om.omct(ps, sim)
                omct_ms.append((time.perf_counter() - t0) * 1e3)
                t0 = time.perf_counter()
                mc.drive(traj, ps, ysim)
                yard_ms.append((time.perf_counter() - t0) * 1e3)
        finally:
            many.run_sines = orig
        ratio = [o / y for o, y in zip(omct_ms, yard_ms, strict=True)]
        out[name] = {"runs": res.runs, "steps": steps, "omct": stats(omct_ms), "batch_kernel": stats(kernel_ms),
                     "yardstick_plain_drive_same_steps": stats(yard_ms),
                     "ratio_to_yardstick": {"min": min(ratio), "median": statistics.median(ratio)},
                     "nonlinear_points": sum(sum(tt.nonlinear) for tt in res.tests)}
        print(f"{name:16s} runs {res.runs} steps {steps}: omct min {min(omct_ms):7.1f} ms median "
              f"{statistics.median(omct_ms):7.1f} ms (batch kernel median {statistics.median(kernel_ms):6.1f} ms); "
              f"plain drive, same steps: median {statistics.median(yard_ms):6.1f} ms; "
              f"ratio median {statistics.median(ratio):.2f}")
    path = Path(__file__).parent / "results" / "omct.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
