"""The smallest leg-stroke margin per step (issue 11, workspace): DriveResult.leg_margin and
Metrics.legs["min_margin"] against a plain computation from the leg histories and the stroke limits."""

from __future__ import annotations

import numpy as np
import pytest

import motioncore as mc

B737 = "sample_trajectories/b737_crosswind_takeoff.csv"


def _by_hand(lengths: np.ndarray, lo: float, hi: float) -> tuple[list[float], list[int]]:
    """Per row, the smallest distance of any leg to either limit and that leg (1..6), with plain loops."""
    ms, legs = [], []
    for row in lengths:
        best, which = float("inf"), 0
        for k, ln in enumerate(row):
            d = min(float(ln) - lo, hi - float(ln))
            if d < best:
                best, which = d, k + 1
        ms.append(best)
        legs.append(which)
    return ms, legs


@pytest.mark.parametrize(("name", "gain"), [("hexapod", 0.3), ("hexapod", 0.75), ("hexapod-ffs", 0.75)])
def test_leg_margin_matches_the_leg_histories(name: str, gain: float) -> None:
    sim = mc.load_simulator(name)
    res = mc.drive(mc.read_trajectory(B737), mc.ParameterSet.uniform(gain, 0.3), sim)
    geo = sim.hexapod
    assert geo is not None
    lo, hi = geo.leg_length_limits_m
    for tail, ln in ((False, res.leg_length), (True, res.tail_leg_length)):
        lm = res.leg_margin(tail=tail)
        assert lm is not None and lm.margin_m.shape == (ln.shape[0],) == lm.leg.shape
        ms, legs = _by_hand(ln, lo, hi)
        np.testing.assert_allclose(lm.margin_m, ms, rtol=0, atol=1e-12)
        np.testing.assert_allclose(lm.margin_pct, 100.0 * np.array(ms) / (hi - lo), rtol=1e-12, atol=1e-12)
        assert lm.leg.tolist() == legs
    # the overall minimum in the metrics: the same numbers, with its time
    m = mc.evaluate(res)
    assert m.legs is not None
    mm = m.legs["min_margin"]
    allm, alll = _by_hand(np.vstack([res.leg_length, res.tail_leg_length]), lo, hi)
    j = int(np.argmin(allm))
    assert mm["m"] == pytest.approx(allm[j], abs=1e-12) and mm["leg"] == f"leg{alll[j]}"
    assert mm["pct"] == pytest.approx(100 * allm[j] / (hi - lo), abs=1e-10)
    assert mm["time_s"] == pytest.approx(float(np.r_[res.time, res.tail_time][j]))
    assert mm["in_tail"] == (j >= res.time.size)
    # a margin below zero is exactly a leg beyond its end stop
    assert (mm["m"] < 0) == (max(max(m.legs["stroke"].values()), max(m.legs["stroke_tail"].values())) > 1)


def test_the_overdriven_case_is_negative_and_a_per_axis_simulator_has_none() -> None:
    traj = mc.read_trajectory(B737)
    res = mc.drive(traj, mc.ParameterSet.uniform(0.75, 0.3), mc.load_simulator("hexapod"))
    lm = res.leg_margin()
    assert lm is not None and lm.margin_m.min() < 0 < lm.margin_m.max()
    vms = mc.drive(traj, mc.ParameterSet.uniform(0.75, 0.3), mc.load_simulator("vms"))
    assert vms.leg_margin() is None and vms.leg_margin(tail=True) is None
    assert mc.evaluate(vms).legs is None


def test_decimation_names_the_leg_of_the_kept_margin() -> None:
    """/api/drive decimates the margin min/max per bucket; the leg must be the one at the kept sample,
    not the bucket's own smallest / largest leg number (checked bucket by bucket with plain loops)."""
    from server.services import decimate_indices, decimate_minmax

    rng = np.random.default_rng(3)
    n, pts = 1003, 40
    m = rng.normal(size=n)
    leg = rng.integers(1, 7, size=n).astype(np.float64)
    t = np.arange(n) / 100.0
    _, d = decimate_minmax(t, {"m": m, "pct": 2 * m, "leg": leg}, pts, {"pct": "m", "leg": "m"})
    starts, width = decimate_indices(n, pts)
    for b, s0 in enumerate(starts):
        idx = list(range(s0, min(s0 + width, n)))
        lo = min(idx, key=lambda i: m[i])
        hi = max(idx, key=lambda i: m[i])
        first, second = (lo, hi) if lo <= hi else (hi, lo)
        assert [d["m"][2 * b], d["m"][2 * b + 1]] == [m[first], m[second]]
        assert [d["leg"][2 * b], d["leg"][2 * b + 1]] == [leg[first], leg[second]], b
        assert [d["pct"][2 * b], d["pct"][2 * b + 1]] == [2 * m[first], 2 * m[second]]
