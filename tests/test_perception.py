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


def _lsim_sensed(x: np.ndarray, dt: float, cfg: PerceptionConfig = DEFAULT_PERCEPTION) -> np.ndarray:
    """(6, N) the continuous H(s) of each axis simulated by scipy.signal.lsim (linear interpolation of
    the input between samples, zero initial state): an implementation independent of ``discretise``
    and of the compiled filter loop."""
    import scipy.signal

    t = np.arange(x.shape[0]) * dt
    rows = []
    for i in range(6):
        num, den = otolith_tf(cfg.otolith[i]) if i < 3 else canal_tf(cfg.canal[i - 3])
        rows.append(scipy.signal.lsim((num, den), x[:, i], t)[1])
    return np.array(rows)


def test_metrics_report_the_perceived_error_beside_emc() -> None:
    """evaluate()'s perceived error and felt times against a reference built from scipy.signal.lsim of
    the same H(s) and the formulas of the module doc written out here."""
    import motioncore as mc
    from motioncore.signals import double_pulse_trajectory

    tr = double_pulse_trajectory("surge", duration_s=12.0)
    sim = mc.load_simulator("vms")
    res = mc.drive(tr, mc.ParameterSet.uniform(0.5, 0.5), sim)
    m = mc.evaluate(res)
    assert m.perceived is not None
    dt = 1.0 / sim.rate_hz
    d, p = res.desired.copy(), res.produced.copy()
    d[:, 2] += G0
    p[:, 2] += G0
    vd, vp = _lsim_sensed(d, dt), _lsim_sensed(p, dt)
    e = vp - vd
    n = d.shape[0]
    thr = np.asarray(DEFAULT_PERCEPTION.thresholds)
    w = mc.parse_weights(None)
    ref = float(np.sum(w * np.sum(e * e, axis=1) / np.maximum(np.sum(vd * vd, axis=1), n * thr ** 2)))
    # both are exact for a piecewise-linear input; they differ by rounding only (seen: ~1e-12 relative)
    assert m.perceived.error == pytest.approx(ref, rel=1e-8) and m.perceived.error > 0
    jnd = np.maximum(thr[:, None], 0.1 * np.abs(vd))
    felt = np.count_nonzero(np.abs(e) > jnd, axis=1) * dt
    assert felt[0] > 1.0  # the surge double pulse is felt
    for a, f in zip(mc.AXES, felt, strict=True):
        # a sample within rounding of its JND could flip: allow one sample either way
        assert m.perceived.time_above[a] == pytest.approx(f, abs=1.01 * dt), a
    d_ = m.to_dict()
    assert d_["perceived"]["error"] == m.perceived.error and set(d_["perceived"]["time_above_s"]) == set(mc.AXES)
    assert d_["perceived"]["weber_fraction"] == 0.1 and d_["perceived"]["otolith_model"] == "young_meiry"
    assert "perceived" in d_["units"]
    assert mc.evaluate(res, perception=None).perceived is None


# --- the difference measure: when is a difference between simulator and aircraft felt ------------------
def _step_case(a: float, ratio: float, duration: float = 60.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sustained surge step of ``a`` m/s² (ramped over the first sample), the simulator giving
    ``ratio`` of it; and the closed-form sensed aircraft surge (Young–Meiry step response)."""
    n = int(duration / DT)
    t = np.arange(n) * DT
    d = np.zeros((n, 6))
    d[:, 2] = -G0
    d[1:, 0] = a
    p = d.copy()
    p[:, 0] *= ratio
    m = OtolithModel()
    tl, ts, ta, k = m.tau_l, m.tau_s, m.tau_a, m.gain
    tt = t - DT / 2  # the first-order-hold ramp over the first step: a step at DT/2, to first order
    ref = a * k * (1 - (tl - ta) / (tl - ts) * np.exp(-tt / tl) - (ts - ta) / (ts - tl) * np.exp(-tt / ts))
    ref[0] = 0.0
    return d, p, ref


def test_a_sustained_cue_at_half_its_size_is_felt_as_different() -> None:
    """2 m/s² sustained surge, cue at 50 %: the sensed difference is half the sensed stimulus, which
    beats the Weber JND (10 % of it) and, once the sensed stimulus passes 2 × 0.17 m/s², the absolute
    threshold: felt from ~0.1 s on, for the whole run.  Time computed from the closed-form response."""
    d, p, ref = _step_case(2.0, 0.5)
    q = perceived_error(d, p, DT, W)
    expected = np.count_nonzero(0.5 * ref > np.maximum(0.17, 0.1 * ref)) * DT
    assert expected > 59.0
    # the closed form is first-order in DT at the onset (slope ~3 m/s³ there): allow two samples
    assert q.time_above["surge"] == pytest.approx(expected, abs=2.01 * DT)
    assert all(q.time_above[a] == 0.0 for a in ("sway", "heave", "roll", "pitch", "yaw"))


def test_a_sustained_cue_at_95_percent_is_not_felt_even_when_the_difference_beats_the_absolute_threshold() -> None:
    """6 m/s² sustained surge, cue at 95 %: the sensed difference (5 % of the sensed stimulus) exceeds
    the 0.17 m/s² absolute threshold for seconds around the onset peak — the old measure counted that
    as felt — but never the Weber JND (10 % of the stimulus)."""
    d, p, ref = _step_case(6.0, 0.95)
    q = perceived_error(d, p, DT, W)
    assert q.time_above["surge"] == 0.0
    absolute_only = np.count_nonzero(0.05 * ref > 0.17) * DT
    assert absolute_only > 5.0  # the case discriminates: an absolute threshold alone says "felt" here
    # a Weber fraction below 5 % makes the same cue felt for that part of the run
    q2 = perceived_error(d, p, DT, W, PerceptionConfig(weber_fraction=0.04))
    assert q2.time_above["surge"] == pytest.approx(np.count_nonzero(0.05 * ref > np.maximum(0.17, 0.04 * ref)) * DT,
                                                   abs=2.01 * DT)
    assert q2.time_above["surge"] > 5.0


def test_the_difference_threshold_is_the_larger_of_the_absolute_one_and_weber() -> None:
    """felt_mask on hand-made sensed rows (SI): JND = max(thr, 0.1·|V(A*)|)."""
    from motioncore.perception import difference_threshold, felt_mask

    vd = np.zeros((6, 5))
    de = np.zeros((6, 5))
    vd[0] = [0.0, 1.0, 3.0, 3.0, -5.0]    # surge: thr 0.17 → JND 0.17, 0.17, 0.3, 0.3, 0.5
    de[0] = [0.2, 0.16, 0.29, -0.31, 0.49]
    vd[3] = [0.0, 0.0, 1.0, 1.0, 1.0]     # roll: thr 3 deg/s = 0.05236 rad/s; 0.1 rad/s → JND 0.1
    de[3] = [0.06, -0.05, 0.09, 0.11, -0.2]
    jnd = difference_threshold(vd, DEFAULT_PERCEPTION.thresholds, 0.1)
    assert jnd[0].tolist() == pytest.approx([0.17, 0.17, 0.3, 0.3, 0.5])
    assert jnd[3].tolist() == pytest.approx([3 * DEG, 3 * DEG, 0.1, 0.1, 0.1])
    f = felt_mask(vd, de, DEFAULT_PERCEPTION)
    assert f[0].tolist() == [True, False, False, True, False]
    assert f[3].tolist() == [True, False, False, True, True]
    assert not f[[1, 2, 4, 5]].any()


def test_a_tilt_that_matches_a_sustained_surge_gif_is_not_felt_by_the_otoliths() -> None:
    """The aircraft: a sustained 1 m/s² surge (specific force f_x = a, f_z = −g), reached by a 10 s
    cosine ramp.  The simulator: no translation, a pure pitch tilt θ with g·sin θ = a (f_x = g sin θ,
    f_z = −g cos θ, θ'' as the pitch cue).  Same f_x: the surge otolith cannot tell them apart; heave
    differs by g(1 − cos θ) ≈ a²/2g = 0.05 m/s² < 0.28; the tilt rate peaks below 1 deg/s < 3.6.
    The same run compared as kinematic acceleration (the simulator's f_x = 0) is felt."""
    n = int(40 / DT)
    t = np.arange(n) * DT
    a0, ramp = 1.0, 10.0
    a = np.where(t < ramp, a0 * 0.5 * (1 - np.cos(np.pi * t / ramp)), a0)
    d = np.zeros((n, 6))
    d[:, 0] = a
    d[:, 2] = -G0
    theta = np.arcsin(a / G0)
    p = np.zeros((n, 6))
    p[:, 0] = G0 * np.sin(theta)
    p[:, 2] = -G0 * np.cos(theta)
    p[:, 4] = np.gradient(np.gradient(theta, DT), DT)
    assert np.max(np.abs(np.gradient(theta, DT))) < 1.0 * DEG
    q = perceived_error(d, p, DT, W)
    assert q.time_above["surge"] == 0.0 and q.time_above["heave"] == 0.0 and q.time_above["pitch"] == 0.0
    assert q.rms["surge"] < 1e-9  # identical specific force
    kin = p.copy()
    kin[:, 0] = 0.0  # what an acceleration comparison would see: no translation at all
    kin[:, 2] = -G0
    assert perceived_error(d, kin, DT, W).time_above["surge"] > 20.0


def test_the_dead_zone_shrinks_by_the_difference_threshold() -> None:
    """Cue at 95 % of a 6 m/s² sustained surge: within the Weber JND, so with the dead zone it costs
    nothing (without it, it costs)."""
    d, p, _ = _step_case(6.0, 0.95, duration=30.0)
    assert perceived_error(d, p, DT, W).normalized["surge"] > 0
    assert perceived_error(d, p, DT, W, DEFAULT_PERCEPTION.with_dead_zone()).normalized["surge"] == 0.0


# --- Telban & Cardullo's revised otolith as an option -------------------------------------------------
def test_the_otolith_model_is_selectable_by_name_and_round_trips() -> None:
    from motioncore.perception import OTOLITH_MODELS

    assert DEFAULT_PERCEPTION.otolith_model == "young_meiry"
    tc = PerceptionConfig.from_dict({"otolith_model": "telban_cardullo"})
    assert tc.otolith_model == "telban_cardullo"
    assert tc.otolith == (OtolithModel(gain=0.4, tau_a=10.0, tau_l=5.0, tau_s=0.016),) * 3
    assert DEFAULT_PERCEPTION.with_otolith("telban-cardullo") == tc
    assert PerceptionConfig.from_dict(tc.to_dict()) == tc and tc.to_dict()["otolith_model"] == "telban_cardullo"
    over = PerceptionConfig.from_dict({"otolith_model": "telban_cardullo", "otolith": {"heave": {"gain": 0.5}}})
    assert over.otolith_model == "custom" and over.otolith[0] == OTOLITH_MODELS["telban_cardullo"]
    assert over.otolith[2].gain == 0.5 and over.otolith[2].tau_s == 0.016
    assert PerceptionConfig.from_dict(over.to_dict()) == over


@pytest.mark.parametrize("w", [0.3, 3.0, 10.0])
def test_the_telban_cardullo_otolith_senses_its_own_transfer_function(w: float) -> None:
    cfg = DEFAULT_PERCEPTION.with_otolith("telban_cardullo")
    h, w_exact = _first_harmonic(0, w, cfg)  # type: ignore[misc]
    num, den = otolith_tf(cfg.otolith[0])
    ref = _analytic(num, den, w_exact)
    assert abs(abs(h) / abs(ref) - 1) < 0.01, (abs(h), abs(ref))
    assert abs(math.degrees(np.angle(h / ref))) < 1.0
    # and it is a different model: at 10 rad/s Young–Meiry senses |H| ≈ 0.15, this one ≈ 0.79
    if w == 10.0:
        assert abs(ref) > 0.75 and abs(_analytic(*otolith_tf(OtolithModel()), w_exact)) < 0.16


def test_the_telban_cardullo_otolith_step_follows_its_closed_form() -> None:
    """The same lead-lag closed form with τa 10, τL 5, τS 0.016 s, checked through sense() (the short
    τS makes the onset fast: the first-order-hold ramp matters, so compare after 0.2 s)."""
    cfg = DEFAULT_PERCEPTION.with_otolith("telban_cardullo")
    m = cfg.otolith[0]
    n = int(30 / DT)
    t = np.arange(n) * DT
    x = np.zeros((n, 6))
    x[:, 2] = -G0
    x[1:, 0] = 1.0
    y = sense(x, DT, cfg)[:, 0]
    tl, ts, ta, k = m.tau_l, m.tau_s, m.tau_a, m.gain
    tt = t - DT / 2
    ref = k * (1 - (tl - ta) / (tl - ts) * np.exp(-tt / tl) - (ts - ta) / (ts - tl) * np.exp(-tt / ts))
    sel = t > 0.2
    assert np.max(np.abs(y[sel] - ref[sel])) < 0.005 * k * ta / tl


@pytest.mark.parametrize("bad, msg", [({"otolith_model": "wobbly"}, "otolith_model"),
                                      ({"otolith_model": 3}, "otolith_model"),
                                      ({"weber_fraction": 1.5}, "weber_fraction"),
                                      ({"weber_fraction": "ten"}, "weber_fraction")])
def test_bad_otolith_model_or_weber_fraction_names_the_field(bad: dict, msg: str) -> None:
    with pytest.raises(ValueError, match=msg):
        PerceptionConfig.from_dict(bad)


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


def test_the_cli_drive_selects_the_otolith_model() -> None:
    import json
    import subprocess

    from mt_testutil import run_cli

    def run(*extra: str) -> subprocess.CompletedProcess[str]:   # the CLI's main() in this process
        return run_cli("drive", "sample_trajectories/double_pulse_surge.csv",
                       "--params", "sample_trajectories/shuttle_standard.json", "--units", "si", *extra)

    default, tc = run(), run("--otolith", "telban_cardullo")
    assert default.returncode == 0 and tc.returncode == 0, (default.stderr, tc.stderr)
    pd, pt = json.loads(default.stdout)["perceived"], json.loads(tc.stdout)["perceived"]
    assert pd["otolith_model"] == "young_meiry" and pt["otolith_model"] == "telban_cardullo"
    assert pd["error"] > 0 and pt["error"] > 0 and pd["error"] != pt["error"]  # the surge channel differs
    assert pd["normalized"]["pitch"] == pytest.approx(pt["normalized"]["pitch"], rel=1e-12)  # canals unchanged
    bad = run("--otolith", "hosman")
    assert bad.returncode == 2 and "--otolith" in bad.stderr


def test_the_drive_api_selects_the_otolith_model(api_server) -> None:  # type: ignore[no-untyped-def]
    import httpx
    from mt_server import csv_bytes

    with httpx.Client(base_url=api_server.url, timeout=60.0) as c:
        r = c.post("/api/trajectories", files={"file": ("perception_small.csv", csv_bytes(4.0, 50.0), "text/csv")})
        assert r.status_code == 201, r.text
        body = {"trajectory": r.json()["id"], "params": "paper-illustrative", "compare": "paper-illustrative"}
        a = c.post("/api/drive", json=body)
        b = c.post("/api/drive", json={**body, "otolith_model": "telban_cardullo"})
        assert a.status_code == 200 and b.status_code == 200, (a.text, b.text)
        pa, pb = a.json()["metrics"]["perceived"], b.json()["metrics"]["perceived"]
        assert pa["otolith_model"] == "young_meiry" and pb["otolith_model"] == "telban_cardullo"
        assert b.json()["compare"]["metrics"]["perceived"]["otolith_model"] == "telban_cardullo"
        assert pa["error"] != pb["error"]
        bad = c.post("/api/drive", json={**body, "otolith_model": "hosman"})
        assert bad.status_code == 422 and "otolith_model" in bad.text


def test_felt_false_gives_the_same_error_without_the_felt_time() -> None:
    """The optimiser's shortcut: the same error (the same filters on the same difference; rounding
    only), no felt time; with the dead zone on it falls back to the full computation."""
    from motioncore.perception import perceived_denominators

    d, p, _ = _step_case(2.0, 0.5, duration=20.0)
    den = perceived_denominators(d, DT)
    full = perceived_error(d, p, DT, W, denom=den)
    quick = perceived_error(d, p, DT, W, denom=den, felt=False)
    assert quick.error == pytest.approx(full.error, rel=1e-12) and quick.time_above == {}
    assert quick.normalized == pytest.approx(full.normalized, rel=1e-12)
    dz = DEFAULT_PERCEPTION.with_dead_zone()
    assert perceived_error(d, p, DT, W, dz, denom=den, felt=False).time_above == full.time_above
