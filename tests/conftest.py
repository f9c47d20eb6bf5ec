"""Shared fixtures: one real server for the API/job tests, and one real Chromium for the session.

Playwright's sync API allows one running instance per thread, so every test that needs a browser
(tests/browser/ and the hardening tests) shares the ``browser`` fixture defined here.
"""

from __future__ import annotations

import inspect
import os
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings as hypothesis_settings
from mt_server import ServerProcess
from mt_testutil import HYPOTHESIS_PROFILE_ENV, timeout_factor

CHROMIUM = os.environ.get("MOTIONTUNE_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
    "--no-first-run", "--no-default-browser-check", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]


# Hypothesis: ``full`` (scripts/test.sh, .ci/run) keeps every property test's own example count; ``fast``
# (scripts/test.sh --fast) runs a quarter of it (mt_testutil.examples).  The inputs that once found a bug
# are kept as explicit examples (e.g. tests/test_csv_parser_fuzz.py::test_examples), tried in both.
hypothesis_settings.register_profile("full", deadline=None, print_blob=True)
hypothesis_settings.register_profile("fast", deadline=None, print_blob=True, max_examples=25)
hypothesis_settings.load_profile(os.environ.get(HYPOTHESIS_PROFILE_ENV, "full"))


SLOW_MODULES = {
    # real server processes (uvicorn, each with a worker pool), a Dask cluster, or Chromium
    "test_api.py", "test_api_fuzz.py", "test_api_groups.py", "test_api_omct.py", "test_dask_server.py",
    "test_distributed.py", "test_hardening.py", "test_jobs.py", "test_memory.py", "test_shutdown.py",
    "test_tradeoff_jobs.py",
    # the README's and the examples' own commands, end to end; live flights in real time (processes)
    "test_readme.py", "test_examples.py", "test_live_flight.py",
}
"""Modules whose every test is ``slow``: ``scripts/test.sh --fast`` leaves them out.  Single heavy
tests elsewhere carry ``@pytest.mark.slow`` themselves; tests/browser/ is ``slow`` as a whole, and so is
every test that uses a server process or Chromium through a fixture (``SLOW_FIXTURES``)."""

SLOW_FIXTURES = {"api_server", "mt_server", "browser", "page", "chromium", "dask_client"}
"""Fixtures that start a real server process, Chromium or a Dask cluster: a test using one is ``slow``;
so is a test whose own body, or any fixture it uses (a module's own server, say), starts one (``STARTS``)."""

STARTS = re.compile(r"\b(ServerProcess|Server|sync_playwright)\(|\bmd\.cluster\(|(?<![\w.])_start\(")
"""A server process (the harness, or a module's own ``_start`` helper), Chromium, a Dask cluster."""
_starts_cache: dict[object, bool] = {}


def _starts_a_process(fn: object) -> bool:
    """Whether the source of ``fn`` starts a server process, Chromium or a Dask cluster."""
    if fn not in _starts_cache:
        try:
            src = inspect.getsource(fn)  # type: ignore[arg-type]
        except (OSError, TypeError):
            src = ""
        _starts_cache[fn] = STARTS.search(src) is not None
    return _starts_cache[fn]


def _uses_a_process(item: pytest.Item) -> bool:
    if SLOW_FIXTURES.intersection(getattr(item, "fixturenames", ())):
        return True
    info = getattr(item, "_fixtureinfo", None)
    defs = getattr(info, "name2fixturedefs", {}) if info is not None else {}
    if any(_starts_a_process(d.func) for ds in defs.values() for d in ds):
        return True
    fn = getattr(item, "function", None)
    return fn is not None and _starts_a_process(fn)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    slow = pytest.mark.slow
    factor = timeout_factor()
    for item in items:
        mark = item.get_closest_marker("timeout")   # a ceiling for a quiet machine (or the ini's), scaled
        base = float(mark.args[0]) if mark is not None and mark.args else float(config.getini("timeout") or 0)
        if base > 0 and factor > 1:
            item.add_marker(pytest.mark.timeout(base * factor))
        path = Path(str(item.fspath))
        if (path.name in SLOW_MODULES or "browser" in path.parts or "browser" in item.keywords
                or _uses_a_process(item)):
            item.add_marker(slow)


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="session")
def api_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    base: Path = tmp_path_factory.mktemp("mt-server")
    # the one test server that warms its job workers (tests/test_jobs.py::test_jobs_ready_after_warm_up
    # checks it); every other server starts without (mt_server.ServerProcess)
    srv = ServerProcess(base / "data", warm=True).start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="session")
def dask_client() -> Iterator[object]:
    """One local Dask cluster for the session (two worker processes on 127.0.0.1, warmed): the tests of
    the scale-out (tests/test_distributed.py) and of the server's Dask setting (tests/test_dask_server.py)
    share it; only the tests of ``--workers`` itself start their own."""
    pytest.importorskip("distributed")
    from motioncore import distributed as md

    with md.cluster(workers=2) as c:  # LocalCluster(n_workers=2, processes=True, host=127.0.0.1)
        yield c
