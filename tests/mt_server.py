"""A real ``motiontune serve`` in a subprocess, for the API and job tests (uvicorn, SQLite, viser)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from mt_testutil import timeout_factor

REPO = Path(__file__).resolve().parent.parent
HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServerProcess:
    """``python -m server.cli serve`` on 127.0.0.1 with a free port and the given data dir: the one
    server harness of the tests (tests/browser/mt_browser.py's ``Server`` is this with the browser
    tests' defaults).

    ``warm``: warm the job workers at startup (``MOTIONTUNE_WARM_UP``). Off by default: warming
    spawns the worker pool and runs two optimisations in each worker, ~10 s of CPU per server on
    this 2-core machine, which only the tests of the warm-up itself need (the session ``api_server``
    keeps it on); without it the pool starts on the first job, from the same numba cache.
    ``test_jobs``: enable the ``sleep`` job kind (``MOTIONTUNE_TEST_JOBS``).
    ``log_path``: where the server's output goes (default ``server-PORT.log`` beside the data dir).
    """

    def __init__(self, data_dir: Path, token: str | None = None, env: dict[str, str] | None = None,
                 args: tuple[str, ...] = (), *, warm: bool = False, test_jobs: bool = True,
                 log_path: Path | None = None) -> None:
        self.data_dir = data_dir
        self.args = tuple(args)  # more ``serve`` options
        self.token = token
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {**os.environ, "MOTIONTUNE_TEST_JOBS": "1" if test_jobs else "0",
                    "MOTIONTUNE_WARM_UP": "1" if warm else "0", **(env or {})}
        self.env.pop("MOTIONTUNE_TOKEN", None)
        self._log_path = log_path
        self.proc: subprocess.Popen[bytes] | None = None
        self.startup_s = 0.0

    @property
    def log_path(self) -> Path:
        return self._log_path or self.data_dir.parent / f"server-{self.port}.log"

    def start(self, timeout: float = 60.0) -> ServerProcess:
        """Start and wait until ``/api/health`` answers; ``timeout`` is a ceiling for a quiet machine,
        scaled by the load (:func:`mt_testutil.timeout_factor`)."""
        timeout *= timeout_factor()
        cmd = [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(self.port),
               "--data-dir", str(self.data_dir)]
        if self.token:
            cmd += ["--token", self.token]
        cmd += list(self.args)
        t0 = time.monotonic()
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, cwd=REPO, env=self.env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        health = f"http://127.0.0.1:{self.port}/api/health"
        while time.monotonic() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self.read_log()}")
            try:
                if httpx.get(health, headers=headers, timeout=2.0).status_code == 200:
                    self.startup_s = time.monotonic() - t0
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"server did not become healthy in {timeout:.0f} s: {self.read_log()}")

    def read_log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-3000:]
        except OSError:
            return ""

    def kill9(self) -> None:
        """SIGKILL the server process only (its workers notice their parent is gone and exit)."""
        assert self.proc is not None
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                pass
        # whatever is left in the server's own session (its workers), by process group id
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc = None
        log = getattr(self, "log", None)
        if log is not None:
            log.close()


def module_server(prefix: str, env: dict[str, str] | None = None, client_timeout: float = 30.0) -> tuple[Any, Any]:
    """A module's own server and a client of it, as two module-scoped fixtures: ``srv, client =
    module_server("mt-x", env={...})`` at module level (the server started with ``env`` in a fresh data
    dir under ``prefix``, stopped after the module)."""
    import pytest

    @pytest.fixture(scope="module")
    def srv(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
        s = ServerProcess(tmp_path_factory.mktemp(prefix) / "data", env=env).start()
        try:
            yield s
        finally:
            s.stop()

    @pytest.fixture(scope="module")
    def client(srv: ServerProcess) -> Iterator[httpx.Client]:
        with httpx.Client(base_url=srv.url, timeout=client_timeout) as c:
            yield c

    return srv, client


def csv_bytes(duration_s: float = 10.0, rate_hz: float = 100.0, amp: float = 3.0) -> bytes:
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    cols = np.column_stack([t, amp * np.sin(0.8 * t) * np.exp(-((t - duration_s / 3) / 3) ** 2),
                            0.5 * np.sin(0.3 * t), -32.174 + 1.5 * np.sin(1.1 * t),
                            2 * np.sin(0.9 * t), 1.5 * np.cos(0.5 * t), 0.3 * np.sin(0.2 * t)])
    lines = [HEADER] + [",".join(f"{v:.6g}" for v in row) + "\n" for row in cols]
    return "".join(lines).encode()


def viewer_relay_first_message(client: httpx.Client, cookie: str | None = None) -> int:
    """Open the viewer's websocket through /viewer as viser's client does; size of the first message.

    Uses the synchronous websocket client: other tests (Playwright's sync API) may hold an event
    loop in this thread, so no asyncio here.
    """
    from websockets.sync.client import connect

    url = str(client.base_url).replace("http://", "ws://").rstrip("/") + "/viewer"
    headers = {"Cookie": cookie} if cookie else None
    with connect(url, subprotocols=["viser-v1.1.1"], additional_headers=headers,  # type: ignore[list-item]
                 open_timeout=10, max_size=None) as ws:
        return len(ws.recv(timeout=10))
