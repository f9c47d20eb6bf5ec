"""Large JSON bodies and the event loop (issue 25, item 2), and the strict job fields.

- a real uvicorn (this process, a thread, 127.0.0.1, the project's ``GuardedH11Protocol``) in front
  of :class:`server.errors.JsonDepthMiddleware`: however many large bodies arrive at once, at most
  ``LARGE_BODY_SLOTS`` are read at a time, and each is checked and parsed in a worker thread, never on
  the event loop's thread;
- a real ``motiontune serve``: a large body means what the same small body means (NaN refused as
  "not a number", malformed JSON the same 422), job fields refuse NaN as not a number, and
  ``/api/health``'s trajectory count follows uploads and deletes.
"""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn
from mt_server import csv_bytes, free_port, module_server

from server import errors
from server.httpserver import uvicorn_limits

CEILING_S = 30.0  # last-resort bound on waiting for a condition (loaded machine); never a speed budget


class _Counting(errors.JsonDepthMiddleware):
    """The JSON guard, counting the bodies it is reading at once."""

    entered = 0
    active = 0
    peak = 0

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            type(self).entered += 1
        await super().__call__(scope, receive, send)

    @staticmethod
    async def _read(scope: Any, receive: Any, send: Any) -> Any:
        c = _Counting
        c.active += 1
        c.peak = max(c.peak, c.active)
        try:
            return await errors.JsonDepthMiddleware._read(scope, receive, send)
        finally:
            c.active -= 1


async def _echo(scope: Any, receive: Any, send: Any) -> None:
    """The app behind the guard: says whether the guard left a parsed body, and its length."""
    if scope["type"] == "lifespan":
        while (await receive())["type"] != "lifespan.shutdown":
            await send({"type": "lifespan.startup.complete"})
        await send({"type": "lifespan.shutdown.complete"})
        return
    parsed = scope.get(errors.PARSED_JSON_KEY)
    body = json.dumps({"parsed": errors.PARSED_JSON_KEY in scope,
                       "n": len(parsed) if isinstance(parsed, list) else None}).encode()
    await send({"type": "http.response.start", "status": 200,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


@pytest.fixture
def guarded(monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[int, dict[str, Any]]]:
    """uvicorn on a free loopback port serving ``_echo`` behind the counting guard; yields the port
    and a record of which threads parsed a body."""
    seen: dict[str, Any] = {"parse_threads": []}
    real = errors.check_and_parse_json

    def recording(body: bytes, limit: int = errors.MAX_JSON_DEPTH) -> Any:
        seen["parse_threads"].append(threading.get_ident())
        return real(body, limit)

    monkeypatch.setattr(errors, "check_and_parse_json", recording)
    _Counting.entered = _Counting.active = _Counting.peak = 0
    port = free_port()
    config = uvicorn.Config(_Counting(_echo), host="127.0.0.1", port=port, log_level="warning",
                            **uvicorn_limits())
    server = uvicorn.Server(config)

    def run() -> None:
        seen["loop_thread"] = threading.get_ident()
        asyncio.run(server.serve())

    t = threading.Thread(target=run, daemon=True)
    t.start()
    deadline = time.monotonic() + CEILING_S
    while not server.started:
        assert time.monotonic() < deadline and t.is_alive(), "uvicorn did not start"
        time.sleep(0.02)
    try:
        yield port, seen
    finally:
        server.should_exit = True
        t.join(CEILING_S)


def _read_json_response(s: socket.socket, deadline: float) -> tuple[int, Any]:
    data = b""
    while b"\r\n\r\n" not in data:
        s.settimeout(max(0.1, deadline - time.monotonic()))
        chunk = s.recv(65536)
        assert chunk, "closed without an answer"
        data += chunk
    head, _, rest = data.partition(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    n = int([ln.split(b":", 1)[1] for ln in head.split(b"\r\n") if ln.lower().startswith(b"content-length")][0])
    while len(rest) < n:
        s.settimeout(max(0.1, deadline - time.monotonic()))
        chunk = s.recv(65536)
        assert chunk
        rest += chunk
    return status, json.loads(rest[:n])


def test_large_bodies_are_read_a_few_at_a_time_and_parsed_off_the_loop(guarded: tuple[int, dict[str, Any]]) -> None:
    """Six 300 kB bodies, each sent half and held: the guard reads ``LARGE_BODY_SLOTS`` of them and
    leaves the rest unread; once all are sent, every one is answered, with its parse done in a
    worker thread and handed to the app."""
    port, seen = guarded
    slots = errors.JsonDepthMiddleware.LARGE_BODY_SLOTS
    n_clients = slots + 4
    body = b"[" + b"0," * 149_999 + b"0]"
    half = len(body) // 2
    socks = []
    for _ in range(n_clients):
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(f"POST /x HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                  f"Content-Length: {len(body)}\r\n\r\n".encode() + body[:half])
        socks.append(s)
    try:
        deadline = time.monotonic() + CEILING_S
        # every request has reached the guard, and as many reads as it allows have begun
        while not (_Counting.entered == n_clients and _Counting.active >= min(slots, n_clients)):
            assert time.monotonic() < deadline, (_Counting.entered, _Counting.active)
            time.sleep(0.02)
        for s in socks:
            s.sendall(body[half:])
        for s in socks:
            status, answer = _read_json_response(s, deadline)
            assert status == 200 and answer == {"parsed": True, "n": 150_000}, (status, answer)
    finally:
        for s in socks:
            s.close()
    assert _Counting.peak == slots, f"{_Counting.peak} large bodies read at once (at most {slots})"
    assert len(seen["parse_threads"]) == n_clients
    assert seen["loop_thread"] not in seen["parse_threads"], "a large body was parsed on the event loop's thread"


def test_small_bodies_are_not_queued_behind_large_ones(guarded: tuple[int, dict[str, Any]]) -> None:
    """With every large-body slot held by a half-sent body, a small JSON body is still answered."""
    port, _ = guarded
    slots = errors.JsonDepthMiddleware.LARGE_BODY_SLOTS
    body = b"[" + b"0," * 99_999 + b"0]"
    socks = []
    for _ in range(slots):
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(f"POST /x HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                  f"Content-Length: {len(body)}\r\n\r\n".encode() + body[:1000])
        socks.append(s)
    try:
        deadline = time.monotonic() + CEILING_S
        while _Counting.active < slots:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        r = httpx.post(f"http://127.0.0.1:{port}/x", content=b"[1,2,3]", headers={"Content-Type": "application/json"},
                       timeout=CEILING_S)
        assert r.status_code == 200 and r.json() == {"parsed": False, "n": None}
    finally:
        for s in socks:
            s.close()


# --------------------------------------------------------------------------------------------
# a real server


srv, client = module_server("mt-bodies", env={"MOTIONTUNE_HEAVY_THREADS": "1"}, client_timeout=60.0)


def _post_raw(client: httpx.Client, path: str, text: str, pad_to: int = 0) -> httpx.Response:
    """POST ``text`` as JSON, padded with trailing blanks to ``pad_to`` bytes (a large body that
    means the same)."""
    data = text.encode()
    data += b" " * max(0, pad_to - len(data))
    return client.post(path, content=data, headers={"Content-Type": "application/json"})


@pytest.mark.parametrize("pad_to", [0, 200_000], ids=["small", "large"])
def test_job_fields_refuse_nan_as_not_a_number(client: httpx.Client, pad_to: int) -> None:
    tid = client.get("/api/trajectories").json()[0]["id"]
    n_jobs = len(client.get("/api/jobs").json())
    for field, value in (("margin", "NaN"), ("cue_floor", "NaN"), ("per_axis_tolerance", "NaN"),
                         ("cvar_level", "NaN"), ("weights", '{"surge": NaN}')):
        r = _post_raw(client, "/api/jobs", f'{{"kind": "optimize", "trajectory": "{tid}", "{field}": {value}}}', pad_to)
        assert r.status_code == 422, (field, r.status_code, r.text[:300])
        d = r.json()["detail"]
        assert field in d and "not a number" in d, (field, d)
        assert "greater than" not in d and "less than" not in d, (field, d)
    assert len(client.get("/api/jobs").json()) == n_jobs  # nothing queued


def test_a_large_body_means_what_the_small_one_means(client: httpx.Client) -> None:
    pset = {"name": "big-body", "axes": {a: {"gain": 0.5, "washout": 0.5}
                                         for a in ("surge", "sway", "heave", "roll", "pitch", "yaw")}}
    r = _post_raw(client, "/api/parameter-sets", json.dumps(pset), 300_000)
    assert r.status_code == 201, r.text[:300]
    assert r.json()["name"] == "big-body"
    small = _post_raw(client, "/api/parameter-sets", '{"name": "x", ')
    large = _post_raw(client, "/api/parameter-sets", '{"name": "x", ', 300_000)
    assert small.status_code == large.status_code == 422
    for bad in (small, large):  # the same refusal (its position is where the text ends)
        assert bad.json()["detail"].endswith(": JSON decode error"), bad.text
    client.delete(f"/api/parameter-sets/{r.json()['id']}")


def test_health_counts_trajectories_after_every_write(client: httpx.Client, tmp_path: Path) -> None:
    n0 = client.get("/api/health").json()["trajectories"]
    assert n0 == len(client.get("/api/trajectories").json())
    r = client.post("/api/trajectories", files={"file": ("health-count.csv", csv_bytes(5.0), "text/csv")})
    assert r.status_code == 201, r.text[:300]
    assert client.get("/api/health").json()["trajectories"] == n0 + 1
    assert client.delete(f"/api/trajectories/{r.json()['id']}").status_code == 204
    assert client.get("/api/health").json()["trajectories"] == n0
