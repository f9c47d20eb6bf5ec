"""Vestibular models and the perceived-motion error (domain §7), against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motioncore.perception import (
    DEFAULT_PERCEPTION,
    CanalModel,
    OtolithModel,
    PerceptionConfig,
    canal_tf,
    discretise,
    otolith_tf,
    perceived_error,
    sense,
)
from motioncore.units import DEG, G0

DT = 0.01
W = np.array([10.0, 1.0, 10.0, 1.0, 5.0, 1.0])


def _analytic(num: np.ndarray, den: np.ndarray, w: float) -> complex:
    s = 1j * w
    return complex(np.polyval(num, s) / np.polyval(den, s))


def _first_harmonic(axis: int, w: float, cfg: PerceptionConfig = DEFAULT_PERCEPTION) -> complex:
    """Drive one axis of ``sense`` with a sine, settle 500 s, fit the first harmonic over whole periods."""
    period = 2 * math.pi / w
    n_settle = int(500 / DT)
    n_per = round(period / DT)
    periods = max(3, math.ceil(20 / period))
    # a whole number of periods on the sample grid: pick the frequency that fits exactly
    w = 2 * math.pi / (n_per * DT)
    n = n_settle + periods * n_per
    t = np.arange(n) * DT
    x = np.zeros((n, 6))
    x[:, 2] = -G0
    x[:, axis] += np.sin(w * t)
    y = sense(x, DT, cfg)[n_settle:, axis]
    tt = t[n_settle:]
    c = 2 * np.mean(y * np.sin(w * tt))
    s = 2 * np.mean(y * np.cos(w * tt))
    return complex(c, s), w  # type: ignore[return-value]


@pytest.mark.parametrize("axis", [0, 2, 3, 5])
@pytest.mark.parametrize("w", [0.05, 0.3, 1.0, 3.0, 10.0])
def test_sensed_sine_matches_the_analytic_transfer_function(axis: int, w: float) -> None:
    h, w_exact = _first_harmonic(axis, w)  # type: ignore[misc]
    if axis < 3:
        num, den = otolith_tf(DEFAULT_PERCEPTION.otolith[axis])
    else:
        num, den = canal_tf(DEFAULT_PERCEPTION.canal[axis - 3])  # acceleration in
    ref = _analytic(num, den, w_exact)
    assert abs(abs(h) / abs(ref) - 1) < 0.01, (abs(h), abs(ref))
    dphi = math.degrees(np.angle(h / ref))
    assert abs(dphi) < 1.0, dphi


def test_discrete_filters_match_the_continuous_response_from_dc_to_nyquist_tenth() -> None:
    for num, den in (otolith_tf(OtolithModel()), canal_tf(CanalModel()), canal_tf(CanalModel(lead=False))):
        b, a = discretise(num, den, DT)
        for w in np.geomspace(0.01, 0.1 * math.pi / DT, 25):
            z = np.exp(1j * w * DT)
            hd = np.polyval(b, z) / np.polyval(a, z)  # b, a in descending powers of z
            hc = _analytic(num, den, w)
            assert abs(abs(hd) / abs(hc) - 1) < 0.01
            assert abs(math.degrees(np.angle(hd / hc))) < 1.0


def test_otolith_step_follows_the_closed_form() -> None:
    m = OtolithModel()
    n = int(60 / DT)
    t = np.arange(n) * DT
    x = np.zeros((n, 6))
    x[:, 2] = -G0
    x[1:, 0] = 1.0  # a step between samples 0 and 1: linear in between (first-order hold)
    y = sense(x, DT)[:, 0]
    tl, ts, ta, k = m.tau_l, m.tau_s, m.tau_a, m.gain
    ts_ = t - DT / 2  # the input ramps from 0 to 1 over the first step: a step at DT/2, to first order
    ref = k * (1 - (tl - ta) / (tl - ts) * np.exp(-ts_ / tl) - (ts - ta) / (ts - tl) * np.exp(-ts_ / ts))
    sel = t > 1.0
    assert np.max(np.abs(y[sel] - ref[sel])) < 0.01 * k * ta / tl  # within 1 % of the mid-band level
    assert y[-1] == pytest.approx(k * (1 + 0.0), rel=0.01)  # steady state K (60 s >> tau_L)
    assert y.max() == pytest.approx(ref.max(), rel=0.005)  # the overshoot of the onset, then decay to K
    assert t[np.argmax(y)] == pytest.approx(t[np.argmax(ref)], abs=0.05)


def test_canal_response_to_a_constant_acceleration_adapts_with_its_time_constants() -> None:
    m = CanalModel(lead=False)
    cfg = PerceptionConfig(canal=(m, m, m))
    n = int(200 / DT)
    t = np.arange(n) * DT
    a0 = 1.0 * DEG
    x = np.zeros((n, 6))
    x[:, 2] = -G0
    x[1:, 4] = a0
    y = sense(x, DT, cfg)[:, 4]
    ts_ = t - DT / 2
    ref = m.gain * m.tau_a * m.tau_1 * a0 * (np.exp(-ts_ / m.tau_a) - np.exp(-ts_ / m.tau_1)) / (m.tau_a - m.tau_1)
    assert np.max(np.abs(y[1:] - ref[1:])) < 1e-3 * np.max(np.abs(ref))
    t_peak = m.tau_a * m.tau_1 / (m.tau_a - m.tau_1) * math.log(m.tau_a / m.tau_1)
    assert t[np.argmax(y)] == pytest.approx(t_peak, abs=0.05)


def test_the_error_is_linear_so_one_pass_over_the_difference_is_exact() -> None:
    rng = np.random.default_rng(1)
    n = 3000
    d = rng.normal(size=(n, 6)) * 0.5
    d[:, 2] -= G0
    p = d + rng.normal(size=(n, 6)) * 0.2
    e1 = sense(p, DT) - sense(d, DT)
    e2 = sense(p - d, DT, heave_plus_g=False)
    assert np.max(np.abs(e1 - e2)) < 1e-9


def _below_threshold_case() -> tuple[np.ndarray, np.ndarray]:
    n = int(40 / DT)
    t = np.arange(n) * DT
    d = np.zeros((n, 6))
    d[:, 2] = -G0
    d[:, 0] = 1.0 * np.sin(0.5 * t)
    p = d.copy()
    p[:, 0] += 0.12 * np.sin(1.0 * t)  # sensed amplitude ~0.12 (mid-band gain ~1) < 0.17 m/s^2
    return d, p


def test_a_false_cue_just_below_threshold_costs_nothing_with_the_dead_zone() -> None:
    d, p = _below_threshold_case()
    plain = perceived_error(d, p, DT, W)
    dz = perceived_error(d, p, DT, W, DEFAULT_PERCEPTION.with_dead_zone())
    assert plain.error > 0 and plain.normalized["surge"] > 0
    assert dz.error == 0.0
    assert plain.time_above["surge"] == 0.0
    # above threshold both count, and the time above is reported
    p2 = d.copy()
    p2[:, 0] += 0.4 * np.sin(np.arange(p2.shape[0]) * DT)
    dz2 = perceived_error(d, p2, DT, W, DEFAULT_PERCEPTION.with_dead_zone())
    assert dz2.error > 0 and dz2.time_above["surge"] > 5.0


def test_perfect_cueing_scores_zero_and_the_config_round_trips() -> None:
    d, _ = _below_threshold_case()
    assert perceived_error(d, d.copy(), DT, W).error == 0.0
    cfg = PerceptionConfig.from_dict({"otolith": {"surge": {"tau_a": 10.0}}, "thresholds": {"yaw": 0.05},
                                      "dead_zone": True})
    assert cfg.otolith[0].tau_a == 10.0 and cfg.otolith[1].tau_a == 13.2
    assert cfg.thresholds[5] == 0.05 and cfg.dead_zone
    assert PerceptionConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize("bad, msg", [({"otolith": {"roll": {}}}, "unknown axis"),
                                      ({"canal": {"pitch": {"tau_1": -1}}}, "tau_1"),
                                      ({"otolith": {"surge": {"tau_x": 1}}}, "surge"),
                                      ({"wobble": 1}, "unknown key"),
                                      ({"thresholds": {"yaw": 0}}, "thresholds")])
def test_bad_perception_configs_name_the_field(bad: dict, msg: str) -> None:
    with pytest.raises(ValueError, match=msg):
        PerceptionConfig.from_dict(bad)


def test_metrics_report_the_perceived_error_beside_emc() -> None:
    import motioncore as mc
    from motioncore.signals import double_pulse_trajectory

    tr = double_pulse_trajectory("surge", duration_s=12.0)
    sim = mc.load_simulator("vms")
    res = mc.drive(tr, mc.ParameterSet.uniform(0.5, 0.5), sim)
    m = mc.evaluate(res)
    assert m.perceived is not None
    direct = perceived_error(res.desired, res.produced, 1.0 / sim.rate_hz, mc.parse_weights(None))
    assert m.perceived.error == pytest.approx(direct.error, rel=1e-12) and m.perceived.error > 0
    d = m.to_dict()
    assert d["perceived"]["error"] == m.perceived.error and set(d["perceived"]["time_above_s"]) == set(mc.AXES)
    assert "perceived" in d["units"]
    assert mc.evaluate(res, perception=None).perceived is None


def test_compiled_filter_equals_scipy_lfilter() -> None:
    """The compiled IIR loop that senses the signals is the same recursion as scipy's lfilter,
    axis by axis, for any rate (and an empty input stays empty)."""
    from motioncore.perception import DEFAULT_PERCEPTION, _sense_rows, _sense_rows_lfilter

    rng = np.random.default_rng(7)
    x = rng.standard_normal((6, 3000)) * np.array([[1.0], [2.0], [0.5], [0.1], [0.2], [0.05]])
    for dt in (0.01, 0.002, 1 / 60, 0.05):
        got = _sense_rows(x, dt, DEFAULT_PERCEPTION)
        ref = _sense_rows_lfilter(x, dt, DEFAULT_PERCEPTION)
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-14 * np.max(np.abs(ref))), dt
    assert _sense_rows(np.zeros((6, 0)), 0.01, DEFAULT_PERCEPTION).shape == (6, 0)
