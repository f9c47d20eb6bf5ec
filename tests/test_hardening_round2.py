"""Hardening, round two (issue 25), against real servers on 127.0.0.1: trickled bodies, the
connection caps and /api/health beside them, JSON bodies bounded wherever they arrive, range
counts before any work, bounded complete heads, JSON refusals with the security headers, the
``?token=`` link, and the smaller input checks.

The attacks are small and bounded: a few dozen sockets, limits lowered through the server's own
settings (``MOTIONTUNE_BODY_GRACE_S`` and friends) so nothing waits for the production timeouts.
Client sockets to the server all connect to 127.0.0.1; the per-address tests bind their source to
other loopback addresses (127.0.0.2 ...), which are this machine too.
"""

from __future__ import annotations

import contextlib
import json
import math
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote

import httpx
import pytest
from mt_server import REPO, ServerProcess, csv_bytes, module_server
from mt_testutil import timeout_factor

AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"]
PSET = {"name": "r2", "axes": {a: {"gain": 0.5, "washout": 0.5} for a in AXES}}
# the headers every API answer carries (docs/api.md, Hardening), refusals included
SECURITY_HEADERS = {"content-security-policy": "default-src 'none'", "x-content-type-options": "nosniff",
                    "x-frame-options": "SAMEORIGIN", "referrer-policy": "same-origin"}
CEILING_S = 30.0  # last-resort bound on waiting for a condition (loaded machine); never a speed budget


def _refusal_ok(status: int, headers: dict[str, str], body: bytes, want: int | tuple[int, ...]) -> str:
    """A refusal is JSON {"detail": one line} with the security headers; returns the detail."""
    wants = (want,) if isinstance(want, int) else want
    assert status in wants, (status, headers, body[:300])
    h = {k.lower(): v for k, v in headers.items()}
    assert h.get("content-type", "").startswith("application/json"), (status, h, body[:200])
    for k, v in SECURITY_HEADERS.items():
        assert v in h.get(k, ""), (status, k, h)
    detail = json.loads(body)["detail"]
    assert isinstance(detail, str) and detail and "\n" not in detail
    return detail


def _read_response(s: socket.socket, deadline: float) -> tuple[int, dict[str, str], bytes] | None:
    """One HTTP/1.1 response read from a raw socket (Content-Length bodies), or None if the server
    closed the connection without one."""
    data = b""
    while b"\r\n\r\n" not in data:
        s.settimeout(max(0.1, deadline - time.monotonic()))
        try:
            chunk = s.recv(65536)
        except (ConnectionResetError, TimeoutError):
            chunk = b""
        if not chunk:
            return None
        data += chunk
    head, _, rest = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    headers: dict[str, str] = {}
    for line in lines[1:]:
        k, _, v = line.partition(":")
        headers[k.strip().lower()] = v.strip()
    n = int(headers.get("content-length", "0"))
    while len(rest) < n:
        s.settimeout(max(0.1, deadline - time.monotonic()))
        chunk = s.recv(65536)
        if not chunk:
            break
        rest += chunk
    return status, headers, rest[:n]


def _closed(s: socket.socket, deadline: float) -> bool:
    """Whether the server closed ``s`` (EOF or reset) before ``deadline``; what it sent is read and dropped."""
    while time.monotonic() < deadline:
        s.settimeout(max(0.1, min(1.0, deadline - time.monotonic())))
        try:
            if not s.recv(65536):
                return True
        except TimeoutError:
            continue
        except (ConnectionResetError, BrokenPipeError):
            return True
    return False


def _slow_post(port: int, source: str = "127.0.0.1", path: str = "/api/parameter-sets",
               length: int = 100_000) -> socket.socket:
    """A connection that sends a complete head announcing ``length`` body bytes, then one byte."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10, source_address=(source, 0))
    s.sendall(f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
              f"Content-Length: {length}\r\n\r\n[".encode())
    return s


def _start(data_dir: Path, env: dict[str, str] | None = None, args: tuple[str, ...] = (),
           token: str | None = None) -> ServerProcess:
    return ServerProcess(data_dir, token=token, env={"MOTIONTUNE_HEAVY_THREADS": "1", **(env or {})},
                         args=args).start()


# the production limits but a 1 s body grace and 1 kB/s rate (so a trickle is caught in seconds)
srv, client = module_server("mt-r2", env={"MOTIONTUNE_HEAVY_THREADS": "1", "MOTIONTUNE_BODY_GRACE_S": "1",
                                          "MOTIONTUNE_MIN_BODY_RATE": "1024"}, client_timeout=60.0)


# --------------------------------------------------------------------------------------------
# 1. trickled bodies, connection caps, health beside them
def test_a_trickled_body_is_answered_408_and_closed(srv: ServerProcess) -> None:
    """Eight connections announcing 100 kB and sending a byte every 0.3 s: each gets a JSON 408 and
    is closed after the grace; /api/health answers meanwhile; the server stays usable."""
    socks = [_slow_post(srv.port) for _ in range(8)]
    stop = threading.Event()

    def trickle() -> None:
        while not stop.wait(0.3):
            for s in socks:
                with contextlib.suppress(OSError):
                    s.send(b"0")

    t = threading.Thread(target=trickle, daemon=True)
    t.start()
    try:
        r = httpx.get(srv.url + "/api/health", timeout=CEILING_S)
        assert r.status_code == 200 and r.json()["status"] == "ok"
        deadline = time.monotonic() + CEILING_S * timeout_factor()
        for s in socks:
            got = _read_response(s, deadline)
            assert got is not None, "closed without an answer"
            detail = _refusal_ok(*got, want=408)
            assert "too slow" in detail, detail
            assert _closed(s, deadline), "a trickled body's connection was still open"
    finally:
        stop.set()
        t.join(5)
        for s in socks:
            s.close()
    assert httpx.post(srv.url + "/api/parameter-sets", json=PSET, timeout=CEILING_S).status_code == 201


def test_a_body_arriving_steadily_is_not_cut(srv: ServerProcess) -> None:
    """The rate check leaves a body that arrives faster than the minimum alone, however long it takes
    past the grace: 5 kB/s for ~2.5 s (grace 1 s, minimum 1 kB/s) -> the set is stored."""
    body = json.dumps({**PSET, "name": "steady", "notes": "x" * 9_500}).encode()
    with socket.create_connection(("127.0.0.1", srv.port), timeout=CEILING_S) as s:
        s.sendall(f"POST /api/parameter-sets HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\n"
                  f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n".encode())
        for i in range(0, len(body), 500):
            s.sendall(body[i:i + 500])
            time.sleep(0.1)
        got = _read_response(s, time.monotonic() + CEILING_S * timeout_factor())
    assert got is not None and got[0] == 201, got


@pytest.fixture(scope="module")
def capped(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    """Small connection caps (20 in all, 6 per address) and a long header timeout, so held slots stay held."""
    s = _start(tmp_path_factory.mktemp("mt-r2cap") / "data",
               env={"MOTIONTUNE_MAX_CONNECTIONS": "20", "MOTIONTUNE_MAX_CONNECTIONS_PER_CLIENT": "6",
                    "MOTIONTUNE_HEADER_TIMEOUT_S": "120"})
    try:
        yield s
    finally:
        s.stop()


def _get(port: int, path: str, source: str = "127.0.0.1") -> tuple[int, dict[str, str], bytes]:
    with socket.create_connection(("127.0.0.1", port), timeout=CEILING_S, source_address=(source, 0)) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
        got = _read_response(s, time.monotonic() + CEILING_S * timeout_factor())
    assert got is not None, f"no answer to GET {path}"
    return got


def _held(port: int, source: str) -> socket.socket:
    """A slot held with a head that never ends (the server counts it, and keeps it till its timeout)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10, source_address=(source, 0))
    s.sendall(f"POST /api/parameter-sets HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode())
    return s


def _until_refused(port: int, source: str) -> tuple[int, dict[str, str], bytes]:
    """GET /api/trajectories from ``source`` until it is refused (the held sockets are accepted
    asynchronously): the refusal."""
    deadline = time.monotonic() + CEILING_S * timeout_factor()
    while True:
        got = _get(port, "/api/trajectories", source)
        if got[0] != 200 or time.monotonic() > deadline:
            return got
        time.sleep(0.2)


def test_one_address_cannot_take_every_slot_and_health_answers_when_all_are_taken(capped: ServerProcess) -> None:
    held: list[socket.socket] = []
    try:
        # one address: 6 held; its next requests are refused, JSON 503 naming the cap; health passes
        held += [_held(capped.port, "127.0.0.2") for _ in range(6)]
        detail = _refusal_ok(*_until_refused(capped.port, "127.0.0.2"), want=503)
        assert "127.0.0.2" in detail and "at most 6" in detail, detail
        st, _, b = _get(capped.port, "/api/health", "127.0.0.2")
        assert st == 200 and json.loads(b)["status"] == "ok", (st, b[:200])
        # a silent connection past the cap is closed soon, not kept for the header timeout (120 s)
        with socket.create_connection(("127.0.0.1", capped.port), timeout=10, source_address=("127.0.0.2", 0)) as s:
            assert _closed(s, time.monotonic() + CEILING_S * timeout_factor()), "a 7th silent connection from one address stayed open"
        assert _get(capped.port, "/api/trajectories", "127.0.0.3")[0] == 200  # other addresses pass
        # every slot taken (14 more from three addresses, under their own cap): busy for everyone...
        for src, n in (("127.0.0.3", 5), ("127.0.0.4", 5), ("127.0.0.5", 4)):
            held += [_held(capped.port, src) for _ in range(n)]
        detail = _refusal_ok(*_until_refused(capped.port, "127.0.0.6"), want=503)
        assert "busy" in detail, detail
        # ...but health, from any address
        for src in ("127.0.0.2", "127.0.0.6"):
            st, _, b = _get(capped.port, "/api/health", src)
            assert st == 200 and json.loads(b)["status"] == "ok", (st, b[:200])
    finally:
        for s in held:
            s.close()
    deadline = time.monotonic() + CEILING_S * timeout_factor()
    while _get(capped.port, "/api/trajectories", "127.0.0.6")[0] != 200:  # slots freed when they close
        assert time.monotonic() < deadline
        time.sleep(0.2)


# --------------------------------------------------------------------------------------------
# 2. JSON bodies bounded wherever they arrive, checked by compiled code
def test_a_json_body_is_bounded_to_1mb_on_the_upload_route_too(client: httpx.Client) -> None:
    before = client.get("/api/trajectories").json()
    big = b"[" + b"0," * (1024 * 1024) + b"0]"  # 2 MB
    for ctype in ("application/json", None, "text/plain"):
        headers = {"Content-Type": ctype} if ctype else {}
        r = client.post("/api/trajectories", content=big, headers=headers)
        detail = _refusal_ok(r.status_code, dict(r.headers), r.content, 413)
        assert "1 MB" in detail, detail
    # chunked (no Content-Length): counted as it arrives
    r = client.post("/api/trajectories", content=iter([big[i:i + 65536] for i in range(0, len(big), 65536)]),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 413, r.text[:200]
    assert client.get("/api/trajectories").json() == before
    # a real upload (multipart) still has its 50 MB bound
    r = client.post("/api/trajectories", files={"file": ("r2.csv", csv_bytes(3.0), "text/csv")})
    assert r.status_code == 201, r.text


def _depth_reference(data: bytes) -> int:
    """Plain-Python twin of the depth count (the byte loop the server used before)."""
    depth = best = 0
    in_str = esc = False
    for b in data:
        if in_str:
            if esc:
                esc = False
            elif b == 0x5C:
                esc = True
            elif b == 0x22:
                in_str = False
            continue
        if b == 0x22:
            in_str = True
        elif b in (0x5B, 0x7B):
            depth += 1
            best = max(best, depth)
        elif b in (0x5D, 0x7D):
            depth -= 1
    return best


def test_json_depth_matches_a_byte_loop_on_tricky_strings() -> None:
    import random

    from server.errors import json_depth

    rng = random.Random(25)
    pieces = ['a"b', "\\", "[{", '\\"]', "x\\\\", "}}", '"', "\\\\\\", "é[", "\\u005b"]

    def gen(d: int) -> object:
        r = rng.random()
        if d > 9 or r < 0.3:
            return rng.choice([*pieces, 1, None, 2.5])
        if r < 0.65:
            return [gen(d + 1) for _ in range(rng.randint(0, 3))]
        return {rng.choice(["k", "[", '"\\', "{"]): gen(d + 1) for _ in range(rng.randint(0, 3))}

    for _ in range(2000):
        text = json.dumps(gen(0), ensure_ascii=rng.random() < 0.5).encode()
        assert json_depth(text) == _depth_reference(text), text


def test_lone_surrogate_escapes_match_pythons_parser() -> None:
    """The regular-expression check against json.loads plus a walk of every string (the reference)."""
    import random

    from server.errors import lone_surrogate_escape

    rng = random.Random(2025)
    atoms = ["\\ud800", "\\udc00", "\\ud83d\\ude00", "\\\\", "\\\\ud800", "a", "\\u0041", "\\ud83d", "\\\""]

    def lone_in(o: object) -> bool:
        strings = [o] if isinstance(o, str) else (list(o) if isinstance(o, list) else [*o.keys(), *o.values()])  # type: ignore[union-attr]
        return any(0xD800 <= ord(c) <= 0xDFFF for s in strings if isinstance(s, str) for c in s)

    for _ in range(3000):
        parts = ["".join(rng.choice(atoms) for _ in range(rng.randint(0, 4))) for _ in range(rng.randint(1, 3))]
        text = ("[" + ",".join(f'"{p}"' for p in parts) + "]") if rng.random() < 0.5 else \
            ("{" + ",".join(f'"{p}": 1' for p in parts) + "}")
        ref = lone_in(json.loads(text))
        assert (lone_surrogate_escape(text.encode()) is not None) == ref, text


def test_json_guard_on_the_server(client: httpx.Client) -> None:
    """Brackets inside strings (escaped quotes too) do not count; 65 levels are refused, 64 pass the
    guard; a lone surrogate in a 1 MB body is refused naming it."""
    notes = '\\"[' * 200 + "{" * 100
    r = client.post("/api/parameter-sets", content=('{"name": "deep-in-string", "notes": "' + notes + '", "axes": '
                                                    + json.dumps(PSET["axes"]) + "}").encode(),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 201, r.text
    for levels, refused in ((65, True), (64, False)):
        body = ('{"name": "d", "axes": ' + json.dumps(PSET["axes"]) + ', "provenance": '
                + '{"a": ' * (levels - 1) + "1" + "}" * (levels - 1) + "}").encode()
        r = client.post("/api/parameter-sets", content=body, headers={"Content-Type": "application/json"})
        if refused:
            assert r.status_code == 422 and "nested deeper than 64" in r.json()["detail"], r.text[:300]
        else:
            assert "nested deeper" not in r.text, r.text[:300]
    body = b'["\\ud800",' + b'"\\ud83d\\ude00",' * 60_000 + b"0]"
    r = client.post("/api/parameter-sets", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "lone surrogate" in r.json()["detail"], r.text[:300]


# --------------------------------------------------------------------------------------------
# 3. ranges counted before anything is built
def _trajectory_id(client: httpx.Client) -> str:
    return str(client.get("/api/trajectories").json()[0]["id"])


def test_a_tradeoff_range_is_counted_before_it_is_built(client: httpx.Client) -> None:
    tid = _trajectory_id(client)
    jobs_before = len(client.get("/api/jobs").json())
    cases = [("0.00001:1:0.00001", "100000"), ("1e-300:1:1e-300", "more than 10^15"),
             ("0:1:5e-324", "more than 10^15")]
    for spec, shown in cases:
        r = client.post("/api/jobs", json={"kind": "tradeoff", "trajectory": tid, "margins": spec})
        assert r.status_code == 422, (spec, r.status_code, r.text[:200])
        d = r.json()["detail"]
        assert "at most 41 points" in d and shown in d and "fix:" in d, (spec, d)
    r = client.post("/api/jobs", json={"kind": "tradeoff", "trajectory": tid, "margins": [0.5] * 100_000})
    assert r.status_code == 422 and "at most 41 points, got 100000" in r.json()["detail"], r.text[:200]
    assert len(client.get("/api/jobs").json()) == jobs_before


# --------------------------------------------------------------------------------------------
# 4. heads, and every refusal JSON with the documented headers
def test_heads_over_64kb_are_refused_as_json(srv: ServerProcess) -> None:
    for size in (70_000, 100_000, 200_000):
        with socket.create_connection(("127.0.0.1", srv.port), timeout=CEILING_S) as s:
            s.sendall(f"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\nX-Big: {'a' * size}\r\n\r\n"
                      .encode())
            got = _read_response(s, time.monotonic() + CEILING_S * timeout_factor())
        assert got is not None, size
        detail = _refusal_ok(*got, want=(400, 431))
        assert "64 kB" in detail, (size, detail)
    # a head just under the bound is served
    with socket.create_connection(("127.0.0.1", srv.port), timeout=CEILING_S) as s:
        s.sendall(f"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\nX-Big: {'a' * 60_000}\r\n\r\n"
                  .encode())
        got = _read_response(s, time.monotonic() + CEILING_S * timeout_factor())
    assert got is not None and got[0] == 200, got


def test_malformed_request_and_host_origin_refusals_carry_the_headers(srv: ServerProcess,
                                                                      client: httpx.Client) -> None:
    with socket.create_connection(("127.0.0.1", srv.port), timeout=CEILING_S) as s:
        s.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nBad Header Line\r\n\r\n")
        got = _read_response(s, time.monotonic() + CEILING_S * timeout_factor())
    assert got is not None
    _refusal_ok(*got, want=400)
    r = client.get("/api/health", headers={"Host": "rebind.evil.example"})
    assert "not served here" in _refusal_ok(r.status_code, dict(r.headers), r.content, 400)
    r = client.post("/api/parameter-sets", json=PSET, headers={"Origin": "http://evil.example"})
    assert "cross-site" in _refusal_ok(r.status_code, dict(r.headers), r.content, 403)
    r = client.post("/api/parameter-sets", content=b" " * (2 * 1024 * 1024), headers={"Content-Type": "application/json"})
    _refusal_ok(r.status_code, dict(r.headers), r.content, 413)


# --------------------------------------------------------------------------------------------
# 5. the ?token= link
TOKEN = "round-two-token-0123456789"


@pytest.fixture(scope="module")
def tok(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    """A server whose token comes from --token-file (its startup lines are checked too)."""
    root = tmp_path_factory.mktemp("mt-r2tok")
    (root / "tok").write_text(TOKEN + "\n")
    s = ServerProcess(root / "data", args=("--token-file", str(root / "tok")))
    cmd = [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(s.port),
           "--data-dir", str(s.data_dir), "--token-file", str(root / "tok")]
    s.log = open(root / f"server-{s.port}.log", "wb")  # noqa: SIM115
    s.proc = subprocess.Popen(cmd, cwd=REPO, env=s.env, stdout=s.log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    s.token = TOKEN
    try:
        deadline = time.monotonic() + 60 * timeout_factor()
        while True:
            assert s.proc.poll() is None, s.read_log()
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(s.url + "/api/health", headers={"Authorization": f"Bearer {TOKEN}"},
                             timeout=1.0).status_code == 200:
                    break
            assert time.monotonic() < deadline, s.read_log()
            time.sleep(0.1)
        while "motiontune dashboard" not in s.read_log():  # printed once listening
            assert time.monotonic() < deadline, s.read_log()
            time.sleep(0.1)
        yield s
    finally:
        s.stop()


def test_token_link_keeps_the_query_and_writes_need_header_or_cookie(tok: ServerProcess) -> None:
    q = quote(TOKEN, safe="")
    auth = {"Authorization": f"Bearer {TOKEN}"}
    tid = str(httpx.get(tok.url + "/api/trajectories", headers=auth).json()[0]["id"])
    r = httpx.get(f"{tok.url}/api/trajectories/{tid}?max_points=10&token={q}&x=a%26b")
    assert r.status_code == 303, r.text
    assert r.headers["location"] == f"/api/trajectories/{tid}?max_points=10&x=a%26b"
    cookie = r.headers["set-cookie"].split(";", 1)[0]
    r = httpx.get(tok.url + r.headers["location"], headers={"Cookie": cookie})
    assert r.status_code == 200 and len(r.json()["series"]["time"]) <= 10, r.text[:200]
    r = httpx.get(f"{tok.url}/?token={q}")
    assert r.status_code == 303 and r.headers["location"] == "/"
    # a write with the token in the URL: refused, saying what to send; nothing stored
    n = len(httpx.get(tok.url + "/api/parameter-sets", headers=auth).json())
    r = httpx.post(f"{tok.url}/api/parameter-sets?token={q}", json=PSET)
    assert r.status_code == 401 and r.headers["content-type"].startswith("application/json"), r.text
    d = r.json()["detail"]
    assert "Authorization: Bearer" in d and "cookie" in d, d
    assert len(httpx.get(tok.url + "/api/parameter-sets", headers=auth).json()) == n
    assert httpx.post(tok.url + "/api/parameter-sets", json=PSET, headers=auth).status_code == 201
    assert httpx.post(tok.url + "/api/parameter-sets", json={**PSET, "name": "c"},
                      headers={"Cookie": cookie}).status_code == 201


def test_startup_with_a_token_file_prints_no_secret(tok: ServerProcess) -> None:
    log = tok.read_log()
    line = next(ln for ln in log.splitlines() if ln.startswith("motiontune dashboard"))
    assert TOKEN not in log and quote(TOKEN, safe="") not in log, log
    assert f"{tok.url}/" in line and "?token=<" in line and "tok" in line, line


# --------------------------------------------------------------------------------------------
# 6. smaller
def test_two_upgrade_headers_on_the_viser_port_are_a_4xx(client: httpx.Client) -> None:
    v = client.get("/api/viewer").json()
    if not v.get("enabled"):
        pytest.skip("the 3D viewer is not running")
    for extra in ("Upgrade: websocket\r\nUpgrade: websocket\r\n",
                  "Upgrade: websocket\r\nX-Motiontune-Relay: a\r\nX-Motiontune-Relay: b\r\n"):
        with socket.create_connection(("127.0.0.1", int(v["port"])), timeout=CEILING_S) as s:
            s.sendall(("GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: Upgrade\r\n" + extra +
                       "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
            got = _read_response(s, time.monotonic() + CEILING_S * timeout_factor())
        assert got is not None and got[0] in (400, 403), (extra, got)


def _detail(r: httpx.Response, status: int = 422) -> str:
    assert r.status_code == status, (r.status_code, r.text[:300])
    return str(r.json()["detail"])


def test_parameter_sets_are_as_strict_as_the_drive(client: httpx.Client) -> None:
    tid = _trajectory_id(client)
    n = len(client.get("/api/parameter-sets").json())
    for bad in ("0.5", True, None, [0.5]):
        axes = {**PSET["axes"], "surge": {"gain": bad, "washout": 0.5}}
        d = _detail(client.post("/api/parameter-sets", json={"name": "strict", "axes": axes}))
        assert "axes.surge.gain" in d, (bad, d)
        _detail(client.put("/api/parameter-sets/standard", json={"name": "strict", "axes": axes}))
        # the drive refuses the same set inline
        _detail(client.post("/api/drive", json={"trajectory": tid, "params": {"name": "strict", "axes": axes}}))
    d = _detail(client.post("/api/parameter-sets", json={**PSET, "allow_gain_above_one": "yes"}))
    assert "allow_gain_above_one" in d, d
    assert len(client.get("/api/parameter-sets").json()) == n
    # whole numbers are numbers
    ok = {"name": "ints", "axes": {a: {"gain": 1, "washout": 1} for a in AXES}}
    assert client.post("/api/parameter-sets", json=ok).status_code == 201


def test_group_member_flags_and_weights_are_strict(client: httpx.Client) -> None:
    tid = _trajectory_id(client)
    n = len(client.get("/api/groups").json())
    for member, field, words in (({"trajectory": tid, "held_out": "yes"}, "held_out", "boolean"),
                                 ({"trajectory": tid, "held_out": 1}, "held_out", "boolean"),
                                 ({"trajectory": tid, "weight": math.nan}, "weight", "not a number")):
        r = client.post("/api/groups", content=json.dumps({"name": "strict-g", "members": [member]}),
                        headers={"Content-Type": "application/json"})
        d = _detail(r)
        assert field in d and words in d, d
    assert len(client.get("/api/groups").json()) == n


def test_nan_margins_and_weights_are_not_a_number(client: httpx.Client) -> None:
    tid = _trajectory_id(client)

    def post(path: str, body: dict[str, object]) -> str:
        return _detail(client.post(path, content=json.dumps(body), headers={"Content-Type": "application/json"}))

    d = post("/api/drive", {"trajectory": tid, "params": "standard", "margin": math.nan})
    assert "margin" in d and "not a number" in d, d
    d = post("/api/drive", {"trajectory": tid, "params": "standard", "weights": {"surge": math.nan}})
    assert "surge" in d and "not a number" in d, d
    for margins in ([0.5, math.nan], "0.6,nan", "nan:1:0.1"):
        d = post("/api/jobs", {"kind": "tradeoff", "trajectory": tid, "margins": margins})
        assert "margins" in d and "not a number" in d, (margins, d)


@pytest.mark.parametrize("name", ["nul\x00name", "evil\u202eexe.fdp", "isolate\u2066x\u2069", "tab\there",
                                  "line\u2028sep"])
def test_names_refuse_control_and_bidi_characters(client: httpx.Client, name: str) -> None:
    n = (len(client.get("/api/parameter-sets").json()), len(client.get("/api/groups").json()),
         len(client.get("/api/trajectories").json()))
    tid = _trajectory_id(client)
    d = _detail(client.post("/api/parameter-sets", json={**PSET, "name": name}))
    assert "name" in d and "U+" in d, d
    d = _detail(client.post("/api/groups", json={"name": name, "members": [{"trajectory": tid}]}))
    assert "name" in d and "U+" in d, d
    d = _detail(client.post("/api/trajectories", files={"file": ("n.csv", csv_bytes(2.0), "text/csv")},
                            data={"name": name}))
    assert "name" in d and "U+" in d, d
    assert (len(client.get("/api/parameter-sets").json()), len(client.get("/api/groups").json()),
            len(client.get("/api/trajectories").json())) == n


def test_names_keep_ordinary_unicode(client: httpx.Client) -> None:
    name = "Pilot 👩\u200d✈️ — Ünïcode, 日本"  # a zero-width joiner inside an emoji is not a control
    r = client.post("/api/parameter-sets", json={**PSET, "name": name})
    assert r.status_code == 201 and r.json()["name"] == name, r.text


def test_an_omct_amplitude_that_overflows_the_drive_is_refused(client: httpx.Client) -> None:
    for test, amps, field in (("4", [1e308] + [1.0] * 11, "amplitudes.4[0]"),
                              ("1", [0.01] * 11 + [1e6], "amplitudes.1[11]")):
        d = _detail(client.post("/api/omct", json={"params": "shuttle-standard", "amplitudes": {test: amps}},
                                timeout=600))
        assert field in d and "drive" in d, d
    # physical amplitudes still run (0.1 g surge, 0.5 deg pitch)
    r = client.post("/api/omct", json={"params": "shuttle-standard",
                                       "amplitudes": {"4": [0.981] * 12, "1": [0.0087] * 12}}, timeout=600)
    assert r.status_code == 200, r.text[:300]
    gains = [g for t in r.json()["tests"] for g in t["gain"]]
    assert all(g is not None and math.isfinite(g) for g in gains)

