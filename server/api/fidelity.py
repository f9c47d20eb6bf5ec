from __future__ import annotations

from functools import lru_cache
from typing import Any

from fastapi import APIRouter, Query
from starlette.concurrency import run_in_threadpool

from motioncore import fidelity

from ..state import StateDep

router = APIRouter(tags=["fidelity"])

ZETA = 0.7
"""The washout damping used when no simulator is named (both shipped simulators use it too)."""


@lru_cache(maxsize=8)
def _regions(zeta: float) -> dict[str, Any]:
    out: dict[str, Any] = dict(fidelity.regions(zeta=zeta))
    out["zeta"] = zeta
    return out


@router.get("/fidelity/regions")
async def regions(st: StateDep, simulator: str | None = Query(
        default=None, description="simulator id or name: its washout damping ζ shapes the curves "
                                  "(default ζ = 0.7)")) -> dict[str, Any]:
    """Boundary curves in (Omega [rad/s], G) space: ``{translation|rotation: {high|medium: {omega, gain,
    omega_max}}, zeta, simulator}``; "high" is the high/medium boundary, "medium" the medium/low one.
    The same ζ classifies the points in ``/api/drive``'s ``fidelity``."""
    zeta = ZETA
    if simulator is not None:
        sim = await run_in_threadpool(st.services.simulator, simulator)
        zeta = float(sim.damping)
    out = dict(await run_in_threadpool(_regions, zeta))
    out["simulator"] = simulator
    return out
