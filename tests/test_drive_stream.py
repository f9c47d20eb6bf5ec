"""The streaming drive (DriveStream): sample by sample it equals drive() on the whole trajectory,
and the plain-Python twin; nothing is allocated per step; parameter switches are bumpless."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mt_testutil import rest, smooth_noise

import motioncore as mc
from motioncore.drive.config import tail_steps
from motioncore.drive.reference import reference_drive

HERE = Path(__file__).resolve().parent
VMS = mc.load_simulator("vms")
SIMS = ("vms", "hexapod", "hexapod-ffs")
# stream vs drive(): the same compiled step function on the same inputs; the compiler may still pick
# different (equally valid) instructions in the two contexts (e.g. a hoisted 1/dt under the kernel's
# `arcp` flag), which moves results by a few ulps: 1e-12 is the bound, ~1e4 ulps of 1 m.
TOL = 1e-12
# stream vs the plain-Python twin: the kernel-vs-twin agreement (fastmath, a polynomial sin/cos),
# 1e-9 in tests/test_drive.py; 1e-8 leaves room for another CPU's libm over the 25 s runs.
TOL_TWIN = 1e-8


def _case(seed: int, sim_name: str) -> tuple[mc.Trajectory, mc.ParameterSet, mc.Simulator]:
    """A busy 12 s input (noise, a sustained surge step for the tilt) and a random set."""
    rng = np.random.default_rng(seed)
    sim = mc.load_simulator(sim_name)
    t = np.arange(0, 12, 1.0 / sim.rate_hz)
    a = rest(t) + smooth_noise(rng, t.size, np.array([3.0, 3.0, 3.0, 0.4, 0.4, 0.3]))
    a[:, 0] += rng.uniform(-3, 3) * (t > 3)
    ps = mc.ParameterSet(tuple(rng.uniform(0.2, 1.0, 6)), tuple(rng.uniform(0.05, 2.0, 6)))
    sim = replace(sim, limiter_mode=("optimizer", "operational", "off")[seed % 3], settling_tail_s=2.0,
                  offset_compensation=bool(seed % 2))
    return mc.Trajectory(t, a), ps, sim


def _stream_all(s: mc.DriveStream, u: np.ndarray) -> dict[str, np.ndarray]:
    """Every output field of every step, copied."""
    names = ("position", "velocity", "acceleration", "produced", "desired", "tilt", "flags", "legs", "leg_rate",
             "leg_acceleration")
    dt = s.out.dtype
    got = {n: np.empty((u.shape[0], *dt[n].shape), dtype=dt[n].base) for n in names}
    got["k"] = np.empty(u.shape[0], dtype=np.int64)
    got["time"] = np.empty(u.shape[0])
    for k in range(u.shape[0]):
        o = s.step(u[k])
        for n in got:
            got[n][k] = o[n]
    return got


def _drive_input(traj: mc.Trajectory, s: mc.DriveStream) -> tuple[np.ndarray, int]:
    """What drive() feeds its kernel: the trajectory at the drive rate, then the settling tail at rest."""
    u = np.ascontiguousarray(traj.resampled(s.applied.rate_hz).accel)
    tail = rest(np.zeros(tail_steps(s.applied)))
    return np.vstack([u, tail]), u.shape[0]


def _compare(got: dict[str, np.ndarray], res: mc.DriveResult, n: int, tol: float, hexa: bool) -> None:
    both = {"position": ("position", "tail_position"), "produced": ("produced", "tail_produced")}
    for name, (run, tail) in both.items():
        np.testing.assert_allclose(got[name][:n], getattr(res, run), rtol=0, atol=tol, err_msg=name)
        np.testing.assert_allclose(got[name][n:], getattr(res, tail), rtol=0, atol=tol, err_msg=name + " (tail)")
    for name in ("velocity", "acceleration"):
        np.testing.assert_allclose(got[name][:n], getattr(res, name), rtol=0, atol=tol, err_msg=name)
    np.testing.assert_allclose(got["tilt"][:n, 0], res.tilt_pitch, rtol=0, atol=tol, err_msg="tilt pitch")
    np.testing.assert_allclose(got["tilt"][:n, 1], res.tilt_roll, rtol=0, atol=tol, err_msg="tilt roll")
    np.testing.assert_array_equal(got["flags"][:n], res.limiter_flags, err_msg="limiter flags")
    np.testing.assert_array_equal(got["flags"][n:], res.tail_limiter_flags, err_msg="tail limiter flags")
    np.testing.assert_array_equal(got["desired"][:n], res.desired)
    if hexa:
        for name, run, tail in (("legs", "leg_length", "tail_leg_length"), ("leg_rate", "leg_rate", "tail_leg_rate"),
                                ("leg_acceleration", "leg_acceleration", "tail_leg_acceleration")):
            np.testing.assert_allclose(got[name][:n], getattr(res, run), rtol=0, atol=tol, err_msg=name)
            np.testing.assert_allclose(got[name][n:], getattr(res, tail), rtol=0, atol=tol, err_msg=name + " tail")


@pytest.mark.parametrize("sim_name", SIMS)
@pytest.mark.parametrize("seed", range(3))
def test_stream_equals_drive(sim_name: str, seed: int) -> None:
    traj, ps, sim = _case(seed, sim_name)
    res = mc.drive(traj, ps, sim)
    s = mc.DriveStream(ps, sim)
    u, n = _drive_input(traj, s)
    got = _stream_all(s, u)
    _compare(got, res, n, TOL, sim.hexapod is not None)
    np.testing.assert_array_equal(got["k"], np.arange(u.shape[0]))
    np.testing.assert_allclose(got["time"], np.arange(u.shape[0]) / sim.rate_hz, rtol=0, atol=1e-12)
    assert np.any(got["flags"]) or sim.limiter_mode == "off"   # the limiter's branches are exercised


@pytest.mark.parametrize("sim_name", ("vms", "hexapod"))
def test_stream_equals_reference_twin(sim_name: str) -> None:
    traj, ps, sim = _case(1, sim_name)   # operational limiter: position braking too
    traj = mc.Trajectory(traj.time[:600], traj.accel[:600])   # the twin is slow
    ref = reference_drive(traj, ps, sim)
    s = mc.DriveStream(ps, sim)
    u, n = _drive_input(traj, s)
    _compare(_stream_all(s, u), ref, n, TOL_TWIN, sim.hexapod is not None)


def test_stream_with_tilt_settings_and_initial_position_of_the_set() -> None:
    traj, ps, sim = _case(2, "vms")
    ps = ps.with_extras(tilt={"surge": {"lowpass_omega_rad_s": 1.7, "max_tilt_rad": 0.1}},
                        initial_position_m=(0.3, -1.0, 0.5))
    s = mc.DriveStream(ps, sim)
    np.testing.assert_array_equal(s.neutral, [0.3, -1.0, 0.5, 0.0, 0.0, 0.0])
    u, n = _drive_input(traj, s)
    _compare(_stream_all(s, u), mc.drive(traj, ps, sim), n, TOL, False)


def test_reset_starts_over_and_bad_samples_change_nothing() -> None:
    traj, ps, sim = _case(0, "hexapod")
    s = mc.DriveStream(ps, sim)
    u, n = _drive_input(traj, s)
    first = _stream_all(s, u[:300])
    s.reset()
    assert s.k == 0
    again = _stream_all(s, u[:300])
    for name in first:
        np.testing.assert_array_equal(first[name], again[name], err_msg=name)
    before = s.state.tobytes()
    for bad in (np.nan, np.inf, -np.inf):
        x = u[300].copy()
        x[3] = bad
        with pytest.raises(ValueError, match="sample"):
            s.step(x)
        assert s.state.tobytes() == before
    with pytest.raises(ValueError):
        s.step(np.zeros(5))
    assert s.state.tobytes() == before


_MEASURE_ALLOCATIONS = """
import json, tracemalloc
from test_drive_stream import _case, _drive_input
import motioncore as mc


def measure():
    traj, ps, sim = _case(1, "hexapod")
    s = mc.DriveStream(ps, sim)
    u, _ = _drive_input(traj, s)
    for k in range(50):   # compiled, warm
        s.step(u[k])
    rows = [u[k % u.shape[0]] for k in range(50, 2050)]   # the row views, made before the measurement
    tracemalloc.start()
    try:
        base, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for x in rows:
            s.step(x)
        cur, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return {"net": cur - base, "peak": peak - base}


print(json.dumps(measure()))
"""


def test_step_allocates_nothing() -> None:
    # tracemalloc counts every thread of the process: in the suite's process the session's Dask client
    # threads allocate meanwhile (seen on CI: 4,942 bytes net over the 2,000 steps). The measurement runs
    # in a process of its own, with no other thread, so what it counts is the step's.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", _MEASURE_ALLOCATIONS], capture_output=True, text=True,
                         env=env, cwd=HERE.parent, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    # 2000 steps: a single float64 (6,) per step would be >= 2000 * 48 bytes; allow a few hundred bytes
    # of interpreter noise (the loop, a frame), far below one allocation per step
    assert got["net"] < 512, got
    assert got["peak"] < 1024, got


def _with_jerk(sim: mc.Simulator, trans: float, rot: float) -> mc.Simulator:
    lim = tuple(replace(li, jerk=trans if i < 3 else rot) for i, li in enumerate(sim.limits))
    return replace(sim, limits=lim)


A = mc.ParameterSet((0.4, 0.5, 0.4, 0.5, 0.5, 0.4), (0.3, 0.2, 0.3, 0.4, 0.4, 0.3), "A")
B = mc.ParameterSet((1.0, 1.0, 0.9, 1.0, 0.9, 1.0), (1.8, 1.5, 2.0, 1.9, 1.6, 2.0), "B")


def _smooth(n: int) -> mc.Trajectory:
    """Slow sines on every axis (0.1-0.3 Hz), within the velocity limits: the input itself, and the limiter,
    change the acceleration little from one sample to the next."""
    t = np.arange(n) / 100.0
    a = rest(t)
    for j, (amp, f) in enumerate(((0.2, 0.11), (0.3, 0.17), (1.5, 0.13), (0.2, 0.23), (0.2, 0.29), (0.2, 0.19))):
        a[:, j] += amp * np.sin(2 * np.pi * f * t)
    return mc.Trajectory(t, a)


def _switch_jumps(sim: mc.Simulator, transition_s: float, every: int = 3,
                  traj: mc.Trajectory | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For every ``every``-th step k of a run on A, a switch to B just before step k: the largest
    per-sample change of the commanded position, velocity and acceleration (3, 6) over the switch and
    the following steps, and the same quantity for the run without the switch at those steps."""
    if traj is None:
        traj, _, _ = _case(4, "vms")
        traj = mc.Trajectory(traj.time[:500], traj.accel[:500])
    s = mc.DriveStream(A, sim)
    u, n = _drive_input(traj, s)
    u = u[:n]
    snaps, hist = [], np.empty((n, 3, 6))
    for k in range(n):
        snaps.append((s._state.copy(), s.cfg.copy(), s._vec.copy()))
        o = s.step(u[k])
        hist[k] = o.position, o.velocity, o.acceleration
    worst = np.zeros((3, 6))
    worst_plain = np.zeros((3, 6))
    span = 4 + int(round(transition_s * sim.rate_hz))
    for k in range(1, n - span, every):
        t = mc.DriveStream(A, sim)
        t._state[:], t.cfg[:], t._vec[:] = snaps[k]
        t.set_params(B, transition_s=transition_s)
        prev = hist[k - 1]
        for j in range(k, k + span):
            o = t.step(u[j])
            now = np.array([o.position, o.velocity, o.acceleration])
            worst = np.maximum(worst, np.abs(now - prev))
            worst_plain = np.maximum(worst_plain, np.abs(hist[j] - hist[j - 1]))
            prev = now
    return worst, worst_plain


def test_switch_at_the_worst_moment_stays_within_the_limiter_bounds() -> None:
    """A to B (very different gains and washouts) at once, at every instant of a busy run: the
    commanded position, velocity and acceleration never step by more than the limiter allows in one
    sample: v_max dt, a_max dt, j_max dt."""
    sim = _with_jerk(replace(VMS, settling_tail_s=0.0), 30.0, 15.0)
    worst, _ = _switch_jumps(sim, transition_s=0.0)
    dt = 1.0 / sim.rate_hz
    bound = np.array([[li.velocity * dt for li in sim.limits], [li.acceleration * dt for li in sim.limits],
                      [li.jerk * dt for li in sim.limits]])
    # 1e-9 relative: the bounds are met by construction, up to rounding in the limiter's arithmetic
    assert np.all(worst <= bound * (1 + 1e-9)), worst / bound
    # the search found a moment that loads the limiter: the acceleration bound is reached
    assert np.max(worst[2] / bound[2]) > 0.99


def test_switch_without_jerk_limit_is_gradual() -> None:
    """Without a jerk limit an immediate switch steps the acceleration (the washout's -Omega^2 x term
    changes at once); the default transition spreads it.  On a slowly varying input (so that the steps
    are the switch's, not the input's), over every switch instant, the worst acceleration step beyond
    the unswitched run's own is a small fraction of the immediate switch's.  The velocity and
    acceleration limits are out of reach here (x10): without a jerk limit the limiter's own velocity
    stage steps the acceleration, which would hide the switch's."""
    big = tuple(replace(li, velocity=10 * li.velocity, acceleration=10 * li.acceleration) for li in VMS.limits)
    sim = replace(VMS, settling_tail_s=0.0, limits=big)
    traj = _smooth(1200)
    sudden, plain = _switch_jumps(sim, transition_s=0.0, every=10, traj=traj)
    smooth, plain2 = _switch_jumps(sim, transition_s=1.0, every=10, traj=traj)
    extra_sudden = np.max(sudden[2] - plain[2])
    extra_smooth = np.max(smooth[2] - plain2[2])
    assert extra_sudden > 0.3     # m/s^2 or rad/s^2: the immediate switch is a real bump
    assert extra_smooth < 0.05 * extra_sudden, (extra_smooth, extra_sudden)


def test_switch_blends_to_the_target() -> None:
    traj, _, _ = _case(0, "vms")
    sim = replace(VMS, settling_tail_s=0.0)
    s = mc.DriveStream(A, sim)
    u, n = _drive_input(traj, s)
    for k in range(200):
        s.step(u[k])
    s.set_params(B, transition_s=0.5)
    assert s.switching
    for k in range(200, 250):
        s.step(u[k])
    assert not s.switching
    ref = mc.DriveStream(B, sim)   # after the blend, B's coefficients are in effect exactly
    np.testing.assert_array_equal(s._vec[0], ref._vec[0])
    assert s.cfg[0].tobytes() == replace_x_init(ref.cfg[0], s.cfg[0]).tobytes()
    # a set's tilt settings (low-pass frequency, max tilt) blend too
    t = B.with_extras(tilt={"surge": {"lowpass_omega_rad_s": 2.0, "max_tilt_rad": 0.05}})
    s.set_params(t, transition_s=0.1)
    assert s.cfg[0]["tilt_max"][0] == pytest.approx(sim.tilt_surge.max_tilt_rad)
    for k in range(250, 260):
        s.step(u[k])
    assert s.cfg[0]["tilt_max"][0] == 0.05 and s.cfg[0]["tilt_omega"][0] == 2.0
    with pytest.raises(ValueError, match="transition_s"):
        s.set_params(B, transition_s=-1.0)


def replace_x_init(rec: np.void, like: np.void) -> np.void:
    r = rec.copy()
    r["x_init"] = like["x_init"]
    return r
