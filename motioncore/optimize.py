"""Constrained selection of the motion parameters: the paper's twelve, plus residual tilt and cab start.

Problem (Bilimoria & Reardon 2015, Eq. 4-5, and docs/optimizer.md)::

    minimise   E_MC(G_surge..G_yaw, Omega_surge..Omega_yaw [, tilt low-pass, max tilt] [, x0])
    subject to max_t |x_i(t)| <= margin * x_max,i over the run AND over the settling tail
               |x_i(end of tail)| <= neutral_tolerance * x_max,i
               optionally, per axis: RMS_i <= RMS_i(start) * (1 + tol)   ("no worse than the start set")
               optionally, per axis: the (G, Omega) point in fidelity class >= X
               within bounds from physics (:class:`Bounds`)

Two methods (``method``):

* ``"global"`` (default) — differential evolution (current-to-pbest/1/bin with an archive,
  JADE-style adaptation), whole generations in one compiled batch on all cores, Deb's
  feasibility rules; then a local polish (SLSQP with batch finite differences, then a
  feasible-only compass search).  Omega and the tilt low-pass are searched on a log scale.
* ``"local"`` — the paper's own kind of method: an interior-point / trust-region constrained
  method from the start set (scipy ``minimize(method="trust-constr")``, as MATLAB's fmincon).

Every result is re-run through the full drive and evaluated; it is reported feasible only if that
run is.  Parameters ending within 1 % of their search range from a bound are listed in
``at_bounds``.  Reproducible: everything random comes from ``numpy.random.default_rng(seed)``.
Cancellation is polled before every batch.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import fidelity
from .drive import BatchSums, LocalExecutor, SumsExecutor, batch_configs, drive, drive_batch_resampled
from .drive.config import N_SUMS
from .metrics import (
    DEFAULT_FLOORS,
    SCHEMA_VERSION,
    Metrics,
    constraint_names,
    constraints_of,
    denominators,
    emc_of,
    evaluate,
    leg_limits_of,
    neutral_tolerance_of,
)
from .params import ParameterSet, Simulator, parse_weights
from .perception import DEFAULT_PERCEPTION, PerceptionConfig, perceived_denominators, perceived_error
from .trajectory import Trajectory
from .units import AXES, ROTATIONAL, TRANSLATIONAL

__all__ = ["OptimizationResult", "Bounds", "optimize", "Problem", "Status", "METHODS", "trajectory_hash",
           "ROBUST_MODES", "robust_objective", "combine_metrics"]

FloatArray = npt.NDArray[np.float64]
ProgressFn = Callable[[dict[str, Any]], None]
CancelFn = Callable[[], bool]
Status = Literal["converged", "max_iterations", "cancelled", "infeasible"]
METHODS = ("global", "local")
FIDELITY_LEVELS = ("high", "medium", "low")
_LOCAL_MAXITER = 100
_LOCAL_OPTION_KEYS = ("maxiter", "initial_tr_radius", "initial_barrier_parameter", "barrier_tol")
OBJECTIVES = ("emc", "perceived")
ROBUST_MODES = ("mean", "worst", "cvar")
"""How a family's members' E_MC combine into one objective (:func:`robust_objective`)."""
AT_BOUND_FRACTION = 0.01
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


@dataclass(frozen=True)
class OptimizationResult:
    """What :func:`optimize` found.

    params : best parameter set (feasible if ``feasible``), carrying its tilt settings and initial
        position when those were tuned, so it re-drives to the same result anywhere
    metrics / start_metrics : full-resolution metrics of the best and of the start set
    status : "converged", "max_iterations", "cancelled" or "infeasible"; message : a readable line
    at_bounds : names of parameters that ended within 1 % of their search range from a bound
    rules : the constraints that were in force (per-axis rule: on/off and why)
    evaluations : drive runs; iterations : DE generations + polish rounds (or local iterations)
    history : one dict per iteration (iteration, evaluations, best_emc, worst_constraint)
    simulator : the simulator with the result's overrides applied (what the result was driven on)
    provenance : command, seed, version, trajectory hash, simulator name
    members : for a family (``optimize`` on a sequence of trajectories), one dict per member: ``name``,
        ``emc``, ``rms`` (SI), ``travel``, ``travel_tail``, ``final_offset`` (fractions of the limits),
        ``feasible``, ``violations``, ``weight`` (normalised); ``[]`` for one trajectory
    robust : for a family, ``{"mode", "cvar_level", "objective"}`` (the combined objective of the
        result); None for one trajectory.  For a family ``metrics`` / ``start_metrics`` are the
        members' envelope (:func:`combine_metrics`)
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
    status: Status = "converged"
    method: str = "global"
    at_bounds: tuple[str, ...] = ()
    rules: dict[str, Any] = field(default_factory=dict)
    history: list[dict[str, Any]] = field(default_factory=list)
    simulator: Simulator | None = None
    provenance: dict[str, Any] = field(default_factory=dict)
    members: list[dict[str, Any]] = field(default_factory=list)
    robust: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The one JSON form (CLI output, job result, stored with the parameter set)."""
        d: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION, "status": self.status, "message": self.message,
            "feasible": self.feasible, "method": self.method, "params": self.params.to_dict(),
            "metrics": self.metrics.to_dict(), "start_metrics": self.start_metrics.to_dict(),
            "at_bounds": list(self.at_bounds), "rules": dict(self.rules), "evaluations": self.evaluations,
            "iterations": self.iterations, "wall_s": self.wall_s, "seed": self.seed, "margin": self.margin,
            "history": list(self.history), "provenance": dict(self.provenance),
            "members": [dict(m) for m in self.members],
            "robust": None if self.robust is None else dict(self.robust),
            "units": {"wall_s": "s", "margin": "fraction of the position limit",
                      "metrics": "see metrics.units"},
        }
        if self.simulator is not None:
            d["simulator"] = self.simulator.to_dict()
        return d


class _Cancelled(Exception):
    pass


def trajectory_hash(traj: Trajectory) -> str:
    """sha256 of a trajectory's samples (time and the six channels, float64), hex, first 16 digits."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(traj.time, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(traj.accel, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def _package_version() -> str:
    try:
        from importlib.metadata import version

        return version("motiontune")
    except Exception:  # noqa: BLE001 - not installed: running from a source tree
        return "unknown"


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
    p = np.degrees(np.arctan2(2 * zeta * ws, 1 - ws * ws))
    kb = 1.0 - a * np.sqrt(np.maximum(0.0, 1.0 - (p / bdeg) ** 2))
    gb = kb * np.hypot(ws * ws - 1.0, 2 * zeta * ws)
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
        self._cfg_cache: dict[int, npt.NDArray[np.void]] = {}
        self._out_cache: dict[int, FloatArray] = {}
        self._pdenoms: dict[int, FloatArray] = {}

    # constraints beyond feasibility --------------------------------------------------------
    def add_no_worse(self, start_rms: Mapping[str, float], axes: Sequence[str], tolerance: float) -> None:
        cap = np.full(6, np.inf)
        for a in axes:
            i = AXES.index(a)
            cap[i] = max(start_rms[a] * (1.0 + tolerance), 1e-12) * (1.0 + 1e-9)
        self._rms_cap = cap
        self.constraint_names += [f"no_worse.{a}" for a in AXES if math.isfinite(cap[AXES.index(a)])]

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
        return [BatchSums.from_array(r) for r in out]

    def member_objectives(self, z: FloatArray, sums: Sequence[BatchSums]) -> FloatArray:
        """(M, K) each member's objective (E_MC, or the perceived error) for the batch ``z``."""
        if self.objective == "emc":
            return np.column_stack([emc_of(s, d, self.weights) for s, d in zip(sums, self.member_denom, strict=True)])
        return np.column_stack([self._perceived(z, k) for k in range(len(self.member_u))])

    def evaluate(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        z = np.atleast_2d(z)
        if self.family or self.executor is not None:
            return self._evaluate_members(z)
        s = self.sums(z)
        f = emc_of(s, self.denom, self.weights) if self.objective == "emc" else self._perceived(z)
        cons = [constraints_of(s, self.limits, self.margin, self.tolerance, self.operational, self.legs)]
        if self._rms_cap is not None:
            keep = np.isfinite(self._rms_cap)
            rms = np.sqrt(s.sq_error[:, keep] / max(self.n, 1))
            cons.append(rms / self._rms_cap[keep] - 1.0)
        if self._fid:
            y = self.to_physical(z)
            for i, kind, lev in self._fid:
                cons.append(_fidelity_violation(y[:, i], y[:, 6 + i], kind, lev, self.sim.damping)[:, None])
        return f, np.concatenate(cons, axis=1)

    def _evaluate_members(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`evaluate` over the members (a family, or one trajectory through an executor)."""
        sums = self.member_sums(z)
        f = robust_objective(self.member_objectives(z, sums), self.member_weights, self.robust, self.cvar_level)
        feas = [constraints_of(s, self.limits, self.margin, self.tolerance, self.operational, self.legs)
                for s in sums]
        cons = [np.maximum.reduce(feas)]
        if self._rms_cap is not None:
            keep = np.isfinite(self._rms_cap)
            rms = sum(wk * np.sqrt(s.sq_error[:, keep] / max(n, 1))
                      for wk, s, n in zip(self.member_weights, sums, self.member_n, strict=True))
            cons.append(np.asarray(rms) / self._rms_cap[keep] - 1.0)
        if self._fid:
            y = self.to_physical(z)
            for i, kind, lev in self._fid:
                cons.append(_fidelity_violation(y[:, i], y[:, 6 + i], kind, lev, self.sim.damping)[:, None])
        return f, np.concatenate(cons, axis=1)

    def _perceived(self, z: FloatArray, k: int = 0) -> FloatArray:
        """(M,) perceived-motion error on member ``k``: each candidate driven with its histories (the
        batch kernel keeps sums only), then the vestibular models on its error (motioncore.perception).
        For a family this loops over the members: K x the cost of one trajectory, in this process."""
        if k not in self._pdenoms:
            self._pdenoms[k] = perceived_denominators(self.member_u[k], 1.0 / self.sim.rate_hz, self.perception)
        out = np.empty(z.shape[0])
        for i in range(z.shape[0]):
            res = drive(self.member_trajs[k], self.params_of(z[i:i + 1], "candidate", ""), self.sim)
            out[i] = perceived_error(res.desired, res.produced, 1.0 / self.sim.rate_hz, self.weights,
                                     self.perception, denom=self._pdenoms[k]).error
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


def member_weights_of(weights: Sequence[float] | None, k: int) -> FloatArray:
    """(k,) normalised member weights (default equal); a clear error for a wrong length or value."""
    if weights is None:
        return np.full(k, 1.0 / k)
    w = np.asarray(list(weights), dtype=np.float64)
    if w.ndim != 1 or w.size != k:
        raise ValueError(f"member_weights: {w.size} weights for {k} trajectories (one per trajectory)")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not np.sum(w) > 0:
        raise ValueError("member_weights must be finite, >= 0 and not all zero")
    return np.asarray(w / np.sum(w), dtype=np.float64)


def check_robust(mode: str, cvar_level: float) -> None:
    """Clear errors for an unknown robust mode or a CVaR level outside (0, 1)."""
    if mode not in ROBUST_MODES:
        raise ValueError(f"robust must be one of {ROBUST_MODES}, got {mode!r}")
    if not (isinstance(cvar_level, (int, float)) and math.isfinite(cvar_level) and 0 < cvar_level < 1):
        raise ValueError(f"cvar_level must be in (0, 1) (e.g. 0.8: the mean of the worst 20 %), got {cvar_level!r}")


def robust_objective(values: FloatArray, weights: FloatArray, mode: str = "mean",
                     cvar_level: float = 0.8) -> FloatArray:
    """Combine per-member objectives (M, K) (or (K,)) into (M,) (or a 0-d array), members weighted by
    ``weights`` (K,) summing to 1.

    * ``"mean"``: sum_k w_k f_k.
    * ``"worst"``: max over the members of weight > 0.
    * ``"cvar"``: the conditional value at risk at ``cvar_level`` = alpha: the weighted mean of the
      worst (1 - alpha) share of the members' weight, the boundary member counted with the part of
      its weight that falls inside the share (Rockafellar & Uryasev's discrete form).  With 10 equal
      members and alpha = 0.8 it is the mean of the worst two; with 8 and 0.8, (worst + 0.6 x second) / 1.6.
      mean <= cvar <= worst always; alpha -> 0 gives the mean, alpha -> 1 the worst.
    """
    check_robust(mode, cvar_level)
    f = np.asarray(values, dtype=np.float64)
    one = f.ndim == 1
    f = np.atleast_2d(f)
    w = np.asarray(weights, dtype=np.float64)
    if f.shape[1] != w.size:
        raise ValueError(f"robust_objective: {f.shape[1]} member values but {w.size} weights")
    if f.shape[1] == 1:
        out = f[:, 0]    # one member: its own value, whatever the mode (no rounding)
    elif mode == "mean":
        out = f @ w
    elif mode == "worst":
        out = np.max(np.where(w > 0, f, -np.inf), axis=1)
    else:
        beta = 1.0 - cvar_level
        order = np.argsort(-f, axis=1, kind="stable")
        fs = np.take_along_axis(f, order, axis=1)
        ws = w[order]
        before = np.cumsum(ws, axis=1) - ws
        share = np.clip(beta - before, 0.0, ws)
        out = np.sum(share * fs, axis=1) / beta
    out = np.asarray(out, dtype=np.float64)
    return np.asarray(out[0]) if one else out


def combine_metrics(members: Sequence[Metrics], weights: FloatArray, objective: float,
                    names: Sequence[str] | None = None) -> Metrics:
    """The members' envelope as one :class:`Metrics`: ``emc`` = the robust ``objective``; ``rms`` and
    ``normalized`` the weighted means per axis; ``travel``, ``travel_tail``, ``final_offset`` the max
    over the members; feasible only if every member is (violations prefixed with the member's name,
    or its number); ``legs`` those of the member whose binding leg is used most (plus its ``member``)."""
    first = members[0]

    def wmean(key: str) -> dict[str, float]:
        return {a: float(sum(wk * getattr(m, key)[a] for wk, m in zip(weights, members, strict=True)))
                for a in getattr(first, key)}

    def envelope(key: str) -> dict[str, float]:
        return {a: float(max(getattr(m, key)[a] for m in members)) for a in getattr(first, key)}

    label = list(names) if names is not None else [f"member {i + 1}" for i in range(len(members))]
    violations = tuple(f"{label[i]}: {v}" for i, m in enumerate(members) for v in m.violations)
    legs = None
    if first.legs is not None:
        i = int(np.argmax([float((m.legs or {})["binding"]["use"]) for m in members]))
        legs = {**(members[i].legs or {}), "member": i + 1}
    return replace(first, emc=float(objective), rms=wmean("rms"), normalized=wmean("normalized"),
                   travel=envelope("travel"), travel_tail=envelope("travel_tail"),
                   final_offset=envelope("final_offset"), feasible=all(m.feasible for m in members),
                   violations=violations,
                   position_limited={a: any(m.position_limited.get(a, False) for m in members)
                                     for a in first.position_limited},
                   legs=legs, perceived=None)


# ---------------------------------------------------------------------------------------------
def optimize(
    traj: Trajectory | Sequence[Trajectory],
    sim: Simulator,
    start: ParameterSet | None = None,
    weights: Mapping[str, float] | str | FloatArray | None = None,
    margin: float = 1.0,
    seed: int = 0,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
    extended: bool | None = None,
    bounds: Bounds | None = None,
    population: int = 40,
    generations: int = 60,
    polish: bool = True,
    *,
    tune_tilt: bool = True,
    tune_initial_position: bool = False,
    no_worse: bool | Sequence[str] | None = None,
    no_worse_tolerance: float = 0.0,
    min_fidelity: Mapping[str, str] | None = None,
    method: str = "global",
    command: str = "motioncore.optimize",
    reference: ParameterSet | None = None,
    objective: str = "emc",
    robust: str = "mean",
    cvar_level: float = 0.8,
    member_weights: Sequence[float] | None = None,
    member_names: Sequence[str] | None = None,
    executor: SumsExecutor | None = None,
    local_options: Mapping[str, float] | None = None,
) -> OptimizationResult:
    """Find the parameter set minimising E_MC under the constraints (module docstring).

    Parameters
    ----------
    traj, sim : trajectory and simulator (its limiter mode, settling tail and neutral tolerance are
        used as they are; ``vms`` ships in ``optimizer`` mode, position limiting off, as in the paper)
    start : starting set (default: the paper's illustrative G = 0.75, Omega = 0.3); its tilt /
        initial-position extras, if any, apply over ``sim``
    weights : E_MC weights (default the paper's); margin : travel fraction allowed (1.0 paper, 0.85
        in practice), over the run and the settling tail
    seed : random seed (recorded; same seed, same answer)
    progress : called with {iteration, evaluations, best_emc, worst_constraint, fraction, final}
    cancel : polled before every batch; when it returns True the best so far is returned with
        status "cancelled"
    tune_tilt : also tune each horizontal axis' residual-tilt low-pass frequency and maximum tilt
        (default on; ``extended`` is the old name and, when given, overrides it)
    tune_initial_position : also tune the cab's initial position per translational axis
    no_worse : per-axis "no worse than the start set" (RMS <= start x (1 + no_worse_tolerance)):
        None (default) = on for every axis when the start set is feasible at ``margin``, off
        otherwise; True = every axis; False = off; a list of axis names = those axes
    min_fidelity : per axis, the least fidelity class allowed for its (G, Omega) point,
        e.g. {"surge": "medium"}
    method : "global" (differential evolution + polish) or "local" (trust-constr from the start)
    command : recorded in the result's provenance
    reference : the set the per-axis rule compares with (and whose feasibility at ``margin``
        decides its default); default ``start``.  A warm start from another optimum (the margin
        sweep of :mod:`motioncore.tradeoff`) keeps the user's set as the reference.
    objective : "emc" (the paper's E_MC, default) or "perceived" (the same form on the signals the
        vestibular models sense, :mod:`motioncore.perception`); the constraints are the same.  The
        perceived objective drives each candidate with its histories: about 3x the cost per candidate.
        For a family it loops over the members in this process (K x slower; not through ``executor``).

    Robust tuning over a family (docs/robust.md): ``traj`` a sequence of trajectories (the same task
    flown differently) tunes one set for all of them.

    robust : "mean" (weighted mean of the members' E_MC, default), "worst" (the max) or "cvar" (the
        weighted mean of the worst 1 - ``cvar_level`` share of the members, :func:`robust_objective`)
    cvar_level : in (0, 1), default 0.8 (the worst 20 %)
    member_weights : (K,) >= 0, not all zero, default equal; normalised.  They weight the objective
        and the per-axis rule's mean RMS; feasibility is required on every member whatever its weight
    member_names : (K,) names for the per-member report (default the trajectories' names)
    executor : runs the batch kernel's tasks (one per member per batch), e.g. a Dask executor
        (:class:`~motioncore.drive.SumsExecutor`); default in this process, member after member

    The constraints (travel or leg space over each run and its settling tail, end offset) hold on
    every member; the per-axis "no worse than start" rule compares the members' mean RMS per axis
    with the start set's.  ``metrics`` / ``start_metrics`` are then the members' envelope
    (:func:`combine_metrics`), ``members`` the per-member report and ``robust`` the mode and the
    combined objective.  One trajectory gives exactly the result it always did (``members`` = []).
    local_options : the local method's trust-constr settings over its defaults (keys ``maxiter``,
        ``initial_tr_radius``, ``initial_barrier_parameter``, ``barrier_tol``); a warm start near
        an optimum (the margin sweep of :mod:`motioncore.tradeoff`) needs a smaller barrier.
    """
    t0 = time.perf_counter()
    if not (0 < margin <= 1.0):
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    family = not isinstance(traj, Trajectory)
    members = _members_of(traj)
    check_robust(robust, cvar_level)
    mw = member_weights_of(member_weights, len(members))
    names = [m.name for m in members] if member_names is None else [str(n) for n in member_names]
    if len(names) != len(members):
        raise ValueError(f"member_names: {len(names)} names for {len(members)} trajectories")
    if population < 8:
        raise ValueError("population must be at least 8")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not (math.isfinite(no_worse_tolerance) and no_worse_tolerance >= 0):
        raise ValueError(f"no_worse_tolerance must be >= 0, got {no_worse_tolerance}")
    if extended is not None:
        tune_tilt = bool(extended)
    local_opts = dict(local_options or {})
    bad_opts = set(local_opts) - set(_LOCAL_OPTION_KEYS)
    if bad_opts:
        raise ValueError(f"local_options: unknown key(s) {sorted(bad_opts)}; allowed {list(_LOCAL_OPTION_KEYS)}")
    w = np.asarray(weights, dtype=np.float64) if isinstance(weights, np.ndarray) else parse_weights(weights)
    b = bounds or Bounds()
    start = start or ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")
    levels = dict(min_fidelity or {})
    for a, lev in levels.items():
        if a not in AXES:
            raise ValueError(f"min_fidelity: unknown axis {a!r}; axes are {', '.join(AXES)}")
        if lev not in FIDELITY_LEVELS:
            raise ValueError(f"min_fidelity.{a} must be one of {FIDELITY_LEVELS}, got {lev!r}")

    def metrics_on_members(ps: ParameterSet) -> tuple[Metrics, list[Metrics], Simulator]:
        """Full-resolution metrics of ``ps``: one trajectory's own, or a family's envelope and members'."""
        runs = [drive(m, ps, sim) for m in members]
        each = [evaluate(r, w, margin) for r in runs]
        if not family:
            return each[0], each, runs[0].simulator
        obj = float(robust_objective(np.array([m.emc for m in each]), mw, robust, cvar_level))
        return combine_metrics(each, mw, obj, names), each, runs[0].simulator

    start_metrics, start_each, _ = metrics_on_members(start)
    ref_metrics = start_metrics if reference is None else metrics_on_members(reference)[0]
    # the per-axis rule ----------------------------------------------------------------------
    if no_worse is None:
        rule_axes: list[str] = list(AXES) if ref_metrics.feasible else []
        who = "start" if reference is None else "reference"
        reason = (f"default: on, the {who} set is feasible at this margin" if ref_metrics.feasible else
                  f"default: off, the {who} set is not feasible at this margin ("
                  + "; ".join(ref_metrics.violations[:3]) + ")")
    elif no_worse is True:
        rule_axes, reason = list(AXES), "on (requested)"
    elif no_worse is False:
        rule_axes, reason = [], "off (requested)"
    else:
        rule_axes = list(no_worse)
        for a in rule_axes:
            if a not in AXES:
                raise ValueError(f"no_worse: unknown axis {a!r}; axes are {', '.join(AXES)}")
        reason = "on for the requested axes"
    rules: dict[str, Any] = {
        "no_worse": {"active": bool(rule_axes), "axes": rule_axes, "tolerance": no_worse_tolerance,
                     "reason": reason},
        "min_fidelity": levels, "margin": margin, "settling_tail_s": sim.settling_tail_s,
        "neutral_tolerance": sim.neutral_tolerance, "tune_tilt": tune_tilt,
        "tune_initial_position": tune_initial_position, "objective": objective,
    }
    if family:
        rules["robust"] = {"mode": robust, "cvar_level": cvar_level, "members": len(members),
                           "weights": [float(x) for x in mw]}

    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    prob = Problem(traj, sim, w, margin, b, tune_tilt, tune_initial_position, cancel, objective=objective,
                   robust=robust, cvar_level=cvar_level, member_weights=member_weights, executor=executor)
    if rule_axes:
        prob.add_no_worse(ref_metrics.rms, rule_axes, no_worse_tolerance)
    if levels:
        prob.add_min_fidelity(levels)
    rules["constraints"] = list(prob.constraint_names)
    rules["parameters"] = list(prob.names)

    history: list[dict[str, Any]] = []
    state = {"best_f": math.inf, "best_v": math.inf, "worst": math.inf}
    z_start = prob.to_normalised(prob.physical_of(start))[0]
    best_z = z_start.copy()
    iteration = 0
    total_iters = ((generations + (17 if polish else 0)) if method == "global"
                   else int(local_opts.get("maxiter", _LOCAL_MAXITER)))

    def report(it: int | None = None, final: bool = False) -> None:
        nonlocal iteration
        if it is not None:
            iteration = it
        worst = float("nan") if not math.isfinite(state["best_v"]) else state["worst"]
        item = {"iteration": iteration, "evaluations": prob.evaluations, "best_emc": float(state["best_f"]),
                "worst_constraint": worst, "fraction": min(1.0, iteration / total_iters), "final": final}
        history.append({k: item[k] for k in ("iteration", "evaluations", "best_emc", "worst_constraint")})
        if progress is not None:
            progress(item)

    def consider(z: FloatArray, f: FloatArray, c: FloatArray) -> None:
        nonlocal best_z
        v = _violation(c)
        i = int(np.argmin(_rank_key(f, v)))
        if _better(f[i:i + 1], v[i:i + 1], np.array([state["best_f"]]), np.array([state["best_v"]]))[0]:
            best_z = z[i].copy()
            state["best_f"], state["best_v"], state["worst"] = float(f[i]), float(v[i]), float(np.max(c[i]))

    status: Status = "converged"
    try:
        if method == "global":
            it, hit_cap = _global(prob, z_start, population, generations, np.random.default_rng(seed),
                                         consider, report, state)
            iteration = it
            if hit_cap:
                status = "max_iterations"
            if polish and state["best_v"] <= 0:
                z_new, f_new, c_new, rounds = _polish(prob, best_z, state["best_f"])
                consider(z_new[None, :], np.array([f_new]), c_new[None, :])
                report(iteration + rounds)
        else:
            it, ok = _local(prob, z_start, consider, report, options=local_opts)
            iteration = it
            if not ok:
                status = "max_iterations"
    except _Cancelled:
        status = "cancelled"

    params = prob.params_of(best_z, name="optimized",
                            notes=f"motiontune optimize ({method}): seed {seed}, margin {margin:g}, "
                                  f"{prob.evaluations} evaluations")
    final, final_each, final_sim = metrics_on_members(params)
    if status == "cancelled":
        message = ("cancelled" if state["best_v"] <= 0 else "cancelled before a feasible set was found")
    elif state["best_v"] > 0:
        status = "infeasible"
        viol = [nm for nm, cv in zip(prob.constraint_names, _last_c(prob, best_z), strict=True) if cv > 0]
        message = (f"no feasible set found (closest: worst constraint {state['worst']:+.3f}; violated: "
                   f"{', '.join(viol[:6])})")
    elif not final.feasible:
        status = "infeasible"
        message = "the best set was feasible in the batch run but not when re-run; reported infeasible"
    else:
        message = "converged" if status == "converged" else "stopped at the iteration limit"
    at_b = prob.at_bounds(best_z)
    if at_b:
        message += f"; at a search bound: {', '.join(at_b)}"
    report(final=True)
    hashes = [trajectory_hash(m) for m in members]
    provenance = {"command": command, "seed": seed, "version": _package_version(),
                  "trajectory": members[0].name if not family else "family: " + ", ".join(names),
                  "trajectory_hash": hashes[0] if not family else
                  hashlib.sha256(",".join(hashes).encode()).hexdigest()[:16],
                  "simulator": sim.name,
                  "method": method, "start": start.name, "margin": margin, "objective": objective}
    if reference is not None:
        provenance["reference"] = reference.name
    member_report: list[dict[str, Any]] = []
    robust_info: dict[str, Any] | None = None
    if family:
        provenance.update({"trajectories": names, "trajectory_hashes": hashes, "robust": robust,
                           "cvar_level": cvar_level})
        member_report = [{"name": nm, "emc": m.emc, "rms": dict(m.rms), "travel": dict(m.travel),
                          "travel_tail": dict(m.travel_tail), "final_offset": dict(m.final_offset),
                          "feasible": m.feasible, "violations": list(m.violations), "weight": float(wk),
                          "start_emc": s0.emc, "start_feasible": s0.feasible}
                         for nm, m, s0, wk in zip(names, final_each, start_each, mw, strict=True)]
        robust_info = {"mode": robust, "cvar_level": cvar_level, "objective": final.emc,
                       "start_objective": start_metrics.emc}
    params = replace(params, provenance=provenance)
    return OptimizationResult(params=params, metrics=final, start_metrics=start_metrics,
                              evaluations=prob.evaluations, iterations=iteration,
                              wall_s=time.perf_counter() - t0, seed=seed,
                              feasible=final.feasible and status != "infeasible", message=message, margin=margin,
                              status=status, method=method, at_bounds=at_b, rules=rules, history=history,
                              simulator=final_sim, provenance=provenance, members=member_report,
                              robust=robust_info)


def _last_c(prob: Problem, z: FloatArray) -> FloatArray:
    saved = prob.cancel
    prob.cancel = None
    try:
        return np.asarray(prob.evaluate(z[None, :])[1][0], dtype=np.float64)
    finally:
        prob.cancel = saved


def _global(prob: Problem, z_start: FloatArray, population: int, generations: int, rng: np.random.Generator,
            consider: Callable[[FloatArray, FloatArray, FloatArray], None], report: Callable[[int], None],
            state: dict[str, float]) -> tuple[int, bool]:
    """JADE-like DE (current-to-pbest/1/bin, archive, adaptive F and CR).  Returns (iterations, hit the cap)."""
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
    stall = 0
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
        ft, ct = prob.evaluate(trial)
        vt = _violation(ct)
        win = _better(ft, vt, f, v) | ((ft == f) & (vt == v))
        before = state["best_f"]
        consider(trial, ft, ct)
        if np.any(win):
            archive = np.vstack([archive, pop[win]])[-population:]
            s_cr, s_f = cr[win], fs[win]
            mu_cr = 0.9 * mu_cr + 0.1 * float(np.mean(s_cr))
            mu_f = 0.9 * mu_f + 0.1 * float(np.sum(s_f ** 2) / max(np.sum(s_f), 1e-12))
            pop[win], f[win], v[win] = trial[win], ft[win], vt[win]
        report(gen)
        # stop when the population has collapsed onto the best feasible value
        if state["best_v"] <= 0 and before - state["best_f"] <= 1e-6 * max(1.0, abs(state["best_f"])):
            stall += 1
        else:
            stall = 0
        feas = v <= 0
        if state["best_v"] <= 0 and stall >= 8 and np.sum(feas) > population // 2 and (
                np.ptp(f[feas]) <= 1e-4 * max(1.0, abs(state["best_f"]))):
            return gen, False
    return gen, True


def _fd(prob: Problem, h: float = 1e-4) -> Callable[[FloatArray], tuple[float, FloatArray, FloatArray, FloatArray]]:
    """Objective, constraints and their forward-difference gradients from one batch of 1 + d drives."""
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

    return fg


def _polish(prob: Problem, z0: FloatArray, f0: float) -> tuple[FloatArray, float, FloatArray, int]:
    """SLSQP with batch finite differences, then a feasible-only compass search.  Returns (z, f, c, rounds)."""
    from scipy.optimize import minimize

    d = prob.dim
    fg = _fd(prob)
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
        cand = np.clip(np.vstack([best_z + delta * np.eye(d), best_z - delta * np.eye(d)]), 0.0, 1.0)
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
    f0, c0, _, _ = fg(z0)
    consider(z0[None, :], np.array([f0]), c0[None, :])
    its = [0]

    def cb(xk: FloatArray, *args: Any) -> bool:
        its[0] += 1
        fk, ck, _gf, _gc = fg(xk)
        consider(np.asarray(xk)[None, :], np.array([fk]), ck[None, :])
        report(its[0])
        return False

    res = minimize(lambda z: fg(z)[0], z0, jac=lambda z: fg(z)[2], method="trust-constr",
                   bounds=SBounds(np.zeros(d), np.ones(d)),
                   constraints=[NonlinearConstraint(lambda z: fg(z)[1], -np.inf, 0.0, jac=lambda z: fg(z)[3])],
                   callback=cb, options=opts)
    zr = np.clip(res.x, 0.0, 1.0)
    f, c = prob.evaluate(zr[None, :])
    consider(zr[None, :], f, c)
    return its[0], bool(res.status in (1, 2))
