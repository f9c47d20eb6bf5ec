"""The motion drive: compiled kernel vs its plain-Python twin, the analytic filter response,
invariants, convergence and the paper's illustrative example."""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mt_testutil import rest, smooth_noise

import motioncore as mc
from motioncore.drive import FLAG_POSITION, FLAG_VELOCITY
from motioncore.drive.reference import reference_drive
from motioncore.signals import double_pulse_trajectory, sine_trajectory
from motioncore.units import AXES, DEG, FT

VMS = mc.load_simulator("vms")
HEXAPOD = mc.load_simulator("hexapod")
OUTPUTS = ("produced", "position", "velocity", "acceleration", "tilt_pitch", "tilt_roll", "tail_time",
           "tail_produced", "tail_position", "leg_length", "leg_rate", "leg_acceleration", "tail_leg_length",
           "tail_leg_rate", "tail_leg_acceleration")


def _random_case(seed: int) -> tuple[mc.Trajectory, mc.ParameterSet, mc.Simulator]:
    rng = np.random.default_rng(seed)
    t = np.arange(0, 25, 0.01)
    a = rest(t) + smooth_noise(rng, t.size, np.array([3.0, 3.0, 3.0, 0.4, 0.4, 0.3]))
    a[:, 0] += rng.uniform(-3, 3) * (t > 5)  # a sustained surge step makes the tilt work
    ps = mc.ParameterSet(tuple(rng.uniform(0.2, 1.0, 6)), tuple(rng.uniform(0.05, 2.0, 6)))
    sim = replace(
        VMS,
        limiter_mode=("optimizer", "operational", "off")[seed % 3],
        turn_coordination=bool(rng.integers(2)),
        offset_compensation=bool(rng.integers(2)),
        pilot_offset_m=tuple(rng.uniform(-1.5, 1.5, 3)),
        kinematics=("full", "linear")[int(rng.integers(2)) if seed % 4 else 0],
        tilt_surge=replace(VMS.tilt_surge, enabled=bool(seed % 5), lowpass_omega_rad_s=rng.uniform(0.3, 2),
                           saturation_knee=rng.uniform(0.0, 0.95), max_tilt_rad=rng.uniform(0.03, 0.2)),
        tilt_sway=replace(VMS.tilt_sway, lowpass_omega_rad_s=rng.uniform(0.3, 2),
                          saturation_knee=rng.uniform(0.0, 0.95), max_tilt_rad=rng.uniform(0.03, 0.2)),
        initial_position_m=tuple(rng.uniform(-0.5, 0.5) * lim.position for lim in VMS.limits[:3]),
        settling_tail_s=float(rng.uniform(0.0, 4.0)),
    )
    if seed % 2:  # a hexapod whose centre of rotation is off the platform centroid: the legs too
        assert HEXAPOD.hexapod is not None
        cor = rng.uniform(-0.3, 0.3, 3)   # the drive itself (pilot offset from the CoR) is unchanged
        geo = replace(HEXAPOD.hexapod, centre_of_rotation_m=cor, pilot_point_m=cor + np.array(sim.pilot_offset_m))
        sim = replace(sim, hexapod=geo)
    return mc.Trajectory(t, a), ps, sim


ATOL = 1e-9
"""Kernel vs twin: the two add the same terms in a different order (the twin's 3x3 products go
through BLAS, whose kernel is chosen per CPU), so they differ by a few ulps a step; over the
cases' 2,500 to 2,900 steps these stay below 1e-10 (docs/drive.md, 'Kernel vs twin')."""
STATES = ("position", "velocity", "tilt_pitch", "tilt_roll", "tail_time", "tail_position", "leg_length",
          "leg_rate", "tail_leg_length", "tail_leg_rate", "tail_produced", "tail_leg_acceleration")
ACCELERATIONS = ("acceleration", "produced", "leg_acceleration")


def _limiter_gain_bound(fast: mc.DriveResult, ref: mc.DriveResult) -> np.ndarray:
    """(N,) the part of an acceleration difference the limiter's own slopes explain at each step.

    Where the braking law set an axis's acceleration, a = -sign(v) v^2 / (2 d) < a_max, d = x_max - |x|,
    a state difference (dx, dv) moves it by v^2 / (2 d^2) dx + |v| / d dv: near the stop (d of
    a millimetre) that is a gain of thousands.  Where the velocity limit set it,
    a = (v_max - v) / dt moves by dv / dt.  (dx, dv) are the measured kernel-twin differences of the
    limited states, each checked to ATOL itself."""
    sim = ref.simulator
    dt = 1.0 / sim.rate_hz
    x, v = ref.position, ref.velocity
    dx = np.abs(fast.position - ref.position)
    dv = np.abs(fast.velocity - ref.velocity)
    xmax = np.array([lim.position for lim in sim.limits])
    amax = np.array([lim.acceleration for lim in sim.limits])
    d = xmax - np.abs(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        # the law is in force (not saturated at a_max, not past the stop) only where v^2 / (2 d) < a_max
        braking = ((ref.limiter_flags & FLAG_POSITION) != 0) & (d > 0) & (v * v < 2 * d * amax)
        gain = np.where(braking, v * v / (2 * d * d) * dx + np.abs(v) / d * dv, 0.0)
    gain += np.where((ref.limiter_flags & FLAG_VELOCITY) != 0, dv / dt, 0.0)
    # an axis's acceleration reaches the delivered force and the leg accelerations through the
    # rotation (norm 1) and the lever arms alpha x r (pilot offset, platform joints about the CoR)
    arm = float(np.linalg.norm(sim.pilot_offset_m))
    if sim.hexapod is not None:
        arm = max(arm, float(np.linalg.norm(sim.hexapod.platform_joints_m - sim.hexapod.centre_of_rotation_m,
                                            axis=1).max()))
    return np.asarray(4.0 * (1.0 + arm) * gain.sum(axis=1))


def _assert_matches_twin(fast: mc.DriveResult, ref: mc.DriveResult) -> None:
    """States to ATOL everywhere; accelerations to ATOL plus what the limiter's slopes explain
    (see docs/drive.md, 'Kernel vs twin'); limiter decisions identical."""
    np.testing.assert_array_equal(fast.limiter_flags, ref.limiter_flags)
    np.testing.assert_array_equal(fast.tail_limiter_flags, ref.tail_limiter_flags)
    for name in STATES:
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=ATOL, err_msg=name)
    tol = ATOL + _limiter_gain_bound(fast, ref)
    for name in ACCELERATIONS:
        a, b = getattr(fast, name), getattr(ref, name)
        if a.size == 0:
            continue
        excess = np.abs(a - b).max(axis=1) - tol
        k = int(np.argmax(excess))
        assert excess[k] <= 0, (f"{name}: step {k} differs by {np.abs(a - b)[k].max():.3e}, beyond the "
                                f"{tol[k]:.3e} that rounding and the limiter's slopes explain")


@functools.cache
def _reference_of(seed: int) -> mc.DriveResult:
    """The plain-Python twin's drive of case ``seed``, computed once per session (it is deterministic and
    costs seconds; two tests compare against case 7)."""
    return reference_drive(*_random_case(seed))


@pytest.mark.parametrize("seed", range(8))
def test_compiled_matches_reference(seed: int) -> None:
    traj, ps, sim = _random_case(seed)
    fast = mc.drive(traj, ps, sim)
    ref = _reference_of(seed)
    _assert_matches_twin(fast, ref)
    assert (fast.leg_length.shape[0] == fast.time.size) == (sim.hexapod is not None)
    # deterministic: the same call again in this process gives the same bits
    again = mc.drive(traj, ps, sim)
    for name in OUTPUTS:
        assert np.array_equal(getattr(again, name), getattr(fast, name)), name


def test_twin_tolerance_is_no_looser_than_the_limiter_explains() -> None:
    """The acceleration allowance beyond ATOL is zero away from limited steps, and it stays far below
    what a 1e-6 error in an acceleration would need (the bound is a local slope, not a blanket)."""
    traj, ps, sim = _random_case(7)   # the operational case whose braking law amplifies most
    fast = mc.drive(traj, ps, sim)
    ref = _reference_of(7)
    bound = _limiter_gain_bound(fast, ref)
    limited = (ref.limiter_flags & (FLAG_POSITION | FLAG_VELOCITY)).any(axis=1)
    assert np.all(bound[~limited] == 0.0) and limited.any()
    assert bound.max() < 1e-6 and np.mean(bound > 1e-9) < 0.05


def test_reference_cases_exercise_the_limiter() -> None:
    # guard against the agreement test passing only on trivial paths
    hits = 0
    for seed in range(8):
        traj, ps, sim = _random_case(seed)
        hits += int(np.any(mc.drive(traj, ps, sim).limiter_flags))
    assert hits >= 3


def _steady_sine_fit(t: np.ndarray, y: np.ndarray, omega: float, t0: float) -> complex:
    m = t >= t0
    basis = np.column_stack([np.sin(omega * t[m]), np.cos(omega * t[m])])
    (s, c), *_ = np.linalg.lstsq(basis, y[m], rcond=None)
    return complex(s, c)  # y = s sin + c cos = Im((s + i c) e^{i w t})


@pytest.mark.parametrize("axis", ["surge", "heave", "pitch"])
@pytest.mark.parametrize("gain,washout", [(0.75, 0.3), (0.5, 1.0), (1.0, 2.0)])
@pytest.mark.parametrize("omega", [0.3, 1.0, 4.0])
def test_pure_filter_matches_analytic_frequency_response(axis: str, gain: float, washout: float, omega: float) -> None:
    zeta = VMS.damping
    sim = replace(VMS.pure_filter(), rate_hz=1000.0)
    periods = 8
    settle = 8.0 / (zeta * max(washout, 0.1))
    dur = settle + periods * 2 * math.pi / omega
    tr = sine_trajectory(axis, omega, 0.5, dur, rate_hz=1000.0)
    res = mc.drive(tr, mc.ParameterSet.uniform(gain, washout), sim)
    j = AXES.index(axis)
    y_in = tr.accel[:, j] - (-mc.G0 if axis == "heave" else 0.0)
    y_out = res.produced[:, j] - (-mc.G0 if axis == "heave" else 0.0)
    t0 = dur - periods * 2 * math.pi / omega
    ratio = _steady_sine_fit(res.time, y_out, omega, t0) / _steady_sine_fit(res.time, y_in, omega, t0)
    s = 1j * omega
    h = gain * s * s / (s * s + 2 * zeta * washout * s + washout ** 2)
    assert abs(ratio) == pytest.approx(abs(h), rel=3e-3)
    assert math.degrees(np.angle(ratio)) == pytest.approx(math.degrees(np.angle(h)), abs=0.5)


def test_pure_filter_has_zero_dc_gain_and_step_check_values() -> None:
    # domain 2.4 discretisation check: step 1 ft/s^2, G = 1, Omega = 0.5 -> x(10) = 4.1591 ft, x(inf) = 4 ft;
    # cab acceleration a(1) = 0.4188, a(2) = 0.0564, a(5) = -0.2034 ft/s^2 (exact solution)
    sim = VMS.pure_filter()
    t = np.arange(0, 60, 0.01)
    a = rest(t)
    a[:, 0] = FT * 1.0
    a[0, 0] = 0.0
    res = mc.drive(mc.Trajectory(t, a), mc.ParameterSet((1.0,) * 6, (0.5,) * 6, allow_gain_above_one=False), sim)
    x = res.position[:, 0] / FT
    for tt, xv in ((1.0, 0.3933), (2.0, 1.2238), (5.0, 3.4823), (10.0, 4.1591)):
        assert x[int(round(tt * 100))] == pytest.approx(xv, rel=0.015)
    acc = res.acceleration[:, 0] / FT
    for tt, av in ((2.0, 0.0564), (5.0, -0.2034)):
        assert acc[int(round(tt * 100))] == pytest.approx(av, abs=0.01)
    assert x[-1] == pytest.approx(4.0, rel=2e-3)
    assert abs(res.produced[-1, 0]) < 1e-4  # sustained input is washed out completely


def test_operational_mode_never_exceeds_limits_and_returns_to_neutral() -> None:
    sim = replace(VMS, limiter_mode="operational")
    t = np.arange(0, 60, 0.01)
    a = rest(t)
    pulse = (t > 1) & (t < 6)
    a[pulse, 0] = 0.6 * mc.G0
    a[pulse, 1] = -0.6 * mc.G0
    a[pulse, 2] = -mc.G0 - 0.8 * mc.G0
    a[pulse, 3:] = 60 * DEG
    res = mc.drive(mc.Trajectory(t, a), mc.ParameterSet.uniform(1.0, 0.3), sim)
    lim = sim.position_limits()
    assert np.all(np.abs(res.position) <= lim * (1 + 1e-9))
    vmax = np.array([li.velocity for li in sim.limits])
    assert np.all(np.abs(res.velocity) <= vmax * (1 + 1e-9))
    assert np.any(res.limiter_flags & FLAG_POSITION)
    # after the pulse the washout brings the cab back towards neutral
    late = np.abs(res.position[-1])
    peak = np.max(np.abs(res.position), axis=0)
    assert np.all(late[:3] < 0.35 * peak[:3])
    m = mc.evaluate(res)
    assert m.feasible is False and any(m.position_limited.values())


def test_optimizer_mode_reports_travel_beyond_limits() -> None:
    # position limiting is off: travel shows what the parameters demand (domain 2.4 prototype: ~12 ft surge)
    res = mc.drive(double_pulse_trajectory("surge"), mc.ParameterSet.uniform(0.75, 0.3), VMS)
    m = mc.evaluate(res)
    assert m.travel["surge"] > 1.0 and not m.feasible


def test_results_converge_as_drive_rate_rises() -> None:
    tr = double_pulse_trajectory("surge", rate_hz=400.0)
    ps = mc.ParameterSet.uniform(0.75, 0.3)
    runs = {r: mc.drive(tr, ps, replace(VMS, rate_hz=r)) for r in (100.0, 200.0, 400.0)}
    tgrid = np.arange(0, 29.9, 0.05)

    def series(r: float, j: int, attr: str = "produced") -> np.ndarray:
        res = runs[r]
        return np.interp(tgrid, res.time, getattr(res, attr)[:, j])

    # surge produced specific force: the difference halves (at least) as the rate doubles; tolerance 1 % of peak
    peak = np.max(np.abs(series(400.0, 0)))
    d1 = np.max(np.abs(series(100.0, 0) - series(400.0, 0)))
    d2 = np.max(np.abs(series(200.0, 0) - series(400.0, 0)))
    assert d2 < d1 and d1 < 0.02 * peak
    # cab surge position and pitch (tilt) converge as well
    for j in (0, 4):
        p100, p400 = series(100.0, j, "position"), series(400.0, j, "position")
        assert np.max(np.abs(p100 - p400)) < 0.01 * np.max(np.abs(p400))
    # the false pitch acceleration from tilt is bounded by the tilt acceleration limit at every rate
    for r, res in runs.items():
        assert np.max(np.abs(res.produced[:, 4])) <= VMS.tilt_surge.accel_limit_rad_s2 * 1.02, r


def test_pilot_offset_false_cue_is_rigid_body_term() -> None:
    # pure roll/pitch/yaw acceleration input, pilot 1 m ahead and 1 m above: surge/sway/heave false cues
    sim = replace(VMS.pure_filter(), kinematics="full", pilot_offset_m=(1.0, 0.0, -1.0))
    t = np.arange(0, 10, 0.01)
    a = rest(t)
    a[:, 4] = 0.2 * np.sin(1.5 * t)
    res = mc.drive(mc.Trajectory(t, a), mc.ParameterSet.uniform(1.0, 0.01), sim)
    r = np.array(sim.pilot_offset_m)
    alpha = res.produced[:, 3:]
    omega = np.cumsum(alpha, axis=0) * 0.01  # small angles: body rate = integral of alpha
    expected = np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
    # the translational channels receive no demand besides gravity, so the cab accel is ~0 and the
    # pilot feels the offset term (rotated into body axes, plus gravity tilt)
    theta = res.position[:, 4]
    f_expected_x = expected[:, 0] + mc.G0 * np.sin(theta)
    assert np.max(np.abs(res.produced[:, 0] - f_expected_x)) < 0.02 * np.max(np.abs(expected[:, 0])) + 1e-3
    # compensation removes most of the offset's false cue
    comp = mc.drive(mc.Trajectory(t, a), mc.ParameterSet.uniform(1.0, 0.01), replace(sim, offset_compensation=True))
    assert np.std(comp.produced[:, 0] - mc.G0 * np.sin(comp.position[:, 4])) < 0.2 * np.std(expected[:, 0])


# ---- the paper's illustrative example (G = 0.75, Omega = 0.3, VMS config) ------------------------
ILLUSTRATIVE = mc.ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")


@pytest.fixture(scope="module")
def conditions() -> dict[str, mc.DriveResult]:
    return {ax: mc.drive(double_pulse_trajectory(ax), ILLUSTRATIVE, VMS) for ax in ("surge", "sway", "heave")}


def test_illustrative_attenuation_visible_at_onset(conditions: dict[str, mc.DriveResult]) -> None:
    res = conditions["surge"]
    onset = (res.time > 2.0) & (res.time <= 2.3)  # the 0.2 s ramp and just after
    ratio = res.produced[onset, 0] / res.desired[onset, 0]
    assert np.max(ratio) == pytest.approx(0.75, abs=0.01)
    assert np.all(ratio <= 0.75 + 1e-9)


def test_illustrative_surge_washes_out_while_tilt_washes_in(conditions: dict[str, mc.DriveResult]) -> None:
    res = conditions["surge"]
    t = res.time
    i_on, i_late = np.searchsorted(t, 2.3), np.searchsorted(t, 5.9)
    # the delivered surge cue decays during the first pulse ...
    assert res.produced[i_late, 0] < 0.5 * res.produced[i_on, 0]
    # ... while the tilt grows towards its steady state and carries most of what is left
    assert res.tilt_pitch[i_late] > 3 * DEG > res.tilt_pitch[i_on]
    assert mc.G0 * math.sin(res.tilt_pitch[i_late]) > 0.5 * res.produced[i_late, 0]
    # the wash-in shows as a false pitch acceleration although A*_pitch = 0
    assert np.all(res.desired[:, 4] == 0)
    assert np.max(np.abs(res.produced[:, 4])) > 1 * DEG


def test_illustrative_sway_differs_from_surge(conditions: dict[str, mc.DriveResult]) -> None:
    surge, sway = conditions["surge"], conditions["sway"]
    np.testing.assert_allclose(surge.desired[:, 0], sway.desired[:, 1])
    diff = np.max(np.abs(surge.produced[:, 0] - sway.produced[:, 1]))
    assert diff > 0.05 * np.max(np.abs(surge.desired[:, 0]))
    # the long axis' roll spikes are smaller than the short axis' pitch spikes (paper Fig. 4)
    assert np.max(np.abs(sway.produced[:, 3])) < np.max(np.abs(surge.produced[:, 4]))


def test_illustrative_heave_has_no_residual_tilt(conditions: dict[str, mc.DriveResult]) -> None:
    res = conditions["heave"]
    assert np.all(res.tilt_pitch == 0) and np.all(res.tilt_roll == 0)
    assert np.max(np.abs(res.produced[:, 3:])) < 1e-12
    # heave + g follows the pulse at onset with the 0.75 gain, then washes out without tilt help
    onset = (res.time > 2.0) & (res.time <= 2.3)
    ratio = (res.produced[onset, 2] + mc.G0) / (res.desired[onset, 2] + mc.G0)
    assert np.max(ratio) == pytest.approx(0.75, abs=0.01)
    late = np.searchsorted(res.time, 5.9)
    assert (res.produced[late, 2] + mc.G0) < 0.5 * (res.produced[np.searchsorted(res.time, 2.3), 2] + mc.G0)


def test_drive_resamples_to_simulator_rate() -> None:
    tr = double_pulse_trajectory("surge", rate_hz=50.0)
    res = mc.drive(tr, ILLUSTRATIVE, VMS)
    assert res.time.size == int(round(tr.duration_s * 100)) + 1


def _surge_ramp() -> mc.Trajectory:
    """Surge 0 -> 0.4 g over 20 s, hold 20 s, back to 0 over 20 s, hold 20 s (the issue's case)."""
    t = np.arange(0, 80, 0.01)
    f = 0.4 * mc.G0 * np.interp(t, [0, 20, 40, 60, 80], [0, 1, 1, 0, 0])
    a = rest(t)
    a[:, 0] = f
    return mc.Trajectory(t, a)


@pytest.mark.parametrize("gain", [0.5, 1.0])
def test_tilt_saturates_smoothly_without_false_pitch_spikes(gain: float) -> None:
    """Saturating the tilt must not make a step in the produced pitch acceleration: with the clip
    after the low-pass, each entry into / exit from the clip was a 6-8 deg/s^2 jump in 10 ms."""
    ps = mc.ParameterSet((gain, 0.5, 0.5, 0.5, 0.5, 0.5), (1.0,) * 6)
    res = mc.drive(_surge_ramp(), ps, VMS)
    pitch_acc = np.r_[res.produced[:, 4], res.tail_produced[:, 4]]
    assert np.max(np.abs(np.diff(pitch_acc))) <= 2.0 * DEG
    # the ramp does drive the tilt into saturation: it approaches, and never exceeds, the max tilt
    tmax = VMS.tilt_surge.max_tilt_rad
    assert 0.9 * tmax < np.max(np.abs(res.tilt_pitch)) <= tmax
    # and the tilt's false pitch acceleration stays small
    assert np.max(np.abs(pitch_acc)) < 1.0 * DEG


def test_soft_saturation_is_continuous_monotone_and_bounded() -> None:
    from motioncore.drive._kernel import soft_saturate
    from motioncore.drive.reference import soft_saturate as ref_sat

    x = np.linspace(-5, 5, 20001)
    for knee in (0.0, 0.5, 0.8, 0.95):
        y = np.array([soft_saturate(v, 1.0, knee) for v in x])
        assert np.all(np.diff(y) > 0) and np.max(np.abs(y)) < 1.0
        slope = np.diff(y) / np.diff(x)
        assert np.max(np.abs(np.diff(slope))) < 0.01  # no kink: the slope is continuous
        np.testing.assert_allclose(y, [ref_sat(v, 1.0, knee) for v in x], rtol=0, atol=1e-15)
        inside = np.abs(x) <= knee
        np.testing.assert_array_equal(y[inside], x[inside])  # linear below the knee


def test_max_tilt_may_reach_but_not_exceed_the_rotational_limit() -> None:
    lim = VMS.limits[4].position
    replace(VMS, tilt_surge=replace(VMS.tilt_surge, max_tilt_rad=lim))
    with pytest.raises(ValueError, match="tilt.surge.max_tilt_rad"):
        replace(VMS, tilt_surge=replace(VMS.tilt_surge, max_tilt_rad=lim * 1.01))


@pytest.mark.parametrize("seed", [1, 2])
def test_reused_output_buffers_give_the_twins_result(seed: int) -> None:
    """drive(..., out=DriveBuffers()) on buffers grown by a longer, different drive (stale data in
    them) still matches the twin, and the result's histories are views into the buffers (no copy)."""
    traj, ps, sim = _random_case(seed)
    bufs = mc.DriveBuffers()
    long_traj = mc.Trajectory(np.arange(4000) * 0.01, rest(np.arange(4000) * 0.01) + 1.0)
    mc.drive(long_traj, mc.ParameterSet.uniform(0.9, 0.2), HEXAPOD, out=bufs)   # 7 rows: legs too
    fast = mc.drive(traj, ps, sim, out=bufs)
    _assert_matches_twin(fast, reference_drive(traj, ps, sim))
    assert fast.tilt_pitch.flags.c_contiguous and np.shares_memory(fast.position, bufs._block)
    # the documented hazard: the next drive with the same buffers overwrites this result
    before = fast.position.copy()
    mc.drive(traj, mc.ParameterSet.uniform(0.3, 1.5), sim, out=bufs)
    assert not np.array_equal(fast.position, before)


def test_kernel_cache_is_keyed_on_every_kernel_file(tmp_path: Path) -> None:
    """numba keys a cached function on its own file only; the drive's locators add a digest of every
    kernel file, so an edit of ``_step.py`` alone recompiles ``_kernel.run`` that inlines it."""
    from motioncore.drive import _cache, _kernel, _step

    for fn in (_kernel.run, _step._step):
        assert isinstance(fn._cache._impl._locator, (_cache.DriveInTreeLocator, _cache.DriveUserProvidedLocator))
    for name in ("_step.py", "_kernel.py"):
        (tmp_path / name).write_text("x = 1\n")
    before = _cache.sources_digest(tmp_path)
    (tmp_path / "_step.py").write_text("x = 2\n")
    assert _cache.sources_digest(tmp_path) != before
    stamp = _kernel.run._cache._impl._locator.get_source_stamp()
    assert stamp[1] == _cache.sources_digest()
