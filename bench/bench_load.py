"""Load benchmark (issue 14): /api/health latency and drive throughput while N clients drive at once.

Starts ``motiontune serve`` from a source tree (this repository by default, or ``--tree DIR``, e.g.
a ``git worktree`` of an older commit for the "before" figure) on a free loopback port with a
temporary data dir, then for ``--seconds`` runs ``--clients`` concurrent clients each calling
``POST /api/drive`` (the seeded Shuttle trajectory, the illustrative set, a comparison set) in a
loop, while one prober calls ``GET /api/health`` every 50 ms.  Loopback only; bounded in clients
(at most 200) and time (at most 120 s).

    python bench/bench_load.py --label after [--tree DIR] [--clients 50] [--seconds 20]

Prints a summary and merges ``{label: {...}}`` into ``bench/results/load.json``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
from runinfo import loadavg, run_info

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "load.json"
AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def pct(xs: list[float], q: float) -> float:
    if not xs:
        return float("nan")
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


@contextmanager
def serve_tree(tree: Path, *, prefix: str = "mt-bench-", samples_dir: Path | None = None,
               up_timeout_s: float = 90.0, warm_timeout_s: float = 300.0) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    """``motiontune serve`` from the source tree ``tree`` on a free loopback port with a temporary
    data dir (the repository's samples seeded unless ``samples_dir``): yields ``(url, process)`` once
    ``/api/health`` answers and its job workers are warm (``jobs_ready``, or ``warm_timeout_s``
    passed: their warm-up is CPU the measurement should not share); stopped (SIGTERM, then SIGKILL
    of its process group) and the data dir removed on exit.  ``RuntimeError`` if it does not come up."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    tmp = Path(tempfile.mkdtemp(prefix=prefix))
    env = {k: v for k, v in os.environ.items() if k != "MOTIONTUNE_TOKEN"}
    env["MOTIONTUNE_SAMPLES_DIR"] = str(samples_dir or ROOT / "sample_trajectories")
    proc = subprocess.Popen([sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
                             "--data-dir", str(tmp / "data")], cwd=tree, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + up_timeout_s
        while True:
            try:
                r = httpx.get(url + "/api/health", timeout=1)
                if r.status_code == 200:
                    break
            except (httpx.HTTPError, ValueError):
                pass
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError("server did not come up")
            time.sleep(0.2)
        deadline = time.monotonic() + warm_timeout_s
        while time.monotonic() < deadline:  # the job workers' warm-up, off the measurement
            try:
                if httpx.get(url + "/api/health", timeout=5).json().get("jobs_ready", True):
                    break
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.5)
        time.sleep(1.0)
        yield url, proc
    finally:
        stop_server(proc, tmp)


def stop_server(proc: subprocess.Popen[bytes], tmp: str | Path) -> None:
    """SIGTERM the server (its own process group), wait up to 15 s, kill what is left, remove ``tmp``."""
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(15)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    shutil.rmtree(tmp, ignore_errors=True)


async def run_load(url: str, clients: int, seconds: float) -> dict[str, object]:
    body = {"trajectory": "shuttle-approach-landing", "params": "paper-illustrative",
            "compare": {"name": "b", "axes": {a: {"gain": 0.6, "washout": 0.5} for a in AXES}},
            "simulator": "vms", "max_points": 1500}
    stop = time.monotonic() + seconds
    drive_lat: list[float] = []
    errors = 0
    health_lat: list[float] = []
    limits = httpx.Limits(max_connections=clients + 5, max_keepalive_connections=clients + 5)
    async with httpx.AsyncClient(base_url=url, timeout=60.0, limits=limits) as c:
        r = await c.post("/api/drive", json=body)  # warm
        r.raise_for_status()

        async def driver() -> None:
            nonlocal errors
            while time.monotonic() < stop:
                t0 = time.perf_counter()
                try:
                    r = await c.post("/api/drive", json=body)
                    ok = r.status_code == 200
                except httpx.HTTPError:
                    ok = False
                if ok:
                    drive_lat.append(time.perf_counter() - t0)
                else:
                    errors += 1

        async def prober() -> None:
            async with httpx.AsyncClient(base_url=url, timeout=60.0) as h:
                await asyncio.sleep(1.0)  # let the drivers ramp up
                while time.monotonic() < stop - 0.5:
                    t0 = time.perf_counter()
                    r = await h.get("/api/health")
                    if r.status_code == 200:
                        health_lat.append(time.perf_counter() - t0)
                    await asyncio.sleep(0.05)

        t0 = time.monotonic()
        await asyncio.gather(prober(), *(driver() for _ in range(clients)))
        wall = time.monotonic() - t0
    return {"clients": clients, "seconds": round(wall, 2), "drives": len(drive_lat), "errors": errors,
            "drives_per_s": round(len(drive_lat) / wall, 2),
            "drive_p50_ms": round(pct(drive_lat, 50) * 1e3, 1), "drive_p95_ms": round(pct(drive_lat, 95) * 1e3, 1),
            "health_n": len(health_lat), "health_p50_ms": round(pct(health_lat, 50) * 1e3, 1),
            "health_p95_ms": round(pct(health_lat, 95) * 1e3, 1),
            "health_max_ms": round(max(health_lat, default=float("nan")) * 1e3, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", default="after")
    ap.add_argument("--tree", default=str(ROOT), help="source tree to run the server from")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    clients = max(1, min(args.clients, 200))
    seconds = max(2.0, min(args.seconds, 120.0))
    tree = Path(args.tree).resolve()
    load0 = loadavg()
    with serve_tree(tree, prefix="mt-load-") as (url, _proc):
        res = asyncio.run(run_load(url, clients, seconds))
    info = run_info(tree, load0)
    res.update({"tree": str(tree), "commit": info["git_commit"], **info, "python": platform.python_version()})
    print(json.dumps({args.label: res}, indent=2))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    data = json.loads(OUT.read_text()) if OUT.exists() else {}
    data[args.label] = res
    OUT.write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
