"""Server memory for uploads (issue: hardening).  Prints and saves bench/results/upload_rss.json.

A real server (``motiontune serve`` in a subprocess, fresh data dir per case); its RSS is sampled every
10 ms from /proc while the uploads run: idle, peak and 3 s after.  Idle is measured once the server is steady (workers warm, one small upload done, RSS
flat for 2 s).  Cases: one valid 2 M-row upload
(~47 MB), one refused 49 MB / 3.7 M-row upload, and four concurrent valid 2 M-row uploads.
Targets: one upload peak <= idle + 5 x upload; four concurrent <= idle + 1 GB; back within 10 % of
idle after.

Run: .venv/bin/python bench/bench_upload_rss.py
"""

from __future__ import annotations

import json
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_csv import make_files  # noqa: E402
from mt_server import ServerProcess  # noqa: E402
from runinfo import loadavg, run_info  # noqa: E402

MB = 1024 * 1024


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def steady_idle(url: str, pid: int, tmp: Path) -> float:
    """Idle RSS once the server is warm: workers ready, one small upload done (so the lazily imported
    upload path counts as idle, not as retained memory), and RSS steady to 1 MB over 2 s (max 30 s)."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if httpx.get(url + "/api/health", timeout=10).json().get("jobs_ready"):
            break
        time.sleep(0.2)
    small = tmp / "small.csv"
    if not small.exists():
        small.write_text(
            "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n"
            + "".join(f"{i * 0.01:.2f},0,0,-32.174,0,0,0\n" for i in range(1000)))
    with open(small, "rb") as f:
        httpx.post(url + "/api/trajectories", files={"file": ("small.csv", f, "text/csv")}, timeout=60)
    prev = rss_mb(pid)
    while time.monotonic() < deadline:
        time.sleep(2.0)
        now = rss_mb(pid)
        if abs(now - prev) < 1.0:
            return now
        prev = now
    return prev


def case(files: list[Path], tmp: Path, label: str) -> dict[str, Any]:
    srv = ServerProcess(tmp / f"data-{label}").start()
    try:
        assert srv.proc is not None
        pid = srv.proc.pid
        idle = steady_idle(srv.url, pid, tmp)
        peak = [idle]
        stop = threading.Event()

        def sample() -> None:
            while not stop.is_set():
                peak[0] = max(peak[0], rss_mb(pid))
                time.sleep(0.01)

        codes: list[int] = []

        def upload(p: Path) -> None:
            with open(p, "rb") as f:
                r = httpx.post(srv.url + "/api/trajectories", files={"file": (p.name, f, "text/csv")}, timeout=300)
            codes.append(r.status_code)

        th = threading.Thread(target=sample)
        th.start()
        t0 = time.perf_counter()
        ups = [threading.Thread(target=upload, args=(p,)) for p in files]
        for u in ups:
            u.start()
        for u in ups:
            u.join()
        wall = time.perf_counter() - t0
        time.sleep(3.0)
        stop.set()
        th.join()
        after = rss_mb(pid)
        size = sum(p.stat().st_size for p in files) / MB
        return {"uploads": len(files), "upload_mb_total": size, "status_codes": codes, "idle_mb": idle,
                "peak_mb": peak[0], "peak_over_idle_mb": peak[0] - idle, "after_mb": after,
                "after_over_idle_fraction": (after - idle) / idle, "wall_s": wall}
    finally:
        srv.stop()


def main() -> None:
    load0 = loadavg()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        f = make_files(tmp)
        res = {"one_valid_2m": case([f["valid_2m"]], tmp, "one"),
               "one_refused_49mb": case([f["bad_49mb"]], tmp, "bad"),
               "four_valid_2m": case([f["valid_2m"]] * 4, tmp, "four")}
    one = res["one_valid_2m"]
    res["targets"] = {"one_upload_peak_over_idle_le_5x_upload": one["peak_over_idle_mb"] <= 5 * one["upload_mb_total"],
                      "four_uploads_peak_over_idle_le_1gb": res["four_valid_2m"]["peak_over_idle_mb"] <= 1024,
                      "memory_returns_within_10_percent": all(v["after_over_idle_fraction"] <= 0.10
                                                              for k, v in res.items() if isinstance(v, dict)
                                                              and "after_over_idle_fraction" in v)}
    res["run"] = run_info(ROOT, load0)
    print(json.dumps(res, indent=2))
    out = Path(__file__).parent / "results" / "upload_rss.json"
    out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
