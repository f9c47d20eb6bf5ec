"""The washout transfer-function object (motioncore.washout): H(s), H(jw), K/P, the discrete form,
and the compiled kernel against it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

import motioncore as mc
from motioncore import fidelity
from motioncore.washout import Washout, decay_rate


def test_check_values_of_the_domain_reference() -> None:
    # domain.md 1.2: G = 1, Omega = 0.5 gives K = 0.97474 and P = 43.025 deg; the paper's example
    # G = 0.75, Omega = 0.3 gives K = 0.748, P = 24.8 deg
    k, p = Washout(1.0, 0.5).gain_phase()
    assert k == pytest.approx(0.97474, abs=5e-6) and p == pytest.approx(43.025, abs=5e-4)
    k, p = Washout(0.75, 0.3).gain_phase()
    assert k == pytest.approx(0.748, abs=5e-4) and p == pytest.approx(24.8, abs=0.05)


@pytest.mark.parametrize("w", [0.1, 1.0, 3.7])
def test_gain_phase_is_the_modulus_and_argument_of_the_complex_response(w: float) -> None:
    # the closed forms (hypot, atan2) against complex arithmetic on H(jw), on a grid incl. Omega > 1
    rng = np.random.default_rng(3)
    g = rng.uniform(0.1, 1.5, 200)
    om = rng.uniform(0.0, 3.0, 200)
    zeta = rng.uniform(0.3, 1.2, 200)
    h = Washout(g, om, zeta)
    k, p = h.gain_phase(w)
    s = 1j * w
    direct = g * s * s / (s * s + 2 * zeta * om * s + om * om)
    assert np.allclose(k, np.abs(direct), rtol=1e-13, atol=0)
    assert np.allclose(p, np.degrees(np.angle(direct)), rtol=0, atol=1e-11)
    assert np.allclose(h.response(w), direct, rtol=1e-13, atol=0)


def test_fidelity_uses_the_washout() -> None:
    # fidelity's K, P = the object's at 1 rad/s; boundary_gain = K_b / |H(j1)| at unit gain
    for g, om in ((0.75, 0.3), (0.4, 1.3), (1.0, 0.0)):
        assert fidelity.gain_phase(g, om) == pytest.approx(Washout(g, om).gain_phase(1.0), rel=1e-15)
    om = 0.3
    kb_check = 1.0 - 0.4 * math.sqrt(1.0 - (fidelity.gain_phase(1.0, om)[1] / 35.0) ** 2)
    assert fidelity.boundary_gain(om) == pytest.approx(kb_check / Washout(1.0, om).gain_phase()[0], rel=1e-14)


def test_discrete_form_coefficients_match_its_response_and_its_loop() -> None:
    dt = 0.01
    h = Washout(0.8, 0.7, 0.7)
    b, a = h.ba(dt)
    w = np.array([0.05, 0.3, 1.0, 5.0, 40.0])
    # lfilter coefficients against the closed-form H_d(e^{jw dt}): two computations of one filter.
    # Both cancel ~(w dt)^2 out of O(1) terms near z = 1, so their relative rounding is ~1e-16 / (w dt)^2
    # (measured 1.3e-10 at w dt = 5e-4, 5e-16 at 0.4); allowed 1e-15 / (w dt)^2.  A coefficient wrong by
    # 1e-6 relative moves the response by >= 6e-8 relative at every one of these frequencies.
    _, hz = signal.freqz(b, a, worN=w * dt)
    hd = h.discrete_response(w, dt)
    assert np.all(np.abs(hz - hd) <= 1e-15 / (w * dt) ** 2 * np.abs(hd))
    # ... and against the kernel's step written in plain Python (a = G u - c v - k x; v += a dt; x += v dt)
    u = np.random.default_rng(0).normal(size=3000)
    acc, _, _ = h.step_states(u, dt)
    assert np.allclose(signal.lfilter(b, a, u), acc, rtol=0, atol=1e-11 * np.abs(acc).max())
    # the discrete form tends to the continuous one as w dt -> 0 (first-order in dt)
    err = [abs(h.discrete_response(0.5, d) - h.response(0.5)) for d in (1e-2, 1e-3)]
    assert err[1] < err[0] / 5 and err[1] < 1e-3


def test_decay_rate() -> None:
    assert decay_rate(0.5, 0.7) == pytest.approx(0.35)
    assert decay_rate(0.0, 0.7) == math.inf   # no washout: nothing to settle
    # overdamped: the slowest root of s^2 + 2 zeta Omega s + Omega^2
    assert decay_rate(1.0, 1.25) == pytest.approx(-max(np.roots([1.0, 2.5, 1.0]).real))


def _multisine(n: int, dt: float) -> np.ndarray:
    t = np.arange(n) * dt
    u = np.zeros((n, 6))
    for j, (amp, w) in enumerate(((2.0, 0.7), (1.5, 1.9), (3.0, 0.4), (0.2, 2.5), (0.3, 1.1), (0.1, 0.25))):
        u[:, j] = amp * (np.sin(w * t) + 0.5 * np.sin(3.1 * w * t + 0.3) * np.sin(0.2 * t))
    u[:, 2] -= mc.G0
    return u


@pytest.mark.parametrize("sim_name", ["vms", "hexapod"])
def test_kernel_small_signal_response_is_the_discrete_washout(sim_name: str) -> None:
    """Pure-filter mode (no tilt, coordination, limiter; small-angle kinematics, zero pilot offset): the
    compiled drive's produced cue on each axis is the discrete washout H_d of its desired cue, over the run
    and its settling tail (the same samples).  Tolerance 1e-9 of the input's amplitude: the kernel's
    state-space recursion and lfilter's direct form round differently, and with poles at
    z ~ 1 - Omega dt the rounding is amplified by ~1 / (Omega dt)^2 (~1e5 here): ~1e-11 expected."""
    sim = mc.load_simulator(sim_name).pure_filter()
    ps = mc.ParameterSet(gains=(0.6, 0.8, 0.5, 0.7, 0.9, 0.4), washouts=(0.3, 0.9, 1.4, 0.5, 0.7, 2.0))
    dt = 1.0 / sim.rate_hz
    n = 4000
    u = _multisine(n, dt)
    res = mc.drive(mc.Trajectory(np.arange(n) * dt, u), ps, sim)
    nt = res.tail_produced.shape[0]
    assert nt > 0
    rest = np.zeros((nt, 6))
    rest[:, 2] = -mc.G0
    u_all = np.vstack([u, rest])
    produced = np.vstack([res.produced, res.tail_produced])
    position = np.vstack([res.position, res.tail_position])
    for j in range(6):
        h = Washout(ps.gains[j], ps.washouts[j], sim.damping)
        inc = u_all[:, j] + (mc.G0 if j == 2 else 0.0)      # heave on f_z + g
        out = produced[:, j] + (mc.G0 if j == 2 else 0.0)
        b, a = h.ba(dt)
        expected = signal.lfilter(b, a, inc)
        scale = np.abs(inc).max()
        assert np.abs(out - expected).max() <= 1e-9 * scale, (sim_name, j, np.abs(out - expected).max())
        # and the cab position is the object's integrated state (the same recursion, in plain Python)
        _, _, x = h.step_states(inc, dt)
        x0 = position[0, j] if j < 3 else 0.0       # rail axes start at the configured initial position
        assert np.abs(position[:, j] - x0 - x).max() <= 1e-9 * max(np.abs(x).max(), 1e-12), (sim_name, j)
