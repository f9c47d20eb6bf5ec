"""The fidelity–margin sweep (motioncore.tradeoff) and the optimiser's per-axis reference."""

from __future__ import annotations

import numpy as np
import pytest
from mt_testutil import timeout_factor

import motioncore as mc
from motioncore.signals import double_pulse_trajectory
from motioncore.tradeoff import parse_margins, tradeoff, warm_start

VMS = mc.load_simulator("vms")
FAST = {"population": 16, "generations": 10}


def _traj() -> mc.Trajectory:
    return double_pulse_trajectory("surge", duration_s=12.0)


def test_margins_parse_ranges_and_lists_and_refuse_nonsense() -> None:
    assert parse_margins("0.6:1.0:0.05") == pytest.approx([0.6 + 0.05 * k for k in range(9)])
    assert parse_margins("1, 0.8,0.9") == [0.8, 0.9, 1.0]
    for bad in ("0.6:1.2:0.1", "a:b:c", "0.5:0.4:0.1", "0.6:1.0", "0", ""):
        with pytest.raises(ValueError, match="margin"):
            parse_margins(bad)


def test_the_pure_margin_curve_is_monotone_and_every_point_fits_its_margin() -> None:
    tr = _traj()
    start = mc.ParameterSet.uniform(0.3, 1.0, name="soft")
    res = tradeoff(tr, VMS, start, [0.5, 0.7, 0.85, 1.0], per_axis="off", seed=1, **FAST)
    ms = [p.margin for p in res.points]
    assert ms == [0.5, 0.7, 0.85, 1.0]
    emc = [p.metrics.emc for p in res.points]
    assert all(a >= b - 1e-9 for a, b in zip(emc, emc[1:], strict=False)), emc
    for p in res.points:
        assert p.feasible
        again = mc.evaluate(mc.drive(tr, p.params, VMS), None, p.margin)  # re-driven, not trusted
        assert again.feasible and again.emc == pytest.approx(p.metrics.emc, rel=1e-9)
        assert max(again.travel.values()) <= p.margin + 1e-9
    # smaller margins cost fidelity: the smallest margin's optimum is strictly worse than the largest's
    assert emc[0] > emc[-1]
    d = res.to_dict()
    assert [q["margin"] for q in d["points"]] == ms and d["points"][0]["params"]["axes"]
    assert res.csv().splitlines()[0].startswith("margin,emc,perceived,travel_surge")


def test_the_rule_switch_is_named_and_each_regime_is_monotone() -> None:
    tr = _traj()

    def travel(g: float) -> float:
        return max(mc.evaluate(mc.drive(tr, mc.ParameterSet.uniform(g, 1.0), VMS), None, 1.0).travel.values())

    lo, hi = 0.3, 0.75  # a start that fits only the larger margins: bisect its gain to ~0.8 of travel
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if travel(mid) < 0.8 else (lo, mid)
    start = mc.ParameterSet.uniform(lo, 1.0, name="fits-0.8")
    t2 = travel(lo)
    assert 0.7 < t2 < 0.85
    res = tradeoff(tr, VMS, start, [0.6, t2 + 0.02, 1.0], seed=2, **FAST)
    rules = [p.rule_active for p in res.points]
    assert rules == [False, True, True]
    assert res.rule_switch == pytest.approx(t2 + 0.02)
    on = [p for p in res.points if p.rule_active]
    assert on[0].metrics.emc >= on[1].metrics.emc - 1e-9
    for p in on:  # the per-axis rule held against the user's start set, not the warm start
        for a in mc.AXES:
            assert p.metrics.rms[a] <= res.points[1].metrics.rms[a] * 10  # sanity
            assert p.metrics.rms[a] <= mc.evaluate(mc.drive(tr, start, VMS), None, 1.0).rms[a] * (1 + 1e-6)


def test_the_per_axis_rule_compares_with_the_reference_not_the_warm_start() -> None:
    tr = _traj()
    ref = mc.ParameterSet.uniform(0.5, 0.5, name="ref")
    warm = mc.ParameterSet.uniform(0.9, 0.2, name="warm")
    r = mc.optimize(tr, VMS, warm, method="local", reference=ref, no_worse=True)
    ref_rms = mc.evaluate(mc.drive(tr, ref, VMS), None, 1.0).rms
    assert r.provenance["reference"] == "ref"
    if r.feasible:
        for a in mc.AXES:
            assert r.metrics.rms[a] <= ref_rms[a] * (1 + 1e-6)
    assert np.isfinite(r.metrics.emc)


def test_the_envelope_adopts_a_smaller_margins_set_only_when_it_meets_the_larger_margins_rules() -> None:
    """Fake optimiser results: the raw optimum at 0.9 is worse than the one found at 0.8."""
    from types import SimpleNamespace

    from motioncore.tradeoff import monotone_envelope

    def metrics(emc: float, travel: float, rms: float = 1.0) -> SimpleNamespace:
        return SimpleNamespace(emc=emc, feasible=True, travel={a: travel for a in mc.AXES},
                               rms={a: rms for a in mc.AXES})

    def result(name: str, emc: float, travel: float, rule: bool, rms: float = 1.0) -> SimpleNamespace:
        return SimpleNamespace(params=name, metrics=metrics(emc, travel, rms), rules={"no_worse": {"active": rule}},
                               status="converged", method="local", evaluations=1, wall_s=0.0, feasible=True,
                               at_bounds=())

    raw = {0.8: result("a", 5.0, 0.8, False), 0.9: result("b", 6.0, 0.9, False), 1.0: result("c", 4.0, 1.0, False)}
    start = {m: metrics(10.0, 0.5) for m in raw}
    pts = monotone_envelope(raw, start, lambda ps, m: metrics({"a": 5.0, "b": 6.0, "c": 4.0}[ps], 0.8))  # type: ignore[arg-type]
    assert [p.metrics.emc for p in pts] == [5.0, 5.0, 4.0]
    assert [p.adopted_from for p in pts] == [None, 0.8, None] and pts[1].raw_emc == 6.0
    # in another regime of the per-axis rule, or when the smaller margin's set breaks the rule, no adoption
    raw[0.9] = result("b", 6.0, 0.9, True)
    pts = monotone_envelope(raw, start, lambda ps, m: metrics(5.0, 0.8))  # type: ignore[arg-type]
    assert pts[1].metrics.emc == 6.0 and pts[1].adopted_from is None
    raw[0.8] = result("a", 5.0, 0.8, True)
    pts = monotone_envelope(raw, start, lambda ps, m: metrics(5.0, 0.8, rms=20.0))  # type: ignore[arg-type]
    assert pts[1].metrics.emc == 6.0  # its RMS is worse than the start's: the rule refuses it


@pytest.mark.slow   # the tradeoff command as a user runs it (a subprocess, two optimisations): not --fast
def test_cli_tradeoff_prints_the_curve_and_writes_csv_and_sets(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json
    import subprocess
    import sys

    out = tmp_path / "tr"
    r = subprocess.run([sys.executable, "-m", "server.cli", "tradeoff", "sample_trajectories/double_pulse_surge.csv",
                        "--start", "sample_trajectories/shuttle_standard.json", "--margins", "0.7,1",
                        "--out", str(out)], capture_output=True, text=True, timeout=300 * timeout_factor())
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert [p["margin"] for p in d["points"]] == [0.7, 1.0]
    assert all(p["perceived"] is not None and p["emc"] > 0 for p in d["points"])
    assert d["points"][0]["emc"] >= d["points"][1]["emc"] - 1e-9 or d["rule_switch"] is not None
    rows = (out / "tradeoff.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[1].startswith("0.7,")
    ps = mc.load_parameter_set(out / "params_0.7.json")
    again = mc.evaluate(mc.drive(mc.read_trajectory("sample_trajectories/double_pulse_surge.csv"), ps, VMS), None, 0.7)
    assert again.feasible and again.emc == pytest.approx(d["points"][0]["emc"], rel=1e-9)
    bad = subprocess.run([sys.executable, "-m", "server.cli", "tradeoff", "sample_trajectories/double_pulse_surge.csv",
                          "--start", "sample_trajectories/shuttle_standard.json", "--margins", "0.5:1.5:0.1"],
                         capture_output=True, text=True, timeout=120 * timeout_factor())
    assert bad.returncode == 2 and "margins must be in (0, 1]" in bad.stderr


def test_the_perceived_objective_minimises_what_is_sensed() -> None:
    tr = _traj()
    start = mc.ParameterSet.uniform(0.3, 1.0, name="soft")
    pe = mc.optimize(tr, VMS, start, method="local", objective="perceived")
    em = mc.optimize(tr, VMS, start, method="local", objective="emc")
    assert pe.rules["objective"] == "perceived" and pe.provenance["objective"] == "perceived"
    assert pe.feasible and em.feasible
    start_m = mc.evaluate(mc.drive(tr, start, VMS))
    assert pe.metrics.perceived is not None and start_m.perceived is not None and em.metrics.perceived is not None
    assert pe.metrics.perceived.error < start_m.perceived.error
    # each objective does better than the other on its own measure (here: the perceived optimum tilts
    # faster, below the canal threshold, which E_MC charges as pitch error against a ~zero demand)
    assert pe.metrics.perceived.error < em.metrics.perceived.error * 0.97
    assert em.metrics.emc < pe.metrics.emc * 0.97
    with pytest.raises(ValueError, match="objective"):
        mc.optimize(tr, VMS, start, objective="vibes")


def test_warm_start_brings_a_set_within_a_smaller_margin() -> None:
    """A set using too much travel at a margin is brought within it (travel and tail) by scaling
    only what was over: the gains of the axes over the margin, and the surge tilt limit when pitch
    is over; washouts and the other gains are kept.  No gain goes below the search bound."""
    tr = double_pulse_trajectory("surge", duration_s=12.0)
    ps = mc.ParameterSet.from_dict({"name": "wide", "axes": {a: {"gain": 0.2 if a == "surge" else 0.8, "washout": 0.3}
                                                             for a in mc.AXES},
                                    "tilt": {"surge": {"lowpass_omega_rad_s": 1.0, "max_tilt_rad": 0.12},
                                             "sway": {"lowpass_omega_rad_s": 1.0, "max_tilt_rad": 0.1}}})
    used = mc.evaluate(mc.drive(tr, ps, VMS), None, 1.0)
    use = {a: max(used.travel[a], used.travel_tail[a]) for a in mc.AXES}
    m = round(0.6 * use["surge"], 3)
    assert 0.2 < m < 1.0
    over = [a for a in mc.AXES if use[a] > m]
    assert "surge" in over
    ws, drives = warm_start(tr, VMS, ps, m, mc.parse_weights(None))
    got = mc.evaluate(mc.drive(tr, ws, VMS), None, m)
    assert got.feasible, got.violations
    assert 2 <= drives <= 5
    assert ws.washouts == ps.washouts
    for i, a in enumerate(mc.AXES):
        if a in over:
            assert ws.gains[i] <= ps.gains[i] * m / use[a] * 0.995 * (1 + 1e-12)
        else:
            assert ws.gains[i] == ps.gains[i]
    if "pitch" in over:
        assert ws.tilt["surge"]["max_tilt_rad"] < 0.12
    else:
        assert ws.tilt["surge"]["max_tilt_rad"] == 0.12
    # already within the margin: one drive, the set unchanged
    same, n = warm_start(tr, VMS, ps, 1.0, mc.parse_weights(None))
    if used.feasible:
        assert n == 1 and same.gains == ps.gains and same.tilt == ps.tilt
    # a margin no gain above the bound can meet: the gains stop at the bound, the set is returned
    tiny, _ = warm_start(tr, VMS, ps, 0.01, mc.parse_weights(None))
    assert min(tiny.gains) >= 0.05


def test_local_options_reach_trust_constr_and_are_checked() -> None:
    tr = double_pulse_trajectory("surge", duration_s=6.0)
    start = mc.ParameterSet.uniform(0.5, 0.5)
    short = mc.optimize(tr, VMS, start=start, method="local", local_options={"maxiter": 3}, seed=0)
    assert short.iterations <= 3
    assert len([h for h in short.history if h["iteration"] > 0]) <= 4
    with pytest.raises(ValueError, match="local_options"):
        mc.optimize(tr, VMS, start=start, method="local", local_options={"gtol": 1.0})
    with pytest.raises(ValueError, match="local_options"):
        tradeoff(tr, VMS, start, [0.9, 1.0], local_options={"maxiter": 3})
