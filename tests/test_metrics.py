"""E_MC, RMS, travel and feasibility against a direct transcription of the paper's Eq. 5."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import motioncore as mc
from motioncore.metrics import DEFAULT_FLOORS
from motioncore.signals import double_pulse_trajectory

VMS = mc.load_simulator("vms")


def _direct_emc(desired: np.ndarray, produced: np.ndarray, w: list[float]) -> float:
    total = 0.0
    for i in range(6):
        d, p = desired[:, i].copy(), produced[:, i].copy()
        if i == 2:
            d, p = d + mc.G0, p + mc.G0
        num = np.trapezoid((p - d) ** 2) if False else np.sum((p - d) ** 2)
        den = max(np.sum(d ** 2), d.size * DEFAULT_FLOORS[i] ** 2)
        total += w[i] * num / den
    return float(total)


def test_emc_matches_the_paper_formula_and_weights() -> None:
    tr = mc.read_trajectory("sample_trajectories/shuttle_approach_landing.csv")
    res = mc.drive(tr, mc.ParameterSet.uniform(0.6, 0.8), VMS)
    m = mc.evaluate(res)
    assert m.emc == pytest.approx(_direct_emc(res.desired, res.produced, [10, 1, 10, 1, 5, 1]), rel=1e-12)
    err = res.produced - res.desired
    for i, a in enumerate(mc.AXES):
        assert m.rms[a] == pytest.approx(float(np.sqrt(np.mean(err[:, i] ** 2))), rel=1e-12)
        assert m.travel[a] == pytest.approx(np.max(np.abs(res.position[:, i])) / VMS.position_limits()[i])
    m2 = mc.evaluate(res, weights="surge=1,pitch=0")
    assert m2.emc == pytest.approx(_direct_emc(res.desired, res.produced, [1, 1, 10, 1, 0, 1]), rel=1e-12)


def test_perfect_cueing_has_zero_error() -> None:
    res = mc.drive(double_pulse_trajectory("surge"), mc.ParameterSet.uniform(1.0, 0.0),
                   replace(VMS.pure_filter()))
    m = mc.evaluate(res)
    assert m.emc < 1e-20 and all(v < 1e-10 for v in m.rms.values())


def test_zero_demand_channel_is_normalised_by_the_floor_not_by_zero() -> None:
    res = mc.drive(double_pulse_trajectory("surge"), mc.ParameterSet.uniform(0.75, 0.3), VMS)
    m = mc.evaluate(res)
    assert np.all(res.desired[:, 4] == 0)
    n = res.time.size
    expected = np.sum(res.produced[:, 4] ** 2) / (n * DEFAULT_FLOORS[4] ** 2)
    assert m.normalized["pitch"] == pytest.approx(expected) and np.isfinite(m.emc)


def test_feasible_depends_on_margin() -> None:
    tr = mc.read_trajectory("sample_trajectories/shuttle_approach_landing.csv")
    ps = mc.load_parameter_set("sample_trajectories/shuttle_standard.json")
    res = mc.drive(tr, ps, VMS)
    worst = max(mc.evaluate(res).travel.values())
    assert mc.evaluate(res, margin=min(1.0, worst + 0.01)).feasible
    assert not mc.evaluate(res, margin=worst - 0.01).feasible
    with pytest.raises(ValueError, match="margin"):
        mc.evaluate(res, margin=0)
