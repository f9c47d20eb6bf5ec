"""Drive benchmark (issue: the motion core).  Prints and saves bench/results/drive.json.

* full drive (tilt, coordination, limiter on; VMS config) on a 100 s trajectory at 100 Hz:
  median ms after warm-up, and the ratio to the plain-Python reference implementation;
* the compiled kernel alone (preallocated outputs), to separate compute from allocation;
* time for 1k, 10k, 100k, 1M steps (cost linear in length?) and a 1 h trajectory at 100 Hz, on a
  synthetic stress input (smoothed noise that keeps the limiter and the tilt busy) and on real
  flight content (the Shuttle sample, and the Shuttle tiled to 1 h).
* the yardstick, side by side in the same process: ``scipy.signal.lfilter`` running the six linear
  washouts G s^2/(s^2 + 2 zeta Omega s + Omega^2) (coefficients designed beforehand) plus a double
  integration (two cumsums) of the same samples as the drive: the 10k-step run *and* the settling tail
  the drive also computes (rest input); the drive's ratio to it, min and median, for ``drive()`` as
  it is called by default and with reused output buffers (``drive(..., out=DriveBuffers())``);
* per-step cost at 1M steps over that at 10k (run + tail steps), default and with reused buffers;
* minor page faults per call of the optimiser's batch path (0 = no per-call allocation of histories).
Targets: drive <= 1.0 x the yardstick on 10k steps (min and median); per-step cost at 1M <= 1.1 x that
at 10k.

Timings on the shared machine wander by 2-10x; ``--callgrind TARGET REPS`` runs only TARGET (``drive``,
``drive-buffers``, ``yardstick`` or ``none``) REPS times on the 10k-step input after a warm-up, for
``valgrind --tool=callgrind``: (Ir(REPS) - Ir(none)) / REPS is the instruction count per call
(bench/results/drive_callgrind.json, made by hand with the commands written there).

Run: .venv/bin/python bench/bench_drive.py
"""

from __future__ import annotations

import json
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import motioncore as mc
from motioncore.drive.reference import reference_drive


def trajectory(n: int, seed: int = 0) -> mc.Trajectory:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    a = np.zeros((n, 6))
    a[:, 2] = -mc.G0
    k = np.ones(50) / 50
    for j, s in enumerate((3.0, 1.0, 3.0, 0.1, 0.1, 0.05)):
        a[:, j] += s * np.convolve(rng.normal(size=n), k, "same") * 7
    return mc.Trajectory(t, a, f"bench-{n}")


def cfg_tail(sim: mc.Simulator) -> int:
    from motioncore.drive.config import tail_steps

    return tail_steps(sim)


def timed(fn, repeat: int) -> list[float]:  # type: ignore[no-untyped-def]
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def yardstick(u: np.ndarray) -> Callable[[], None]:
    from scipy import signal

    coef = [signal.bilinear([0.75, 0.0, 0.0], [1.0, 2 * 0.7 * 0.3, 0.09], fs=100.0) for _ in range(6)]

    def run() -> None:
        for j in range(6):
            y = signal.lfilter(coef[j][0], coef[j][1], u[:, j])
            np.cumsum(np.cumsum(y) * 0.01) * 0.01

    return run


def with_tail(tr: mc.Trajectory, sim: mc.Simulator) -> np.ndarray:
    """The samples the drive computes: the run, then the settling tail's rest input (heave -g)."""
    rest = np.zeros((cfg_tail(sim), 6))
    rest[:, 2] = -mc.G0
    return np.ascontiguousarray(np.vstack([tr.accel, rest]))


def side_by_side(tr: mc.Trajectory, ps: mc.ParameterSet, sim: mc.Simulator, repeat: int = 300) -> dict[str, float]:
    """drive() (default, and with reused buffers) and the yardstick on the same samples (run + tail),
    interleaved, ``repeat`` times each, in this process."""
    yard = yardstick(with_tail(tr, sim))
    bufs = mc.DriveBuffers()
    mc.drive(tr, ps, sim)
    mc.drive(tr, ps, sim, out=bufs)
    yard()
    d, b, y = [], [], []
    for _ in range(repeat):
        d += timed(lambda: mc.drive(tr, ps, sim), 1)
        b += timed(lambda: mc.drive(tr, ps, sim, out=bufs), 1)
        y += timed(yard, 1)
    return {"steps": tr.n + cfg_tail(sim), "repeats": repeat,
            "drive_min_ms": min(d), "drive_median_ms": statistics.median(d),
            "drive_buffers_min_ms": min(b), "drive_buffers_median_ms": statistics.median(b),
            "yardstick_min_ms": min(y), "yardstick_median_ms": statistics.median(y),
            "ratio_min": min(d) / min(y), "ratio_median": statistics.median(d) / statistics.median(y),
            "ratio_buffers_min": min(b) / min(y), "ratio_buffers_median": statistics.median(b) / statistics.median(y)}


def per_step_scaling(ps: mc.ParameterSet, sim: mc.Simulator) -> dict[str, object]:
    """us per step (run + tail) at 10k and 1M steps, default and with reused buffers, and their ratio;
    the 10k and 1M runs alternate so that both see the same load."""
    out: dict[str, object] = {}
    trs = {n: trajectory(n) for n in (10_001, 1_000_001)}
    bufs = {n: mc.DriveBuffers() for n in trs}
    for n, t in trs.items():
        mc.drive(t, ps, sim)
        mc.drive(t, ps, sim, out=bufs[n])
    res: dict[int, dict[str, list[float]]] = {n: {"default": [], "buffers": []} for n in trs}
    for _ in range(7):
        for n, t in trs.items():
            for _ in range(1 if n > 100_000 else 30):
                res[n]["default"] += timed(lambda t=t: mc.drive(t, ps, sim), 1)
                res[n]["buffers"] += timed(lambda t=t, n=n: mc.drive(t, ps, sim, out=bufs[n]), 1)
    for kind in ("default", "buffers"):
        per = {n: {"min_us": min(v[kind]) * 1e3 / (n + cfg_tail(sim)),
                   "median_us": statistics.median(v[kind]) * 1e3 / (n + cfg_tail(sim))} for n, v in res.items()}
        out[kind] = {"us_per_step_10k": per[10_001], "us_per_step_1M": per[1_000_001],
                     "ratio_1M_over_10k_min": per[1_000_001]["min_us"] / per[10_001]["min_us"],
                     "ratio_1M_over_10k_median": per[1_000_001]["median_us"] / per[10_001]["median_us"]}
    return out


def feature_costs(ps: mc.ParameterSet, sim: mc.Simulator, repeat: int = 150) -> dict[str, dict[str, float]]:
    """Where the drive's time goes: the 10k-step drive (reused buffers) with one feature switched off at
    a time (all runtime switches of the same compiled kernel), interleaved with the yardstick."""
    from dataclasses import replace

    tr = trajectory(10_001)
    variants = {
        "all_on": sim,
        "no_tilt": replace(sim, tilt_surge=replace(sim.tilt_surge, enabled=False),
                           tilt_sway=replace(sim.tilt_sway, enabled=False)),
        "linear_kinematics": replace(sim, kinematics="linear"),
        "limiter_off": replace(sim, limiter_mode="off"),
        "no_pilot_offset": replace(sim, pilot_offset_m=(0.0, 0.0, 0.0)),
        "pure_filter": sim.pure_filter(),
    }
    bufs = {k: mc.DriveBuffers() for k in variants}
    yard = yardstick(with_tail(tr, sim))
    for k, v in variants.items():
        mc.drive(tr, ps, v, out=bufs[k])
    t: dict[str, list[float]] = {k: [] for k in [*variants, "yardstick"]}
    for _ in range(repeat):
        for k, v in variants.items():
            t[k] += timed(lambda v=v, k=k: mc.drive(tr, ps, v, out=bufs[k]), 1)
        t["yardstick"] += timed(yard, 1)
    y0 = min(t["yardstick"])
    return {k: {"min_ms": min(v), "median_ms": statistics.median(v), "ratio_min": min(v) / y0} for k, v in t.items()}


def callgrind_target(target: str, reps: int) -> None:
    """For ``valgrind --tool=callgrind``: the warm-up, then ``target`` ``reps`` times (10k-step input)."""
    sim = mc.load_simulator("vms")
    ps = mc.ParameterSet.uniform(0.75, 0.3)
    tr = trajectory(10_001)
    yard = yardstick(with_tail(tr, sim))
    bufs = mc.DriveBuffers()
    mc.drive(tr, ps, sim)
    mc.drive(tr, ps, sim, out=bufs)
    yard()
    fn = {"drive": lambda: mc.drive(tr, ps, sim), "drive-buffers": lambda: mc.drive(tr, ps, sim, out=bufs),
          "yardstick": yard, "none": lambda: None}[target]
    for _ in range(reps):
        fn()


def batch_faults(tr: mc.Trajectory, ps: mc.ParameterSet, sim: mc.Simulator) -> float:
    import resource

    from motioncore.drive import batch_configs, drive_batch_resampled
    from motioncore.drive.config import N_SUMS

    u = np.ascontiguousarray(tr.accel)
    vecs = np.tile(ps.vector(), (40, 1))
    cfgs = batch_configs(sim, 40)
    out = np.empty((40, N_SUMS))
    drive_batch_resampled(u, vecs, sim, cfgs, out)
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(20):
        drive_batch_resampled(u, vecs, sim, cfgs, out)
    return (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / 20


def main() -> None:
    sim = mc.load_simulator("vms")
    ps = mc.ParameterSet.uniform(0.75, 0.3)
    tr = trajectory(10_001)
    yard = side_by_side(tr, ps, sim)
    print("yardstick (run + tail):", json.dumps(yard, indent=2), flush=True)
    scale = per_step_scaling(ps, sim)
    print("per step:", json.dumps(scale, indent=2), flush=True)
    features = feature_costs(ps, sim)
    print("by feature:", json.dumps(features, indent=2), flush=True)
    mc.drive(tr, ps, sim)  # warm-up (JIT or cache load)
    full = timed(lambda: mc.drive(tr, ps, sim), 50)
    ref = timed(lambda: reference_drive(tr, ps, sim), 3)
    from motioncore.drive import _kernel
    from motioncore.drive.config import N_SUMS, pack_config

    n = tr.n + int(cfg_tail(sim))
    bufs = [np.empty((n, 6)) for _ in range(4)] + [np.empty((2, n)), np.zeros((n, 6), np.uint8), np.zeros(N_SUMS)]
    bufs += [np.empty((1, 6))] * 3   # leg histories: unused for vms
    g, w, cfg = np.array(ps.gains), np.array(ps.washouts), pack_config(sim)
    kernel = timed(lambda: _kernel.run(tr.accel, g, w, cfg, True, *bufs), 50)
    res: dict[str, object] = {
        "kernel_only_100s_100Hz_median_ms": statistics.median(kernel),
        "kernel_only_100s_100Hz_min_ms": min(kernel),
        "machine": platform.processor() or platform.machine(),
        "full_drive_100s_100Hz_median_ms": statistics.median(full),
        "full_drive_100s_100Hz_min_ms": min(full),
        "reference_100s_100Hz_median_ms": statistics.median(ref),
        "speedup_vs_reference": statistics.median(ref) / statistics.median(full),
        "vs_lfilter_yardstick_10k_steps_run_and_tail": yard,
        "per_step_1M_over_10k": scale,
        "drive_10k_by_feature_off": features,
        "batch_minor_page_faults_per_call": batch_faults(tr, ps, sim),
    }
    scaling = {}
    for n in (1_000, 10_000, 100_000, 1_000_000):
        trn = trajectory(n)
        mc.drive(trn, ps, sim)
        ts = timed(lambda trn=trn: mc.drive(trn, ps, sim), 9 if n < 1_000_000 else 5)
        scaling[str(n)] = {"median": statistics.median(ts), "min": min(ts)}
    res["ms_by_steps"] = scaling
    res["ms_per_10k_steps_at_1M"] = {k: v / 100 for k, v in scaling["1000000"].items()}
    hour = trajectory(360_001)
    mc.drive(hour, ps, sim)
    th = timed(lambda: mc.drive(hour, ps, sim), 5)
    res["one_hour_100Hz_ms"] = {"median": statistics.median(th), "min": min(th)}
    # the same figures on real flight content: the Shuttle sample, and the Shuttle tiled to 1 h
    shuttle = mc.read_trajectory(Path(__file__).parents[1] / "sample_trajectories" / "shuttle_approach_landing.csv")
    std = mc.load_parameter_set(Path(__file__).parents[1] / "sample_trajectories" / "shuttle_standard.json")
    mc.drive(shuttle, std, sim)
    ts = timed(lambda: mc.drive(shuttle, std, sim), 50)
    res["shuttle_95s_100Hz_ms"] = {"median": statistics.median(ts), "min": min(ts)}
    reps = int(np.ceil(360_001 / shuttle.n))
    acc = np.tile(shuttle.accel, (reps, 1))[:360_001]
    tiled = mc.Trajectory(np.arange(acc.shape[0]) / 100.0, acc, "shuttle-tiled-1h")
    mc.drive(tiled, std, sim)
    th = timed(lambda: mc.drive(tiled, std, sim), 5)
    res["shuttle_tiled_one_hour_100Hz_ms"] = {"median": statistics.median(th), "min": min(th)}

    from motioncore.drive import drive_batch

    vecs = np.tile(ps.vector(), (64, 1))
    drive_batch(tr, vecs, sim)
    b = timed(lambda: drive_batch(tr, vecs, sim), 5)
    res["batch_64_sets_100s_ms_per_set"] = statistics.median(b) / 64
    res["note"] = ("a shared 2-core VM: timings swing by up to 2x between runs; min shows what the code does "
                   "when it has a core to itself")
    res["targets"] = {"drive_over_yardstick": 1.0, "per_step_1M_over_10k": 1.1, "one_hour_100Hz_ms": 50.0}
    res["load_average"] = list(__import__("os").getloadavg())
    print(json.dumps(res, indent=2))
    out = Path(__file__).parent / "results" / "drive.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    import sys

    if len(sys.argv) == 4 and sys.argv[1] == "--callgrind":
        callgrind_target(sys.argv[2], int(sys.argv[3]))
    else:
        main()
