"""Thread limiters, so heavy work never starves the event loop or the light routes.

``run_heavy`` (the drive, the viewer scene, full-series reads): at most ``HEAVY_THREADS`` at once
(1 by default, ``Settings.heavy_threads`` / ``MOTIONTUNE_HEAVY_THREADS`` to change it, set by ``create_app``: the drive kernel and the encoding hold the
GIL, so more threads only fight over it and slow the event loop — measured with bench/bench_load.py
on 2 cores, 50 drive clients: 1 thread 43 drives/s and /api/health p95 46 ms, 2 threads 48 drives/s
but health p95 157 ms), queued in their own limiter rather than in
anyio's shared default one, so ``/api/health`` and the other quick routes always find a thread
(``run_light``: their own limiter, never behind 50 drives).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import anyio.to_thread
from anyio import CapacityLimiter

__all__ = ["run_heavy", "run_light", "configure_heavy_threads", "heavy_threads"]

T = TypeVar("T")

_heavy = [1]
LIGHT_THREADS = 8
_limiters: dict[str, CapacityLimiter] = {}


def _limiter(name: str, n: int) -> CapacityLimiter:
    lim = _limiters.get(name)
    if lim is None:
        lim = _limiters[name] = CapacityLimiter(n)
    return lim


def configure_heavy_threads(n: int) -> None:
    """The heavy pool's size (the app's ``Settings.heavy_threads``); a pool already made is resized."""
    if n < 1:
        raise ValueError(f"heavy threads: 1 or more, got {n}")
    _heavy[0] = n
    if "heavy" in _limiters:
        _limiters["heavy"].total_tokens = n


def heavy_threads() -> int:
    return _heavy[0]


async def run_heavy(fn: Callable[..., T], *args: Any) -> T:
    return await anyio.to_thread.run_sync(fn, *args, limiter=_limiter("heavy", _heavy[0]))


async def run_light(fn: Callable[..., T], *args: Any) -> T:
    return await anyio.to_thread.run_sync(fn, *args, limiter=_limiter("light", LIGHT_THREADS))
