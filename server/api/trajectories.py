from __future__ import annotations

import sqlite3
from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Query, UploadFile
from fastapi.responses import StreamingResponse
from starlette.background import BackgroundTask
from starlette.concurrency import run_in_threadpool

from motioncore.trajectory import MAX_BYTES

from ..apierror import ApiInvalid
from ..concurrency import run_heavy
from ..errors import valid_name
from ..memory import drop_frames, release_memory
from ..models import TrajectoryDetail, TrajectoryPublic
from ..services import ROUND_DECIMALS, parse_mapping, parse_upload
from ..state import StateDep
from ..streaming import json_stream
from ._route import JsonRoute

router = APIRouter(tags=["trajectories"], route_class=JsonRoute)

UPLOAD_BODY_LIMIT = MAX_BYTES + 5 * 1024 * 1024
"""Whole multipart body (the file plus the form overhead)."""


def _spooled_size(f: Any) -> int:
    f.seek(0, 2)
    size = int(f.tell())
    f.seek(0)
    return size


@router.get("/trajectories", response_model=list[TrajectoryPublic])
async def list_trajectories(st: StateDep) -> list[dict[str, Any]]:
    return [m.to_dict() for m in await run_in_threadpool(st.store.list_trajectories)]


@router.post("/trajectories", status_code=201, response_model=TrajectoryPublic,
             responses={413: {"description": "file larger than 50 MB"}, 422: {"description": "invalid trajectory"}})
async def upload_trajectory(st: StateDep, file: Annotated[UploadFile, File(description="trajectory CSV")],
                            name: Annotated[str | None, Form(max_length=200)] = None,
                            mapping: Annotated[str | None, Form(max_length=100_000,
                                               description="preset (jsbsim, flightgear) or mapping JSON")] = None,
                            ) -> dict[str, Any]:
    """Upload a canonical CSV (or a foreign log with ``mapping``); nothing is stored if it fails.  A
    name already shown by a stored trajectory gets a number: ``shuttle (2)``."""
    # the multipart parser has already spooled the file (to disk past 1 MB): measure it there and hand
    # the file object to the parser, which reads it in blocks — no copy of the upload in memory
    size = await run_in_threadpool(_spooled_size, file.file)
    if size > MAX_BYTES:
        raise ApiInvalid(f"the file is larger than {MAX_BYTES // 2**20} MB (fix: decimate it or split it)", status=413)
    data = file.file
    filename = (file.filename or "upload.csv")[-255:]
    stem = filename.rsplit("/", 1)[-1].rsplit("\\", 1)[-1]
    stem = stem[: -len(".csv")] if stem.lower().endswith(".csv") else stem
    nm = (name or "").strip() or stem or "trajectory"
    valid_name(nm, "name" if (name or "").strip() else "name (taken from the file name; give name)")
    mp = parse_mapping(mapping)
    nm = await run_in_threadpool(_name_apart, st.store, nm)
    traj: Any = None
    fault: BaseException | None = None
    try:
        traj = await run_in_threadpool(parse_upload, data, nm, mp, max_accel_g=st.settings.max_accel_g,
                                       max_angular_accel_deg_s2=st.settings.max_angular_accel_deg_s2)
        meta = await run_in_threadpool(st.store.add_trajectory, traj, filename)
    except (sqlite3.Error, OSError) as e:  # a store fault after the parse: the store's frames hold the arrays
        fault = drop_frames(e)  # (its handler logs the message only)
    finally:
        traj = None  # nor does this frame, when a traceback keeps it
        await run_in_threadpool(release_memory)  # the parse's pages go back to the OS, accepted or not
    if fault is not None:
        raise fault
    return meta.to_dict()


def _name_apart(store: Any, name: str) -> str:
    """``name``, or when a stored trajectory is already shown under it (the same file uploaded again)
    the first free ``name (2)``, ``name (3)``, ...: two trajectories never read the same in a list."""
    taken = {m.name for m in store.list_trajectories()}
    if name not in taken:
        return name
    k = 2
    while f"{name} ({k})" in taken:
        k += 1
    return f"{name} ({k})"


@router.get("/trajectories/{tid}", response_model=TrajectoryDetail)
async def get_trajectory(st: StateDep, tid: str,
                         max_points: Annotated[int, Query(ge=10, le=2_000_000)] = 2000) -> dict[str, Any]:
    """Metadata plus the desired channels (SI), min/max-decimated to at most ``max_points``.

    Streamed: the series are encoded a chunk at a time, never as Python lists of the whole series."""
    out = await run_heavy(st.services.trajectory_series_arrays, tid, max_points)
    return StreamingResponse(json_stream(out, ROUND_DECIMALS), media_type="application/json",  # type: ignore[return-value]
                             background=BackgroundTask(release_memory))  # pages back to the OS once sent


@router.delete("/trajectories/{tid}", status_code=204)
async def delete_trajectory(st: StateDep, tid: str) -> None:
    await run_in_threadpool(st.store.delete_trajectory, tid)
    st.services.trajectories.forget(tid)
