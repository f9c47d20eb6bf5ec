"""Attack benchmark (issue 25): /api/health latency under a slow-body and a big-JSON attack, and
the time and server memory of the 92-byte trade-off request.

Starts ``motiontune serve`` from a source tree (this repository by default, or ``--tree DIR``, e.g.
an export of an older commit for the "before" figure) on a free loopback port with a temporary data
dir (``bench_load.serve_tree``: measured once its job workers are warm), then, one after the other,
while a prober (a process of its own) calls ``GET /api/health`` every 50 ms:

- ``slow_body``: ``--slow`` connections (at most 600) each send a head announcing
  ``Content-Length: 100000`` and then one byte a second, for ``--seconds``; also counted: how many of
  them the server closed by the end;
- ``big_json``: 20 clients post 1 MB JSON bodies in a loop (``[0,0,...]`` and ``["\\ud800",...``),
  plus one 54 MB ``[0,0,...]`` body to the upload route, for ``--seconds``; also the server process's
  VmRSS before the attack and 2 s after it;
- ``tradeoff``: one ``POST /api/jobs`` with ``margins: "0.0000001:1:0.0000001"``: its answer, wall
  time and the server process's peak RSS growth (``VmHWM`` in /proc).

Loopback only (target 127.0.0.1); bounded in connections and time (at most 60 s a phase).

    python bench/bench_attacks.py --label after [--tree DIR] [--slow 511] [--seconds 15] [--only big_json]

Prints a summary and merges ``{label: {...}}`` into ``bench/results/attacks.json``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import platform
import socket
import time
from pathlib import Path
from typing import Any

import httpx
from bench_load import pct, serve_tree
from bench_series_rss import status_kib
from runinfo import loadavg, run_info

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "attacks.json"
AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"]


def _probe(url: str, stop: Any, out: Any) -> None:
    lat: list[float] = []
    other: dict[str, int] = {}
    with httpx.Client(base_url=url, timeout=60.0) as c:
        while not stop.is_set():
            t0 = time.perf_counter()
            try:
                r = c.get("/api/health")
                key = None if r.status_code == 200 else f"{r.status_code} {r.headers.get('content-type', '')}"
            except httpx.HTTPError as e:
                key = type(e).__name__
            if key is None:
                lat.append(time.perf_counter() - t0)
            else:
                other[key] = other.get(key, 0) + 1
            stop.wait(0.05)
    out.send((lat, other))


class Prober:
    """GET /api/health every 50 ms, in a process of its own (so the attack's client code, in this
    one, does not delay it through the GIL): latencies of the 200s, and the other outcomes."""

    def __init__(self, url: str) -> None:
        ctx = mp.get_context("spawn")
        self._stop = ctx.Event()
        self._recv, send = ctx.Pipe(duplex=False)
        self._p = ctx.Process(target=_probe, args=(url, self._stop, send), daemon=True)
        self.lat: list[float] = []
        self.other: dict[str, int] = {}

    def __enter__(self) -> Prober:
        self._p.start()
        time.sleep(1.0)  # the prober's own start (spawn, imports) before the attack begins
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._recv.poll(70):
            self.lat, self.other = self._recv.recv()
        self._p.join(10)

    def summary(self) -> dict[str, object]:
        return {"health_n": len(self.lat), "health_p50_ms": round(pct(self.lat, 50) * 1e3, 1),
                "health_p99_ms": round(pct(self.lat, 99) * 1e3, 1),
                "health_max_ms": round(max(self.lat, default=float("nan")) * 1e3, 1), "health_not_200": self.other}


def slow_body(port: int, n: int, seconds: float) -> dict[str, object]:
    url = f"http://127.0.0.1:{port}"
    socks: list[socket.socket] = []
    head = (f"POST /api/parameter-sets HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
            "Content-Length: 100000\r\n\r\n[").encode()
    with Prober(url) as p:
        for _ in range(n):
            try:
                s = socket.create_connection(("127.0.0.1", port), timeout=5)
                s.sendall(head)
                s.setblocking(False)
                socks.append(s)
            except OSError:
                break
        end = time.monotonic() + seconds
        closed: set[int] = set()
        while time.monotonic() < end:
            for i, s in enumerate(socks):
                if i in closed:
                    continue
                try:
                    s.send(b"0")
                    with_data = s.recv(4096)
                    if with_data == b"":
                        closed.add(i)
                except BlockingIOError:
                    pass
                except OSError:
                    closed.add(i)
            time.sleep(1.0)
    for s in socks:
        s.close()
    return {"connections": len(socks), "closed_by_server": len(closed), "seconds": seconds, **p.summary()}


async def _big_json(url: str, seconds: float) -> dict[str, int]:
    zeros = b"[" + b"0," * (512 * 1024 - 2) + b"0]"  # just under 1 MiB (the bound)
    surr = b'["\\ud800",' + b'"\\ud800",' * (1024 * 1024 // 9 - 2) + b"0]"  # just under 1 MiB
    huge = b"[" + b"0," * (27 * 1024 * 1024) + b"0]"  # 54 MB
    stop = time.monotonic() + seconds
    codes: dict[str, int] = {}
    hdr = {"Content-Type": "application/json"}
    async with httpx.AsyncClient(base_url=url, timeout=120.0,
                                 limits=httpx.Limits(max_connections=30)) as c:
        async def loop(body: bytes) -> None:
            while time.monotonic() < stop:
                try:
                    r = await c.post("/api/parameter-sets", content=body, headers=hdr)
                    k = str(r.status_code)
                except httpx.HTTPError as e:
                    k = type(e).__name__
                codes[k] = codes.get(k, 0) + 1

        async def once_huge() -> None:
            try:
                r = await c.post("/api/trajectories", content=huge, headers=hdr)
                k = f"upload {r.status_code}"
            except httpx.HTTPError as e:
                k = f"upload {type(e).__name__}"
            codes[k] = codes.get(k, 0) + 1

        await asyncio.gather(once_huge(), *(loop(zeros if i % 2 else surr) for i in range(20)))
    return codes


def big_json(port: int, seconds: float) -> dict[str, object]:
    url = f"http://127.0.0.1:{port}"
    with Prober(url) as p:
        codes = asyncio.run(_big_json(url, seconds))
    return {"seconds": seconds, "answers": codes, **p.summary()}


def tradeoff(port: int, pid: int) -> dict[str, object]:
    url = f"http://127.0.0.1:{port}"
    tid = httpx.get(url + "/api/trajectories", timeout=30).json()[0]["id"]
    body = {"kind": "tradeoff", "trajectory": tid, "margins": "0.0000001:1:0.0000001"}
    rss0 = status_kib(pid, "VmRSS")
    hwm0 = status_kib(pid, "VmHWM")
    t0 = time.perf_counter()
    r = httpx.post(url + "/api/jobs", json=body, timeout=300)
    wall = time.perf_counter() - t0
    return {"request_bytes": len(json.dumps(body)), "margins": body["margins"],
            "status": r.status_code, "detail": r.json().get("detail"), "wall_ms": round(wall * 1e3, 1),
            "rss_before_mb": round(rss0 / 1024, 1), "peak_rss_growth_mb": round(max(0, status_kib(pid, "VmHWM")
                                                                                   - max(hwm0, rss0)) / 1024, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", default="after")
    ap.add_argument("--tree", default=str(ROOT), help="source tree to run the server from")
    ap.add_argument("--slow", type=int, default=511)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--only", choices=["slow_body", "big_json", "tradeoff"], default=None,
                    help="run this one attack (after the idle figure)")
    args = ap.parse_args()
    n = max(1, min(args.slow, 600))
    seconds = max(2.0, min(args.seconds, 60.0))
    tree = Path(args.tree).resolve()
    load0 = loadavg()
    res: dict[str, object] = {}
    with serve_tree(tree, prefix="mt-attack-") as (url, proc):
        port = int(url.rsplit(":", 1)[1])
        with Prober(url) as idle:
            time.sleep(3.0)
        res["idle"] = idle.summary()
        if args.only in (None, "slow_body"):
            res["slow_body"] = slow_body(port, n, seconds)
            time.sleep(2.0)
        if args.only in (None, "big_json"):
            rss0 = status_kib(proc.pid, "VmRSS")
            res["big_json"] = big_json(port, seconds)
            time.sleep(2.0)
            # the server's resident memory around the attack (the issue saw it 110 MB higher after)
            res["big_json"].update(rss_before_mb=round(rss0 / 1024, 1),
                                   rss_after_mb=round(status_kib(proc.pid, "VmRSS") / 1024, 1))
        if args.only in (None, "tradeoff"):
            res["tradeoff"] = tradeoff(port, proc.pid)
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
