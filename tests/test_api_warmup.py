"""The job workers' warm-up says why it did not finish (issue 26, item 7: the first ``scripts/run.sh``
logged ``warming the job workers failed:`` with an empty reason).

The cause, reproduced on a fresh clone with an empty numba cache on this 2-core machine: every
worker compiles the kernels, which took longer than the warm-up's 120 s wait, and
``TimeoutError()`` has no message.  A real server needs minutes of compilation to show it, so the
manager is driven here with runners whose warm-up ends the ways a real one can."""

from __future__ import annotations

import logging
import threading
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
