"""The optimisation problem in normalised coordinates: bounds, searched dimensions, constraints, Deb's rules."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import fidelity
from ..drive import (
    BatchSums,
    LocalExecutor,
    SumsExecutor,
    batch_configs,
    drive,
    drive_batch_cut,
    drive_batch_resampled,
)
from ..drive._kernel import CUT_SIZE
from ..drive.config import N_SUMS, tail_steps
from ..metrics import (
    DEFAULT_FLOORS,
    constraint_names,
    constraints_of,
    denominators,
    emc_of,
    leg_limits_of,
    neutral_tolerance_of,
)
from ..options import OBJECTIVES
from ..params import ParameterSet, Simulator
from ..perception import DEFAULT_PERCEPTION, PerceptionConfig, perceived_denominators, perceived_error
from ..trajectory import Trajectory
from ..units import AXES, ROTATIONAL, TRANSLATIONAL
from ..washout import Washout
from ._robust import check_robust, member_weights_of, robust_objective

FloatArray = npt.NDArray[np.float64]

ProgressFn = Callable[[dict[str, Any]], None]
CancelFn = Callable[[], bool]
_LOCAL_MAXITER = 100
_LOCAL_OPTION_KEYS = ("maxiter", "initial_tr_radius", "initial_barrier_parameter", "barrier_tol")
AT_BOUND_FRACTION = 0.01
"""A parameter within this fraction of its search range (searched scale) from a bound is flagged."""
CUT_SLACK = 1e-9
"""The cut-off stops a run only when it is past its bound or a cap by more than this relative
amount, so that rounding can never make a stopped run one that would have won."""
_NO_CUT = 1e300
"""No bound / no cap in a cut-off record (the kernel's arithmetic assumes finite values)."""
"""A parameter within this fraction of its search range (searched scale) from a bound is flagged."""


@dataclass(frozen=True)
class Bounds:
    """Search bounds, from physics (docs/optimizer.md, 'Bounds').

    * G in [0.05, 1]: below 0.05 an axis gives practically no cue; above 1 it exaggerates.
    * Omega in [0.01, 3] rad/s (log scale): 0 is a pure double integrator that drifts for any
      sustained input; above 3 rad/s almost no cue is left at 1 rad/s (K ~ G / Omega^2).
    * Tilt low-pass in [0.2, 3] rad/s (log scale): slower than 0.2 rad/s the tilt lags a sustained
      cue by many seconds; faster than 3 rad/s it follows onset transients, which tilt cannot
      render without a large false rotational cue.
    * Max tilt in [2 deg, the axis' rotational position limit] (``tilt_max_max`` None = that
      limit): a tilt beyond the cab's rotational travel cannot be reached.
    * Initial position in +-``initial_fraction`` x margin x limit per translational axis.
    """

    gain_min: float = 0.05
    gain_max: float = 1.0
    omega_min: float = 0.01
    omega_max: float = 3.0
    tilt_omega_min: float = 0.2
    tilt_omega_max: float = 3.0
    tilt_max_min: float = 2.0 * math.pi / 180
    tilt_max_max: float | None = None
    initial_fraction: float = 0.9

    def __post_init__(self) -> None:
        if not (0 < self.gain_min < self.gain_max <= 2):
            raise ValueError(f"gain bounds must satisfy 0 < min < max <= 2, got [{self.gain_min}, {self.gain_max}]")
        if not (0 < self.omega_min < self.omega_max <= 20):
            raise ValueError(f"washout bounds must satisfy 0 < min < max <= 20, got [{self.omega_min}, {self.omega_max}]")
        if not (0 < self.tilt_omega_min < self.tilt_omega_max <= 50):
            raise ValueError("tilt low-pass bounds must satisfy 0 < min < max <= 50 rad/s")
        if not (0 < self.initial_fraction <= 1):
            raise ValueError("initial_fraction must be in (0, 1]")


class _Cancelled(Exception):
    pass


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Dim:
    """One searched parameter.  Beyond the twelve, ``kind`` ("tilt" or "initial") with ``axis`` and
    ``field`` say what it sets, and ``cfg_key`` / ``cfg_index`` where it goes in the kernel record."""

    name: str
    lo: float
    hi: float
    log: bool
    kind: str = ""
    axis: str = ""
    field: str = ""
    cfg_key: str = ""
    cfg_index: int = 0


def _dims(sim: Simulator, b: Bounds, margin: float, tune_tilt: bool, tune_initial: bool) -> list[_Dim]:
    dims = [_Dim(f"{a}.gain", b.gain_min, b.gain_max, False) for a in AXES]
    dims += [_Dim(f"{a}.washout", b.omega_min, b.omega_max, True) for a in AXES]
    if tune_tilt:
        for ax, rot in (("surge", 4), ("sway", 3)):
            if getattr(sim, f"tilt_{ax}").enabled:
                ch = 0 if ax == "surge" else 1
                dims.append(_Dim(f"tilt.{ax}.lowpass_omega_rad_s", b.tilt_omega_min, b.tilt_omega_max, True,
                                 "tilt", ax, "lowpass_omega_rad_s", "tilt_omega", ch))
                top = sim.limits[rot].position if b.tilt_max_max is None else min(b.tilt_max_max,
                                                                                   sim.limits[rot].position)
                dims.append(_Dim(f"tilt.{ax}.max_tilt_rad", min(b.tilt_max_min, 0.5 * top), top, False,
                                 "tilt", ax, "max_tilt_rad", "tilt_max", ch))
    if tune_initial:
        for i, a in enumerate(TRANSLATIONAL):
            x = b.initial_fraction * margin * sim.limits[i].position
            dims.append(_Dim(f"initial_position.{a}", -x, x, False, "initial", a, "", "x_init", i))
    return dims


def _fidelity_violation(g: FloatArray, w: FloatArray, kind: str, level: str, zeta: float) -> FloatArray:
    """> 0 where (G, Omega) is outside the ``level`` region (``"high"`` or ``"medium"``); <= 0 inside.

    Inside the boundary's Omega range the value is G_b(Omega) - G; beyond its end (P > b) it is
    1 + (Omega / Omega_max - 1), always positive.
    """
    wmax = fidelity.omega_max(kind, level, zeta)
    a, bdeg = fidelity.ELLIPSES[(kind, level)]
    ws = np.minimum(w, wmax)
    h = Washout(1.0, ws, zeta)              # H(j1) at unit gain: P (deg) and G / K
    p = h.gain_phase(1.0)[1]
    kb = 1.0 - a * np.sqrt(np.maximum(0.0, 1.0 - (p / bdeg) ** 2))
    gb = kb * h.denominator_modulus(1.0)
    return np.asarray(np.where(w > wmax, w / wmax, gb - g), dtype=np.float64)


class Problem:
    """The optimisation problem in normalised coordinates z in [0, 1]^d (log scale where marked).

    ``evaluate(Z)`` runs the batch drive and returns (E_MC (M,), constraints (M, K)), every
    constraint <= 0 when met: the feasibility constraints of :func:`motioncore.metrics.constraints_of`
    (per-axis travel, or for a hexapod the legs' stroke, rate and acceleration),
    then the per-axis "no worse than start" and fidelity-class constraints in force.  It counts
    evaluations and polls ``cancel``.

    A family (``traj`` a sequence of trajectories): every batch is one kernel task per member
    through ``executor.map_sums`` (default :class:`~motioncore.drive.LocalExecutor`); the objective
    is :func:`robust_objective` of the members' E_MC (``robust``, ``cvar_level``,
    ``member_weights``); the feasibility constraints are the elementwise max over the members (same
    names as for one trajectory); the per-axis rule caps the members' weighted mean RMS per axis.
    ``evaluations`` counts drive runs (a population of M on K members is M x K).
    """

    def __init__(self, traj: Trajectory | Sequence[Trajectory], sim: Simulator, weights: FloatArray, margin: float,
                 bounds: Bounds, tune_tilt: bool, tune_initial: bool, cancel: CancelFn | None,
                 floors: tuple[float, ...] = DEFAULT_FLOORS, objective: str = "emc",
                 perception: PerceptionConfig = DEFAULT_PERCEPTION, *, robust: str = "mean",
                 cvar_level: float = 0.8, member_weights: Sequence[float] | None = None,
                 executor: SumsExecutor | None = None):
        if objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        check_robust(robust, cvar_level)
        self.objective = objective
        self.perception = perception
        self.family = not isinstance(traj, Trajectory)
        members = _members_of(traj)
        self.robust, self.cvar_level = robust, float(cvar_level)
        self.member_weights = member_weights_of(member_weights, len(members))
        self.executor = executor
        self.member_trajs = [m.resampled(sim.rate_hz) for m in members]
        self.member_u = [np.ascontiguousarray(m.accel) for m in self.member_trajs]
        self.member_n = [u.shape[0] for u in self.member_u]
        self.member_denom = [denominators(u, floors) for u in self.member_u]
        self.traj = self.member_trajs[0]
        self.u = self.member_u[0]
        self.n = self.u.shape[0]
        self.sim = sim
        self.weights = weights
        self.margin = margin
        self.bounds = bounds
        self.cancel = cancel
        self.dims = _dims(sim, bounds, margin, tune_tilt, tune_initial)
        self.names = [dm.name for dm in self.dims]
        self.dim = len(self.dims)
        self.log = np.array([dm.log for dm in self.dims])
        self.lo = np.array([math.log(dm.lo) if dm.log else dm.lo for dm in self.dims])
        self.hi = np.array([math.log(dm.hi) if dm.log else dm.hi for dm in self.dims])
        self._lo_phys = np.array([dm.lo for dm in self.dims])
        self._hi_phys = np.array([dm.hi for dm in self.dims])
        self.denom = self.member_denom[0]
        self.limits = sim.position_limits()
        self.tolerance = neutral_tolerance_of(sim)
        self.operational = sim.limiter_mode == "operational"
        self.evaluations = 0
        self.legs = leg_limits_of(sim)
        self.constraint_names: list[str] = list(constraint_names(sim))
        self._rms_cap: FloatArray | None = None   # (6,) RMS caps per axis (inf = no cap)
        self._fid: list[tuple[int, str, str]] = []  # (axis index, kind, level)
        self._k_floor: FloatArray | None = None     # (6,) least Sinacori K per axis (keep_cues)
        self._cfg_cache: dict[int, npt.NDArray[np.void]] = {}
        self._out_cache: dict[int, FloatArray] = {}
        self._pdenoms: dict[int, FloatArray] = {}
        self.sim_tail = tail_steps(sim)
        self.full_steps = 0     # drive steps the cut-off runs would have taken without it
        self.stopped_steps = 0  # drive steps they took
        self.steps = 0          # drive steps of every batch (the search's work, load-independent)

    # constraints beyond feasibility --------------------------------------------------------
    def add_no_worse(self, start_rms: Mapping[str, float], axes: Sequence[str], tolerance: float) -> None:
        cap = np.full(6, np.inf)
        for a in axes:
            i = AXES.index(a)
            cap[i] = max(start_rms[a] * (1.0 + tolerance), 1e-12) * (1.0 + 1e-9)
        self._rms_cap = cap
        self.constraint_names += [f"no_worse.{a}" for a in AXES if math.isfinite(cap[AXES.index(a)])]

    def add_keep_cues(self, k_start: FloatArray, floor: float) -> None:
        """Per axis, Sinacori K = |H(j1)| >= floor x ``k_start`` (the start set's K per axis)."""
        self._k_floor = np.maximum(floor * np.asarray(k_start, dtype=np.float64), 1e-12)
        self.constraint_names += [f"keep_cues.{a}" for a in AXES]

    def sinacori_k(self, y: FloatArray) -> FloatArray:
        """(M, 6) Sinacori gain K = G / |1 - Omega^2 + 2j zeta Omega| of each axis (physical ``y``)."""
        w = y[:, 6:12]
        return np.asarray(y[:, :6] / np.hypot(1.0 - w * w, 2.0 * self.sim.damping * w), dtype=np.float64)

    def _rule_constraints(self, z: FloatArray) -> list[FloatArray]:
        """The fidelity-class and keep-cues constraints (closed form in G and Omega), each <= 0 when met."""
        out: list[FloatArray] = []
        if not self._fid and self._k_floor is None:
            return out
        y = self.to_physical(z)
        for i, kind, lev in self._fid:
            out.append(_fidelity_violation(y[:, i], y[:, 6 + i], kind, lev, self.sim.damping)[:, None])
        if self._k_floor is not None:
            out.append(1.0 - self.sinacori_k(y) / self._k_floor)
        return out

    def add_min_fidelity(self, levels: Mapping[str, str]) -> None:
        for a, lev in levels.items():
            if lev == "low":
                continue
            kind = "rotation" if a in ROTATIONAL else "translation"
            self._fid.append((AXES.index(a), kind, lev))
            self.constraint_names.append(f"fidelity.{a}")

    # coordinates ---------------------------------------------------------------------------
    def to_physical(self, z: FloatArray) -> FloatArray:
        y = self.lo + np.clip(np.atleast_2d(z), 0.0, 1.0) * (self.hi - self.lo)
        y[:, self.log] = np.exp(y[:, self.log])
        # exp(log(b)) may land an ulp outside b: clip to the physical bounds exactly
        return np.asarray(np.clip(y, self._lo_phys, self._hi_phys), dtype=np.float64)

    def to_normalised(self, y: FloatArray) -> FloatArray:
        q = np.array(y, dtype=np.float64, ndmin=2)
        lo_p = np.where(self.log, np.exp(self.lo), self.lo)
        hi_p = np.where(self.log, np.exp(self.hi), self.hi)
        q = np.clip(q, lo_p, hi_p)
        q[:, self.log] = np.log(q[:, self.log])
        return np.asarray(np.clip((q - self.lo) / (self.hi - self.lo), 0.0, 1.0), dtype=np.float64)

    def physical_of(self, ps: ParameterSet) -> FloatArray:
        """(d,) physical vector of a parameter set (its extras over the simulator's defaults)."""
        sim = ps.apply(self.sim)
        vals = list(ps.vector())
        for dm in self.dims[12:]:
            if dm.kind == "tilt":
                vals.append(float(getattr(getattr(sim, f"tilt_{dm.axis}"), dm.field)))
            else:
                vals.append(float(sim.initial_position_m[dm.cfg_index]))
        return np.array(vals)

    def _configs(self, y: FloatArray) -> npt.NDArray[np.void]:
        """(M,) kernel records for the batch ``y``: the simulator's, cached per batch size, with the
        tuned extras (tilt, initial position) written in."""
        m = y.shape[0]
        if m not in self._cfg_cache:
            self._cfg_cache[m] = batch_configs(self.sim, m)
        c = self._cfg_cache[m]
        for j, dm in enumerate(self.dims[12:], start=12):
            c[dm.cfg_key][:, dm.cfg_index] = y[:, j]
        return c

    def sums(self, z: FloatArray) -> BatchSums:
        if self.cancel is not None and self.cancel():
            raise _Cancelled
        y = self.to_physical(z)
        m = y.shape[0]
        if m not in self._out_cache:
            self._out_cache[m] = np.empty((m, N_SUMS))
        s = drive_batch_resampled(self.u, y[:, :12], self.sim, self._configs(y), self._out_cache[m])
        self.evaluations += m
        self.steps += m * (self.n + self.sim_tail)
        return s

    def member_sums(self, z: FloatArray) -> list[BatchSums]:
        """One batch on every member (one kernel task each, through the executor)."""
        if self.cancel is not None and self.cancel():
            raise _Cancelled
        y = self.to_physical(z)
        m = y.shape[0]
        vec = np.ascontiguousarray(y[:, :12])
        cfgs = self._configs(y)
        ex = self.executor if self.executor is not None else LocalExecutor()
        out = ex.map_sums([(u, vec, cfgs) for u in self.member_u])
        if len(out) != len(self.member_u):
            raise RuntimeError(f"the executor returned {len(out)} results for {len(self.member_u)} tasks")
        for r in out:
            if r.shape != (m, N_SUMS):
                raise RuntimeError(f"the executor returned sums of shape {r.shape}, expected {(m, N_SUMS)}")
        self.evaluations += m * len(self.member_u)
        self.steps += m * sum(n_k + self.sim_tail for n_k in self.member_n)
        return [BatchSums.from_array(r) for r in out]

    def member_objectives(self, z: FloatArray, sums: Sequence[BatchSums],
                          rows: npt.NDArray[np.bool_] | None = None) -> FloatArray:
        """(M, K) each member's objective (E_MC, or the perceived error) for the batch ``z``; the
        perceived error only of ``rows`` (default all; the others, cut off, get +inf)."""
        if self.objective == "emc":
            return np.column_stack([emc_of(s, d, self.weights) for s, d in zip(sums, self.member_denom, strict=True)])
        return np.column_stack([self._perceived(z, k, rows) for k in range(len(self.member_u))])

    def evaluate(self, z: FloatArray, bound: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """(objective (M,), constraints (M, K)) of the batch ``z``.

        ``bound`` (M,), optional: the cut-off (docs/optimizer.md, 'Cut-off').  A row with a finite or
        +inf bound is wanted only if it is feasible with an objective <= its bound; its drive stops as
        soon as it is sure to be neither (its E_MC so far is above the bound, a travel or a per-axis
        RMS cap is exceeded, or a closed-form rule is violated before it starts).  Such a row's values
        are partial, but it still loses under Deb's rules to a feasible set with that objective: its
        constraints show the violation, or its objective is above the bound.  NaN: the whole run."""
        z = np.atleast_2d(z)
        cut = bound is not None and self.legs is None and self.executor is None
        if self.family or self.executor is not None:
            return self._evaluate_members(z, np.asarray(bound, dtype=np.float64) if cut else None)
        rules = self._rule_constraints(z)
        if cut:
            ss, dead = self._sums_cut(z, np.asarray(bound, dtype=np.float64), rules)
            s = ss[0]
        else:
            s, dead = self.sums(z), None
        if self.objective == "emc":
            f = emc_of(s, self.denom, self.weights)
        else:
            f = self._perceived(z, rows=None if dead is None else ~dead)
        cons = [constraints_of(s, self.limits, self.margin, self.tolerance, self.operational, self.legs)]
        if self._rms_cap is not None:
            keep = np.isfinite(self._rms_cap)
            rms = np.sqrt(s.sq_error[:, keep] / max(self.n, 1))
            cons.append(rms / self._rms_cap[keep] - 1.0)
        cons += rules
        return f, np.concatenate(cons, axis=1)

    def _sums_cut(self, z: FloatArray, bound: FloatArray,
                  rules: list[FloatArray]) -> tuple[list[BatchSums], npt.NDArray[np.bool_]]:
        """The batch drive on every member, in this process, with the cut-off of ``bound`` (see
        :meth:`evaluate`).  Returns the sums per member (partial where stopped) and (M,) whether a row
        was stopped.

        The members run one after the other, so a row's bound for member k is what is left of it after
        members 0..k-1: the objective (any robust mode) is at least the weighted mean of the members'
        objectives, each >= 0, so member k stops once sum_{j<k} w_j f_j + w_k f_k(so far) > bound; the
        per-axis rule caps the weighted mean RMS the same way; travel is capped on every member (the
        envelope is the max); a row stopped on one member stops at the first step of the next."""
        if self.cancel is not None and self.cancel():
            raise _Cancelled
        y = self.to_physical(z)
        m = y.shape[0]
        vec = np.ascontiguousarray(y[:, :12])
        cfgs = self._configs(y)
        on = ~np.isnan(bound)
        slack = 1.0 + CUT_SLACK
        emc = self.objective == "emc"
        b = np.where(on & np.isfinite(bound), bound * slack + CUT_SLACK, np.inf)
        dead = np.zeros(m, dtype=bool)
        if rules:  # a closed-form rule is broken: stopped at the first step
            dead = np.any(np.concatenate(rules, axis=1) > 0, axis=1) & on
        f_acc = np.zeros(m)
        rms_acc = np.zeros((m, 6))
        cap = self._rms_cap
        out: list[BatchSums] = []
        for k, (u, wk, n_k, den) in enumerate(zip(self.member_u, self.member_weights, self.member_n,
                                                    self.member_denom, strict=True)):
            # finite sentinels: the kernel is compiled with fastmath "ninf" (no infinities in its arithmetic)
            cuts = np.full((m, CUT_SIZE), _NO_CUT)
            cuts[:, 1:7] = 0.0
            if emc and wk > 0:
                left = (b - f_acc) / wk
                cuts[:, 0] = np.where(on & np.isfinite(left), left, _NO_CUT)
                cuts[on, 1:7] = self.weights / den
            cuts[on, 7:13] = self.margin * self.limits * slack
            if cap is not None and wk > 0:
                room = (cap * slack - rms_acc) / wk  # (M, 6): what this member's RMS may still add
                q = np.where(room > 0, room * room * max(n_k, 1), -1.0)
                cuts[on, 13:19] = np.where(np.isfinite(cap), q, _NO_CUT)[on]
            cuts[dead, 0] = -1.0  # E_MC >= 0 > -1: stops at the first step
            cuts[dead, 1:7] = 1.0
            key = -(k + 1) * 100000 - m  # one buffer per member and batch size (the sums are views of it)
            if key not in self._out_cache:
                self._out_cache[key] = np.empty((m, N_SUMS))
            sk, stopped = drive_batch_cut(u, vec, cfgs, cuts, self._out_cache[key])
            dead |= stopped > 0
            if emc:
                f_acc += wk * emc_of(sk, den, self.weights)
            rms_acc += wk * np.sqrt(sk.sq_error / max(n_k, 1))
            run = int(np.sum(np.where(stopped > 0, stopped, n_k + self.sim_tail)))
            self.stopped_steps += run
            self.steps += run
            self.full_steps += m * (n_k + self.sim_tail)
            out.append(sk)
        self.evaluations += m * len(self.member_u)
        return out, dead

    def _evaluate_members(self, z: FloatArray, bound: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """:meth:`evaluate` over the members (a family, or one trajectory through an executor); the
        cut-off (``bound``) only in this process (no executor)."""
        rules = self._rule_constraints(z)
        if bound is not None:
            sums, dead = self._sums_cut(z, bound, rules)
        else:
            sums, dead = self.member_sums(z), None
        f = robust_objective(self.member_objectives(z, sums, None if dead is None else ~dead), self.member_weights,
                             self.robust, self.cvar_level)
        feas = [constraints_of(s, self.limits, self.margin, self.tolerance, self.operational, self.legs)
                for s in sums]
        cons = [np.maximum.reduce(feas)]
        if self._rms_cap is not None:
            keep = np.isfinite(self._rms_cap)
            rms = sum(wk * np.sqrt(s.sq_error[:, keep] / max(n, 1))
                      for wk, s, n in zip(self.member_weights, sums, self.member_n, strict=True))
            cons.append(np.asarray(rms) / self._rms_cap[keep] - 1.0)
        cons += rules
        return f, np.concatenate(cons, axis=1)

    def _perceived(self, z: FloatArray, k: int = 0, rows: npt.NDArray[np.bool_] | None = None) -> FloatArray:
        """(M,) perceived-motion error on member ``k``: each candidate driven with its histories (the
        batch kernel keeps sums only), then the vestibular models on its error (motioncore.perception).
        For a family this loops over the members: K x the cost of one trajectory, in this process."""
        if k not in self._pdenoms:
            self._pdenoms[k] = perceived_denominators(self.member_u[k], 1.0 / self.sim.rate_hz, self.perception)
        out = np.full(z.shape[0], np.inf)  # a row cut off (``rows`` False) is infeasible: no value needed
        for i in range(z.shape[0]):
            if rows is not None and not rows[i]:
                continue
            res = drive(self.member_trajs[k], self.params_of(z[i:i + 1], "candidate", ""), self.sim)
            out[i] = perceived_error(res.desired, res.produced, 1.0 / self.sim.rate_hz, self.weights,
                                     self.perception, denom=self._pdenoms[k], felt=False).error
        return out

    def params_of(self, z: FloatArray, name: str, notes: str) -> ParameterSet:
        y = self.to_physical(z)[0]
        ps = ParameterSet.from_vector(y[:12], name=name, notes=notes)
        tilt: dict[str, dict[str, float]] = {}
        init = list(self.sim.initial_position_m)
        has_init = False
        for j, dm in enumerate(self.dims[12:], start=12):
            if dm.kind == "tilt":
                tilt.setdefault(dm.axis, {})[dm.field] = float(y[j])
            else:
                init[dm.cfg_index] = float(y[j])
                has_init = True
        return replace(ps, tilt=tilt, initial_position_m=(init[0], init[1], init[2]) if has_init else None)

    def at_bounds(self, z: FloatArray) -> tuple[str, ...]:
        zz = np.clip(np.asarray(z, dtype=np.float64).ravel(), 0.0, 1.0)
        return tuple(nm for nm, v in zip(self.names, zz, strict=True)
                     if v <= AT_BOUND_FRACTION or v >= 1.0 - AT_BOUND_FRACTION)


def _members_of(traj: Trajectory | Sequence[Trajectory]) -> list[Trajectory]:
    """The trajectory, or the family's members, as a list; clear errors for an empty or mixed sequence."""
    if isinstance(traj, Trajectory):
        return [traj]
    if isinstance(traj, (str, bytes)) or not isinstance(traj, Sequence):
        raise TypeError(f"traj must be a Trajectory or a sequence of Trajectory, got {type(traj).__name__}")
    members = list(traj)
    if not members:
        raise ValueError("traj: an empty sequence of trajectories (a family needs at least one member)")
    for i, m in enumerate(members):
        if not isinstance(m, Trajectory):
            raise TypeError(f"traj[{i}] must be a Trajectory, got {type(m).__name__}")
    return members


def _violation(c: FloatArray) -> FloatArray:
    return np.asarray(np.sum(np.maximum(c, 0.0), axis=-1), dtype=np.float64)


def _better(f1: FloatArray, v1: FloatArray, f2: FloatArray, v2: FloatArray) -> npt.NDArray[np.bool_]:
    """Deb's rules, elementwise: is (f1, v1) better than (f2, v2)?"""
    return np.where((v1 <= 0) & (v2 <= 0), f1 < f2, np.where((v1 <= 0) | (v2 <= 0), v1 <= 0, v1 < v2))


def _rank_key(f: FloatArray, v: FloatArray) -> FloatArray:
    """Sort key realising Deb's rules: feasible by f, then infeasible by violation."""
    big = np.max(np.abs(f[np.isfinite(f)]), initial=1.0) + 1.0
    return np.asarray(np.where(v <= 0, f, big * (1.0 + v) + big), dtype=np.float64)


