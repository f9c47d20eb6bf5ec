from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from fastapi import APIRouter

from ..concurrency import run_light
from ..models import Health
from ..state import StateDep

router = APIRouter(tags=["health"])

try:
    VERSION = version("motiontune")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    VERSION = "0.0.0"


@router.get("/health", response_model=Health)
async def health(st: StateDep) -> Health:
    n = await run_light(st.store.count_trajectories)  # never queued behind drives
    return Health(version=VERSION, trajectories=n, jobs_ready=st.jobs is not None and st.jobs.ready,
                  dask_scheduler=st.settings.dask_scheduler is not None)
