"""``/api/live``: the server's one live session (server/live/hub.py), for the dashboard's Live tab.

The input and the output were named when the server started (``serve --live-input --live-output``);
no route takes an address.  The writes (engage, park, switch, record) are state changes: they pass the
same-origin check and, on a server with a token, the token check like every write.  ``GET /api/live``
and its event stream are the watch: on a server with a token they are also open without it (GET only),
so a second browser can watch a flight but cannot engage, switch or record without the token.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Any, Literal

import msgspec
from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field
from sse_starlette import EventSourceResponse, ServerSentEvent
from starlette.concurrency import run_in_threadpool

from ..apierror import ApiBusy, ApiConflict
from ..errors import valid_name
from ..models import Ref
from ..state import AppState, StateDep
from ._route import JsonRoute

router = APIRouter(prefix="/live", tags=["live"], route_class=JsonRoute)

WATCH_PATHS = frozenset({"/api/live", "/api/live/events"})
"""Read-only live routes a browser without the token may GET (the watch)."""


class LiveEngage(BaseModel):
    model_config = ConfigDict(extra="forbid")
    params: Ref = Field(description="the parameter set to fly (an id or a section 4 object)")
    slot: Literal["a", "b"] = Field(default="a", description="which of the page's sets it is (for the traces)")


class LiveSwitch(BaseModel):
    model_config = ConfigDict(extra="forbid")
    params: Ref = Field(description="the set to move the running drive to, bumpless (docs/live.md)")
    slot: Literal["a", "b"] = "b"


class LiveRecord(BaseModel):
    model_config = ConfigDict(extra="forbid")
    on: bool
    name: str | None = Field(default=None, max_length=200, description="the trajectory's name (on: true)")


def _hub(st: AppState) -> Any:
    hub = getattr(st, "live", None)
    if hub is None:
        raise ApiBusy("no live session on this server: start it with `motiontune serve --live-input URL "
                      "--live-output URL` (docs/live.md)", status=404)
    return hub


def _conflict(fn: Any, *a: Any) -> Any:
    try:
        return fn(*a)
    except RuntimeError as e:
        raise ApiConflict(str(e)) from None


@router.get("")
async def live_state(st: StateDep) -> dict[str, Any]:
    """Whether this server has a live session, its input and output (fixed at start) and its state now."""
    hub = getattr(st, "live", None)
    if hub is None:
        return {"configured": False}
    return {"configured": True, "config": hub.config_public(), "state": hub.snapshot()}


@router.get("/events", response_class=EventSourceResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "events 'frame': {state, samples, events} at about 30 Hz"}})
async def live_events(st: StateDep, history: bool = True) -> EventSourceResponse:
    """Server-Sent Events ``frame``: the state, the samples taken since the last frame (SI, heave as A+g)
    and the events (state changes, guard, switches, records) since the last frame.  A client that
    cannot keep up gets fewer, larger frames; the loop never waits for it.  ``history``: the first
    frame carries the last 30 s."""
    hub = _hub(st)
    from ..live.hub import FRAME_HZ

    async def stream() -> AsyncIterator[ServerSentEvent]:
        seq = 0 if history else hub.seq
        eid = 0 if history else hub.n_events
        last_frame = -1
        while True:
            if hub.frames != last_frame:
                last_frame = hub.frames
                seq, samples = hub.samples_after(seq)
                events = hub.events_after(eid)
                if events:
                    eid = events[-1]["id"]
                body = {"state": hub.snapshot(), "samples": samples, "events": events}
                yield ServerSentEvent(msgspec.json.encode(body).decode(), event="frame")
            await asyncio.sleep(1.0 / FRAME_HZ)

    return EventSourceResponse(stream(), ping=15)


@router.post("/engage")
async def live_engage(st: StateDep, body: LiveEngage) -> dict[str, Any]:
    """Start the live session with ``params`` (409 while one runs); it engages the base when the base
    is ready and the input is fresh, and parks by itself when the input is lost."""
    hub = _hub(st)
    params = await run_in_threadpool(st.services.parameter_set, body.params)
    return await run_in_threadpool(_conflict, hub.engage, params, body.slot)


@router.post("/park")
async def live_park(st: StateDep) -> dict[str, Any]:
    """Wash out to neutral and park (a recording in progress is stored first)."""
    return await run_in_threadpool(_hub(st).park)


@router.post("/switch")
async def live_switch(st: StateDep, body: LiveSwitch) -> dict[str, Any]:
    """Move the running drive to ``params`` at the next tick, bumpless (409 when nothing runs)."""
    hub = _hub(st)
    params = await run_in_threadpool(st.services.parameter_set, body.params)
    return await run_in_threadpool(_conflict, hub.switch, params, body.slot)


@router.post("/record")
async def live_record(st: StateDep, body: LiveRecord) -> dict[str, Any]:
    """``on: true`` starts recording the drive's input; ``on: false`` stores it as a trajectory (named
    ``name``, its file name saying the adapter and address) and answers its metadata."""
    hub = _hub(st)
    if body.on:
        name = valid_name((body.name or "").strip() or "live flight", "name")
        return await run_in_threadpool(_conflict, hub.record_start, name)
    return {"recorded": await run_in_threadpool(_conflict, hub.record_stop), "state": hub.snapshot()}
