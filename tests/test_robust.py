"""Robust optimisation over a family of trajectories (issue 12): the executor hook, the combined
objective and constraints, the per-member report, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import motioncore as mc
from motioncore.drive import LocalExecutor, batch_configs, drive_batch, run_sums
from motioncore.drive.config import CFG_DTYPE, N_SUMS


def _pulse(name: str, amp: float, t_on: float = 1.0, dur: float = 2.0, axis: int = 0, n: int = 1200,
           rate: float = 100.0) -> mc.Trajectory:
    t = np.arange(n) / rate
    acc = np.zeros((n, 6))
    acc[:, 2] = -mc.units.G0
    on = (t >= t_on) & (t < t_on + dur)
    acc[on, axis] += amp
    back = (t >= t_on + dur) & (t < t_on + 2 * dur)
    acc[back, axis] -= amp
    return mc.Trajectory(t, acc, name=name)


def test_run_sums_matches_drive_batch_and_checks_shapes() -> None:
    sim = mc.load_simulator("vms")
    tr = _pulse("a", 2.0).resampled(sim.rate_hz)
    rng = np.random.default_rng(3)
    vec = np.column_stack([rng.uniform(0.2, 1.0, (5, 6)), rng.uniform(0.05, 2.0, (5, 6))])
    cfg = batch_configs(sim, 5)
    u = np.ascontiguousarray(tr.accel)
    out = run_sums(u, vec, cfg)
    assert out.shape == (5, N_SUMS)
    ref = drive_batch(tr, vec, sim)
    np.testing.assert_array_equal(out[:, 0:6], ref.sq_error)
    np.testing.assert_array_equal(out[:, 6:12], ref.max_position)
    ex = LocalExecutor()
    res = ex.map_sums([(u, vec, cfg), (u, vec[:2], cfg[:2])])
    np.testing.assert_array_equal(res[0], out)
    np.testing.assert_array_equal(res[1], out[:2])
    with pytest.raises(ValueError, match="vectors"):
        run_sums(u, vec[:, :11], cfg)
    with pytest.raises(ValueError, match="configs"):
        run_sums(u, vec, cfg[:4])
    with pytest.raises(ValueError, match="configs"):
        run_sums(u, vec, np.zeros(5, dtype=[("x", float)]))
    with pytest.raises(ValueError, match="u must be"):
        run_sums(u[:, :5], vec, cfg)
    assert cfg.dtype == CFG_DTYPE
