"""Clean shutdown of a real ``motiontune serve``: SIGTERM / SIGINT end it with exit 0 after the
graceful shutdown (running jobs marked 'interrupted'), with no traceback in its output; a dropped
3D-viewer websocket is one INFO line at most."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import httpx
import pytest
from mt_server import ServerProcess
from mt_testutil import timeout_factor


def _wait_status(c: httpx.Client, jid: str, want: set[str], timeout: float = 30.0) -> dict[str, object]:
    deadline = time.monotonic() + timeout * timeout_factor()   # a ceiling, scaled by the load
    while time.monotonic() < deadline:
        j = c.get(f"/api/jobs/{jid}").json()
        if j["status"] in want:
            return dict(j)
        time.sleep(0.05)
    raise AssertionError(f"job {jid} never reached {want}")


def _log(srv: ServerProcess) -> str:
    return (srv.data_dir.parent / f"server-{srv.port}.log").read_text(errors="replace")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_shuts_down_cleanly_with_exit_0(tmp_path: Path, sig: signal.Signals) -> None:
    data = tmp_path / "data"
    srv = ServerProcess(data).start(60)
    assert srv.proc is not None
    try:
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            jid = c.post("/api/jobs", json={"kind": "sleep", "duration_s": 60}).json()["id"]
            _wait_status(c, jid, {"running"})
        srv.proc.send_signal(sig)
        rc = srv.proc.wait(30)
    finally:
        srv.stop()
    log = _log(srv)
    assert rc == 0, f"exit status {rc}: {log[-2000:]}"
    assert "Traceback" not in log and "Exception in ASGI application" not in log, log[-3000:]
    srv2 = ServerProcess(data).start(60)
    try:
        with httpx.Client(base_url=srv2.url, timeout=30) as c:
            j = c.get(f"/api/jobs/{jid}").json()
            assert j["status"] == "interrupted" and j["error"]
    finally:
        srv2.stop()


def test_dropped_viewer_socket_is_one_info_line(tmp_path: Path) -> None:
    from websockets.sync.client import connect

    srv = ServerProcess(tmp_path / "data").start(60)
    try:
        for abrupt in (True, False):
            ws = connect(srv.url.replace("http://", "ws://") + "/viewer", subprotocols=["viser-v1.1.1"],  # type: ignore[list-item]
                         open_timeout=10, max_size=None)
            ws.recv(timeout=10)
            if abrupt:
                ws.socket.close()  # the network drops: no close frame
            else:
                ws.close()
        deadline = time.monotonic() + 10 * timeout_factor()
        while time.monotonic() < deadline and _log(srv).count("3D viewer connection ended") < 1:
            time.sleep(0.1)
        time.sleep(1.0)
        assert srv.proc is not None
        srv.proc.send_signal(signal.SIGTERM)
        assert srv.proc.wait(30) == 0
    finally:
        srv.stop()
    log = _log(srv)
    assert "Traceback" not in log and "Exception in ASGI application" not in log, log[-3000:]
    ended = [ln for ln in log.splitlines() if "3D viewer connection ended" in ln]
    assert 1 <= len(ended) <= 2 and all(ln.startswith("INFO") for ln in ended), ended
