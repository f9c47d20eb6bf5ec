"""Shared fixtures: one real server for the API/job tests, and one real Chromium for the session.

Playwright's sync API allows one running instance per thread, so every test that needs a browser
(tests/browser/ and the hardening tests) shares the ``browser`` fixture defined here.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from mt_server import ServerProcess

CHROMIUM = os.environ.get("MOTIONTUNE_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-background-networking",
    "--no-first-run", "--no-default-browser-check", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]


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
    srv = ServerProcess(base / "data").start()
    try:
        yield srv
    finally:
        srv.stop()
