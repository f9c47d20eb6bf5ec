"""The API in this process: the real app (real SQLite file, real job manager) through
``httpx.ASGITransport``, with a job runner of threads instead of worker processes.  The fast tier's
API check (``scripts/test.sh --fast``); tests/test_api.py and tests/test_jobs.py do the same on a
real server process."""

from __future__ import annotations

import asyncio
import queue
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from mt_server import csv_bytes
from mt_testutil import timeout_factor

import motioncore as mc
from motioncore.trajectory import parse_trajectory
from server.app import create_app
from server.jobs.manager import ProcessJobRunner
from server.settings import Settings


class ThreadJobRunner:
    """:class:`server.jobs.manager.JobRunner` in this process: a thread pool, one queue for the
    progress channel, ``threading.Event`` for cancel flags."""

    def __init__(self, max_workers: int = 2) -> None:
        self._pool = ThreadPoolExecutor(max_workers, thread_name_prefix="mt-test-job")
        self._channel: queue.Queue[Any] = queue.Queue()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)

    def channel(self) -> queue.Queue[Any]:
        return self._channel

    def event(self) -> threading.Event:
        return threading.Event()


class InProcessAPI:
    """The app's lifespan and an ``httpx.AsyncClient`` on an event loop of its own thread (Playwright's
    sync API may hold an event loop in the main thread), called synchronously."""

    def __init__(self, data_dir: Path) -> None:
        self.app = create_app(Settings.from_env(data_dir=data_dir, viewer=False, warm_up=False, test_jobs=True))
        self.loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self.loop.run_forever, name="mt-test-asgi", daemon=True)
        self._thread.start()
        self._lifespan = self.app.router.lifespan_context(self.app)
        self._call(self._lifespan.__aenter__())
        jobs = self.app.state.mt.jobs
        assert isinstance(jobs.runner, ProcessJobRunner) and not jobs.runner.started()  # nothing spawned
        jobs.runner = ThreadJobRunner()
        self.client = httpx.AsyncClient(transport=httpx.ASGITransport(app=self.app), base_url="http://127.0.0.1",
                                        timeout=120.0)

    def _call(self, coro: Any, timeout: float = 300.0) -> Any:
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout)

    def get(self, path: str, **kw: Any) -> httpx.Response:
        return self._call(self.client.get(path, **kw))  # type: ignore[no-any-return]

    def post(self, path: str, **kw: Any) -> httpx.Response:
        return self._call(self.client.post(path, **kw))  # type: ignore[no-any-return]

    def close(self) -> None:
        try:
            self._call(self.client.aclose())
            self._call(self._lifespan.__aexit__(None, None, None))
        finally:
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(30)


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[InProcessAPI]:
    a = InProcessAPI(tmp_path_factory.mktemp("mt-inprocess") / "data")
    try:
        yield a
    finally:
        a.close()


@pytest.fixture(scope="module")
def small(api: InProcessAPI) -> str:
    r = api.post("/api/trajectories", files={"file": ("inprocess.csv", csv_bytes(12.0), "text/csv")})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def test_health_and_the_shipped_catalogue(api: InProcessAPI) -> None:
    h = api.get("/api/health").json()
    assert h["status"] == "ok" and h["trajectories"] >= 1
    assert {"vms", "hexapod"} <= {s["id"] for s in api.get("/api/simulators").json()}
    assert api.get("/api/parameter-sets").json()


def test_drive_answers_what_the_core_computes(api: InProcessAPI, small: str) -> None:
    """The API's drive of an uploaded CSV vs the core run on the same file here: the request's
    parameters, units and the metric reach the kernel unchanged (same kernel, same CPU: 1e-12)."""
    ps = mc.ParameterSet.uniform(0.6, 0.8)
    body = {"name": "inline", "axes": {a: {"gain": 0.6, "washout": 0.8} for a in mc.AXES}}
    r = api.post("/api/drive", json={"trajectory": small, "params": body, "simulator": "vms", "margin": 0.9})
    assert r.status_code == 200, r.text
    d = r.json()
    res = mc.drive(parse_trajectory(csv_bytes(12.0), name="inprocess"), ps, mc.load_simulator("vms"))
    m = mc.evaluate(res, None, 0.9)
    assert d["metrics"]["emc"] == pytest.approx(m.emc, rel=1e-12)
    assert d["metrics"]["feasible"] is m.feasible
    for a in mc.AXES:
        assert d["metrics"]["travel"][a] == pytest.approx(m.travel[a], rel=1e-12), a
    # the histories are sent rounded (6 significant digits) and thinned: within that rounding
    assert np.max(np.abs(d["position"]["surge"])) == pytest.approx(np.max(np.abs(res.position[:, 0])), rel=1e-2)


def test_bad_input_names_the_field_and_stores_nothing(api: InProcessAPI, small: str) -> None:
    before = api.get("/api/parameter-sets").json()
    bad = {"name": "bad", "axes": {a: {"gain": 0.6, "washout": 0.8} for a in mc.AXES}}
    bad["axes"]["surge"]["gain"] = -1.0
    r = api.post("/api/parameter-sets", json=bad)
    assert r.status_code == 422 and "surge" in r.json()["detail"] and "gain" in r.json()["detail"], r.text
    assert api.get("/api/parameter-sets").json() == before
    r = api.post("/api/drive", json={"trajectory": "no-such-trajectory", "params": bad})
    assert r.status_code in (404, 422) and r.json()["detail"]


def test_an_optimisation_job_runs_in_the_thread_runner(api: InProcessAPI, small: str) -> None:
    r = api.post("/api/jobs", json={"kind": "optimize", "trajectory": small, "start": "paper-illustrative",
                                    "simulator": "vms", "margin": 0.9, "seed": 3, "method": "local"})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    deadline = time.monotonic() + 600 * timeout_factor()   # a ceiling only: the loop ends when the job does
    while (job := api.get(f"/api/jobs/{jid}").json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, job
        time.sleep(0.05)
    assert job["status"] == "done", job
    res = job["result"]
    assert res["feasible"] is True and res["metrics"]["emc"] <= res["start_metrics"]["emc"] + 1e-9
    assert res["metrics"]["margin"] == 0.9
    # the saved set re-drives to the EMC the job reported (the set is the one the optimiser found)
    d = api.post("/api/drive", json={"trajectory": small, "params": res["parameter_set_id"], "margin": 0.9}).json()
    assert d["metrics"]["emc"] == pytest.approx(res["metrics"]["emc"], rel=1e-9)
    assert api.get(f"/api/parameter-sets/{res['parameter_set_id']}").json()["origin"] == "optimizer"
