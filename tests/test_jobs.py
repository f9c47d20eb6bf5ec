"""Jobs against a real server: an optimisation's whole life with its SSE events, cancel, bounds
(429), kill -9 and restart (job 'interrupted', data intact), and the access token."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from mt_server import ServerProcess, csv_bytes, viewer_relay_first_message
from mt_testutil import timeout_factor

TERMINAL = {"done", "failed", "cancelled", "interrupted"}


@pytest.fixture(scope="module")
def client(api_server: ServerProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=api_server.url, timeout=30.0) as c:
        yield c


@pytest.fixture(scope="module")
def small_traj(client: httpx.Client) -> str:
    r = client.post("/api/trajectories", files={"file": ("jobs_small.csv", csv_bytes(4.0, 50.0), "text/csv")})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def sse_events(client: httpx.Client, path: str, timeout: float = 60.0,
               headers: dict[str, str] | None = None) -> list[tuple[str, Any]]:
    events: list[tuple[str, Any]] = []
    ev, data = "message", []
    with client.stream("GET", path, timeout=timeout, headers=headers) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if line.startswith("event:"):
                ev = line[6:].strip()
            elif line.startswith("data:"):
                data.append(line[5:].strip())
            elif line == "" and data:
                events.append((ev, json.loads("\n".join(data))))
                ev, data = "message", []
    return events


def wait_status(client: httpx.Client, jid: str, statuses: set[str], timeout: float = 30.0) -> dict[str, Any]:
    t0 = time.monotonic()
    timeout *= timeout_factor()   # a ceiling for a quiet machine, scaled by the load
    while time.monotonic() - t0 < timeout:
        j = client.get(f"/api/jobs/{jid}").json()
        if j["status"] in statuses:
            return j
        time.sleep(0.05)
    raise AssertionError(f"job {jid} stayed {j['status']}")


def test_optimize_job_life_with_sse(client: httpx.Client, small_traj: str) -> None:
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, "start": "paper-illustrative",
                                       "simulator": "vms", "margin": 0.9, "seed": 3})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    assert r.json()["status"] in ("queued", "running")
    events = sse_events(client, f"/api/jobs/{jid}/events")
    kinds = [e for e, _ in events]
    assert kinds[-1] == "status" and kinds.count("status") == 1
    final = events[-1][1]
    assert final["status"] == "done", final
    progress = [d for e, d in events if e == "progress"]
    # a fast job can finish before the stream attaches; then the stored progress stands for it
    assert progress or final["progress"]
    for p in progress:
        assert {"iteration", "evaluations", "best_emc", "worst_constraint", "fraction", "final"} <= set(p)
    res = final["result"]
    assert res["seed"] == 3 and res["evaluations"] > 0 and "metrics" in res and "start_metrics" in res
    assert res["metrics"]["emc"] <= res["start_metrics"]["emc"] + 1e-9
    assert res["metrics"]["margin"] == 0.9
    # the core's OptimizationResult.to_dict() as it is
    for k in ("schema_version", "status", "message", "feasible", "method", "params", "at_bounds", "rules",
              "history", "provenance", "simulator", "units", "iterations", "wall_s"):
        assert k in res, k
    assert res["status"] in ("converged", "max_iterations") and res["feasible"] is True
    assert res["method"] == "global" and isinstance(res["at_bounds"], list)
    assert res["rules"]["no_worse"]["active"] is res["start_metrics"]["feasible"]
    assert res["rules"]["tune_tilt"] is True and "tilt" in res["params"]
    assert f"job {jid}" in res["provenance"]["command"] and res["provenance"]["trajectory_hash"]
    assert {"travel_tail", "final_offset", "violations", "units"} <= set(res["metrics"])
    ps = client.get(f"/api/parameter-sets/{res['parameter_set_id']}")
    assert ps.status_code == 200
    assert ps.json()["body"]["name"] == f"optimized-{small_traj}-{jid}"
    assert ps.json()["origin"] == "optimizer"
    # the stored set re-drives as the optimiser saw it: its tilt, plus where it came from
    body = ps.json()["body"]
    assert body["tilt"] == res["params"]["tilt"] and body["axes"] == res["params"]["axes"]
    assert body["provenance"] == res["provenance"] and body["schema_version"] == res["schema_version"]
    d = client.post("/api/drive", json={"trajectory": small_traj, "params": res["parameter_set_id"],
                                        "margin": 0.9}).json()
    assert d["metrics"]["emc"] == pytest.approx(res["metrics"]["emc"], rel=1e-9)
    job = client.get(f"/api/jobs/{jid}").json()
    assert job["status"] == "done" and job["progress"]["fraction"] == 1.0
    assert any(j["id"] == jid for j in client.get("/api/jobs").json())
    # the stream of a finished job gives its status at once
    again = sse_events(client, f"/api/jobs/{jid}/events")
    assert again == [("status", job)]


def test_job_request_errors(client: httpx.Client, small_traj: str) -> None:
    assert client.post("/api/jobs", json={"kind": "optimize"}).status_code == 422
    assert client.post("/api/jobs", json={"kind": "optimize", "trajectory": "nope"}).status_code == 404
    r = client.post("/api/jobs", json={"kind": "bake", "trajectory": small_traj})
    assert r.status_code == 422 and "kind" in r.json()["detail"]
    assert client.get("/api/jobs/99999").status_code == 404
    assert client.get("/api/jobs/abc").status_code == 404


def test_optimize_job_with_options(client: httpx.Client, small_traj: str) -> None:
    opts = {"method": "local", "per_axis": False, "per_axis_tolerance": 0.05, "min_fidelity": {"surge": "medium"},
            "tune_tilt": False, "tune_initial_position": True}
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, "start": "paper-illustrative",
                                       "seed": 1, **opts})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    job = wait_status(client, jid, TERMINAL, timeout=120)
    assert job["status"] == "done", job
    for k, v in opts.items():  # the request is recorded as given
        assert job["request"][k] == v, k
    res = job["result"]
    assert res["method"] == "local" and res["provenance"]["method"] == "local"
    assert res["rules"]["no_worse"]["active"] is False and "off" in res["rules"]["no_worse"]["reason"]
    assert res["rules"]["no_worse"]["tolerance"] == 0.05
    assert res["rules"]["min_fidelity"] == {"surge": "medium"} and "fidelity.surge" in res["rules"]["constraints"]
    assert res["rules"]["tune_tilt"] is False and res["rules"]["tune_initial_position"] is True
    assert "tilt" not in res["params"] and set(res["params"]["initial_position_m"]) == {"surge", "sway", "heave"}
    assert {"initial_position.surge", "initial_position.heave"} <= set(res["rules"]["parameters"])
    if res["feasible"]:
        body = client.get(f"/api/parameter-sets/{res['parameter_set_id']}").json()["body"]
        assert body["initial_position_m"] == res["params"]["initial_position_m"]
    # `extended`, the old name of tune_tilt, is gone (CHANGELOG): refused by name
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, "extended": True})
    assert r.status_code == 422 and "extended" in r.text, r.text


@pytest.mark.parametrize("opts,needle", [
    ({"method": "newton"}, "method"),
    ({"min_fidelity": {"surge": "ultra"}}, "min_fidelity"),
    ({"min_fidelity": {"warp": "high"}}, "min_fidelity"),
    ({"per_axis_tolerance": -0.1}, "per_axis_tolerance"),
    ({"tune_tilt": "sometimes"}, "tune_tilt"),
    ({"bogus_option": 1}, "bogus_option"),
])
def test_optimize_job_option_errors(client: httpx.Client, small_traj: str, opts: dict[str, Any], needle: str) -> None:
    before = len(client.get("/api/jobs").json())
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, **opts})
    assert r.status_code == 422 and needle in r.json()["detail"], r.text
    assert len(client.get("/api/jobs").json()) == before


def _narrow_vms(client: httpx.Client) -> dict[str, Any]:
    """The vms simulator with a 0.1 mm surge rail: no parameter set can be feasible on it."""
    vms = client.get("/api/simulators/vms").json()["body"]
    lim = dict(vms["limits"], surge=dict(vms["limits"]["surge"], position_m=1e-4))
    return dict(vms, name="vms-narrow", limits=lim)


def _optimized_sets(client: httpx.Client) -> list[str]:
    return sorted(p["id"] for p in client.get("/api/parameter-sets").json() if p["origin"] == "optimizer")


def test_cancel_before_a_feasible_set_ends_cancelled_and_saves_nothing(client: httpx.Client) -> None:
    r = client.post("/api/trajectories", files={"file": ("jobs_long.csv", csv_bytes(90.0), "text/csv")})
    assert r.status_code == 201, r.text
    tid = r.json()["id"]
    before = _optimized_sets(client)
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": tid, "simulator": _narrow_vms(client)})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    wait_status(client, jid, {"running"}, timeout=60)
    t0 = time.monotonic()
    while not client.get(f"/api/jobs/{jid}").json()["progress"] and time.monotonic() - t0 < 30 * timeout_factor():
        time.sleep(0.05)  # let it get into the search
    assert client.delete(f"/api/jobs/{jid}").status_code == 200
    job = wait_status(client, jid, TERMINAL, timeout=60)
    assert job["status"] == "cancelled", job
    res = job["result"]
    assert res is not None and res["status"] == "cancelled" and res["feasible"] is False
    assert "before a feasible set" in res["message"]
    assert res["metrics"]["violations"] and res["metrics"]["travel"]["surge"] > 1
    assert not res.get("parameter_set_id")
    assert _optimized_sets(client) == before
    client.delete(f"/api/trajectories/{tid}")


def test_infeasible_optimisation_is_done_flagged_and_not_saved(client: httpx.Client, small_traj: str) -> None:
    before = _optimized_sets(client)
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": small_traj, "simulator": _narrow_vms(client),
                                       "seed": 0})
    assert r.status_code == 202, r.text
    job = wait_status(client, r.json()["id"], TERMINAL, timeout=180)
    assert job["status"] == "done", job
    res = job["result"]
    assert res["status"] == "infeasible" and res["feasible"] is False and "no feasible set" in res["message"]
    assert res["parameter_set_id"] is None and res["metrics"]["violations"]
    assert _optimized_sets(client) == before


def test_cancel_running_and_queued(client: httpx.Client) -> None:
    jid = client.post("/api/jobs", json={"kind": "sleep", "duration_s": 30}).json()["id"]
    wait_status(client, jid, {"running"})
    t0 = time.monotonic()
    r = client.delete(f"/api/jobs/{jid}")
    assert r.status_code == 200
    j = wait_status(client, jid, TERMINAL, timeout=10)
    # promptly: well before the 30 s job would end by itself (5 s on a quiet machine, scaled by the load)
    assert j["status"] == "cancelled" and time.monotonic() - t0 < min(5 * timeout_factor(), 25)
    assert client.delete(f"/api/jobs/{jid}").status_code == 409


def test_twenty_jobs_at_once_are_bounded(client: httpx.Client) -> None:
    results: list[httpx.Response] = []
    lock = threading.Lock()

    def submit() -> None:
        with httpx.Client(base_url=str(client.base_url), timeout=30) as c:
            r = c.post("/api/jobs", json={"kind": "sleep", "duration_s": 3})
        with lock:
            results.append(r)

    threads = [threading.Thread(target=submit) for _ in range(20)]
    for t in threads:
        t.start()
    assert client.get("/api/health", timeout=5).status_code == 200
    for t in threads:
        t.join()
    codes = sorted(r.status_code for r in results)
    accepted = [r.json()["id"] for r in results if r.status_code == 202]
    rejected = [r for r in results if r.status_code == 429]
    assert len(accepted) + len(rejected) == 20, codes
    assert 1 <= len(accepted) <= 18 and len(rejected) >= 2
    assert all("too many jobs" in r.json()["detail"] for r in rejected)
    assert client.get("/api/health", timeout=5).status_code == 200
    for jid in accepted:  # cancel what is still queued or running; every job is accounted for
        client.delete(f"/api/jobs/{jid}")
    for jid in accepted:
        assert wait_status(client, jid, TERMINAL, timeout=30)["status"] in ("done", "cancelled")
    # bounded, not broken: a new job is accepted once the queue drained
    jid = client.post("/api/jobs", json={"kind": "sleep", "duration_s": 0.1}).json()["id"]
    assert wait_status(client, jid, TERMINAL)["status"] == "done"


def test_kill9_restart_interrupted_and_rerun(tmp_path: Path) -> None:
    data = tmp_path / "data"
    srv = ServerProcess(data).start()
    try:
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            tid = c.post("/api/trajectories", files={"file": ("kill.csv", csv_bytes(6.0), "text/csv")}).json()["id"]
            body = {"name": "kept", "axes": {a: {"gain": 0.7, "washout": 0.4}
                                             for a in ("surge", "sway", "heave", "roll", "pitch", "yaw")}}
            pid = c.post("/api/parameter-sets", json=body).json()["id"]
            jid = c.post("/api/jobs", json={"kind": "sleep", "duration_s": 60}).json()["id"]
            wait_status(c, jid, {"running"})
            before = c.get(f"/api/trajectories/{tid}", params={"max_points": 100000}).json()
        srv.kill9()
        srv2 = ServerProcess(data)
        srv2.start()
        try:
            with httpx.Client(base_url=srv2.url, timeout=30) as c:
                after = c.get(f"/api/trajectories/{tid}", params={"max_points": 100000}).json()
                assert after["series"] == before["series"] and after["n"] == before["n"]
                assert c.get(f"/api/parameter-sets/{pid}").json()["body"]["axes"]["surge"]["gain"] == 0.7
                j = c.get(f"/api/jobs/{jid}").json()
                assert j["status"] == "interrupted" and j["error"]
                assert sse_events(c, f"/api/jobs/{jid}/events")[-1][1]["status"] == "interrupted"
                # seeding happens once: no duplicates after the restart
                ids = [s["id"] for s in c.get("/api/simulators").json()]
                assert ids.count("vms") == 1 and "vms-2" not in ids
                r = c.post(f"/api/jobs/{jid}/rerun")
                assert r.status_code == 202 and r.json()["rerun_of"] == jid
                new = r.json()["id"]
                assert new != jid
                wait_status(c, new, {"running"})
                c.delete(f"/api/jobs/{new}")
                assert wait_status(c, new, TERMINAL)["status"] == "cancelled"
        finally:
            srv2.stop()
    finally:
        srv.stop()


def test_token_required_when_configured(tmp_path: Path) -> None:
    token = "s3cret-token"
    srv = ServerProcess(tmp_path / "data", token=token).start()
    try:
        assert httpx.get(srv.url + "/api/health").status_code == 401
        assert httpx.get(srv.url + "/api/health").json()["detail"]
        bad = httpx.get(srv.url + "/api/health", headers={"Authorization": "Bearer wrong"})
        assert bad.status_code == 401
        assert httpx.get(srv.url + "/").status_code == 401
        assert httpx.get(srv.url + "/docs").status_code == 401
        ok = httpx.get(srv.url + "/api/health", headers={"Authorization": f"Bearer {token}"})
        assert ok.status_code == 200
        # the page opened as /?token=... sets the cookie and drops the token from the address
        r = httpx.get(srv.url + f"/?token={token}")
        assert r.status_code == 303 and r.headers["location"] == "/"
        assert "motiontune_token" in r.headers["set-cookie"] and "httponly" in r.headers["set-cookie"].lower()
        with httpx.Client(base_url=srv.url, cookies={"motiontune_token": token}, timeout=30) as c:
            assert c.get("/api/health").status_code == 200
            assert c.get("/").status_code == 200
            jid = c.post("/api/jobs", json={"kind": "sleep", "duration_s": 0.2}).json()["id"]
            events = sse_events(c, f"/api/jobs/{jid}/events")  # EventSource sends only cookies
            assert events[-1][0] == "status" and events[-1][1]["status"] == "done"
        with httpx.Client(base_url=srv.url, cookies={"motiontune_token": "nope"}) as c:
            assert c.get("/api/health").status_code == 401
            # the 3D viewer is behind the same check: its page and its websocket relay
            assert c.get("/viewer/").status_code == 401
            with pytest.raises(Exception, match="1008|403|rejected|closed"):
                viewer_relay_first_message(c, cookie="motiontune_token=nope")
        with httpx.Client(base_url=srv.url, cookies={"motiontune_token": token}, timeout=30) as c:
            assert c.get("/viewer/").status_code == 200
            assert viewer_relay_first_message(c, cookie=f"motiontune_token={token}") > 0
    finally:
        srv.stop()


def test_serve_refuses_public_host_without_token(tmp_path: Path) -> None:
    import subprocess
    import sys

    from mt_server import REPO

    env = {k: v for k, v in __import__("os").environ.items() if k != "MOTIONTUNE_TOKEN"}
    r = subprocess.run([sys.executable, "-m", "server.cli", "serve", "--host", "0.0.0.0", "--port", "0",
                        "--data-dir", str(tmp_path / "d")], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=30 * timeout_factor())
    assert r.returncode == 2 and "token" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "d").exists()


def test_jobs_ready_after_warm_up(client: httpx.Client) -> None:
    """The workers are started and warmed in the background: /api/health says when."""
    t0 = time.monotonic()
    while not client.get("/api/health").json()["jobs_ready"]:
        assert time.monotonic() - t0 < 120 * timeout_factor(), "the job workers never became ready"
        time.sleep(0.1)


# ----------------------------------------------------------------------------------------------
# the worker in-process: job status from the optimiser's typed status


def test_every_optimiser_status_maps_to_a_job_status() -> None:
    from typing import get_args

    from motioncore.optimize import Status
    from server.jobs.worker import JOB_STATUS_OF_RESULT, job_status_of

    assert set(JOB_STATUS_OF_RESULT) == set(get_args(Status))
    assert job_status_of("cancelled") == "cancelled"
    assert {job_status_of(s) for s in ("converged", "max_iterations", "infeasible")} == {"done"}
    with pytest.raises(RuntimeError, match="unknown status"):
        job_status_of("exploded")


class _Channel:
    def __init__(self) -> None:
        self.items: list[Any] = []

    def put(self, item: Any) -> None:
        self.items.append(item)


class _CancelAfter:
    """A cancel flag that turns on at its n-th poll."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.polls = 0

    def is_set(self) -> bool:
        self.polls += 1
        return self.polls > self.n


def test_worker_reports_cancel_by_status_not_message() -> None:
    """Cancelled before a feasible set: the core's message is 'cancelled before a feasible set was
    found' (not 'cancelled'); the job must still end cancelled, with the result as the core made it."""
    import numpy as np

    import motioncore as mc
    from server.jobs import worker

    t = np.arange(0.0, 20.0, 0.01)
    a = np.zeros((t.size, 6))
    a[:, 0] = np.sin(t)
    a[:, 2] = -mc.G0
    sim = mc.load_simulator("vms").to_dict()
    sim["limits"]["surge"]["position_m"] = 1e-4
    payload = {"time": t, "accel": a, "name": "cancel-test", "simulator": sim, "start": None, "weights": None,
               "options": mc.OptimizeOptions().to_dict(), "command": "{}"}
    worker.CANCEL_POLL_S, saved = 0.0, worker.CANCEL_POLL_S
    try:
        out = worker.run_job("7", "optimize", payload, _Channel(), _CancelAfter(3))
    finally:
        worker.CANCEL_POLL_S = saved
    assert out["status"] == "cancelled"
    res = out["result"]
    assert res["status"] == "cancelled" and res["feasible"] is False
    assert res["message"].startswith("cancelled before a feasible set")
    assert "job 7" in res["provenance"]["command"]
