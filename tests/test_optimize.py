"""The optimiser on problems with a known answer, reproducibility and cancellation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import motioncore as mc
from motioncore.signals import double_pulse_trajectory

VMS = mc.load_simulator("vms")


def _generous(sim: mc.Simulator) -> mc.Simulator:
    big = tuple(mc.AxisLimits(1e4, 1e4, 1e4) for _ in range(6))
    return replace(sim.pure_filter(), limits=big)


def _short_pulse(axis: str = "surge") -> mc.Trajectory:
    return double_pulse_trajectory(axis, duration_s=12.0)


def test_generous_limits_pure_filter_goes_to_full_gain_and_lowest_washout() -> None:
    res = mc.optimize(_short_pulse(), _generous(VMS), seed=1, generations=40)
    assert res.feasible
    g, w = np.array(res.params.gains), np.array(res.params.washouts)
    # only surge carries a demand: its gain goes to the upper bound, its washout to the lower
    assert g[0] > 0.97 and w[0] < 0.02
    assert res.metrics.emc < 0.05 * res.start_metrics.emc


def test_tight_limit_is_active_at_the_optimum() -> None:
    sim = _generous(VMS)
    lim = list(sim.limits)
    lim[0] = mc.AxisLimits(0.5, 1e4, 1e4)  # surge travel 0.5 m
    res = mc.optimize(_short_pulse(), replace(sim, limits=tuple(lim)), seed=2, generations=40)
    assert res.feasible
    assert res.metrics.travel["surge"] == pytest.approx(1.0, abs=0.02)


def test_result_is_feasible_when_a_feasible_start_exists_and_margin_is_honoured() -> None:
    tr = mc.read_trajectory("sample_trajectories/shuttle_approach_landing.csv")
    start = mc.load_parameter_set("sample_trajectories/shuttle_standard.json")
    assert mc.evaluate(mc.drive(tr, start, VMS), margin=0.85).feasible
    res = mc.optimize(tr, VMS, start=start, margin=0.85, seed=3, generations=15)
    assert res.feasible and max(res.metrics.travel.values()) <= 0.85 + 1e-9
    assert res.metrics.emc <= res.start_metrics.emc
    # verified by re-running the full drive
    again = mc.evaluate(mc.drive(tr, res.params, VMS), margin=0.85)
    assert again.emc == pytest.approx(res.metrics.emc) and again.feasible


def test_same_seed_same_answer_and_seed_recorded() -> None:
    tr = _short_pulse()
    a = mc.optimize(tr, VMS, seed=7, generations=8, polish=False)
    b = mc.optimize(tr, VMS, seed=7, generations=8, polish=False)
    c = mc.optimize(tr, VMS, seed=8, generations=8, polish=False)
    assert a.seed == 7 and a.params.vector().tolist() == b.params.vector().tolist()
    assert a.evaluations == b.evaluations
    assert c.params.vector().tolist() != a.params.vector().tolist()


def test_cancellation_stops_within_one_iteration() -> None:
    seen: list[dict[str, object]] = []
    stop_at = 3

    def progress(p: dict[str, object]) -> None:
        seen.append(p)

    def cancel() -> bool:
        return len([p for p in seen if not p["final"]]) >= stop_at

    res = mc.optimize(_short_pulse(), VMS, seed=0, generations=50, progress=progress, cancel=cancel)
    assert res.message.startswith("cancelled")
    assert res.iterations <= stop_at + 1
    assert seen[-1]["final"] is True
    assert {"iteration", "evaluations", "best_emc", "worst_constraint", "fraction"} <= set(seen[0])


def test_no_feasible_set_is_reported_honestly() -> None:
    sim = replace(VMS, limits=tuple(replace(li, position=1e-4) for li in VMS.limits))
    res = mc.optimize(_short_pulse(), sim, seed=0, generations=5, polish=False)
    assert not res.feasible and "no feasible set" in res.message


def test_extended_mode_tunes_tilt_and_returns_the_simulator() -> None:
    res = mc.optimize(_short_pulse(), VMS, seed=0, generations=6, polish=False, extended=True)
    assert res.simulator is not None
    again = mc.evaluate(mc.drive(_short_pulse(), res.params, res.simulator))
    assert again.emc == pytest.approx(res.metrics.emc)
