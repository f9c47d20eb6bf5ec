"""The global stage: JADE-like differential evolution (current-to-pbest/1/bin with an archive)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from ..params import ParameterSet
from ._problem import Problem, _better, _rank_key, _violation

FloatArray = npt.NDArray[np.float64]


def _global(prob: Problem, z_start: FloatArray, population: int, generations: int, rng: np.random.Generator,
            consider: Callable[[FloatArray, FloatArray, FloatArray], None], report: Callable[[int], None],
            state: dict[str, float], tol: float = 1e-4,
            stall_generations: int = 20, cut: bool = True) -> tuple[int, str, FloatArray, FloatArray, FloatArray]:
    """JADE-like DE (current-to-pbest/1/bin, archive, adaptive F and CR) run to its convergence
    criterion (docs/optimizer.md, 'Convergence'): once more than half the population is feasible, it
    stops when

    * ``"stalled"``: the best feasible objective improved by at most ``tol`` x |best| over the last
      ``stall_generations`` generations, or
    * ``"collapsed"``: the feasible members' objective spread (max - min) is at most ``tol`` x |best|;

    ``"max_iterations"`` when it reaches ``generations`` first.

    ``cut`` (default on): a trial whose parent is feasible is evaluated with the parent's objective as
    its cut-off bound (:meth:`Problem.evaluate`): its drive stops as soon as it is sure to lose to
    the parent.  A trial that loses changes nothing (not the population, the archive, the adaptation
    nor the best so far), so the search takes the same path with or without it, only faster.  Returns (generations run, the
    reason, the final population (P, d), its objective (P,) and violation (P,))."""
    d = prob.dim
    seeds = [z_start]
    for gw in ((0.75, 0.3), (0.3, 1.5)):
        z = z_start.copy()
        z[:12] = prob.to_normalised(prob.physical_of(ParameterSet.uniform(*gw)))[0][:12]
        seeds.append(z)
    z_seed = np.array(seeds)
    n_lhs = population - z_seed.shape[0]
    lhs = (rng.permuted(np.tile(np.arange(n_lhs), (d, 1)), axis=1).T + rng.random((n_lhs, d))) / n_lhs
    pop = np.vstack([z_seed, lhs])
    f, c = prob.evaluate(pop)
    v = _violation(c)
    consider(pop, f, c)
    mu_cr, mu_f = 0.5, 0.5
    archive = np.empty((0, d))
    p_best = max(2, int(0.15 * population))
    best_hist: list[float] = []
    gen = 0
    for gen in range(1, generations + 1):
        order = np.argsort(_rank_key(f, v))
        cr = np.clip(rng.normal(mu_cr, 0.1, population), 0.0, 1.0)
        fs = np.clip(mu_f + 0.1 * rng.standard_cauchy(population), 0.05, 1.0)
        pb = pop[order[rng.integers(0, p_best, population)]]
        union = np.vstack([pop, archive]) if archive.size else pop
        r1 = rng.integers(0, population, population)
        r2 = rng.integers(0, union.shape[0], population)
        mutant = pop + fs[:, None] * (pb - pop) + fs[:, None] * (pop[r1] - union[r2])
        mutant = np.where(mutant < 0, pop * rng.random((population, d)), mutant)  # bounce back inside
        mutant = np.where(mutant > 1, pop + (1 - pop) * rng.random((population, d)), mutant)
        cross = rng.random((population, d)) < cr[:, None]
        cross[np.arange(population), rng.integers(0, d, population)] = True
        trial = np.where(cross, mutant, pop)
        # the cut-off: a trial facing a feasible parent is only wanted if it beats it (Deb's rules)
        ft, ct = prob.evaluate(trial, np.where(v <= 0, f, np.nan) if cut else None)
        vt = _violation(ct)
        win = _better(ft, vt, f, v) | ((ft == f) & (vt == v))
        consider(trial, ft, ct)
        if np.any(win):
            archive = np.vstack([archive, pop[win]])[-population:]
            s_cr, s_f = cr[win], fs[win]
            mu_cr = 0.9 * mu_cr + 0.1 * float(np.mean(s_cr))
            mu_f = 0.9 * mu_f + 0.1 * float(np.sum(s_f ** 2) / max(np.sum(s_f), 1e-12))
            pop[win], f[win], v[win] = trial[win], ft[win], vt[win]
        report(gen)
        if state["best_v"] > 0:
            continue  # no feasible point yet: the criterion starts with the first one
        best = state["best_f"]
        feas = v <= 0
        if np.sum(feas) <= population // 2:
            best_hist.clear()  # the window starts when most of the population is feasible
            continue
        best_hist.append(best)
        scale = tol * max(abs(best), 1e-12)
        if len(best_hist) > stall_generations and best_hist[-1 - stall_generations] - best <= scale:
            return gen, "stalled", pop, f, v
        if np.ptp(f[feas]) <= scale:
            return gen, "collapsed", pop, f, v
    return gen, "max_iterations", pop, f, v
