"""Memory bounds of the server's own state (issue: hardening, "memory returns to idle")."""

from __future__ import annotations

import numpy as np
import pytest

import motioncore as mc
from server.memory import configure_allocator, release_memory
from server.services import TrajectoryCache
from server.store import NotFound


class _Store:
    """A store that makes trajectories of a given length on demand and counts loads."""

    def __init__(self, rows: dict[str, int]) -> None:
        self.rows = rows
        self.loads = 0

    def load_trajectory(self, tid: str) -> mc.Trajectory:
        if tid not in self.rows:
            raise NotFound(tid)
        self.loads += 1
        n = self.rows[tid]
        a = np.zeros((n, 6))
        a[:, 2] = -9.80665
        return mc.Trajectory(time=np.arange(n) * 0.01, accel=a, name=tid)


MB = 2**20
ROW = 7 * 8  # time + six channels, float64


def test_trajectory_cache_is_bounded_by_bytes_not_count() -> None:
    n = (10 * MB) // ROW  # ~10 MB each
    store = _Store({f"t{i}": n for i in range(8)})
    cache = TrajectoryCache(store, size=16, max_bytes=35 * MB)  # type: ignore[arg-type]
    for i in range(8):
        cache.get(f"t{i}")
    assert cache.nbytes <= 35 * MB
    assert cache.nbytes >= 29 * MB  # it still keeps what fits (three of them)
    loads = store.loads
    cache.get("t7")  # the most recent is kept
    assert store.loads == loads
    cache.get("t0")  # the oldest was evicted
    assert store.loads == loads + 1


def test_a_trajectory_larger_than_the_budget_is_served_but_not_kept() -> None:
    store = _Store({"big": (20 * MB) // ROW, "small": 100})
    cache = TrajectoryCache(store, max_bytes=10 * MB)  # type: ignore[arg-type]
    cache.get("small")
    assert cache.get("big").n == (20 * MB) // ROW
    assert cache.nbytes < MB
    cache.get("small")
    assert store.loads == 2  # small stayed cached, big was not


def test_allocator_controls_apply_on_glibc() -> None:
    import platform

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("malloc_trim/mallopt are glibc's")
    assert configure_allocator() is True
    release_memory()  # must not raise


def test_a_one_off_read_uses_the_cache_but_does_not_fill_it() -> None:
    store = _Store({"t": 1000})
    cache = TrajectoryCache(store)  # type: ignore[arg-type]
    cache.get("t", keep=False)
    assert cache.nbytes == 0 and store.loads == 1
    cache.get("t")
    cache.get("t", keep=False)
    assert store.loads == 2 and cache.nbytes > 0
