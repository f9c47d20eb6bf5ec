"""Shared fixtures for the API/job tests: one real server for the session."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from mt_server import ServerProcess


@pytest.fixture(scope="session")
def api_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    base: Path = tmp_path_factory.mktemp("mt-server")
    srv = ServerProcess(base / "data").start()
    try:
        yield srv
    finally:
        srv.stop()
