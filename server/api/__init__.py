"""HTTP routes, one module per resource; every route is thin and delegates to services/jobs."""

from __future__ import annotations

from fastapi import APIRouter

from . import (
    drive,
    fidelity,
    groups,
    health,
    jobs,
    live,
    omct,
    parameter_sets,
    simulators,
    trajectories,
    viewer,
)

__all__ = ["api_router"]

api_router = APIRouter(prefix="/api")
for _m in (health, trajectories, groups, parameter_sets, simulators, drive, omct, fidelity, jobs, viewer, live):
    api_router.include_router(_m.router)
