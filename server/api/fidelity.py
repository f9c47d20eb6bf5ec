from __future__ import annotations

from functools import lru_cache
from typing import Any

from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from motioncore import fidelity

router = APIRouter(tags=["fidelity"])

ZETA = 0.7


@lru_cache(maxsize=1)
def _regions() -> dict[str, Any]:
    out: dict[str, Any] = dict(fidelity.regions(zeta=ZETA))
    out["zeta"] = ZETA
    return out


@router.get("/fidelity/regions")
async def regions() -> dict[str, Any]:
    """Boundary curves in (Omega [rad/s], G) space: ``{translation|rotation: {high|medium: {omega, gain,
    omega_max}}, zeta}``; "high" is the high/medium boundary, "medium" the medium/low one."""
    return await run_in_threadpool(_regions)
