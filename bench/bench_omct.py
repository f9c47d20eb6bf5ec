"""OMCT benchmark (issue 13).  Prints and saves bench/results/omct.json.

The full Objective Motion Cueing Test (10 tests x 12 frequencies; 72 distinct drive runs, about 1.06 M
drive steps at 100 Hz with the default settings) of the standard Shuttle set, on the ``vms`` and
``hexapod`` simulators, and in pure-filter mode: wall time of ``motioncore.omct.omct`` after a warm-up
(numba compile and cache load excluded), min and median of repeats.  Side by side, in the same
process, a yardstick: the plain drive (``motioncore.drive``, full histories) over the same total
number of steps, as one long trajectory; the ratio shows what the OMCT adds around the drive (input
synthesis, per-step sin/cos projections, the fits).  Also the compiled batch call alone.
Target: <= 1 s for all 120 points on this machine.

Then ``POST /api/omct`` against a real server (``motiontune serve`` on a free loopback port,
tests/mt_server.py) with A = shuttle-standard and B = shuttle-optimised on the ``vms``: after a
warm-up request, ``--api-repeat`` timed requests over one keep-alive connection (min and median),
each followed, as a yardstick in this process, by the two in-process OMCTs the request runs (A and
B) so the ratio shows what HTTP, validation and JSON add. Target: <= 1 s per request.

The load average (1, 5, 15 min) at start and end and the git commit are recorded with the figures.

Run: .venv/bin/python bench/bench_omct.py [--repeat N] [--api-repeat N] [--no-api] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

import motioncore as mc
from motioncore import omct as om

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from mt_server import ServerProcess  # noqa: E402


def stats(ms: list[float]) -> dict[str, float]:
    return {"min_ms": min(ms), "median_ms": statistics.median(ms)}


def git_commit() -> str | None:
    try:
        r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                           timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (r.stdout.strip() + ("-dirty" if dirty else "")) if r.returncode == 0 else None


def loadavg() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def bench_api(repeat: int) -> dict[str, Any]:
    """POST /api/omct (A = shuttle-standard, B = shuttle-optimised, vms) against a real server, beside
    the same two OMCTs in this process."""
    body = {"params": "shuttle-standard", "compare": "shuttle-optimised", "simulator": "vms"}
    pa = mc.load_parameter_set(ROOT / "sample_trajectories" / "shuttle_standard.json")
    pb = mc.load_parameter_set(ROOT / "sample_trajectories" / "shuttle_optimised.json")
    vms = mc.load_simulator("vms")
    with tempfile.TemporaryDirectory(prefix="mt-bench-omct-") as tmp:
        (Path(tmp) / "data").mkdir()
        srv = ServerProcess(Path(tmp) / "data").start(timeout=120)
        try:
            with httpx.Client(base_url=srv.url, timeout=120) as client:
                t0 = time.perf_counter()
                r = client.post("/api/omct", json=body)   # warm-up: the server loads the compiled code
                first_ms = (time.perf_counter() - t0) * 1e3
                r.raise_for_status()
                d = r.json()
                assert d["params"]["name"] == pa.name and d["compare"]["params"]["name"] == pb.name, d["params"]
                assert len(d["tests"]) == 10 and len(d["compare"]["tests"]) == 10
                # the server's answer is the in-process one
                ref = om.omct(pa, vms).to_dict()["tests"]
                assert max(abs(x - y) for t, u in zip(d["tests"], ref, strict=True)
                           for x, y in zip(t["gain"], u["gain"], strict=True)) < 1e-12
                api_ms, yard_ms = [], []
                for _ in range(repeat):
                    t0 = time.perf_counter()
                    r = client.post("/api/omct", json=body)
                    api_ms.append((time.perf_counter() - t0) * 1e3)
                    r.raise_for_status()
                    t0 = time.perf_counter()
                    om.omct(pa, vms)
                    om.omct(pb, vms)
                    yard_ms.append((time.perf_counter() - t0) * 1e3)
        finally:
            srv.stop()
    ratio = [a / y for a, y in zip(api_ms, yard_ms, strict=True)]
    res = {"request": body, "repeat": repeat, "first_request_ms": first_ms, "post_api_omct": stats(api_ms),
           "yardstick_in_process_omct_a_and_b": stats(yard_ms),
           "ratio_to_yardstick": {"min": min(ratio), "median": statistics.median(ratio)}, "target_ms": 1000.0,
           "target_met_median": statistics.median(api_ms) <= 1000.0}
    print(f"POST /api/omct A+B (vms): min {min(api_ms):7.1f} ms median {statistics.median(api_ms):7.1f} ms "
          f"(first {first_ms:.0f} ms); in-process omct A+B median {statistics.median(yard_ms):6.1f} ms; "
          f"ratio median {statistics.median(ratio):.2f}; target 1000 ms")
    return res


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=15, help="repeats of each in-process OMCT (default 15)")
    ap.add_argument("--api-repeat", type=int, default=15,
                    help="timed POST /api/omct requests after one warm-up (default 15; >= 10 for a figure)")
    ap.add_argument("--no-api", action="store_true", help="skip the POST /api/omct timing")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "omct.json",
                    help="where the JSON goes (default bench/results/omct.json; smoke runs: elsewhere)")
    args = ap.parse_args()
    ps = mc.load_parameter_set(ROOT / "sample_trajectories" / "shuttle_standard.json")
    out: dict[str, object] = {"machine": platform.machine(), "python": sys.version.split()[0], "cpus": os.cpu_count(),
                              "commit": git_commit(), "loadavg_start": loadavg(),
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
    if not args.no_api:
        out["api"] = bench_api(args.api_repeat)
    out["loadavg_end"] = loadavg()
    print(f"load average (1, 5, 15 min) start {out['loadavg_start']} end {out['loadavg_end']}; commit {out['commit']}")
    path = args.out
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
