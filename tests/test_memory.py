"""Memory bounds of the server's own state (issue: hardening, "memory returns to idle")."""

from __future__ import annotations

import numpy as np
import pytest
from mt_testutil import timeout_factor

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


# --------------------------------------------------------------------------------------------
# a real server: a large upload refused after the whole parse gives its memory back


def _rss_mb(pid: int) -> float:
    for line in open(f"/proc/{pid}/status"):  # noqa: SIM115
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def _steady_rss_mb(pid: int, timeout_s: float = 20.0) -> float:
    import time

    deadline = time.monotonic() + timeout_s * timeout_factor()   # a ceiling, scaled by the load
    prev = _rss_mb(pid)
    while time.monotonic() < deadline:
        time.sleep(1.0)
        now = _rss_mb(pid)
        if abs(now - prev) < 2.0:
            return now
        prev = now
    return prev


def test_refused_large_upload_returns_its_memory(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A ~47 MB CSV whose last row puts it past 4 h is read whole before it is refused (422); three such
    refusals in a row must leave the server near its idle RSS (it grew ~125 MB a refusal when the error's
    context kept the parser's frames, and their arrays, in a reference cycle)."""
    import sys
    import time

    if not sys.platform.startswith("linux"):
        pytest.skip("reads RSS from /proc")
    import httpx
    from mt_server import HEADER, ServerProcess, csv_bytes

    big = tmp_path / "too_long.csv"
    n = 1_850_001  # 100 Hz: 18,500 s, past the 4 h limit only at the end
    with open(big, "w") as f:
        f.write(HEADER)
        np.savetxt(f, np.arange(n) / 100.0, fmt="%.2f,0,0,-32.174,0,0,0")
    size_mb = big.stat().st_size / MB
    assert 40 < size_mb < 50
    srv = ServerProcess(tmp_path / "data").start()
    try:
        assert srv.proc is not None
        pid = srv.proc.pid
        with httpx.Client(base_url=srv.url, timeout=300) as c:
            deadline = time.monotonic() + 240 * timeout_factor()  # the job workers warm up first (their start is not idle)
            while not c.get("/api/health").json().get("jobs_ready"):
                assert time.monotonic() < deadline, "the job workers did not get ready"
                time.sleep(0.2)
            # warm the upload and refusal paths (lazy imports count as idle, not as held memory)
            assert c.post("/api/trajectories", files={"file": ("ok.csv", csv_bytes(), "text/csv")}).status_code == 201
            assert c.post("/api/trajectories", files={"file": ("bad.csv", csv_bytes()[:200], "text/csv")}
                          ).status_code == 422
            idle = _steady_rss_mb(pid)
            after = []
            for _ in range(3):
                with open(big, "rb") as fh:
                    r = c.post("/api/trajectories", files={"file": ("too_long.csv", fh, "text/csv")})
                assert r.status_code == 422, r.text
                assert "longer than 4 h" in r.json()["detail"]
                after.append(_steady_rss_mb(pid))
            names = [t["name"] for t in c.get("/api/trajectories").json()]
            assert "too_long" not in names  # nothing stored
        print(f"idle {idle:.0f} MB, after each refusal {[round(a) for a in after]} MB (upload {size_mb:.1f} MB)")
        # back within 10 % of idle (the target), and no growth from one refusal to the next
        assert after[-1] <= idle * 1.10, (idle, after)
        assert after[-1] - after[0] < 0.25 * size_mb, (idle, after)
    finally:
        srv.stop()
