"""A real ``motiontune serve`` in a subprocess, for the API and job tests (uvicorn, SQLite, viser)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).resolve().parent.parent
HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServerProcess:
    """``python -m server.cli serve`` on 127.0.0.1 with a free port and the given data dir."""

    def __init__(self, data_dir: Path, token: str | None = None, env: dict[str, str] | None = None,
                 args: tuple[str, ...] = ()) -> None:
        self.data_dir = data_dir
        self.args = tuple(args)  # more ``serve`` options
        self.token = token
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {**os.environ, "MOTIONTUNE_TEST_JOBS": "1", **(env or {})}
        self.env.pop("MOTIONTUNE_TOKEN", None)
        self.proc: subprocess.Popen[bytes] | None = None
        self.startup_s = 0.0

    def start(self, timeout: float = 30.0) -> ServerProcess:
        cmd = [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(self.port),
               "--data-dir", str(self.data_dir)]
        if self.token:
            cmd += ["--token", self.token]
        cmd += list(self.args)
        t0 = time.monotonic()
        self.log = open(self.data_dir.parent / f"server-{self.port}.log", "wb")  # noqa: SIM115
        self.proc = subprocess.Popen(cmd, cwd=REPO, env=self.env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        while time.monotonic() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self.read_log()}")
            try:
                if httpx.get(self.url + "/api/health", headers=headers, timeout=1.0).status_code == 200:
                    self.startup_s = time.monotonic() - t0
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"server did not become healthy: {self.read_log()}")

    def read_log(self) -> str:
        try:
            return (self.data_dir.parent / f"server-{self.port}.log").read_text(errors="replace")[-3000:]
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
