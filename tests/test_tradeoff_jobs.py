"""The fidelity-margin sweep as a job, and the objective on optimise jobs, against a real server:
SSE progress (margin k of n), the persisted result equal to the CLI's JSON, cancel, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from mt_server import REPO, ServerProcess, csv_bytes
from mt_testutil import timeout_factor
from test_jobs import TERMINAL, sse_events, wait_status

CSV = csv_bytes(4.0, 50.0)


@pytest.fixture(scope="module")
def client(api_server: ServerProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=api_server.url, timeout=30.0) as c:
        yield c


@pytest.fixture(scope="module")
def small_traj(client: httpx.Client) -> str:
    r = client.post("/api/trajectories", files={"file": ("tradeoff_small.csv", CSV, "text/csv")})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def test_tradeoff_job_progress_and_result_equal_the_cli(client: httpx.Client, small_traj: str,
                                                        tmp_path: Path) -> None:
    r = client.post("/api/jobs", json={"kind": "tradeoff", "trajectory": small_traj, "start": "paper-illustrative",
                                       "simulator": "vms", "margins": "0.5:0.9:0.2", "seed": 4})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    events = sse_events(client, f"/api/jobs/{jid}/events", timeout=240)
    assert [e for e, _ in events][-1] == "status"
    job = events[-1][1]
    assert job["status"] == "done", job
    assert job["kind"] == "tradeoff" and job["request"]["margins"] == "0.5:0.9:0.2"
    progress = [d for e, d in events if e == "progress"] or [job["progress"]]
    for p in progress:
        assert {"point", "points", "fraction", "evaluations", "done", "final"} <= set(p), p
        assert p["points"] == 3
    # the sweep goes from the largest margin down; the finished margins come with the progress
    assert job["progress"]["final"] is True and len(job["progress"]["done"]) == 3
    mid = [p for p in progress if not p["final"] and p["point"] >= 1]
    for p in mid:
        assert p["margin"] == [0.9, 0.7, 0.5][p["point"]] and len(p["done"]) == p["point"]
    res = job["result"]
    assert [p["margin"] for p in res["points"]] == [0.5, 0.7, 0.9]
    for p in res["points"]:
        assert {"emc", "perceived", "travel", "params", "feasible"} <= set(p)
        assert max(p["travel"].values()) <= p["margin"] + 1e-6 or not p["feasible"]
    # the stored result is what `motiontune tradeoff` prints for the same inputs
    traj_csv = tmp_path / "t.csv"
    traj_csv.write_bytes(CSV)
    start = tmp_path / "start.json"
    start.write_text(json.dumps(client.get("/api/parameter-sets/paper-illustrative").json()["body"]))
    out = subprocess.run([sys.executable, "-m", "server.cli", "tradeoff", str(traj_csv), "--start", str(start),
                          "--margins", "0.5:0.9:0.2", "--seed", "4"], cwd=REPO, capture_output=True, text=True,
                         timeout=300 * timeout_factor())
    assert out.returncode in (0, 1), out.stderr
    cli = json.loads(out.stdout)
    assert set(cli) == set(res)
    assert [p["margin"] for p in cli["points"]] == [p["margin"] for p in res["points"]]
    for a, b in zip(cli["points"], res["points"], strict=True):
        assert a["emc"] == pytest.approx(b["emc"], rel=1e-9), (a["margin"], a["emc"], b["emc"])
        assert a["params"]["axes"] == b["params"]["axes"]
        assert a["feasible"] == b["feasible"] and a["adopted_from"] == b["adopted_from"]
    assert cli["rule_switch"] == res["rule_switch"]
    assert "parameter_set_id" not in res  # a sweep saves no set; the dashboard loads a point as B


def test_tradeoff_job_per_axis_off_and_objective(client: httpx.Client, small_traj: str) -> None:
    r = client.post("/api/jobs", json={"kind": "tradeoff", "trajectory": small_traj, "margins": [0.9, 0.6],
                                       "per_axis": False, "objective": "perceived", "seed": 1})
    assert r.status_code == 202, r.text
    job = wait_status(client, r.json()["id"], TERMINAL, timeout=300)
    assert job["status"] == "done", job
    res = job["result"]
    assert res["per_axis"] == "off" and res["rule_switch"] is None
    assert all(p["per_axis_rule"] is False for p in res["points"])
    assert all(p["params"]["provenance"]["objective"] == "perceived" for p in res["points"])
    # monotone: a smaller margin never does better (the envelope)
    emcs = [p["emc"] for p in res["points"]]
    assert emcs[0] >= emcs[1] - 1e-9


def test_optimize_job_objective(client: httpx.Client, small_traj: str) -> None:
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, "objective": "perceived",
                                       "method": "local", "seed": 2})
    assert r.status_code == 202, r.text
    job = wait_status(client, r.json()["id"], TERMINAL, timeout=180)
    assert job["status"] == "done", job
    res = job["result"]
    assert res["rules"]["objective"] == "perceived" and res["provenance"]["objective"] == "perceived"
    assert job["request"]["objective"] == "perceived"
    assert res["metrics"]["perceived"]["error"] <= res["start_metrics"]["perceived"]["error"] + 1e-9
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, "method": "local", "seed": 2})
    job = wait_status(client, r.json()["id"], TERMINAL, timeout=180)
    assert job["result"]["rules"]["objective"] == "emc"


@pytest.mark.parametrize("opts,needle", [
    ({"kind": "tradeoff", "margins": "1.0:0.5:0.1"}, "margins"),
    ({"kind": "tradeoff", "margins": [0.8, 1.5]}, "margins"),
    ({"kind": "tradeoff", "margins": "a:b:c"}, "margins"),
    ({"kind": "tradeoff", "margins": []}, "margins"),
    ({"kind": "tradeoff", "method": "local"}, "method"),
    ({"kind": "optimize", "objective": "fun"}, "objective"),
    ({"kind": "tradeoff", "objective": "fun"}, "objective"),
])
def test_tradeoff_and_objective_errors(client: httpx.Client, small_traj: str, opts: dict[str, Any],
                                       needle: str) -> None:
    before = len(client.get("/api/jobs").json())
    r = client.post("/api/jobs", json={"trajectory": small_traj, **opts})
    assert r.status_code == 422 and needle in r.json()["detail"], r.text
    assert len(client.get("/api/jobs").json()) == before


def test_tradeoff_job_cancel_keeps_finished_margins(client: httpx.Client) -> None:
    r = client.post("/api/trajectories", files={"file": ("tradeoff_long.csv", csv_bytes(60.0), "text/csv")})
    assert r.status_code == 201, r.text
    tid = r.json()["id"]
    r = client.post("/api/jobs", json={"kind": "tradeoff", "trajectory": tid, "margins": "0.6:1.0:0.05"})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    t0 = time.monotonic()
    while time.monotonic() - t0 < 240 * timeout_factor():  # wait until the first margin is done
        p = client.get(f"/api/jobs/{jid}").json()["progress"]
        if p and p.get("point", 0) >= 1:
            break
        time.sleep(0.1)
    assert client.delete(f"/api/jobs/{jid}").status_code == 200
    job = wait_status(client, jid, TERMINAL, timeout=60)
    assert job["status"] == "cancelled", job
    pts = job["result"]["points"]
    assert 1 <= len(pts) < 9 and max(p["margin"] for p in pts) == 1.0
    assert client.delete(f"/api/jobs/{jid}").status_code == 409
    client.delete(f"/api/trajectories/{tid}")
