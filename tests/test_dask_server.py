"""The server's Dask setting (issue 12): ``motiontune serve --dask-scheduler`` / ``MOTIONTUNE_DASK_SCHEDULER``.

A real ``LocalCluster`` of two worker processes on 127.0.0.1 and real uvicorn servers
(:mod:`mt_server`): the same group optimise job on the 3-member test family gives the same result
on a server with the setting (its members' evaluations run as tasks on the cluster) as on one
without; a closed port fails the job with a message naming the setting, and the server goes on.
"""

from __future__ import annotations

import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest
from mt_server import ServerProcess, free_port
from mt_testutil import timeout_factor

pytest.importorskip("distributed")


FAMILY = Path(__file__).resolve().parent / "data" / "families" / "test_pulses"
JOB = {"kind": "optimize", "robust": "worst", "margin": 0.9, "seed": 2, "start": "paper-illustrative"}


def _samples(base: Path) -> Path:
    d = base / "samples"
    shutil.copytree(FAMILY, d / "families" / "test_pulses")
    return d


def _server(base: Path, name: str, env: dict[str, str] | None = None, args: tuple[str, ...] = ()) -> ServerProcess:
    (base / name).mkdir()
    return ServerProcess(base / name / "data", env={"MOTIONTUNE_SAMPLES_DIR": str(_samples(base / name)), **(env or {})},
                         args=args).start()


# dask_client: the session's cluster (tests/conftest.py)


def _group_job(url: str) -> dict[str, Any]:
    with httpx.Client(base_url=url, timeout=60.0) as c:
        g = next(g for g in c.get("/api/groups").json() if g["name"] == "test pulses")
        r = c.post("/api/jobs", json={**JOB, "group": g["id"]})
        assert r.status_code == 202, r.text
        jid = r.json()["id"]
        t0 = time.monotonic()
        while (job := c.get(f"/api/jobs/{jid}").json())["status"] in ("queued", "running"):
            assert time.monotonic() - t0 < 120 * timeout_factor(), job
            time.sleep(0.1)
        return dict(job)


def _comparable(res: dict[str, Any]) -> dict[str, Any]:
    """The result without what differs between two servers: wall time, the executor, the stored set's
    id, and the command line (it names the job)."""
    d = {k: v for k, v in res.items() if k not in ("wall_s", "executor", "parameter_set_id")}
    d["provenance"] = {k: v for k, v in d["provenance"].items() if k != "command"}
    # the work done, not the result: in process the search cuts losing trials short (docs/optimizer.md
    # "Cut-off"), through an executor it drives them whole; the search's path and numbers are the same
    d["convergence"] = {k: v for k, v in d["convergence"].items() if k not in ("drive_steps", "cut_off")}
    d["params"] = {**d["params"], "provenance": {k: v for k, v in d["params"]["provenance"].items() if k != "command"}}
    return d


def _sums_tasks_run(client: Any) -> int:
    """How many batch-kernel tasks (``_sums_task``, prefix ``sums_task``) finished on the cluster so far."""
    def count(dask_scheduler: Any) -> int:
        tp = dask_scheduler.task_prefixes.get("sums_task")
        return 0 if tp is None else int(tp.state_counts.get("memory", 0))

    return int(client.run_on_scheduler(count))


def test_group_job_on_the_cluster_equals_in_process(tmp_path: Path, dask_client: Any) -> None:
    address = dask_client.scheduler.address
    with ThreadPoolExecutor(2) as pool:  # the two servers start, and run their jobs, side by side
        starting = [pool.submit(_server, tmp_path, "plain"),
                    pool.submit(_server, tmp_path, "dask", {"MOTIONTUNE_DASK_SCHEDULER": address})]
        plain, dask = (f.result() for f in starting)
        try:
            assert httpx.get(plain.url + "/api/health").json()["dask_scheduler"] is False
            health = httpx.get(dask.url + "/api/health").json()
            assert health["dask_scheduler"] is True and address not in str(health)
            before = _sums_tasks_run(dask_client)
            a, b = pool.map(_group_job, (plain.url, dask.url))
            tasks = _sums_tasks_run(dask_client) - before
        finally:
            plain.stop()
            dask.stop()
    assert a["status"] == b["status"] == "done", (a, b)
    ra, rb = a["result"], b["result"]
    assert ra["executor"] == {"kind": "in-process"}
    assert rb["executor"] == {"kind": "dask", "scheduler": address, "workers": 2}
    assert tasks >= rb["iterations"], tasks  # every generation's members went to the cluster
    assert len(rb["members"]) == 2 and len(rb["held_out"]) == 1
    assert _comparable(ra) == _comparable(rb)  # same seed, same numbers, bit for bit


def test_unreachable_scheduler_fails_the_job_and_the_server_goes_on(tmp_path: Path) -> None:
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    srv = _server(tmp_path, "closed", args=("--dask-scheduler", address, "--dask-connect-timeout", "2"))
    try:
        assert httpx.get(srv.url + "/api/health").json()["dask_scheduler"] is True
        job = _group_job(srv.url)
        assert job["status"] == "failed" and job["result"] is None, job
        assert "Dask scheduler (--dask-scheduler) is unreachable" in job["error"] and address in job["error"], job
        assert "\n" not in job["error"]
        with httpx.Client(base_url=srv.url, timeout=30.0) as c:  # still serving: a test job runs to the end
            assert c.get("/api/health").status_code == 200
            jid = c.post("/api/jobs", json={"kind": "sleep", "duration_s": 0.2}).json()["id"]
            t0 = time.monotonic()
            while (j := c.get(f"/api/jobs/{jid}").json())["status"] in ("queued", "running"):
                assert time.monotonic() - t0 < 30 * timeout_factor(), j
                time.sleep(0.05)
            assert j["status"] == "done", j
    finally:
        srv.stop()


@pytest.mark.parametrize("args, needle", [
    (("--dask-scheduler", "127.0.0.1:8786"), "not an address like tcp://"),
    (("--dask-scheduler", "tcp://127.0.0.1:8786", "--dask-connect-timeout", "0"), "--dask-connect-timeout must be > 0"),
])
def test_serve_refuses_a_bad_dask_setting(tmp_path: Path, args: tuple[str, ...], needle: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    from server.cli import main

    rc = main(["serve", "--port", str(free_port()), "--data-dir", str(tmp_path / "data"), *args])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "data").exists()  # refused before anything is created
