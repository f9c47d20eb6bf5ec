"""The local stages: the polish after the global search (SLSQP, compass search) and the local method (trust-constr)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from ._problem import _LOCAL_MAXITER, Problem

FloatArray = npt.NDArray[np.float64]


def _last_c(prob: Problem, z: FloatArray) -> FloatArray:
    saved = prob.cancel
    prob.cancel = None
    try:
        return np.asarray(prob.evaluate(z[None, :])[1][0], dtype=np.float64)
    finally:
        prob.cancel = saved



class _FD:
    """Objective, constraints and their forward-difference gradients, each computed when first asked
    for at a point and kept for the last few points.  The values at a point are one drive; the
    gradients the d drives of its steps (one batch).  A line search's trial point that is rejected
    so costs one drive, not 1 + d; the numbers are the same as from one batch of 1 + d (each row of
    the batch kernel is independent of the others)."""

    KEEP = 4

    def __init__(self, prob: Problem, h: float = 1e-4):
        self.prob, self.h = prob, h
        self._val: dict[bytes, tuple[float, FloatArray]] = {}
        self._grad: dict[bytes, tuple[FloatArray, FloatArray]] = {}

    @staticmethod
    def _key(z: FloatArray) -> bytes:
        return np.round(z, 14).tobytes()

    def _remember(self, store: dict[bytes, Any], key: bytes, value: Any) -> None:
        store[key] = value
        while len(store) > self.KEEP:
            del store[next(iter(store))]

    def value(self, z: FloatArray) -> tuple[float, FloatArray]:
        key = self._key(z)
        if key not in self._val:
            f, c = self.prob.evaluate(np.clip(z, 0.0, 1.0)[None, :])
            self._remember(self._val, key, (float(f[0]), c[0]))
        return self._val[key]

    def grad(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = self._key(z)
        if key not in self._grad:
            f0, c0 = self.value(z)
            zz = np.clip(z, 0.0, 1.0)
            steps = np.where(zz + self.h <= 1.0, self.h, -self.h)
            f, c = self.prob.evaluate(zz + np.diag(steps))
            self._remember(self._grad, key, ((f - f0) / steps, ((c - c0) / steps[:, None]).T))
        return self._grad[key]

    def __call__(self, z: FloatArray) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """(f, c, grad f, jacobian c) at ``z`` (all four: values and gradients)."""
        f, c = self.value(z)
        gf, gc = self.grad(z)
        return f, c, gf, gc


def _fd(prob: Problem, h: float = 1e-4) -> _FD:
    return _FD(prob, h)


POLISH_FTOL = 1e-6
"""SLSQP's stopping accuracy in the polish, relative to |E_MC| (its KKT test: the change of the
objective over a step and the constraint violation below ftol)."""
POLISH_MAXITER = 40
DISTINCT = 0.1
"""Candidates for the multi-start polish differ by more than this in some normalised coordinate."""


def distinct_candidates(pop: FloatArray, f: FloatArray, v: FloatArray, first: FloatArray, k: int) -> list[FloatArray]:
    """``first`` then up to ``k - 1`` more of the best feasible members of ``pop``, each more than
    :data:`DISTINCT` away (max norm, normalised coordinates) from every one already chosen."""
    chosen = [np.asarray(first, dtype=np.float64)]
    for i in np.argsort(np.where(v <= 0, f, np.inf)):
        if len(chosen) >= k or v[i] > 0:
            break
        if all(np.max(np.abs(pop[i] - c)) > DISTINCT for c in chosen):
            chosen.append(pop[i].copy())
    return chosen


def _slsqp(prob: Problem, z0: FloatArray, f0: float) -> tuple[FloatArray, float, FloatArray, dict[str, Any]]:
    """SLSQP from ``z0`` with batch finite differences.  Returns (z, f, c, info): the feasible end
    point if it is better than ``z0`` (else ``z0``); info {kkt, iterations, message, emc}."""
    from scipy.optimize import minimize

    d = prob.dim
    fg = _fd(prob)
    f_start, c_start = fg.value(z0)
    best_z, best_f, best_c = z0.copy(), f0, c_start
    info: dict[str, Any] = {"kkt": False, "iterations": 0, "message": "not run", "emc": float(f0)}
    scale = max(abs(f0), 1e-12) if np.isfinite(f0) else 1.0
    try:
        res = minimize(lambda z: fg.value(z)[0] / scale, z0, jac=lambda z: fg.grad(z)[0] / scale, method="SLSQP",
                       bounds=[(0.0, 1.0)] * d,
                       constraints=[{"type": "ineq", "fun": lambda z: -fg.value(z)[1],
                                     "jac": lambda z: -fg.grad(z)[1]}],
                       options={"maxiter": POLISH_MAXITER, "ftol": POLISH_FTOL})
        zr = np.clip(res.x, 0.0, 1.0)
        fr, cr = prob.evaluate(zr[None, :])
        info.update(kkt=bool(res.status == 0), iterations=int(res.nit), message=str(res.message))
        if np.max(cr[0]) <= 0 and fr[0] < best_f:
            best_z, best_f, best_c = zr, float(fr[0]), cr[0]
    except (ValueError, np.linalg.LinAlgError) as e:
        info["message"] = f"failed: {e}"
    info["emc"] = float(best_f)
    return best_z, best_f, best_c, info


def _polish(prob: Problem, z0: FloatArray, f0: float,
            starts: list[FloatArray] | None = None) -> tuple[FloatArray, float, FloatArray, int, list[dict[str, Any]]]:
    """SLSQP from ``z0`` and from each of ``starts`` (multi-start: the best distinct candidates of
    the final population), then a feasible-only compass search from the best end point.
    Returns (z, f, c, rounds, one info dict per SLSQP start)."""
    d = prob.dim
    best_z, best_f, best_c, info0 = _slsqp(prob, z0, f0)
    infos = [info0]
    for zs in starts or []:
        fs_, cs_ = prob.evaluate(zs[None, :])
        fs0 = float(fs_[0]) if np.max(cs_[0]) <= 0 else np.inf
        z1, f1, c1, inf1 = _slsqp(prob, zs, fs0)
        infos.append(inf1)
        if f1 < best_f and np.max(c1) <= 0:
            best_z, best_f, best_c = z1, f1, c1
    rounds = len(infos)

    # compass search: +-delta on every coordinate in one batch, shrink when nothing improves
    delta = 0.02
    for _ in range(16):
        if delta < 1e-4:
            break
        cand = np.clip(np.vstack([best_z + delta * np.eye(d), best_z - delta * np.eye(d)]), 0.0, 1.0)
        # cut-off at the best so far: a candidate is only wanted if it is feasible and improves
        f, c = prob.evaluate(cand, np.full(cand.shape[0], best_f))
        ok = np.max(c, axis=1) <= 0
        rounds += 1
        if np.any(ok & (f < best_f - 1e-12)):
            i = int(np.argmin(np.where(ok, f, np.inf)))
            best_z, best_f, best_c = cand[i], float(f[i]), c[i]
            delta *= 1.5
        else:
            delta *= 0.5
    return best_z, best_f, best_c, rounds, infos


def _local(prob: Problem, z0: FloatArray, consider: Callable[[FloatArray, FloatArray, FloatArray], None],
           report: Callable[[int], None], maxiter: int = 0,
           options: Mapping[str, float] | None = None) -> tuple[int, bool]:
    """The paper's kind of method: trust-constr (interior point / trust region, like fmincon) from
    the start set, with batch finite-difference gradients.  Tolerances as the paper's fmincon run:
    first-order optimality 1e-3 and a relative step of 1e-2 (on the normalised scale)."""
    from scipy.optimize import Bounds as SBounds
    from scipy.optimize import NonlinearConstraint, minimize

    opts: dict[str, Any] = {"maxiter": maxiter or _LOCAL_MAXITER, "gtol": 1e-3, "xtol": 1e-2,
                            "initial_tr_radius": 0.05, **(options or {})}
    opts["maxiter"] = int(opts["maxiter"])
    d = prob.dim
    fg = _fd(prob)
    f0, c0 = fg.value(z0)
    consider(z0[None, :], np.array([f0]), c0[None, :])
    its = [0]

    def cb(xk: FloatArray, *args: Any) -> bool:
        its[0] += 1
        fk, ck = fg.value(xk)
        consider(np.asarray(xk)[None, :], np.array([fk]), ck[None, :])
        report(its[0])
        return False

    res = minimize(lambda z: fg.value(z)[0], z0, jac=lambda z: fg.grad(z)[0], method="trust-constr",
                   bounds=SBounds(np.zeros(d), np.ones(d)),
                   constraints=[NonlinearConstraint(lambda z: fg.value(z)[1], -np.inf, 0.0,
                                                    jac=lambda z: fg.grad(z)[1])],
                   callback=cb, options=opts)
    zr = np.clip(res.x, 0.0, 1.0)
    f, c = prob.evaluate(zr[None, :])
    consider(zr[None, :], f, c)
    return its[0], bool(res.status in (1, 2))
