"""Optimisation latency: the command line against the dashboard's path (a job on a real server).

The same run both ways — the Shuttle approach and landing from the Shuttle standard set, on the
shipped ``vms`` simulator, seed 0, the optimiser's defaults:

* CLI: wall time of ``motiontune optimize sample_trajectories/shuttle_approach_landing.csv
  --start sample_trajectories/shuttle_standard.json --out ...`` (a fresh process each time:
  interpreter start, imports, numba cache load, the run, the JSON out);
* dashboard: ``motiontune serve`` (uvicorn) on a free loopback port with a fresh data dir;
  ``POST /api/jobs`` with the seeded trajectory and start set, then ``GET /api/jobs/{id}`` every
  20 ms until the job is finished — what the page waits for (it listens on the SSE stream,
  which ends at the same moment).

The first job is submitted as soon as ``/api/health`` answers (``cold``, the worst case: the
worker pool may still be warming up); then the benchmark waits for ``jobs_ready`` in
``/api/health`` and times ``--repeats`` CLI runs and jobs, alternating (a CLI run, then a job),
so that other load on the machine weighs on both alike.  Target: dashboard <= CLI + 1 s (min
and median).

    .venv/bin/python bench/bench_job_latency.py [--repeats 3]

Prints a summary and writes ``bench/results/job_latency.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "bench" / "results" / "job_latency.json"
TRAJ = "sample_trajectories/shuttle_approach_landing.csv"
START = "sample_trajectories/shuttle_standard.json"
MOTIONTUNE = [sys.executable, "-m", "server.cli"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cli_once(out: Path) -> tuple[float, dict[str, Any]]:
    t0 = time.perf_counter()
    p = subprocess.run([*MOTIONTUNE, "optimize", TRAJ, "--start", START, "--out", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1):
        raise RuntimeError(f"motiontune optimize failed ({p.returncode}): {p.stderr[-2000:]}")
    return wall, json.loads(p.stdout)


class Server:
    def __init__(self, data_dir: Path) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = open(data_dir.parent / "server.log", "wb")  # noqa: SIM115 - closed in stop()
        env = {k: v for k, v in os.environ.items() if k != "MOTIONTUNE_TOKEN"}
        self.t0 = time.perf_counter()
        self.proc = subprocess.Popen([*MOTIONTUNE, "serve", "--port", str(self.port), "--data-dir", str(data_dir)],
                                     cwd=ROOT, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def wait_healthy(self, timeout: float = 60.0) -> float:
        while time.perf_counter() - self.t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}")
            try:
                if httpx.get(self.url + "/api/health", timeout=1.0).status_code == 200:
                    return time.perf_counter() - self.t0
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        raise RuntimeError("server did not become healthy")

    def wait_jobs_ready(self, c: httpx.Client, timeout: float = 120.0) -> float:
        while time.perf_counter() - self.t0 < timeout:
            if c.get("/api/health").json().get("jobs_ready"):
                return time.perf_counter() - self.t0
            time.sleep(0.1)
        raise RuntimeError("the job workers never reported ready")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.log.close()


def job_once(c: httpx.Client, traj_id: str, start_id: str) -> tuple[float, dict[str, Any]]:
    t0 = time.perf_counter()
    r = c.post("/api/jobs", json={"kind": "optimize", "trajectory": traj_id, "start": start_id, "simulator": "vms",
                                  "seed": 0})
    r.raise_for_status()
    jid = r.json()["id"]
    while True:
        j = c.get(f"/api/jobs/{jid}").json()
        if j["status"] in ("done", "failed", "cancelled", "interrupted"):
            wall = time.perf_counter() - t0
            if j["status"] != "done":
                raise RuntimeError(f"job {jid} ended {j['status']}: {j.get('error')}")
            return wall, j
        time.sleep(0.02)


def summary(xs: list[float]) -> dict[str, float]:
    return {"min_s": round(min(xs), 3), "median_s": round(statistics.median(xs), 3), "max_s": round(max(xs), 3)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.repeats < 3:
        ap.error("--repeats must be at least 3")
    tmp = Path(tempfile.mkdtemp(prefix="mt-bench-jobs-"))
    try:
        cli: list[float] = []
        cli_runs: list[dict[str, Any]] = []
        jobs: list[float] = []
        job_runs: list[dict[str, Any]] = []
        srv = Server(tmp / "data")
        try:
            healthy_s = srv.wait_healthy()
            with httpx.Client(base_url=srv.url, timeout=60.0) as c:
                trajs = {t["filename"]: t["id"] for t in c.get("/api/trajectories").json()}
                traj_id = trajs[Path(TRAJ).name]
                sets = {p["name"]: p["id"] for p in c.get("/api/parameter-sets").json()}
                start_id = sets.get("shuttle-standard") or next(v for k, v in sets.items() if "standard" in k)
                cold, cold_job = job_once(c, traj_id, start_id)
                print(f"job right after /api/health (cold): {cold:.2f} s "
                      f"(optimiser {cold_job['result']['wall_s']:.2f} s)")
                ready_s = srv.wait_jobs_ready(c)
                # CLI and job runs alternate, so that a busy machine slows both alike
                for k in range(args.repeats):
                    wall, out = cli_once(tmp / f"best{k}.json")
                    cli.append(wall)
                    cli_runs.append({"wall_s": round(wall, 3), "optimizer_wall_s": round(out["wall_s"], 3),
                                     "evaluations": out["evaluations"], "emc": out["emc"],
                                     "status": out.get("status")})
                    print(f"CLI run {k + 1}: {wall:.2f} s (optimiser {out['wall_s']:.2f} s, "
                          f"{out['evaluations']} evaluations)")
                    wall, j = job_once(c, traj_id, start_id)
                    jobs.append(wall)
                    res = j["result"]
                    job_runs.append({"wall_s": round(wall, 3), "optimizer_wall_s": round(res["wall_s"], 3),
                                     "evaluations": res["evaluations"], "emc": res["metrics"]["emc"],
                                     "status": res.get("status")})
                    print(f"job run {k + 1}: {wall:.2f} s (optimiser {res['wall_s']:.2f} s, "
                          f"{res['evaluations']} evaluations)")
        finally:
            srv.stop()

        c_sum, j_sum = summary(cli), summary(jobs)
        result = {
            "what": "motiontune optimize (Shuttle, shuttle_standard start, vms, seed 0): CLI process wall time vs "
                    "POST /api/jobs -> poll GET /api/jobs/{id} (20 ms) until done, on a real uvicorn server",
            "cli": {**c_sum, "runs": cli_runs},
            "dashboard_job": {**j_sum, "runs": job_runs},
            "dashboard_job_cold": {"wall_s": round(cold, 3), "server_healthy_s": round(healthy_s, 3),
                                   "jobs_ready_s": round(ready_s, 3),
                                   "note": "submitted as soon as /api/health answered"},
            "difference_s": {"min": round(j_sum["min_s"] - c_sum["min_s"], 3),
                             "median": round(j_sum["median_s"] - c_sum["median_s"], 3)},
            "target": "dashboard <= CLI + 1 s",
            "met": bool(j_sum["min_s"] <= c_sum["min_s"] + 1 and j_sum["median_s"] <= c_sum["median_s"] + 1),
            "repeats": args.repeats,
            "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
            "measured": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        print(f"CLI        min {c_sum['min_s']:.2f} s  median {c_sum['median_s']:.2f} s")
        print(f"dashboard  min {j_sum['min_s']:.2f} s  median {j_sum['median_s']:.2f} s  "
              f"(cold first job {cold:.2f} s)")
        print(f"difference min {result['difference_s']['min']:+.2f} s  median {result['difference_s']['median']:+.2f} s"
              f"  -> target {'met' if result['met'] else 'NOT met'}; saved {OUT.relative_to(ROOT)}")
        return 0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
