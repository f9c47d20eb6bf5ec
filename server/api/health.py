from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from fastapi import APIRouter

from ..concurrency import run_light
from ..models import Health
from ..state import StateDep
from ..store import Store

router = APIRouter(tags=["health"])

try:
    VERSION = version("motiontune")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    VERSION = "0.0.0"


class _Count:
    """The store's trajectory count, counted again only after a write: a health probe then needs no
    thread (a thread hop is two more turns of an event loop that may be busy with large bodies)."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.value: int | None = None
        self.writes = 0
        store.on_write(self.stale)

    def stale(self) -> None:
        self.writes += 1
        self.value = None

    async def get(self) -> int:
        v = self.value
        if v is None:
            seen = self.writes
            v = await run_light(self.store.count_trajectories)  # never queued behind drives
            if self.writes == seen:  # no write while counting: the figure holds until the next one
                self.value = v
        return v


_counts: dict[int, _Count] = {}


def _count_of(store: Store) -> _Count:
    c = _counts.get(id(store))
    if c is None or c.store is not store:
        c = _counts[id(store)] = _Count(store)
    return c


@router.get("/health", response_model=Health)
async def health(st: StateDep) -> Health:
    n = await _count_of(st.store).get()
    return Health(version=VERSION, trajectories=n, jobs_ready=st.jobs is not None and st.jobs.ready,
                  dask_scheduler=st.settings.dask_scheduler is not None)
