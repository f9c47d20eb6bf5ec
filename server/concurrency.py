"""Thread limiters, so heavy work never starves the event loop or the light routes.

``run_heavy`` (the drive, the viewer scene, full-series reads): at most ``HEAVY_THREADS`` at once
(1 by default, ``MOTIONTUNE_HEAVY_THREADS`` to change it: the drive kernel and the encoding hold the
GIL, so more threads only fight over it and slow the event loop — measured with bench/bench_load.py
on 2 cores, 50 drive clients: 1 thread 43 drives/s and /api/health p95 46 ms, 2 threads 48 drives/s
but health p95 157 ms), queued in their own limiter rather than in
anyio's shared default one, so ``/api/health`` and the other quick routes always find a thread
(``run_light``: their own limiter, never behind 50 drives).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

import anyio.to_thread
from anyio import CapacityLimiter

__all__ = ["run_heavy", "run_light", "HEAVY_THREADS"]

T = TypeVar("T")

HEAVY_THREADS = int(os.environ.get("MOTIONTUNE_HEAVY_THREADS", "0") or 0) or 1
LIGHT_THREADS = 8
_limiters: dict[str, CapacityLimiter] = {}


def _limiter(name: str, n: int) -> CapacityLimiter:
    lim = _limiters.get(name)
    if lim is None:
        lim = _limiters[name] = CapacityLimiter(n)
    return lim


async def run_heavy(fn: Callable[..., T], *args: Any) -> T:
    return await anyio.to_thread.run_sync(fn, *args, limiter=_limiter("heavy", HEAVY_THREADS))


async def run_light(fn: Callable[..., T], *args: Any) -> T:
    return await anyio.to_thread.run_sync(fn, *args, limiter=_limiter("light", LIGHT_THREADS))
