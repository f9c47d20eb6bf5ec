"""Constrained selection of the twelve motion parameters (gains G and washout frequencies Omega).

Problem (Bilimoria & Reardon 2015, Eq. 4-5)::

    minimise   E_MC(G_surge..G_yaw, Omega_surge..Omega_yaw)
    subject to max_t |x_i(t)| <= margin * x_max,i   for the six axes
               G in [0.05, 1],  Omega in [0.01, 3] rad/s   (configurable)

The limiter and the tilt-rate limit make E_MC and the travel non-smooth, so a gradient method
alone gets stuck.  The method here (docs/optimizer.md):

1. **Global stage** — differential evolution (current-to-pbest/1/bin with an external archive,
   JADE-style parameter adaptation), whole generations evaluated in one batch by the compiled
   drive on all cores.  Omega is searched on a log scale.  Constraints by Deb's feasibility
   rules: a feasible set beats an infeasible one; infeasible sets compare by total violation.
   The start set, the paper's illustrative set (0.75, 0.3) and a conservative corner seed the
   population; the rest is a Latin hypercube drawn from the seed.
2. **Local polish** — SLSQP on the best feasible point with batch finite-difference gradients
   of the objective and the six constraints, then a batch compass (pattern) search that only
   accepts feasible improvements, so the polish can never leave the feasible set.
3. **Verification** — the returned set is re-run through the full drive and evaluated; it is
   reported feasible only if that run is.

Reproducible: everything random comes from ``numpy.random.default_rng(seed)``; the seed is in
the result.  Cancellation is polled between batches (at least once per iteration).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .drive import drive, drive_batch
from .drive.config import CFG_SIZE, TILT_X, TILT_Y, pack_config
from .metrics import DEFAULT_FLOORS, Metrics, denominators, evaluate
from .params import ParameterSet, Simulator, parse_weights
from .trajectory import Trajectory

__all__ = ["OptimizationResult", "Bounds", "optimize", "Problem"]

FloatArray = npt.NDArray[np.float64]
ProgressFn = Callable[[dict[str, Any]], None]
CancelFn = Callable[[], bool]


@dataclass(frozen=True)
class Bounds:
    """Search bounds (domain reference 4.4): G in [gain_min, gain_max], Omega in [omega_min, omega_max] rad/s.

    Extended mode adds per horizontal axis the residual-tilt low-pass frequency (rad/s) and the
    maximum tilt (rad).
    """

    gain_min: float = 0.05
    gain_max: float = 1.0
    omega_min: float = 0.01
    omega_max: float = 3.0
    tilt_omega_min: float = 0.2
    tilt_omega_max: float = 3.0
    tilt_max_min: float = 2.0 * math.pi / 180
    tilt_max_max: float = 14.0 * math.pi / 180

    def __post_init__(self) -> None:
        if not (0 < self.gain_min < self.gain_max <= 2):
            raise ValueError(f"gain bounds must satisfy 0 < min < max <= 2, got [{self.gain_min}, {self.gain_max}]")
        if not (0 < self.omega_min < self.omega_max <= 20):
            raise ValueError(f"washout bounds must satisfy 0 < min < max <= 20, got [{self.omega_min}, {self.omega_max}]")


@dataclass(frozen=True)
class OptimizationResult:
    """What :func:`optimize` found.

    params : best parameter set (feasible if ``feasible``)
    metrics / start_metrics : full-resolution metrics of the best and of the start set
    evaluations : drive runs; iterations : DE generations + polish rounds
    history : one dict per iteration (iteration, evaluations, best_emc, worst_constraint)
    simulator : the simulator used (extended mode returns the tuned tilt settings in it)
    """

    params: ParameterSet
    metrics: Metrics
    start_metrics: Metrics
    evaluations: int
    iterations: int
    wall_s: float
    seed: int
    feasible: bool
    message: str
    margin: float
    history: list[dict[str, Any]] = field(default_factory=list)
    simulator: Simulator | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "params": self.params.to_dict(), "metrics": self.metrics.to_dict(),
            "start_metrics": self.start_metrics.to_dict(), "evaluations": self.evaluations,
            "iterations": self.iterations, "wall_s": self.wall_s, "seed": self.seed, "feasible": self.feasible,
            "message": self.message, "margin": self.margin, "history": list(self.history),
        }
        if self.simulator is not None:
            d["simulator"] = self.simulator.to_dict()
        return d


class _Cancelled(Exception):
    pass


class Problem:
    """The optimisation problem in normalised coordinates z in [0, 1]^d (Omega on a log scale).

    ``evaluate(Z)`` runs the batch drive and returns (E_MC (M,), constraints (M, 6)) with
    c_i = travel_i / margin - 1 (<= 0 is feasible).  It counts evaluations and polls ``cancel``.
    """

    def __init__(self, traj: Trajectory, sim: Simulator, weights: FloatArray, margin: float, bounds: Bounds,
                 extended: bool, cancel: CancelFn | None, floors: tuple[float, ...] = DEFAULT_FLOORS):
        self.traj = traj.resampled(sim.rate_hz)
        self.sim = sim
        self.weights = weights
        self.margin = margin
        self.bounds = bounds
        self.extended = extended
        self.cancel = cancel
        self.dim = 16 if extended else 12
        self.denom = denominators(self.traj.accel, floors)
        self.limits = sim.position_limits()
        self.base_cfg = pack_config(sim)
        self.evaluations = 0
        self.operational = sim.limiter_mode == "operational"
        b = bounds
        self.lo = np.array([b.gain_min] * 6 + [math.log(b.omega_min)] * 6
                           + ([math.log(b.tilt_omega_min)] * 2 + [b.tilt_max_min] * 2 if extended else []))
        self.hi = np.array([b.gain_max] * 6 + [math.log(b.omega_max)] * 6
                           + ([math.log(b.tilt_omega_max)] * 2 + [b.tilt_max_max] * 2 if extended else []))

    # coordinates ---------------------------------------------------------------------------
    def to_physical(self, z: FloatArray) -> FloatArray:
        """(M, d) normalised -> (M, d) physical: G, Omega (rad/s)[, tilt omega x/y, tilt max x/y]."""
        y = self.lo + np.clip(z, 0.0, 1.0) * (self.hi - self.lo)
        y[:, 6:12] = np.exp(y[:, 6:12])
        if self.extended:
            y[:, 12:14] = np.exp(y[:, 12:14])
        return np.asarray(y, dtype=np.float64)

    def to_normalised(self, y: FloatArray) -> FloatArray:
        y = np.array(y, dtype=np.float64, ndmin=2)
        q = y.copy()
        q[:, 6:12] = np.log(np.clip(q[:, 6:12], math.exp(self.lo[6]), math.exp(self.hi[6])))
        if self.extended:
            q[:, 12:14] = np.log(np.clip(q[:, 12:14], math.exp(self.lo[12]), math.exp(self.hi[12])))
        return np.asarray(np.clip((q - self.lo) / (self.hi - self.lo), 0.0, 1.0), dtype=np.float64)

    def configs(self, y: FloatArray) -> FloatArray | None:
        if not self.extended:
            return None
        c = np.tile(self.base_cfg, (y.shape[0], 1))
        c[:, TILT_X + 1] = y[:, 12]
        c[:, TILT_Y + 1] = y[:, 13]
        c[:, TILT_X + 5] = y[:, 14]
        c[:, TILT_Y + 5] = y[:, 15]
        assert c.shape[1] == CFG_SIZE
        return c

    def evaluate(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self.cancel is not None and self.cancel():
            raise _Cancelled
        y = self.to_physical(np.atleast_2d(z))
        sums = drive_batch(self.traj, y[:, :12], self.sim, self.configs(y))
        self.evaluations += y.shape[0]
        emc = np.sum(self.weights * sums.sq_error / self.denom, axis=1)
        cons = sums.max_position / (self.margin * self.limits) - 1.0
        if self.operational:
            # in operational mode, position limiting acting at all is a violation
            cons = np.maximum(cons, np.where(sums.position_limited_steps > 0, 1e-3, -np.inf))
        return emc, cons

    def params_of(self, z: FloatArray, name: str, notes: str) -> tuple[ParameterSet, Simulator]:
        y = self.to_physical(np.atleast_2d(z))[0]
        ps = ParameterSet.from_vector(y[:12], name=name, notes=notes)
        sim = self.sim
        if self.extended:
            sim = replace(sim, tilt_surge=replace(sim.tilt_surge, lowpass_omega_rad_s=float(y[12]),
                                                  max_tilt_rad=float(y[14])),
                          tilt_sway=replace(sim.tilt_sway, lowpass_omega_rad_s=float(y[13]), max_tilt_rad=float(y[15])))
        return ps, sim


def _violation(c: FloatArray) -> FloatArray:
    return np.asarray(np.sum(np.maximum(c, 0.0), axis=-1), dtype=np.float64)


def _better(f1: FloatArray, v1: FloatArray, f2: FloatArray, v2: FloatArray) -> npt.NDArray[np.bool_]:
    """Deb's rules, elementwise: is (f1, v1) better than (f2, v2)?"""
    return np.where((v1 <= 0) & (v2 <= 0), f1 < f2, np.where((v1 <= 0) | (v2 <= 0), v1 <= 0, v1 < v2))


def _rank_key(f: FloatArray, v: FloatArray) -> FloatArray:
    """Sort key realising Deb's rules: feasible by f, then infeasible by violation."""
    big = np.max(np.abs(f[np.isfinite(f)]), initial=1.0) + 1.0
    return np.asarray(np.where(v <= 0, f, big * (1.0 + v) + big), dtype=np.float64)


def optimize(
    traj: Trajectory,
    sim: Simulator,
    start: ParameterSet | None = None,
    weights: Mapping[str, float] | str | FloatArray | None = None,
    margin: float = 1.0,
    seed: int = 0,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
    extended: bool = False,
    bounds: Bounds | None = None,
    population: int = 40,
    generations: int = 60,
    polish: bool = True,
) -> OptimizationResult:
    """Find the parameter set minimising E_MC under the travel constraints (see module docstring).

    Parameters
    ----------
    traj, sim : trajectory and simulator (its limiter mode is used as is; ``vms`` ships in
        ``optimizer`` mode, position limiting off, as in the paper)
    start : starting set (defaults to the paper's illustrative G = 0.75, Omega = 0.3)
    weights : E_MC weights (default the paper's)
    margin : travel fraction allowed (1.0 paper, 0.85 in practice)
    seed : random seed (recorded in the result; same seed, same answer)
    progress : called with {iteration, evaluations, best_emc, worst_constraint, fraction, final}
    cancel : polled before every batch; when it returns True the best so far is returned with
        message "cancelled"
    extended : also optimise the residual-tilt low-pass frequency and maximum tilt per axis
    """
    t0 = time.perf_counter()
    if not (0 < margin <= 1.0):
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    if population < 8:
        raise ValueError("population must be at least 8")
    w = np.asarray(weights, dtype=np.float64) if isinstance(weights, np.ndarray) else parse_weights(weights)
    b = bounds or Bounds()
    start = start or ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")
    prob = Problem(traj, sim, w, margin, b, extended, cancel)
    rng = np.random.default_rng(seed)
    d = prob.dim
    history: list[dict[str, Any]] = []
    total_iters = generations + (17 if polish else 0)

    start_metrics = evaluate(drive(traj, start, sim), w, margin)

    def phys_start(ps: ParameterSet) -> FloatArray:
        y = list(ps.vector())
        if extended:
            y += [sim.tilt_surge.lowpass_omega_rad_s, sim.tilt_sway.lowpass_omega_rad_s,
                  min(sim.tilt_surge.max_tilt_rad, b.tilt_max_max), min(sim.tilt_sway.max_tilt_rad, b.tilt_max_max)]
        return np.array(y)

    # initial population: start, paper set, conservative corner, Latin hypercube
    seeds = [phys_start(start), phys_start(ParameterSet.uniform(0.75, 0.3)),
             phys_start(ParameterSet.uniform(0.3, 1.5))]
    z_seed = prob.to_normalised(np.array(seeds))
    n_lhs = population - z_seed.shape[0]
    lhs = (rng.permuted(np.tile(np.arange(n_lhs), (d, 1)), axis=1).T + rng.random((n_lhs, d))) / n_lhs
    pop = np.vstack([z_seed, lhs])

    best_z = pop[0].copy()
    best_f, best_v = math.inf, math.inf
    iteration = 0
    message = "converged"

    def report(final: bool = False) -> None:
        worst = float("nan") if not math.isfinite(best_v) else best_worst[0]
        item = {"iteration": iteration, "evaluations": prob.evaluations, "best_emc": float(best_f),
                "worst_constraint": worst, "fraction": min(1.0, iteration / total_iters), "final": final}
        history.append({k: item[k] for k in ("iteration", "evaluations", "best_emc", "worst_constraint")})
        if progress is not None:
            progress(item)

    best_worst = [math.inf]

    def consider(z: FloatArray, f: FloatArray, c: FloatArray) -> None:
        nonlocal best_z, best_f, best_v
        v = _violation(c)
        i = int(np.argmin(_rank_key(f, v)))
        if _better(f[i:i + 1], v[i:i + 1], np.array([best_f]), np.array([best_v]))[0]:
            best_z, best_f, best_v = z[i].copy(), float(f[i]), float(v[i])
            best_worst[0] = float(np.max(c[i]))

    try:
        f, c = prob.evaluate(pop)
        v = _violation(c)
        consider(pop, f, c)
        # ---- global stage: JADE-like DE ----------------------------------------------------
        mu_cr, mu_f = 0.5, 0.5
        archive = np.empty((0, d))
        p_best = max(2, int(0.15 * population))
        stall = 0
        for gen in range(generations):
            iteration = gen + 1
            order = np.argsort(_rank_key(f, v))
            cr = np.clip(rng.normal(mu_cr, 0.1, population), 0.0, 1.0)
            fs = np.clip(mu_f + 0.1 * rng.standard_cauchy(population), 0.05, 1.0)
            pb = pop[order[rng.integers(0, p_best, population)]]
            union = np.vstack([pop, archive]) if archive.size else pop
            r1 = rng.integers(0, population, population)
            r2 = rng.integers(0, union.shape[0], population)
            mutant = pop + fs[:, None] * (pb - pop) + fs[:, None] * (pop[r1] - union[r2])
            # bounce back inside [0, 1]
            mutant = np.where(mutant < 0, pop * rng.random((population, d)), mutant)
            mutant = np.where(mutant > 1, pop + (1 - pop) * rng.random((population, d)), mutant)
            cross = rng.random((population, d)) < cr[:, None]
            cross[np.arange(population), rng.integers(0, d, population)] = True
            trial = np.where(cross, mutant, pop)
            ft, ct = prob.evaluate(trial)
            vt = _violation(ct)
            win = _better(ft, vt, f, v) | ((ft == f) & (vt == v))
            improved_best = best_f
            consider(trial, ft, ct)
            if np.any(win):
                archive = np.vstack([archive, pop[win]])[-population:]
                s_cr, s_f = cr[win], fs[win]
                mu_cr = 0.9 * mu_cr + 0.1 * float(np.mean(s_cr))
                mu_f = 0.9 * mu_f + 0.1 * float(np.sum(s_f ** 2) / max(np.sum(s_f), 1e-12))
                pop[win], f[win], v[win] = trial[win], ft[win], vt[win]
            report()
            # stop when the population has collapsed onto the best feasible value
            if best_v <= 0 and improved_best - best_f <= 1e-6 * max(1.0, abs(best_f)):
                stall += 1
            else:
                stall = 0
            feas = v <= 0
            if best_v <= 0 and stall >= 8 and np.sum(feas) > population // 2 and (
                    np.ptp(f[feas]) <= 1e-4 * max(1.0, abs(best_f))):
                break

        # ---- local polish ---------------------------------------------------------------------
        if polish and best_v <= 0:
            z_new, f_new, c_new, rounds = _polish(prob, best_z, best_f)
            iteration += rounds
            consider(z_new[None, :], np.array([f_new]), c_new[None, :])
            report()
    except _Cancelled:
        message = "cancelled"

    if best_v > 0:
        message = (f"no feasible set found (closest: worst travel {1 + best_worst[0]:.3f} x margin)"
                   if message != "cancelled" else "cancelled before a feasible set was found")
    params, sim_out = prob.params_of(best_z, name="optimized",
                                     notes=f"motiontune optimize: seed {seed}, margin {margin:g}, "
                                           f"{prob.evaluations} evaluations")
    final = evaluate(drive(traj, params, sim_out), w, margin)
    if best_v <= 0 and not final.feasible:
        message = "the best set was feasible in the batch run but not when re-run; reported infeasible"
    report(final=True)
    return OptimizationResult(params=params, metrics=final, start_metrics=start_metrics,
                              evaluations=prob.evaluations, iterations=iteration,
                              wall_s=time.perf_counter() - t0, seed=seed, feasible=final.feasible,
                              message=message, margin=margin, history=history,
                              simulator=sim_out if extended else None)


def _polish(prob: Problem, z0: FloatArray, f0: float) -> tuple[FloatArray, float, FloatArray, int]:
    """SLSQP with batch finite differences, then a feasible-only compass search.  Returns (z, f, c, rounds)."""
    from scipy.optimize import minimize

    d = prob.dim
    h = 1e-4
    cache: dict[bytes, tuple[float, FloatArray, FloatArray, FloatArray]] = {}

    def fg(z: FloatArray) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        key = np.round(z, 14).tobytes()
        if key not in cache:
            zz = np.clip(z, 0.0, 1.0)
            steps = np.where(zz + h <= 1.0, h, -h)
            batch = np.vstack([zz, zz + np.diag(steps)])
            f, c = prob.evaluate(batch)
            gf = (f[1:] - f[0]) / steps
            gc = ((c[1:] - c[0]) / steps[:, None]).T
            cache.clear()
            cache[key] = (float(f[0]), c[0], gf, gc)
        return cache[key]

    best_z, best_f = z0.copy(), f0
    _, best_c, _, _ = fg(best_z)
    rounds = 0
    try:
        res = minimize(lambda z: fg(z)[0], z0, jac=lambda z: fg(z)[2], method="SLSQP",
                       bounds=[(0.0, 1.0)] * d,
                       constraints=[{"type": "ineq", "fun": lambda z: -fg(z)[1], "jac": lambda z: -fg(z)[3]}],
                       options={"maxiter": 10, "ftol": 1e-9})
        rounds += 1
        zr = np.clip(res.x, 0.0, 1.0)
        fr, cr = prob.evaluate(zr[None, :])
        if np.max(cr[0]) <= 0 and fr[0] < best_f:
            best_z, best_f, best_c = zr, float(fr[0]), cr[0]
    except (ValueError, np.linalg.LinAlgError):
        pass

    # compass search: +-delta on every coordinate in one batch, shrink when nothing improves
    delta = 0.02
    for _ in range(16):
        if delta < 1e-4:
            break
        cand = np.vstack([best_z + delta * np.eye(d), best_z - delta * np.eye(d)])
        cand = np.clip(cand, 0.0, 1.0)
        f, c = prob.evaluate(cand)
        ok = np.max(c, axis=1) <= 0
        rounds += 1
        if np.any(ok & (f < best_f - 1e-12)):
            i = int(np.argmin(np.where(ok, f, np.inf)))
            best_z, best_f, best_c = cand[i], float(f[i]), c[i]
            delta *= 1.5
        else:
            delta *= 0.5
    return best_z, best_f, best_c, rounds
