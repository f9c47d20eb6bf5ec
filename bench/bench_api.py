"""API benchmark: /api/drive latency, time to a healthy server, idle RSS.

Starts ``motiontune serve`` on a free loopback port with a temporary data dir, uploads a
100 s, 100 Hz trajectory and times ``POST /api/drive`` (the interactive path, called on every
drag) over a keep-alive connection.  Targets: drive p95 <= 30 ms, serve -> healthy <= 3 s.

    python bench/bench_api.py [--requests 200]

Prints a summary and writes ``bench/results/api.json``.
"""

from __future__ import annotations

import argparse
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
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "api.json"
HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def trajectory_csv(duration_s: float = 100.0, rate_hz: float = 100.0) -> bytes:
    rng = np.random.default_rng(0)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    k = np.ones(50) / 50
    noise = np.column_stack([np.convolve(rng.normal(size=t.size), k, "same") for _ in range(6)])
    cols = [t, 4 * np.sin(0.3 * t) + 10 * noise[:, 0], 2 * np.sin(0.2 * t) + 5 * noise[:, 1],
            -32.174 + 3 * np.sin(0.5 * t) + 10 * noise[:, 2], 5 * noise[:, 3] * 10, 3 * noise[:, 4] * 10,
            noise[:, 5] * 10]
    body = "\n".join(",".join(f"{v:.6g}" for v in row) for row in np.column_stack(cols))
    return (HEADER + body + "\n").encode()


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=200)
    args = ap.parse_args()
    exe = shutil.which("motiontune", path=str(Path(sys.executable).parent)) or "motiontune"
    port = free_port()
    data = Path(tempfile.mkdtemp(prefix="mt-bench-"))
    url = f"http://127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k != "MOTIONTUNE_TOKEN"}
    t0 = time.monotonic()
    proc = subprocess.Popen([exe, "serve", "--port", str(port), "--data-dir", str(data / "data")], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        healthy_s = None
        while time.monotonic() - t0 < 60:
            try:
                if httpx.get(url + "/api/health", timeout=0.5).status_code == 200:
                    healthy_s = time.monotonic() - t0
                    break
            except httpx.HTTPError:
                time.sleep(0.02)
        if healthy_s is None:
            print("server did not come up", file=sys.stderr)
            return 1
        with httpx.Client(base_url=url, timeout=30) as c:
            r = c.post("/api/trajectories", files={"file": ("bench_100s.csv", trajectory_csv(), "text/csv")})
            r.raise_for_status()
            tid = r.json()["id"]
            body = {"trajectory": tid, "params": "paper-illustrative", "simulator": "vms"}
            for _ in range(10):  # warm: JIT cache, trajectory cache, connection
                c.post("/api/drive", json=body).raise_for_status()
            time.sleep(1.0)
            idle_rss = rss_kib(proc.pid)
            lat: list[float] = []
            size = 0
            for i in range(args.requests):
                g = 0.5 + 0.4 * (i % 10) / 10  # a "drag": the parameters change every call
                body["params"] = {"name": "drag", "axes": {a: {"gain": g, "washout": 0.3 + 0.01 * (i % 7)}
                                                           for a in ("surge", "sway", "heave", "roll", "pitch",
                                                                     "yaw")}}
                t1 = time.perf_counter()
                r = c.post("/api/drive", json=body)
                r.raise_for_status()
                size = len(r.content)
                lat.append((time.perf_counter() - t1) * 1000)
            body["compare"] = "paper-illustrative"
            lat_cmp: list[float] = []
            for _ in range(max(20, args.requests // 4)):
                t1 = time.perf_counter()
                c.post("/api/drive", json=body).raise_for_status()
                lat_cmp.append((time.perf_counter() - t1) * 1000)
            busy_rss = rss_kib(proc.pid)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        shutil.rmtree(data, ignore_errors=True)
    res = {
        "trajectory": {"duration_s": 100.0, "rate_hz": 100.0, "samples": 10000},
        "drive_ms": {"p50": pct(lat, 50), "p95": pct(lat, 95), "max": max(lat), "n": len(lat),
                     "response_bytes": size, "target_p95": 30.0},
        "drive_with_compare_ms": {"p50": pct(lat_cmp, 50), "p95": pct(lat_cmp, 95), "n": len(lat_cmp)},
        "serve_to_healthy_s": {"value": healthy_s, "target": 3.0},
        "idle_rss_mib": idle_rss / 1024, "rss_after_drive_mib": busy_rss / 1024,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
        "when": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(res, indent=2) + "\n")
    print(f"/api/drive (100 s @ 100 Hz): p50 {res['drive_ms']['p50']:.1f} ms, p95 {res['drive_ms']['p95']:.1f} ms "
          f"(target <= 30), {size / 1024:.0f} KiB per response")
    print(f"/api/drive with compare:     p50 {res['drive_with_compare_ms']['p50']:.1f} ms, "
          f"p95 {res['drive_with_compare_ms']['p95']:.1f} ms")
    print(f"serve -> healthy: {healthy_s:.2f} s (target <= 3)")
    print(f"idle RSS: {res['idle_rss_mib']:.0f} MiB (after the drive runs: {res['rss_after_drive_mib']:.0f} MiB)")
    print(f"saved {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
