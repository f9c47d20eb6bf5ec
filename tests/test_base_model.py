"""The motion system beyond the washout: the limiter's jerk limits (domain.md section 3, step 4)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from mt_testutil import rest, smooth_noise

import motioncore as mc
from motioncore.drive import FLAG_JERK, FLAG_POSITION
from motioncore.drive.reference import reference_drive

VMS = mc.load_simulator("vms")


def _with_jerk(sim: mc.Simulator, trans: float, rot: float) -> mc.Simulator:
    lim = tuple(replace(li, jerk=trans if i < 3 else rot) for i, li in enumerate(sim.limits))
    return replace(sim, limits=lim)


def _busy(seed: int, seconds: float = 20.0) -> mc.Trajectory:
    rng = np.random.default_rng(seed)
    t = np.arange(0, seconds, 0.01)
    a = rest(t) + smooth_noise(rng, t.size, np.array([4.0, 4.0, 4.0, 0.6, 0.6, 0.5]), width=10)
    a[:, 1] += 3.0 * (t > seconds / 3)   # a sustained sway step: the velocity limit is approached hard
    return mc.Trajectory(t, a)


PS = mc.ParameterSet((0.9, 1.0, 0.9, 1.0, 1.0, 0.9), (0.4, 0.3, 0.6, 0.5, 0.5, 0.4))


@pytest.mark.parametrize("mode", ["optimizer", "operational"])
def test_jerk_never_exceeds_the_limit(mode: str) -> None:
    sim = _with_jerk(replace(VMS, limiter_mode=mode), 8.0, 4.0)
    res = mc.drive(_busy(1), PS, sim)
    acc = np.vstack([np.zeros((1, 6)), res.acceleration])   # the limiter starts from a_prev = 0
    jerk = np.abs(np.diff(acc, axis=0)) * sim.rate_hz
    jmax = np.array([li.jerk for li in sim.limits])
    # relative 1e-9: the clip is exact up to the rounding of a_prev +- j dt
    assert np.all(jerk <= jmax * (1 + 1e-9)), (jerk.max(axis=0), jmax)
    # the limit is active (it binds), and the velocity limit holds too
    assert np.all(np.any(res.limiter_flags & FLAG_JERK, axis=0))
    vmax = np.array([li.velocity for li in sim.limits])
    assert np.all(np.abs(res.velocity) <= vmax * (1 + 1e-9))


def test_without_jerk_limit_the_jerk_stage_is_off() -> None:
    res = mc.drive(_busy(1), PS, VMS)    # jerk_m_s3 / jerk_rad_s3 null in vms.sim.json
    assert not np.any(res.limiter_flags & FLAG_JERK)
    jerk = np.abs(np.diff(res.acceleration, axis=0)) * VMS.rate_hz
    assert np.all(jerk.max(axis=0)[:3] > 8.0)   # a limit of 8 would bind: the stage really is off


@pytest.mark.parametrize("mode", ["optimizer", "operational"])
def test_jerk_limited_kernel_matches_the_twin(mode: str) -> None:
    sim = _with_jerk(replace(VMS, limiter_mode=mode, settling_tail_s=1.0), 8.0, 4.0)
    traj = _busy(2, seconds=6.0)
    fast = mc.drive(traj, PS, sim)
    ref = reference_drive(traj, PS, sim)
    for name in ("produced", "position", "velocity", "acceleration", "tail_position"):
        # the kernel-vs-twin tolerance of tests/test_drive.py (fastmath, polynomial sin/cos)
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name)
    # every limiter decision identical, but the position stage's 'acted' bit (2) in operational mode: during a
    # planned stop the jerk ramp brakes exactly along the planned profile, so each step's 'does a still stop
    # inside?' test is an equality, and the two decide it by rounding (seen on AMD EPYC: 12 of 3,600
    # axis-steps, where the accelerations differ by <= 3.1e-13, far inside the 1e-9 checked above)
    others = np.uint8(0xFF ^ FLAG_POSITION)   # the flags are uint8
    np.testing.assert_array_equal(fast.limiter_flags & others, ref.limiter_flags & others)
    differ = (fast.limiter_flags ^ ref.limiter_flags) & FLAG_POSITION
    assert np.count_nonzero(differ) <= 0.01 * differ.size, np.count_nonzero(differ)
    both = fast.limiter_flags & ref.limiter_flags & FLAG_POSITION
    assert mode == "optimizer" or np.count_nonzero(both) > 10 * np.count_nonzero(differ)  # the stage acts
    assert np.any(fast.limiter_flags & FLAG_JERK)


# ------------------------------------------------------------------------------- the base model
from motioncore.params import ActuatorAxis, BaseModel  # noqa: E402

HEXAPOD = mc.load_simulator("hexapod")


def _run_with(sim: mc.Simulator, bm: BaseModel | None, seconds: float = 8.0) -> mc.DriveResult:
    return mc.drive(_busy(3, seconds), PS, replace(sim, base_model=bm, settling_tail_s=1.0))


@pytest.mark.parametrize("sim", [VMS, HEXAPOD], ids=["vms", "hexapod"])
def test_delay_shifts_every_output_by_exactly_k_samples(sim: mc.Simulator) -> None:
    d = 7
    plain = _run_with(sim, None)
    late = _run_with(sim, BaseModel(delay_s=d / sim.rate_hz))
    names = ["position", "velocity", "acceleration", "produced"]
    if sim.hexapod is not None:
        names += ["leg_length", "leg_rate", "leg_acceleration"]
    for name in names:
        a, b = getattr(plain, name), getattr(late, name)
        # the same arithmetic on the same numbers, only later: exact up to the last bit
        np.testing.assert_allclose(b[d:], a[:-d], rtol=0, atol=1e-12, err_msg=name)
    # before the first command arrives the base stays at the start pose, at rest
    np.testing.assert_array_equal(late.position[:d], np.repeat(plain.position[:1], d, axis=0))
    assert not np.any(late.velocity[:d]) and not np.any(late.acceleration[:d])
    # the tail continues the delayed run: its first samples are the run's last commands
    np.testing.assert_allclose(late.tail_position[:d], plain.position[-d:], rtol=0, atol=1e-12)


def _step_response(t: np.ndarray, wn: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Analytic unit-step response of 1 / (s^2/wn^2 + 2 z s/wn + 1) (z < 1) and its derivative."""
    wd = wn * np.sqrt(1 - z * z)
    e = np.exp(-z * wn * t)
    y = 1 - e * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    yd = wn / np.sqrt(1 - z * z) * e * np.sin(wd * t)
    return np.where(t > 0, y, 0.0), np.where(t > 0, yd, 0.0)


def test_actuator_is_the_step_response_superposed_over_the_held_commands() -> None:
    """The actual pose is the analytic step response of 1/(s^2/wn^2 + 2 zeta s/wn + 1) to each change of
    the command (held over a step), superposed: y_k = c_0 + sum_j (c_j - c_j-1) s((k - j) dt)."""
    acts = (ActuatorAxis(25.0, 0.6), ActuatorAxis(40.0, 0.3), None, ActuatorAxis(15.0, 0.9), None,
            ActuatorAxis(60.0, 0.5))
    plain = _run_with(VMS, None, seconds=3.0)
    base = _run_with(VMS, BaseModel(0.0, acts), seconds=3.0)
    dt = 1.0 / VMS.rate_hz
    c = plain.position
    n = c.shape[0]
    lag = (np.arange(n)[:, None] - np.arange(n)[None, :]) * dt     # (k, j): t_k - t_j
    for i, ax in enumerate(acts):
        if ax is None:   # an ideal axis passes the command through
            np.testing.assert_array_equal(base.position[:, i], c[:, i])
            np.testing.assert_array_equal(base.acceleration[:, i], plain.acceleration[:, i])
            continue
        s, sd = _step_response(lag, ax.natural_frequency_rad_s, ax.damping)
        dc = np.diff(c[:, i], prepend=c[0, i])
        y = c[0, i] + s @ dc
        yd = sd @ dc
        scale = np.abs(c[:, i]).max()
        # analytic vs the kernel's matrix-exponential step: rounding only (sums of n terms)
        np.testing.assert_allclose(base.position[:, i], y, rtol=0, atol=1e-9 * scale, err_msg=f"axis {i}")
        np.testing.assert_allclose(base.velocity[:, i], yd, rtol=0, atol=1e-9 * scale * ax.natural_frequency_rad_s)
        # and y'' is the model's own right-hand side
        wn, z = ax.natural_frequency_rad_s, ax.damping
        np.testing.assert_allclose(base.acceleration[:, i], wn * wn * (c[:, i] - y) - 2 * z * wn * yd, rtol=0,
                                   atol=1e-9 * scale * wn * wn)


@pytest.mark.parametrize("w", [2.0, 10.0, 30.0])
def test_actuator_gain_and_phase_match_the_transfer_function(w: float) -> None:
    """Pure filter, a sine desired in heave: the actual heave over the commanded, at w, is
    H(jw) = 1/((jw/wn)^2 + 2 zeta jw/wn + 1) times the hold's half-sample delay e^{-jw dt/2}."""
    wn, z = 20.0, 0.5
    sim = replace(VMS.pure_filter(), settling_tail_s=0.0, rate_hz=1000.0)
    t = np.arange(0, 6.0, 1e-3)
    a = rest(t)
    a[:, 2] += np.sin(w * t) * np.minimum(t / 0.5, 1.0)
    traj = mc.Trajectory(t, a)
    ps = mc.ParameterSet.uniform(1.0, 5.0)   # the washout's transient (decay zeta Omega = 3.5/s) is gone by 3 s
    cmd = mc.drive(traj, ps, sim).position[:, 2]
    act = mc.drive(traj, ps, replace(sim, base_model=BaseModel(0.0, (None, None, ActuatorAxis(wn, z), None, None,
                                                                       None)))).position[:, 2]
    m = t >= 3.0
    basis = np.column_stack([np.sin(w * t[m]), np.cos(w * t[m]), np.ones(m.sum()), t[m]])
    fc = np.linalg.lstsq(basis, cmd[m], rcond=None)[0]
    fa = np.linalg.lstsq(basis, act[m], rcond=None)[0]
    ratio = complex(fa[0], fa[1]) / complex(fc[0], fc[1])
    s = 1j * w / wn
    want = 1.0 / (s * s + 2 * z * s + 1) * np.exp(-1j * w * 1e-3 / 2)
    # the hold's other effects are O((w dt)^2) ~ 1e-4 at 30 rad/s, 1 kHz; the fit over whole-ish periods
    # of a washed-out sine: 2e-3 relative
    assert abs(ratio - want) < 2e-3 * abs(want), (ratio, want)


def test_base_model_json_round_trip_and_strict_validation() -> None:
    d = VMS.to_dict()
    d["base_model"] = {"delay_s": 0.03, "actuator": {"heave": {"natural_frequency_rad_s": 30.0, "damping": 0.7}}}
    sim = mc.load_simulator(d)
    assert sim.base_model == BaseModel(0.03, (None, None, ActuatorAxis(30.0, 0.7), None, None, None))
    assert mc.load_simulator(sim.to_dict()) == sim
    assert mc.load_simulator("vms").base_model is None     # off by default
    bad = [({"delay_s": 0.025}, "base_model.delay_s"),
           ({"delay_s": -0.01}, "base_model.delay_s"),
           ({"delay": 0.01}, "delay"),
           ({"actuator": {"heave": {"natural_frequency_rad_s": 30.0}}}, "damping"),
           ({"actuator": {"heave": {"natural_frequency_rad_s": -1.0, "damping": 0.7}}},
            "base_model.actuator.heave.natural_frequency_rad_s"),
           ({"actuator": {"heave": {"natural_frequency_rad_s": 30.0, "damping": 0.0}}},
            "base_model.actuator.heave.damping"),
           ({"actuator": {"heav": {"natural_frequency_rad_s": 30.0, "damping": 0.7}}}, "heav")]
    for bm, field in bad:
        d["base_model"] = bm
        with pytest.raises(ValueError, match=field.replace(".", r"\.")):
            mc.load_simulator(d)


def test_base_model_in_the_stream_the_batch_and_the_twin() -> None:
    from motioncore.drive import drive_batch
    from motioncore.drive.config import tail_steps
    from motioncore.drive.reference import reference_drive

    bm = BaseModel(0.04, (ActuatorAxis(25.0, 0.6), None, ActuatorAxis(30.0, 0.8), ActuatorAxis(20.0, 0.7), None,
                          ActuatorAxis(35.0, 0.5)))
    sim = replace(HEXAPOD, base_model=bm, settling_tail_s=0.5, limiter_mode="operational")
    traj = _busy(4, seconds=3.0)
    res = mc.drive(traj, PS, sim)
    ref = reference_drive(traj, PS, sim)
    for name in ("position", "velocity", "acceleration", "produced", "leg_length", "leg_rate", "leg_acceleration",
                 "tail_position"):
        # kernel vs twin: 1e-9, as tests/test_drive.py
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=0, atol=1e-9, err_msg=name)
    s = mc.DriveStream(PS, sim)
    u = np.vstack([traj.resampled(sim.rate_hz).accel, rest(np.zeros(tail_steps(sim)))])
    pos = np.array([s.step(x).position.copy() for x in u])
    n = res.position.shape[0]
    np.testing.assert_allclose(pos[:n], res.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pos[n:], res.tail_position, rtol=0, atol=1e-12)
    b = drive_batch(traj, PS.vector()[None, :], sim)
    np.testing.assert_allclose(b.max_position[0], np.abs(res.position).max(axis=0), rtol=0, atol=1e-12)
    plain = drive_batch(traj, PS.vector()[None, :], replace(sim, base_model=None))
    assert not np.allclose(b.sq_error, plain.sq_error)   # the batch sees the base too
