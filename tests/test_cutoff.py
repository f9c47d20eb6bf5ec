"""The optimiser's cut-off (docs/optimizer.md, 'Cut-off'): a drive stops as soon as its set is sure to
lose, and the search finds exactly what it finds without it."""

from __future__ import annotations

import numpy as np
import pytest

import motioncore as mc
from motioncore.drive import _kernel, batch_configs, drive_batch_cut, drive_batch_resampled
from motioncore.optimize import Problem, _problem
from motioncore.optimize._problem import _NO_CUT

VMS = mc.load_simulator("vms")
SHUTTLE = "sample_trajectories/shuttle_approach_landing.csv"
STANDARD = "sample_trajectories/shuttle_standard.json"


def _u(traj: mc.Trajectory) -> np.ndarray:
    return np.ascontiguousarray(traj.resampled(VMS.rate_hz).accel)


def _vectors(m: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.2, 1.0, (m, 6)), rng.uniform(0.1, 2.0, (m, 6))])


def test_without_a_cut_the_sums_are_the_full_runs() -> None:
    u = _u(mc.read_trajectory(SHUTTLE))
    v = _vectors(6)
    full = drive_batch_resampled(u, v, VMS).sq_error.copy()
    cuts = np.full((6, _kernel.CUT_SIZE), _NO_CUT)
    cuts[:, 1:7] = 0.0
    s, stopped = drive_batch_cut(u, v, batch_configs(VMS, 6), cuts)
    assert np.all(stopped == 0)
    # the same compiled steps: equal to rounding (1e-12 relative)
    np.testing.assert_allclose(s.sq_error, full, rtol=1e-12)


def test_a_run_stops_once_past_its_bound_and_its_partial_values_show_why() -> None:
    u = _u(mc.read_trajectory(SHUTTLE))
    v = _vectors(4, seed=3)
    full = drive_batch_resampled(u, v, VMS)
    sq, mx = full.sq_error.copy(), full.max_position.copy()
    coef = np.ones(6)
    cuts = np.full((4, _kernel.CUT_SIZE), _NO_CUT)
    cuts[:, 1:7] = coef
    cuts[0, 0] = 0.5 * float(sq[0] @ coef)         # E_MC bound at half the final value: stops
    cuts[1, 0] = 2.0 * float(sq[1] @ coef)         # twice the final value: never stops
    cuts[2, 7:13] = 0.5 * mx[2]                    # travel caps at half the run's max: stops
    cuts[3, 0] = -1.0                              # "stop now"
    s, stopped = drive_batch_cut(u, v, batch_configs(VMS, 4), cuts)
    n = u.shape[0]
    assert 0 < stopped[0] < n and stopped[1] == 0 and 0 < stopped[2] < n and stopped[3] == 1
    assert float(s.sq_error[0] @ coef) > cuts[0, 0]            # stopped because past the bound ...
    assert float(s.sq_error[0] @ coef) < float(sq[0] @ coef)   # ... before the end
    assert np.any(s.max_position[2] > cuts[2, 7:13])
    np.testing.assert_allclose(s.sq_error[1], sq[1], rtol=1e-12)


def test_problem_cut_rows_lose_to_their_bound_and_uncut_rows_are_exact() -> None:
    tr = mc.read_trajectory(SHUTTLE)
    start = mc.load_parameter_set(STANDARD)
    prob = Problem(tr, VMS, mc.parse_weights(None), 1.0, _problem.Bounds(), True, False, None)
    k0 = np.array([mc.fidelity.gain_phase(g, w, VMS.damping)[0] for g, w in zip(start.gains, start.washouts,
                                                                                 strict=True)])
    prob.add_keep_cues(k0, 0.5)
    rng = np.random.default_rng(5)
    z = rng.random((24, prob.dim))
    f, c = prob.evaluate(z)
    v = np.sum(np.maximum(c, 0.0), axis=1)
    bound = np.full(24, np.nan)
    bound[:16] = np.median(f)  # rows 16.. are evaluated whole
    fc, cc = prob.evaluate(z, bound)
    vc = np.sum(np.maximum(cc, 0.0), axis=1)
    np.testing.assert_allclose(fc[16:], f[16:], rtol=1e-12)
    np.testing.assert_allclose(cc[16:], c[16:], rtol=1e-12, atol=1e-15)
    wins = (v[:16] <= 0) & (f[:16] <= bound[:16])  # the rows that are wanted: feasible within the bound
    for i in range(16):
        if wins[i]:  # a wanted row ran to the end: the same values
            assert fc[i] == pytest.approx(f[i], rel=1e-12) and vc[i] <= 0
        else:        # an unwanted row shows it: infeasible, or its (partial) objective above the bound
            assert vc[i] > 0 or fc[i] > bound[i]
    assert prob.stopped_steps < prob.full_steps  # something was cut


@pytest.mark.parametrize("margin", [1.0, 0.85])
def test_the_search_finds_the_same_with_and_without_the_cut(monkeypatch: pytest.MonkeyPatch, margin: float) -> None:
    full = mc.read_trajectory(SHUTTLE)
    keep = (full.time >= 20.0) & (full.time < 60.0)  # 40 s of the approach: a short search
    tr = mc.Trajectory(time=full.time[keep] - 20.0, accel=full.accel[keep], name="shuttle 20-60 s")
    start = mc.load_parameter_set(STANDARD)
    kw = dict(start=start, margin=margin, seed=4, population=16, generations=25, polish_starts=2)
    cut = mc.optimize(tr, VMS, **kw)
    saved = cut.convergence["cut_off"]["saved"]
    original = Problem.evaluate

    def whole(self: Problem, z: np.ndarray, bound: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        return original(self, z, None)

    monkeypatch.setattr(Problem, "evaluate", whole)
    ref = mc.optimize(tr, VMS, **kw)
    assert saved > 0.05  # the cut did cut (15 % of the cut rows' steps on this short search)
    # the same path: same generations, evaluations, and set (to rounding: 1e-10 relative)
    assert (cut.iterations, cut.evaluations, cut.status) == (ref.iterations, ref.evaluations, ref.status)
    np.testing.assert_allclose(cut.params.vector(), ref.params.vector(), rtol=1e-10)
    assert cut.metrics.emc == pytest.approx(ref.metrics.emc, rel=1e-10)
