"""Trajectory groups: CRUD and the per-member evaluation of one parameter set."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query
from starlette.concurrency import run_in_threadpool

from motioncore.reports import group_report

from ..concurrency import run_heavy
from ..groups import add_group, put_group
from ..models import GroupBody, GroupEvaluate, GroupPublic
from ..state import StateDep
from ._route import JsonRoute

router = APIRouter(prefix="/groups", tags=["groups"], route_class=JsonRoute)


def _members(body: GroupBody) -> list[dict[str, Any]]:
    return [m.model_dump() for m in body.members]


@router.get("", response_model=list[GroupPublic])
async def list_groups(st: StateDep) -> list[dict[str, Any]]:
    return await run_in_threadpool(st.store.list_groups)


@router.post("", status_code=201, response_model=GroupPublic,
             responses={409: {"description": "a group of that name exists"},
                        422: {"description": "no members, all held out, an unknown or repeated trajectory"}})
async def create_group(st: StateDep, body: GroupBody) -> dict[str, Any]:
    gid = await run_in_threadpool(add_group, st.store, body.name, body.description, _members(body))
    return await run_in_threadpool(st.store.get_group, gid)


@router.get("/{gid}", response_model=GroupPublic)
async def get_group(st: StateDep, gid: str) -> dict[str, Any]:
    return await run_in_threadpool(st.store.get_group, gid)


@router.put("/{gid}", response_model=GroupPublic, responses={409: {"description": "another group has that name"}})
async def replace_group(st: StateDep, gid: str, body: GroupBody) -> dict[str, Any]:
    await run_in_threadpool(put_group, st.store, gid, body.name, body.description, _members(body))
    return await run_in_threadpool(st.store.get_group, gid)


@router.delete("/{gid}", status_code=204)
async def delete_group(st: StateDep, gid: str,
                       with_trajectories: Annotated[bool, Query(description="also delete the members that are in "
                                                                            "no other group")] = False) -> None:
    gone = await run_in_threadpool(st.store.delete_group, gid, with_trajectories)
    for tid in gone:
        st.services.trajectories.forget(tid)


@router.post("/{gid}/evaluate")
async def evaluate_group(st: StateDep, gid: str, body: GroupEvaluate) -> dict[str, Any]:
    """Drive every member with one parameter set: per-member emc, rms, travel, travel_tail, max_travel,
    feasible, held_out; the weighted mean over the tuning members (``mean``), ``worst_emc``, ``feasible``
    (all tuning members) and ``held_out_feasible``."""
    req = body.model_dump()

    def run() -> dict[str, Any]:
        g = st.store.get_group(gid)
        params = st.services.parameter_set(req["params"])
        sim = st.services.simulator(req.get("simulator"))
        weights = st.services.weights(req.get("weights"))
        trajs = [st.services.trajectories.get(m["trajectory"]) for m in g["members"]]
        try:
            out = group_report(g["members"], trajs, params, sim, weights, float(req["margin"]))
        except ValueError as e:  # the set's tilt / initial position do not fit this simulator
            from ..apierror import ApiInvalid

            raise ApiInvalid(f"params: {e}") from None
        out["group"] = {"id": g["id"], "name": g["name"]}
        return out

    return await run_heavy(run)
