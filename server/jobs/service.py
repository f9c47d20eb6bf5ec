"""What the routes and the app call for jobs: a job request validated into the worker's payload,
its submission (new or re-run), the result saved as a parameter set, and the manager's start.

Synchronous and possibly slow (store reads, a trajectory's arrays): routes call it through
``run_in_threadpool``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import motioncore as mc

from ..apierror import ApiInvalid
from ..models import JobCreate
from ..services import Services
from ..store import Store
from .manager import JobManager

if TYPE_CHECKING:
    from ..settings import Settings

__all__ = ["job_payload", "submit_request", "save_job_result", "start_manager"]


def job_payload(services: Services, req: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(request as recorded, payload for the worker) of a job request; validates references."""
    kind = str(req.get("kind", "optimize"))
    request = {k: v for k, v in req.items() if v is not None}
    if kind == "sleep":
        return request, {"duration_s": float(req.get("duration_s") or 1.0)}
    if req.get("group") and kind != "optimize":
        raise ApiInvalid(f"group: only an optimize job tunes a group (a {kind} job takes a trajectory)")
    if bool(req.get("trajectory")) == bool(req.get("group")):
        raise ApiInvalid("trajectory, group: give exactly one (a trajectory id, or a group id for a robust set)")
    if not req.get("group"):
        request = {k: v for k, v in request.items() if k not in ("robust", "cvar_level")}
        traj = services.trajectories.get(str(req["trajectory"]))
        targets: dict[str, Any] = {"time": traj.time, "accel": traj.accel, "name": traj.name}
    else:
        targets = _group_targets(services, str(req["group"]))
    sim = services.simulator(req.get("simulator"))
    start = services.parameter_set(req["start"], "start") if req.get("start") is not None else None
    services.weights(req.get("weights"))
    if start is not None:
        try:
            start.apply(sim)
        except ValueError as e:
            raise ApiInvalid(f"start: {e}") from None
    try:
        opts = JobCreate.model_validate({k: v for k, v in req.items() if k != "rerun_of"}).optimize_options()
    except ValueError as e:  # pydantic's ValidationError is a ValueError too
        raise ApiInvalid(f"options: {e}") from None
    if not req.get("group"):
        opts = opts.replace(robust="mean", cvar_level=0.8)  # one trajectory: no family to combine
    summary = {k: (v.get("name", "inline") if isinstance(v, Mapping) and k in ("start", "simulator") else v)
               for k, v in request.items() if k not in ("kind", "name")}
    payload = {
        **targets,
        "simulator": sim.to_dict(), "start": start.to_dict() if start is not None else None,
        "weights": req.get("weights"), "options": opts.to_dict(),
        "command": json.dumps(summary, sort_keys=True, separators=(",", ":")),
    }
    if kind == "tradeoff":
        payload.update(_tradeoff_payload(req))
    return request, payload


def _group_targets(services: Services, gid: str) -> dict[str, Any]:
    """A group job's payload part: the tuning members' arrays, names and weights, and the held-out ones."""
    from ..store import NotFound

    try:
        g = services.store.get_group(gid)
    except NotFound as e:
        raise e.at("group") from None

    def arrays(m: Mapping[str, Any]) -> dict[str, Any]:
        t = services.trajectories.get(str(m["trajectory"]), keep=False)
        return {"time": t.time, "accel": t.accel, "name": str(m["name"]), "trajectory": str(m["trajectory"]),
                "weight": float(m["weight"])}

    return {"group": {"id": g["id"], "name": g["name"]}, "name": g["name"],
            "members": [arrays(m) for m in g["members"] if not m["held_out"]],
            "held_out": [arrays(m) for m in g["members"] if m["held_out"]]}


def _tradeoff_payload(req: Mapping[str, Any]) -> dict[str, Any]:
    """A tradeoff job's own fields: the margins (list or start:stop:step) and the per-axis rule
    (true: where the start set fits each margin, as the optimiser; false: off)."""
    from motioncore.tradeoff import parse_margins

    spec = req.get("margins")
    try:
        margins = parse_margins("0.6:1.0:0.05" if spec is None else spec)
    except (ValueError, TypeError) as e:
        raise ApiInvalid(str(e) if str(e).startswith("margins") else f"margins: {e}") from None
    if req.get("method") not in (None, "global"):
        raise ApiInvalid("method: a tradeoff job sets the method per margin (global, then local warm starts)")
    return {"margins": margins, "per_axis": "optimizer" if req.get("per_axis", True) else "off"}


def submit_request(jobs: JobManager, services: Services, req: Mapping[str, Any], rerun_of: str | None = None) -> str:
    """Validate a job request (``JobCreate`` as a dict) and queue it; returns the new job's id.
    ``rerun_of`` (the id of the job it repeats) is recorded in the new job's request."""
    request, payload = job_payload(services, req)
    if rerun_of is not None:
        request["rerun_of"] = rerun_of
    return jobs.submit(str(req.get("kind", "optimize")), request, payload)


def save_job_result(store: Store, job_id: str, kind: str, request: Mapping[str, Any],
                    result: dict[str, Any]) -> dict[str, Any]:
    """When an optimise job is done, its best set becomes a stored parameter set — if it is feasible.

    The result is the core's ``OptimizationResult.to_dict()``; this adds ``parameter_set_id`` (the
    stored set's id, or null when nothing was saved: an ``infeasible`` result).  The stored set
    carries the result's tilt / initial position, ``schema_version`` and ``provenance``.
    Cancelled jobs never get here (nothing is saved for them).
    """
    if kind != "optimize" or "params" not in result:
        return result
    result = dict(result)
    if result.get("status") == "infeasible" or not result.get("feasible", False):
        result["parameter_set_id"] = None
        return result
    target = request.get("group") or request.get("trajectory") or "trajectory"
    name = request.get("name") or f"optimized-{target}-{job_id}"
    ps = mc.ParameterSet.from_dict(result["params"])
    emc = result.get("metrics", {}).get("emc")
    notes = (f"optimised by job {job_id} ({result.get('method', 'global')}): seed {result.get('seed')}, "
             f"margin {request.get('margin', 1.0)}, E_MC {emc}; {result.get('message', '')}").strip()
    ps = dataclasses.replace(ps, name=str(name), notes=notes)
    meta = {k: result[k] for k in ("schema_version", "provenance") if result.get(k) is not None}
    result["parameter_set_id"] = store.add_parameter_set(ps, origin="optimizer", meta=meta)
    return result


def start_manager(store: Store, settings: Settings) -> JobManager:
    """The app's job manager (bounds from ``settings``; a finished optimisation's set saved to ``store``),
    started: with ``settings.warm_up`` its workers are spawned and warmed in the background."""
    jobs = JobManager(store, max_running=settings.max_running, max_queued=settings.max_queued,
                      test_jobs=settings.test_jobs, on_result=functools.partial(save_job_result, store),
                      dask_scheduler=settings.dask_scheduler, dask_connect_timeout=settings.dask_connect_timeout)
    jobs.start(warm=settings.warm_up)
    return jobs
