"""The job workers' warm-up says why it did not finish (issue 26, item 7: the first ``scripts/run.sh``
logged ``warming the job workers failed:`` with an empty reason).

The cause, reproduced on a fresh clone with an empty numba cache on this 2-core machine: every
worker compiles the kernels, which took longer than the warm-up's 120 s wait, and
``TimeoutError()`` has no message.  A real server needs minutes of compilation to show it, so the
manager is driven here with runners whose warm-up ends the ways a real one can.

Also here, with a runner of the same kind: the job's final progress is stored even when its message on the
progress channel arrives after the job's end."""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import pytest

from server.jobs.manager import JobManager, describe_error
from server.store import Store


class _Runner:
    """A job runner whose warm-up raises ``exc`` (or returns) once ``go`` is set."""

    def __init__(self, exc: BaseException | None) -> None:
        self.exc = exc
        self.go = threading.Event()

    def warm(self) -> list[dict[str, Any]]:
        self.go.wait(30)
        if self.exc is not None:
            raise self.exc
        return [{"pid": 1, "warm_s": 0.1}]

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        raise AssertionError("no job in this test")

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass

    def channel(self) -> Any:
        raise AssertionError

    def event(self) -> Any:
        raise AssertionError


@pytest.mark.parametrize("exc,needle", [(TimeoutError(), "TimeoutError (no message)"),
                                        (EOFError(), "EOFError (no message)"),
                                        (RuntimeError("pool\nbroke"), "RuntimeError: pool broke")])
def test_a_failed_warm_up_names_its_cause(tmp_path: Path, caplog: pytest.LogCaptureFixture,
                                          exc: BaseException, needle: str) -> None:
    store = Store(tmp_path / "data").open()
    runner = _Runner(exc)
    jobs = JobManager(store, runner)  # type: ignore[arg-type]
    try:
        with caplog.at_level(logging.INFO, logger="motiontune"):
            jobs.start(warm=True)
            assert not jobs.ready
            runner.go.set()
            assert jobs._warm_thread is not None
            jobs._warm_thread.join(30)
        assert jobs.ready  # jobs still run: only the first is slower
        lines = [r.getMessage() for r in caplog.records if "warming the job workers failed" in r.getMessage()]
        assert len(lines) == 1, lines
        assert lines[0].endswith(needle), lines[0]
    finally:
        jobs.shutdown()
        store.close()


def test_describe_error() -> None:
    assert describe_error(TimeoutError()) == "TimeoutError (no message)"
    assert describe_error(ValueError("a  b\nc")) == "ValueError: a b c"


class _LateChannel:
    """A progress channel that delivers nothing until released: the worker's last progress item then
    reaches the manager only after the job's end (the order seen once on CI, where the stored final
    progress of a sweep was the one before the last)."""

    def __init__(self) -> None:
        self.items: list[Any] = []
        self.release = threading.Event()

    def put(self, item: Any) -> None:
        self.items.append(item)

    def get(self, timeout: float | None = None) -> Any:
        if self.release.wait(timeout) and self.items:
            return self.items.pop(0)
        import queue

        raise queue.Empty


class _ThreadRunner:
    """Runs the job in a thread of this process; its channel is late (above)."""

    def __init__(self) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.pool = ThreadPoolExecutor(1)
        self.chan = _LateChannel()

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        return self.pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.pool.shutdown(wait=wait, cancel_futures=cancel_futures)

    def channel(self) -> Any:
        return self.chan

    def event(self) -> Any:
        return threading.Event()


def test_the_final_progress_is_stored_when_its_message_comes_late(tmp_path: Path) -> None:
    store = Store(tmp_path / "data").open()
    runner = _ThreadRunner()
    jobs = JobManager(store, runner, test_jobs=True)  # type: ignore[arg-type]
    try:
        jobs.start(warm=False)
        jid = jobs.submit("sleep", {"kind": "sleep"}, {"duration_s": 0.3})
        deadline = time.monotonic() + 60
        while store.get_job(jid)["status"] not in ("done", "failed") and time.monotonic() < deadline:
            time.sleep(0.02)
        job = store.get_job(jid)
        assert job["status"] == "done", job
        sent = [d for (_, typ, d) in runner.chan.items if typ == "progress"]
        assert sent and sent[-1]["final"] is True  # nothing of it was delivered before the end
        # the stored progress is the worker's last item (its iteration count), not an earlier one
        assert job["progress"] == sent[-1], (job["progress"], sent[-1])
        runner.chan.release.set()  # the late copies now arrive, after the end: they change nothing
        time.sleep(0.5)
        assert store.get_job(jid)["progress"] == sent[-1]
    finally:
        jobs.shutdown()
        store.close()
