"""Peak server RSS for full-resolution series reads (issue 14), ``GET /api/trajectories/{id}?max_points=2000000``
while ``/api/health`` is timed, in two cases (a fresh server each):

- ``1m_rows_8_readers``: a 1 M-row trajectory (the most a 50 MB upload holds at the wide width below),
  ``--readers`` (8) concurrent reads;
- ``2m_rows_1_reader``: the issue's 2 M-row full-series read (the upload limit, in a narrow CSV of < 50 MB),
  one read.

    python bench/bench_series_rss.py --label after [--tree DIR] [--rows N --readers K]

``--rows`` runs that one case instead.  Loopback only, bounded (at most 16 readers, 2 M rows, the upload
limit).  Merges ``{label: {"cases": {...}, "run": {git commit, load averages}}}`` into
``bench/results/series_rss.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from bench_load import free_port, stop_server
from runinfo import loadavg, run_info

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "series_rss.json"
HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n"


def status_kib(pid: int, key: str = "VmRSS") -> int:
    """A ``kB`` figure of ``/proc/PID/status`` (``VmRSS``, ``VmHWM``, ...); 0 when the process is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def rss_kib(pids: list[int]) -> int:
    """The summed resident set of ``pids`` (kB)."""
    return sum(status_kib(pid) for pid in pids)


def csv_file(path: Path, rows: int) -> None:
    if rows > 1_000_000:  # narrow cells, 200 Hz: 2 M rows stay under the 50 MB upload limit
        t = np.arange(rows) / 200.0
        rng = np.random.default_rng(0)
        with open(path, "w") as f:
            f.write("time [s],surge [g],sway [g],heave [g],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n")
            np.savetxt(f, np.column_stack([t, np.round(0.3 * np.sin(t / 7.0), 1), np.round(rng.normal(0, 2.0, rows))]),
                       fmt="%.3f,%.1f,0,-1,0,%d,0")
        return
    t = np.arange(rows) / 100.0
    cols = np.column_stack([t, np.sin(0.3 * t), 0.5 * np.sin(0.2 * t), -32.174 + np.sin(0.5 * t),
                            np.sin(0.9 * t), np.cos(0.5 * t), 0.3 * np.sin(0.2 * t)])
    with open(path, "w") as f:
        f.write(HEADER)
        np.savetxt(f, cols, fmt=["%.2f"] + ["%.3g"] * 6, delimiter=",")


def run_case(tree: Path, rows: int, readers: int) -> dict[str, object]:
    tmp = Path(tempfile.mkdtemp(prefix="mt-rss-"))
    csv = tmp / "big.csv"
    csv_file(csv, rows)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k != "MOTIONTUNE_TOKEN"}
    env["MOTIONTUNE_SAMPLES_DIR"] = str(tmp / "no-samples")
    proc = subprocess.Popen([sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--data-dir",
                             str(tmp / "data")], cwd=tree, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    res: dict[str, object] = {}
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(url + "/api/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline and proc.poll() is None, "server did not come up"
            time.sleep(0.2)
        time.sleep(5)
        with open(csv, "rb") as f:
            r = httpx.post(url + "/api/trajectories", files={"file": ("big.csv", f, "text/csv")}, timeout=300)
        r.raise_for_status()
        tid = r.json()["id"]
        time.sleep(2)
        idle = rss_kib([proc.pid])
        peak = idle
        stop = threading.Event()

        def sample() -> None:
            nonlocal peak
            while not stop.is_set():
                peak = max(peak, rss_kib([proc.pid]))
                time.sleep(0.02)

        health: list[float] = []

        def probe() -> None:
            with httpx.Client(base_url=url, timeout=120) as c:
                while not stop.is_set():
                    t0 = time.perf_counter()
                    c.get("/api/health")
                    health.append(time.perf_counter() - t0)
                    time.sleep(0.05)

        sizes: list[int] = []

        def read() -> None:
            with httpx.Client(base_url=url, timeout=300) as c:
                r = c.get(f"/api/trajectories/{tid}", params={"max_points": 2_000_000})
                sizes.append(len(r.content) if r.status_code == 200 else -r.status_code)

        ts = [threading.Thread(target=sample), threading.Thread(target=probe)]
        for t in ts:
            t.start()
        t0 = time.monotonic()
        rt = [threading.Thread(target=read) for _ in range(readers)]
        for t in rt:
            t.start()
        for t in rt:
            t.join()
        wall = time.monotonic() - t0
        time.sleep(1)
        stop.set()
        for t in ts:
            t.join()
        after = rss_kib([proc.pid])
        hs = sorted(health)
        res = {"rows": rows, "readers": readers, "csv_mb": round(csv.stat().st_size / 2**20, 1), "wall_s": round(wall, 2),
               "response_bytes": sizes[:1],
               "idle_mib": round(idle / 1024, 1), "peak_mib": round(peak / 1024, 1),
               "after_mib": round(after / 1024, 1),
               "health_p50_ms": round(hs[len(hs) // 2] * 1e3, 1) if hs else None,
               "health_max_ms": round(hs[-1] * 1e3, 1) if hs else None}
    finally:
        stop_server(proc, tmp)
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", default="after")
    ap.add_argument("--tree", default=str(ROOT))
    ap.add_argument("--rows", type=int, default=None, help="run this one case instead of the two")
    ap.add_argument("--readers", type=int, default=8)
    args = ap.parse_args()
    tree = Path(args.tree).resolve()
    readers = max(1, min(args.readers, 16))
    if args.rows is not None:
        rows = max(1000, min(args.rows, 2_000_000))
        cases = {f"{rows}_rows_{readers}_readers": (rows, readers)}
    else:
        cases = {"1m_rows_8_readers": (1_000_000, readers), "2m_rows_1_reader": (2_000_000, 1)}
    load0 = loadavg()
    out: dict[str, object] = {"cases": {name: run_case(tree, r, k) for name, (r, k) in cases.items()}}
    out["run"] = run_info(tree, load0)
    print(json.dumps({args.label: out}, indent=2))
    data = json.loads(OUT.read_text()) if OUT.exists() else {}
    data[args.label] = out
    OUT.write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
