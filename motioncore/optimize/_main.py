"""The entry point :func:`optimize`: validates, builds the :class:`Problem`, runs the stages, assembles the result."""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import fidelity
from ..drive import SumsExecutor, drive
from ..metrics import (
    Metrics,
    evaluate,
)
from ..options import OptimizeOptions
from ..params import ParameterSet, Simulator, parse_weights
from ..trajectory import Trajectory
from ..units import AXES, ROTATIONAL
from ._de import _global
from ._local import _last_c, _local, _polish, distinct_candidates
from ._problem import (
    _LOCAL_MAXITER,
    _LOCAL_OPTION_KEYS,
    Bounds,
    CancelFn,
    Problem,
    ProgressFn,
    _better,
    _Cancelled,
    _members_of,
    _rank_key,
    _violation,
)
from ._result import OptimizationResult, Status, _package_version, trajectory_hash
from ._robust import check_robust, combine_metrics, member_weights_of, robust_objective

FloatArray = npt.NDArray[np.float64]


def optimize(
    traj: Trajectory | Sequence[Trajectory],
    sim: Simulator,
    start: ParameterSet | None = None,
    weights: Mapping[str, float] | str | FloatArray | None = None,
    options: OptimizeOptions | None = None,
    **kwargs: Any,
) -> OptimizationResult:
    """Find the parameter set minimising E_MC under the constraints (see :func:`_optimize_once` for the
    parameters).

    Travel comes before cues. When keep_cues is in force and no set within the travel limits keeps every
    axis' K at ``cue_floor`` x the start set's (a start set that overruns its travel by far, where half its
    K cannot fit), the search is run again with the rule off: the result is the best set within travel,
    ``rules.keep_cues`` says that the rule was relaxed and why, and ``cues_lost`` names the axes below the
    floor. A feasible start always keeps the rule (it satisfies it), so this only happens from an
    infeasible start.
    """
    field_names = set(OptimizeOptions.__dataclass_fields__)
    overrides = {k: kwargs.pop(k) for k in list(kwargs) if k in field_names}
    base = options if options is not None else OptimizeOptions()
    opts = base.replace(**overrides) if overrides else base
    first = _optimize_once(traj, sim, start, weights, opts, **kwargs)
    if not (opts.keep_cues and first.status == "infeasible"):
        return first
    second = _optimize_once(traj, sim, start, weights, opts.replace(keep_cues=False), **kwargs)
    if not second.feasible:
        return first
    rules = dict(second.rules)
    rules["keep_cues"] = {**first.rules["keep_cues"], "active": False, "relaxed": True,
                          "why": ("no set within the travel limits keeps K >= "
                                  f"{opts.cue_floor:g} x the start set's on every axis "
                                  f"({first.message}); the rule was relaxed: travel before cues")}
    message = second.message + "; keep_cues relaxed (no set within travel keeps every cue)"
    return replace(second, rules=rules, message=message, options=first.options,
                   evaluations=first.evaluations + second.evaluations,
                   iterations=first.iterations + second.iterations, wall_s=first.wall_s + second.wall_s)


def _optimize_once(
    traj: Trajectory | Sequence[Trajectory],
    sim: Simulator,
    start: ParameterSet | None = None,
    weights: Mapping[str, float] | str | FloatArray | None = None,
    options: OptimizeOptions | None = None,
    *,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
    bounds: Bounds | None = None,
    command: str = "motioncore.optimize",
    reference: ParameterSet | None = None,
    member_weights: Sequence[float] | None = None,
    member_names: Sequence[str] | None = None,
    executor: SumsExecutor | None = None,
    local_options: Mapping[str, float] | None = None,
    **overrides: Any,
) -> OptimizationResult:
    """Find the parameter set minimising E_MC under the constraints (package docstring).

    Parameters
    ----------
    traj, sim : trajectory and simulator (its limiter mode, settling tail and neutral tolerance are
        used as they are; ``vms`` ships in ``optimizer`` mode, position limiting off, as in the paper)
    start : starting set (default: the paper's illustrative G = 0.75, Omega = 0.3); its tilt /
        initial-position extras, if any, apply over ``sim``
    weights : E_MC weights (default the paper's)
    options : :class:`motioncore.options.OptimizeOptions` (margin, seed, method, population, the
        convergence criterion, the rules: per-axis no-worse, min fidelity, keep_cues / cue_floor,
        objective, robust mode); default ``OptimizeOptions()``.  ``overrides`` are its fields given
        as keywords (``optimize(tr, sim, margin=0.85, seed=2)``), applied over ``options`` and
        validated the same way; any other keyword is refused by name.
    progress : called with {iteration, evaluations, best_emc, worst_constraint, fraction, final}
    cancel : polled before every batch; when it returns True the best so far is returned with
        status "cancelled"
    bounds : search bounds (:class:`Bounds`)
    command : recorded in the result's provenance
    reference : the set the per-axis rule and keep_cues compare with (and whose feasibility at the
        margin decides the per-axis rule's default); default ``start``.  A warm start from another
        optimum (the margin sweep of :mod:`motioncore.tradeoff`) keeps the user's set as the reference.
    member_weights, member_names : for a family (``traj`` a sequence of trajectories, docs/robust.md):
        (K,) weights (>= 0, not all zero, default equal; normalised) of the objective and of the
        per-axis rule's mean RMS, and the names of the per-member report
    executor : runs the batch kernel's tasks (one per member per batch), e.g. a Dask executor
        (:class:`~motioncore.drive.SumsExecutor`); default in this process, member after member
    local_options : the local method's trust-constr settings over its defaults (keys ``maxiter``,
        ``initial_tr_radius``, ``initial_barrier_parameter``, ``barrier_tol``); the margin sweep's
        warm starts need a smaller barrier.

    For a family the constraints hold on every member, ``metrics`` / ``start_metrics`` are the
    members' envelope (:func:`combine_metrics`), ``members`` the per-member report and ``robust``
    the mode and the combined objective.  One trajectory gives ``members`` = [].
    """
    opts = (options if options is not None else OptimizeOptions()).replace(**overrides) if overrides else (
        options if options is not None else OptimizeOptions())
    margin, seed, method, objective = opts.margin, opts.seed, opts.method, opts.objective
    population, generations, polish = opts.population, opts.generations, opts.polish
    tune_tilt, tune_initial_position = opts.tune_tilt, opts.tune_initial_position
    no_worse, no_worse_tolerance = opts.no_worse, opts.no_worse_tolerance
    robust, cvar_level = opts.robust, opts.cvar_level
    t0 = time.perf_counter()
    family = not isinstance(traj, Trajectory)
    members = _members_of(traj)
    check_robust(robust, cvar_level)
    mw = member_weights_of(member_weights, len(members))
    names = [m.name for m in members] if member_names is None else [str(n) for n in member_names]
    if len(names) != len(members):
        raise ValueError(f"member_names: {len(names)} names for {len(members)} trajectories")
    local_opts = dict(local_options or {})
    bad_opts = set(local_opts) - set(_LOCAL_OPTION_KEYS)
    if bad_opts:
        raise ValueError(f"local_options: unknown key(s) {sorted(bad_opts)}; allowed {list(_LOCAL_OPTION_KEYS)}")
    w = np.asarray(weights, dtype=np.float64) if isinstance(weights, np.ndarray) else parse_weights(weights)
    b = bounds or Bounds()
    start = start or ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")
    levels = opts.min_fidelity_map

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
        reason = "on for the requested axes"
    rules: dict[str, Any] = {
        "no_worse": {"active": bool(rule_axes), "axes": rule_axes, "tolerance": no_worse_tolerance,
                     "reason": reason},
        "min_fidelity": levels, "margin": margin, "settling_tail_s": sim.settling_tail_s,
        "neutral_tolerance": sim.neutral_tolerance, "tune_tilt": tune_tilt,
        "tune_initial_position": tune_initial_position, "objective": objective,
        "perception": opts.perception_config.otolith_model if objective == "perceived" else None,
    }
    if family:
        rules["robust"] = {"mode": robust, "cvar_level": cvar_level, "members": len(members),
                           "weights": [float(x) for x in mw]}

    prob = Problem(traj, sim, w, margin, b, tune_tilt, tune_initial_position, cancel, objective=objective,
                   perception=opts.perception_config, robust=robust, cvar_level=cvar_level, member_weights=member_weights, executor=executor)
    if rule_axes:
        prob.add_no_worse(ref_metrics.rms, rule_axes, no_worse_tolerance)
    if levels:
        prob.add_min_fidelity(levels)
    cue_ref = reference if reference is not None else start
    k_start = _sinacori(cue_ref, sim.damping)
    if opts.keep_cues:
        prob.add_keep_cues(np.array([k_start[a]["k"] for a in AXES]), opts.cue_floor)
    rules["keep_cues"] = {
        "active": opts.keep_cues, "cue_floor": opts.cue_floor,
        "reason": ("on (default): per axis Sinacori K = |H(j1)| >= cue_floor x the "
                   f"{'reference' if reference is not None else 'start'} set's K") if opts.keep_cues
        else "off (requested)",
        "k_start": {a: k_start[a]["k"] for a in AXES},
        "k_floor": {a: opts.cue_floor * k_start[a]["k"] for a in AXES}}
    rules["constraints"] = list(prob.constraint_names)
    rules["parameters"] = list(prob.names)

    history: list[dict[str, Any]] = []
    state = {"best_f": math.inf, "best_v": math.inf, "worst": math.inf}
    z_start = prob.to_normalised(prob.physical_of(start))[0]
    best_z = z_start.copy()
    iteration = 0
    total_iters = ((min(generations, 150) + (17 if polish else 0)) if method == "global"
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
    convergence: dict[str, Any] = {"method": method}
    try:
        if method == "global":
            it, why, pop, fpop, vpop = _global(prob, z_start, population, generations, np.random.default_rng(seed),
                                               consider, report, state, opts.tol, opts.stall_generations)
            iteration = it
            convergence.update(global_stop=why, generations=it, tol=opts.tol,
                               stall_generations=opts.stall_generations, generation_cap=generations)
            if why == "max_iterations":
                status = "max_iterations"
            if polish and state["best_v"] <= 0:
                starts = distinct_candidates(pop, fpop, vpop, best_z, opts.polish_starts)[1:]
                z_new, f_new, c_new, rounds, infos = _polish(prob, best_z, state["best_f"], starts)
                consider(z_new[None, :], np.array([f_new]), c_new[None, :])
                convergence["polish"] = infos
                report(iteration + rounds)
        else:
            it, ok = _local(prob, z_start, consider, report, options=local_opts)
            iteration = it
            convergence.update(local_kkt=ok, iterations=it)
            if not ok:
                status = "max_iterations"
    except _Cancelled:
        status = "cancelled"
    convergence["drive_steps"] = prob.steps
    if prob.full_steps:
        convergence["cut_off"] = {"steps_full": prob.full_steps, "steps_run": prob.stopped_steps,
                                  "saved": 1.0 - prob.stopped_steps / prob.full_steps}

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
    cues = _sinacori(params, sim.damping)
    for a in AXES:
        cues[a]["k_start"] = k_start[a]["k"]
        cues[a]["k_ratio"] = cues[a]["k"] / k_start[a]["k"] if k_start[a]["k"] > 0 else math.inf
    # relative slack 1e-9: a result on the floor (the rule active) is not a lost cue
    cues_lost = tuple(a for a in AXES if cues[a]["k"] < opts.cue_floor * k_start[a]["k"] * (1.0 - 1e-9))
    if cues_lost:
        message += f"; cues lost (K below {opts.cue_floor:g} x the start set's): {', '.join(cues_lost)}"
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
                              robust=robust_info, cues_lost=cues_lost, cues=cues, options=opts.to_dict(),
                              convergence=convergence)


def _sinacori(ps: ParameterSet, zeta: float) -> dict[str, dict[str, Any]]:
    """Per axis where (G, Omega) lands on the Sinacori chart: K = |H(j1)|, P (deg) and the class."""
    out: dict[str, dict[str, Any]] = {}
    for a, g, w in zip(AXES, ps.gains, ps.washouts, strict=True):
        k, ph = fidelity.gain_phase(float(g), float(w), zeta)
        kind = "rotation" if a in ROTATIONAL else "translation"
        out[a] = {"k": float(k), "p_deg": float(ph), "class": fidelity.classify_kp(k, ph, kind)}
    return out


