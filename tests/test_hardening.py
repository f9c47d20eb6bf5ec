"""Hardening against a real server (issue 14): same origin only, no 500s from input, storage faults,
one server per data directory, tokens, security headers, offline docs.

Browser parts use the system Chromium through Playwright (skipped when either is missing); the
full-disk test needs root and ``mount -t tmpfs`` (skipped with the reason otherwise).
"""

from __future__ import annotations

import contextlib
import http.server
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote

import httpx
import pytest
from mt_server import REPO, ServerProcess, csv_bytes, free_port, module_server
from mt_testutil import timeout_factor

CHROMIUM = os.environ.get("MOTIONTUNE_CHROMIUM", "/usr/bin/chromium")
AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"]
PSET = {"name": "h", "axes": {a: {"gain": 0.5, "washout": 0.5} for a in AXES}}


def _have_browser() -> str | None:
    if not Path(CHROMIUM).exists():
        return f"{CHROMIUM} not found"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed"
    return None


needs_browser = pytest.mark.skipif(_have_browser() is not None, reason=str(_have_browser()))


srv, client = module_server("mt-hard", client_timeout=30.0)


@pytest.fixture(scope="module")
def chromium(browser: object) -> object:
    """The session's Chromium (tests/conftest.py): Playwright allows one sync instance per thread."""
    return browser


def _json_4xx(r: httpx.Response) -> str:
    assert 400 <= r.status_code < 500, (r.status_code, r.text[:300])
    assert r.headers["content-type"].startswith("application/json"), r.headers
    detail = r.json()["detail"]
    assert isinstance(detail, str) and "\n" not in detail
    return detail


# --------------------------------------------------------------------------------------------
# same origin
def test_rebinding_host_refused(client: httpx.Client) -> None:
    r = client.post("/api/trajectories", files={"file": ("reb.csv", csv_bytes(3.0), "text/csv")})
    assert r.status_code == 201, r.text
    tid = r.json()["id"]
    for method in ("DELETE", "GET"):
        r = client.request(method, f"/api/trajectories/{tid}", headers={"Host": "rebind.evil.example"})
        assert r.status_code == 400, r.text
        assert "rebind.evil.example" in _json_4xx(r)
    r = client.get("/api/health", headers={"Host": f"rebind.evil.example:{client.base_url.port}"})
    assert r.status_code == 400
    assert client.get(f"/api/trajectories/{tid}").status_code == 200  # still there
    for ok_host in ("localhost", "127.0.0.1", "[::1]"):
        assert client.get("/api/health", headers={"Host": f"{ok_host}:{client.base_url.port}"}).status_code == 200


def test_foreign_origin_refused_on_writes(client: httpx.Client) -> None:
    own = str(client.base_url).rstrip("/")
    bad = [{"Origin": "http://127.0.0.1:1"}, {"Origin": "null"}, {"Origin": "http://evil.example"},
           {"Sec-Fetch-Site": "cross-site"}, {"Origin": own.replace("http://", "https://")}]
    for h in bad:
        r = client.post("/api/parameter-sets", json=PSET, headers=h)
        assert r.status_code == 403, (h, r.text)
        assert "cross-site" in _json_4xx(r)
    # same origin, and no Origin at all (command-line clients), pass; reads are not affected
    assert client.post("/api/parameter-sets", json=PSET, headers={"Origin": own,
                                                                   "Sec-Fetch-Site": "same-origin"}).status_code == 201
    assert client.post("/api/parameter-sets", json=PSET).status_code == 201
    assert client.get("/api/parameter-sets", headers={"Origin": "http://evil.example"}).status_code == 200


def test_viewer_websocket_refuses_foreign_origin(client: httpx.Client) -> None:
    from websockets.exceptions import InvalidStatus, WebSocketException
    from websockets.sync.client import connect

    if not client.get("/api/viewer").json().get("enabled"):
        pytest.skip("the 3D viewer is not running")
    url = str(client.base_url).replace("http://", "ws://").rstrip("/") + "/viewer"
    with pytest.raises((InvalidStatus, WebSocketException, OSError)):
        with connect(url, subprotocols=["viser-v1.1.1"],  # type: ignore[list-item]
                     additional_headers={"Origin": "http://evil.example"}, open_timeout=10) as ws:
            ws.recv(timeout=5)
    own = str(client.base_url).rstrip("/")
    with connect(url, subprotocols=["viser-v1.1.1"],  # type: ignore[list-item]
                 additional_headers={"Origin": own}, open_timeout=10, max_size=None) as ws:
        assert len(ws.recv(timeout=10)) > 0


def test_viser_port_refuses_every_websocket_but_the_relay(client: httpx.Client, srv: ServerProcess) -> None:
    """viser's own port: its static client is served, but a websocket without the relay's key is 403,
    whatever its Origin and Host; /viewer (checked) still reaches it; serve prints /viewer/, not the port."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    v = client.get("/api/viewer").json()
    if not v.get("enabled"):
        pytest.skip("the 3D viewer is not running")
    direct = f"ws://127.0.0.1:{v['port']}"
    assert httpx.get(v["direct_url"], timeout=10).status_code == 200  # the static client (no data)
    for headers in ({"Origin": "http://evil.example"}, {"Host": "rebind.evil.example"}, {},
                    {"X-Motiontune-Relay": "guess"}):
        with pytest.raises(InvalidStatus) as e:
            with connect(direct, subprotocols=["viser-v1.1.1"], additional_headers=headers,  # type: ignore[list-item]
                         open_timeout=10) as ws:
                ws.recv(timeout=5)
        assert e.value.response.status_code == 403, headers
    own = str(client.base_url).rstrip("/")
    url = own.replace("http://", "ws://") + "/viewer"
    with connect(url, subprotocols=["viser-v1.1.1"],  # type: ignore[list-item]
                 additional_headers={"Origin": own}, open_timeout=10, max_size=None) as ws:
        assert len(ws.recv(timeout=10)) > 0
    log = srv.read_log()
    assert f"3D viewer: {srv.url}/viewer/" in log, log
    assert f":{v['port']}" not in log, log


class _Page(http.server.BaseHTTPRequestHandler):
    html = b""

    def do_GET(self) -> None:  # noqa: N802
        self.send_response(200)
        self.send_header("Content-Type", "text/html")
        self.end_headers()
        self.wfile.write(self.html)

    def log_message(self, *args: object) -> None:
        pass


@contextlib.contextmanager
def _other_origin(html: str) -> Iterator[int]:
    handler = type("P", (_Page,), {"html": html.encode()})
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    try:
        yield int(httpd.server_address[1])
    finally:
        httpd.shutdown()
        httpd.server_close()


@needs_browser
def test_cross_site_upload_page_refused(chromium, client: httpx.Client, srv: ServerProcess) -> None:  # type: ignore[no-untyped-def]
    n0 = len(client.get("/api/trajectories").json())
    csv = csv_bytes(3.0).decode()
    html = f"""<!doctype html><body><form id=f method=post enctype="multipart/form-data"
      action="{srv.url}/api/trajectories"><textarea name=name>formpost</textarea></form><script>
      const body = new FormData();
      body.append("file", new Blob([{json.dumps(csv)}], {{type: "text/csv"}}), "evil.csv");
      body.append("name", "fetchpost");
      window.done = fetch("{srv.url}/api/trajectories", {{method: "POST", body, mode: "no-cors"}})
        .then(() => "sent", (e) => "error " + e);
      </script></body>"""
    with _other_origin(html) as port:
        for host in ("127.0.0.1", "localhost"):  # same-site other port, and cross-site
            ctx = chromium.new_context()
            ctx.set_default_timeout(30_000 * timeout_factor())   # Playwright's waits: scaled ceilings
            pg = ctx.new_page()
            pg.goto(f"http://{host}:{port}/")
            assert pg.evaluate("window.done") in ("sent",) or pg.evaluate("window.done").startswith("error")
            with contextlib.suppress(Exception):
                with pg.expect_navigation(timeout=10_000):
                    pg.evaluate("document.getElementById('f').submit()")
            ctx.close()
    names = {t["name"] for t in client.get("/api/trajectories").json()}
    assert "fetchpost" not in names and "formpost" not in names
    assert len(client.get("/api/trajectories").json()) == n0


# --------------------------------------------------------------------------------------------
# security headers, offline docs
def test_security_headers_per_route(client: httpx.Client) -> None:
    seen = {}
    paths = ["/", "/app.js", "/api/health", "/docs", "/redoc", "/openapi.json", "/api/jobs/nope"]
    if client.get("/api/viewer").json().get("enabled"):
        paths.append("/viewer/")
    for p in paths:
        r = client.get(p)
        assert r.status_code < 500, (p, r.status_code)
        assert r.headers.get("x-content-type-options") == "nosniff", p
        csp = r.headers.get("content-security-policy", "")
        assert "frame-ancestors 'self'" in csp, (p, csp)
        seen[p] = csp
    assert "script-src 'self';" in seen["/"] and "unsafe-inline" not in seen["/"].split("script-src")[1].split(";")[0]
    assert seen["/api/health"].startswith("default-src 'none'")
    assert seen["/docs"] != seen["/"] and seen["/docs"] == seen["/redoc"]
    if "/viewer/" in seen:
        assert seen["/viewer/"] not in (seen["/"], seen["/docs"])


def test_docs_served_from_local_files(client: httpx.Client) -> None:
    import re

    for p in ("/docs", "/redoc"):
        html = client.get(p).text
        assert "cdn." not in html and "googleapis" not in html, p
        # every src/href of the page is on this server
        refs = re.findall(r'(?:src|href)="([^"]*)"', html)
        assert refs and all(r.startswith("/") and not r.startswith("//") for r in refs), (p, refs)
    assert client.get("/docs/static/swagger-ui-bundle.js").status_code == 200
    js = client.get("/docs/redoc.js")  # the bundle /redoc loads: without the CDN logo built into ReDoc
    assert js.status_code == 200 and js.headers["content-type"].startswith("text/javascript")
    assert 'src="/docs/redoc.js"' in client.get("/redoc").text
    assert "cdn.redoc.ly" in client.get("/docs/static/redoc.standalone.js").text  # the shipped bundle has it ...
    assert "cdn." not in js.text and "API docs by Redocly" not in js.text  # ... the served one not


@needs_browser
def test_pages_render_offline_without_csp_violations(chromium, srv: ServerProcess) -> None:  # type: ignore[no-untyped-def]
    ctx = chromium.new_context()
    ctx.set_default_timeout(30_000 * timeout_factor())   # Playwright's waits: scaled ceilings
    blocked: list[str] = []

    def guard(route, request) -> None:  # type: ignore[no-untyped-def]
        if request.url.startswith(("http://127.0.0.1", "ws://127.0.0.1", "data:", "blob:")):
            route.continue_()
        else:
            blocked.append(request.url)
            route.abort()

    ctx.route("**/*", guard)
    pg = ctx.new_page()
    errors: list[str] = []
    seen: list[str] = []

    def on_console(m) -> None:  # type: ignore[no-untyped-def]
        seen.append(m.text)
        if m.type == "error":
            errors.append(m.text)

    pg.on("console", on_console)

    def wait(expression: str, what: str, ceiling_s: float = 60.0) -> None:
        # polled: wait_for_function evaluates strings (eval), which the CSP forbids
        deadline = time.monotonic() + ceiling_s * timeout_factor()
        while not pg.evaluate(expression):
            assert time.monotonic() < deadline, what
            pg.wait_for_timeout(100)

    def drained(n: int) -> None:
        """A console message logged now arrives after every earlier one (one ordered channel), so
        once it is seen every violation the page reported before it has been recorded."""
        pg.evaluate(f"console.log('mt-marker-{n}')")
        deadline = time.monotonic() + 30 * timeout_factor()
        while f"mt-marker-{n}" not in seen:
            assert time.monotonic() < deadline, f"marker {n} never arrived"
            pg.wait_for_timeout(50)

    pg.goto(srv.url + "/docs")
    pg.wait_for_selector(".swagger-ui .info .title", timeout=60_000 * timeout_factor())
    assert "motiontune" in pg.inner_text(".swagger-ui .info .title")
    drained(1)
    pg.goto(srv.url + "/redoc")
    pg.wait_for_selector("h1", timeout=60_000 * timeout_factor())
    pg.wait_for_selector(".menu-content", timeout=60_000 * timeout_factor())  # the side menu, where ReDoc's logo was
    drained(2)
    pg.goto(srv.url + "/")
    # the first screen is drawn: every request it makes has been made (a refused one logged)
    wait("window.__mt && window.__mt.ready === true", "the dashboard never drew its first screen")
    if httpx.get(srv.url + "/api/viewer").json().get("enabled"):   # and the 3D view in its frame, loaded last
        wait("window.__mt.viewer && window.__mt.viewer.scenes > 0 && !window.__mt.viewer.loading",
             "the 3D view never loaded its scene")
    drained(3)
    if httpx.get(srv.url + "/api/viewer").json().get("enabled"):
        pg.goto(srv.url + "/viewer/")  # viser's client under its own policy
        wait("document.querySelectorAll('canvas').length > 0", "the viewer page drew no canvas")
        drained(4)
    ctx.close()
    csp = [e for e in errors if "Content Security Policy" in e or "Refused to" in e]
    assert csp == [], csp  # nothing off-site is even tried (ReDoc's CDN logo included)
    assert blocked == [], blocked


# --------------------------------------------------------------------------------------------
# no 500s from input
def test_bad_inputs_are_4xx_json(client: httpx.Client) -> None:
    _json_4xx(client.get("/api/jobs/%C2%B2"))
    _json_4xx(client.get("/api/jobs/9223372036854775808"))
    _json_4xx(client.get("/api/jobs/99999999999999999999999999"))
    _json_4xx(client.delete("/api/jobs/%C2%B2"))
    _json_4xx(client.post("/api/jobs/9223372036854775808/rerun"))
    _json_4xx(client.get("/api/jobs/%C2%B2/events"))
    for field in ("trajectory", "params", "simulator", "compare"):
        body = {"trajectory": "x", "params": "paper-illustrative", field: "\ud800"}
        raw = json.dumps(body)  # ensure_ascii: the lone surrogate travels as the escape \ud800
        assert "\\ud800" in raw
        _json_4xx(client.post("/api/drive", content=raw, headers={"Content-Type": "application/json"}))
    raw = json.dumps({"trajectory": "x", "params": {"id": "\ud800"}})
    _json_4xx(client.post("/api/drive", content=raw, headers={"Content-Type": "application/json"}))
    deep = "[" * 20_000 + "]" * 20_000
    d = _json_4xx(client.post("/api/trajectories", files={"file": ("d.csv", csv_bytes(3.0), "text/csv")},
                              data={"mapping": deep}))
    assert "nested" in d
    deep_obj = '{"a":' * 15_000 + "1" + "}" * 15_000
    assert "nested" in _json_4xx(client.post("/api/trajectories", files={"file": ("d.csv", csv_bytes(3.0),
                                                                                    "text/csv")},
                                             data={"mapping": deep_obj}))
    assert "nested" in _json_4xx(client.post("/api/simulators", content=deep,
                                             headers={"Content-Type": "application/json"}))
    _json_4xx(client.get("/api/trajectories/%ED%A0%80"))
    _json_4xx(client.get("/api/parameter-sets/%00"))
    _json_4xx(client.post("/api/parameter-sets", content=json.dumps({**PSET, "name": "\ud800"}),
                          headers={"Content-Type": "application/json"}))
    _json_4xx(client.post("/api/drive", content=b"\xff\xfe", headers={"Content-Type": "application/json"}))
    assert client.get("/api/health").status_code == 200


# --------------------------------------------------------------------------------------------
# one server per data directory
def test_second_server_on_same_data_dir_refused(srv: ServerProcess) -> None:
    second = ServerProcess(srv.data_dir)
    try:
        with pytest.raises(RuntimeError) as e:
            second.start(timeout=30)
    finally:
        second.stop()  # (a second server that did start must not outlive the test)
    msg = str(e.value)
    assert "exited with 2" in msg
    assert f"PID {srv.proc.pid if srv.proc else ''}" in msg and f"port {srv.port}" in msg, msg


def test_kill9_never_blocks_restart(tmp_path: Path) -> None:
    s = ServerProcess(tmp_path / "data").start()
    s.kill9()
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(s.proc.pid if s.proc else 0, signal.SIGKILL)
    s.proc = None
    again = ServerProcess(tmp_path / "data").start()
    try:
        assert httpx.get(again.url + "/api/health").status_code == 200
    finally:
        again.stop()


# --------------------------------------------------------------------------------------------
# tokens
def test_token_rules_at_startup(tmp_path: Path) -> None:
    def run(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
        e = {**os.environ, **(env or {})}
        e.pop("MOTIONTUNE_TOKEN", None) if env is None or "MOTIONTUNE_TOKEN" not in env else None
        return subprocess.run([sys.executable, "-m", "server.cli", "serve", "--port", str(free_port()),
                               "--data-dir", str(tmp_path / "d"), *args], cwd=REPO, env=e, capture_output=True,
                              text=True, timeout=30)

    r = run("--host", "0.0.0.0", "--token", "short")
    assert r.returncode == 2 and "at least 16" in r.stderr, r.stderr
    r = run("--host", "0.0.0.0", env={"MOTIONTUNE_TOKEN": "tooshort"})
    assert r.returncode == 2 and "at least 16" in r.stderr, r.stderr
    (tmp_path / "tok").write_text("tiny\n")
    r = run("--host", "0.0.0.0", "--token-file", str(tmp_path / "tok"))
    assert r.returncode == 2 and "at least 16" in r.stderr, r.stderr
    r = run("--token", "a\tb")
    assert r.returncode == 2 and "non-printable" in r.stderr, r.stderr


def test_token_file_keeps_token_out_of_ps(tmp_path: Path) -> None:
    token = "from-a-file;0123456789\"x"
    (tmp_path / "tok").write_text(token + "\n")
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k != "MOTIONTUNE_TOKEN"}
    p = subprocess.Popen([sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--data-dir",
                          str(tmp_path / "d"), "--token-file", str(tmp_path / "tok")], cwd=REPO, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        url = f"http://127.0.0.1:{port}/api/health"
        deadline = time.monotonic() + 30 * timeout_factor()
        while time.monotonic() < deadline:
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(url, headers={"Authorization": f"Bearer {token}".encode()}).status_code == 200:
                    break
            time.sleep(0.1)
        assert httpx.get(url).status_code == 401
        assert httpx.get(url, headers={"Authorization": f"Bearer {token}".encode()}).status_code == 200
        cmdline = Path(f"/proc/{p.pid}/cmdline").read_bytes().decode(errors="replace")
        assert token not in cmdline
    finally:
        p.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(15)
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(p.pid, signal.SIGKILL)


TOKENS = ['semi;colon "quoted" back\\slash 0123', "ünïcødé-tøkén-€-日本-0123456789", "plain=equals,comma%25percent"]


@pytest.fixture(scope="module", params=TOKENS, ids=["semicolon-quote-backslash", "non-ascii", "equals-percent"])
def token_server(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    token = str(request.param)
    s = ServerProcess(tmp_path_factory.mktemp("mt-tok") / "data", token=token)
    # ServerProcess.start sends the token as a str header (ASCII only): start it here, bytes header
    cmd = [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(s.port),
           "--data-dir", str(s.data_dir), "--token", token]
    s.log = open(s.data_dir.parent / f"server-{s.port}.log", "wb")  # noqa: SIM115
    s.proc = subprocess.Popen(cmd, cwd=REPO, env=s.env, stdout=s.log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 30 * timeout_factor()
        while True:
            assert s.proc.poll() is None, s.read_log()
            with contextlib.suppress(httpx.HTTPError):
                r = httpx.get(s.url + "/api/health", headers={"Authorization": b"Bearer " + token.encode()},
                              timeout=1.0)
                if r.status_code == 200:
                    break
            assert time.monotonic() < deadline, s.read_log()
            time.sleep(0.05)
        yield s
    finally:
        s.stop()


def test_token_header_query_cookie(token_server: ServerProcess) -> None:
    token = token_server.token or ""
    url = token_server.url
    assert httpx.get(url + "/api/health").status_code == 401
    assert httpx.get(url + "/api/health", headers={"Authorization": b"Bearer " + token.encode()}).status_code == 200
    assert httpx.get(url + "/api/health?token=" + quote(token, safe="")).status_code == 303
    r = httpx.get(url + "/?token=" + quote(token, safe=""))
    assert r.status_code == 303 and r.headers["location"] == "/"
    raw_cookie = r.headers["set-cookie"].split(";", 1)[0]
    assert raw_cookie.startswith("motiontune_token=")
    value = raw_cookie.split("=", 1)[1]
    assert all(c.isalnum() or c in "%-._~" for c in value), value  # percent-encoded: safe in a cookie
    assert httpx.get(url + "/api/health", headers={"Cookie": raw_cookie}).status_code == 200
    # redirects stay on this origin
    for evil in ("//evil.example/", "/\\evil.example/", "/%2F%2Fevil.example/"):
        r = httpx.get(url + evil + "?token=" + quote(token, safe=""))
        assert r.status_code == 303, (evil, r.status_code)
        loc = r.headers["location"]
        assert loc.startswith("/") and not loc.startswith("//") and "\\" not in loc, (evil, loc)
        assert httpx.URL(url).join(loc).host == "127.0.0.1"


@needs_browser
def test_token_logs_in_through_the_page(chromium, token_server: ServerProcess) -> None:  # type: ignore[no-untyped-def]
    token = token_server.token or ""
    ctx = chromium.new_context()
    ctx.set_default_timeout(30_000 * timeout_factor())   # Playwright's waits: scaled ceilings
    pg = ctx.new_page()
    resp = pg.goto(token_server.url + "/?token=" + quote(token, safe=""))
    assert resp is not None and resp.status == 200, resp and resp.status
    assert pg.url.rstrip("/") == token_server.url
    status = pg.evaluate("fetch('/api/health').then(r => r.status)")
    assert status == 200
    # and an EventSource-style request (cookie only) too: a second page in the same context
    pg2 = ctx.new_page()
    r2 = pg2.goto(token_server.url + "/api/trajectories")
    assert r2 is not None and r2.status == 200
    ctx.close()


# --------------------------------------------------------------------------------------------
# a full disk (tmpfs)
def _tmpfs_reason(base: Path) -> str | None:
    if os.geteuid() != 0:
        return "needs root to mount a small tmpfs"
    mnt = base / "probe"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        return f"mount -t tmpfs failed: {r.stderr.strip()}"
    subprocess.run(["umount", str(mnt)], check=False)
    return None


def _fill(path: Path) -> None:
    # unbuffered: a write fails with ENOSPC inside the loop, and close() has nothing left to flush
    # (a buffered file could raise ENOSPC again from close(), outside the suppress)
    with open(path, "wb", buffering=0) as f, contextlib.suppress(OSError):
        while True:
            f.write(b"\0" * 65536)


def test_full_disk(tmp_path: Path) -> None:
    reason = _tmpfs_reason(tmp_path)
    if reason:
        pytest.skip(reason)
    mnt = tmp_path / "tfs"  # the data dir itself (the server's log goes next to it, off the tmpfs)
    mnt.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)], check=True)
    # the samples without sample_trajectories/families/: the committed family (10 flights, ~3.5 MB) seeded as a
    # group would not fit this 4 MB disk, and this test is about a disk that fills after a normal seed
    samples = tmp_path / "samples"
    samples.mkdir()
    for f in (REPO / "sample_trajectories").iterdir():
        if f.is_file():
            shutil.copy(f, samples / f.name)
    env = {"MOTIONTUNE_SAMPLES_DIR": str(samples)}
    s = ServerProcess(mnt, env=env)
    try:
        s.start()
        with httpx.Client(base_url=s.url, timeout=30) as c:
            deadline = time.monotonic() + 60 * timeout_factor()
            while not c.get("/api/health").json()["jobs_ready"]:
                assert time.monotonic() < deadline, "job workers never became ready"
                time.sleep(0.2)
            assert c.post("/api/jobs", json={"kind": "sleep", "duration_s": 3}).status_code == 202
            jid = c.get("/api/jobs").json()[0]["id"]
            filler = mnt / "filler"
            _fill(filler)
            r = c.post("/api/trajectories", files={"file": ("full.csv", csv_bytes(10.0), "text/csv")})
            assert r.status_code == 507, r.text
            assert "full" in r.json()["detail"]
            r = c.post("/api/parameter-sets", json=PSET)
            assert r.status_code == 507, r.text
            # reads still work
            assert c.get("/api/health").status_code == 200
            assert c.get("/api/trajectories").status_code == 200
            deadline = time.monotonic() + 30 * timeout_factor()  # the job ends; its final write fails (retried), logged
            while "could not be saved" not in s.read_log():
                assert time.monotonic() < deadline, s.read_log()
                time.sleep(0.2)
            assert c.get(f"/api/jobs/{jid}").json()["status"] in ("queued", "running")
            # its stream is still open; once space is back the next write records it as failed
            events: list[str] = []

            def follow() -> None:
                with httpx.stream("GET", f"{s.url}/api/jobs/{jid}/events", timeout=60) as st:
                    for line in st.iter_lines():
                        events.append(line)

            t = threading.Thread(target=follow, daemon=True)
            t.start()
            time.sleep(0.5)
            filler.unlink()
            assert c.post("/api/parameter-sets", json=PSET).status_code == 201
            job = c.get(f"/api/jobs/{jid}").json()
            assert job["status"] == "failed", job
            assert "could not be saved" in job["error"]
            t.join(20)
            assert not t.is_alive(), "the job's event stream did not end"
            assert any(e.startswith("event: status") for e in events), events
            # a restart on a full disk says so and still serves reads
            _fill(filler)
        s.stop()
        s2 = ServerProcess(mnt, env=env)
        s2.port = s.port
        s2.url = s.url
        s2.start()
        try:
            assert httpx.get(s2.url + "/api/trajectories").status_code == 200
            assert httpx.post(s2.url + "/api/parameter-sets", json=PSET).status_code == 507
        finally:
            s2.stop()
        assert "full" in s2.read_log()
        filler.unlink()
        s3 = ServerProcess(mnt, env=env).start()  # and a clean restart once space is back
        try:
            assert httpx.post(s3.url + "/api/parameter-sets", json=PSET).status_code == 201
        finally:
            s3.stop()
    finally:
        s.stop()
        subprocess.run(["umount", "-l", str(mnt)], check=False)
        shutil.rmtree(mnt, ignore_errors=True)


# --------------------------------------------------------------------------------------------
# connection limits
def test_half_open_connection_is_closed(srv: ServerProcess) -> None:
    import socket

    from server.httpserver import HEADER_TIMEOUT_S

    with socket.create_connection(("127.0.0.1", srv.port), timeout=HEADER_TIMEOUT_S + 10) as s:
        s.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # headers never finished
        t0 = time.monotonic()
        data = b""
        with contextlib.suppress(ConnectionResetError):
            while chunk := s.recv(4096):
                data += chunk
        waited = time.monotonic() - t0
    assert data == b"" and HEADER_TIMEOUT_S - 1 <= waited <= HEADER_TIMEOUT_S + 5, (data[:100], waited)
    assert httpx.get(srv.url + "/api/health").status_code == 200


def test_a_websocket_outlives_the_header_read_timeout(client: httpx.Client) -> None:
    """The header-read timer stops once a request head arrives, also when it upgrades to a websocket
    (the 3D view's socket used to be closed by it after HEADER_TIMEOUT_S)."""
    from websockets.sync.client import connect

    from server.httpserver import HEADER_TIMEOUT_S

    if not client.get("/api/viewer").json().get("enabled"):
        pytest.skip("the 3D viewer is not running")
    url = str(client.base_url).replace("http://", "ws://").rstrip("/") + "/viewer"
    with connect(url, subprotocols=["viser-v1.1.1"],  # type: ignore[list-item]
                 open_timeout=10, max_size=None) as ws:
        assert len(ws.recv(timeout=10)) > 0
        deadline = time.monotonic() + HEADER_TIMEOUT_S + 3
        while time.monotonic() < deadline:  # keep reading what viser sends, as the page does
            with contextlib.suppress(TimeoutError):
                ws.recv(timeout=0.5)
        assert ws.ping().wait(timeout=5), "no pong: the websocket was closed"


# --------------------------------------------------------------------------------------------
# physical bounds: server and CLI configuration
def _spike_csv(surge_ft_s2: float, pitch_deg_s2: float) -> bytes:
    """10 s at 100 Hz, at rest but for one row (line 302: row 300 after the header) with a surge and pitch spike."""
    lines = [HEADER_CANON]
    for i in range(1000):
        s, p = (surge_ft_s2, pitch_deg_s2) if i == 300 else (0.0, 0.0)
        lines.append(f"{i / 100:.2f},{s:g},0,-32.174,0,{p:g},0\n")
    return "".join(lines).encode()


HEADER_CANON = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n"


def test_physical_bounds_are_server_configuration(tmp_path: Path) -> None:
    """--max-accel-g / MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2 reach the upload parser; the defaults stay 100 g,
    10,000 deg/s^2."""
    ten_g = 10 * 32.174  # ft/s^2: under the default 100 g, over a configured 5 g
    s = ServerProcess(tmp_path / "data", args=("--max-accel-g", "5"),
                      env={"MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2": "500"}).start()
    try:
        with httpx.Client(base_url=s.url, timeout=60) as c:
            r = c.post("/api/trajectories", files={"file": ("spike.csv", _spike_csv(ten_g, 0), "text/csv")})
            assert r.status_code == 422, r.text
            d = r.json()["detail"]
            assert "row 302" in d and "'surge [ft/s^2]'" in d and "physical bound of 5 g" in d, d
            r = c.post("/api/trajectories", files={"file": ("spin.csv", _spike_csv(0, 800), "text/csv")})
            assert r.status_code == 422, r.text
            d = r.json()["detail"]
            assert "row 302" in d and "'pitch [deg/s^2]'" in d and "500 deg/s^2" in d, d
            ok = c.post("/api/trajectories", files={"file": ("calm.csv", _spike_csv(4 * 32.174, 400), "text/csv")})
            assert ok.status_code == 201, ok.text
    finally:
        s.stop()
    d = ServerProcess(tmp_path / "data2").start()  # defaults: the same spikes pass
    try:
        with httpx.Client(base_url=d.url, timeout=60) as c:
            r = c.post("/api/trajectories", files={"file": ("spike.csv", _spike_csv(ten_g, 800), "text/csv")})
            assert r.status_code == 201, r.text
    finally:
        d.stop()
    bad = subprocess.run([sys.executable, "-m", "server.cli", "serve", "--max-accel-g", "0", "--data-dir",
                          str(tmp_path / "d3")], cwd=REPO, capture_output=True, text=True, timeout=60 * timeout_factor())
    assert bad.returncode == 2 and "--max-accel-g" in bad.stderr, bad.stderr


def test_physical_bounds_reach_the_cli_reader(tmp_path: Path) -> None:
    csv = tmp_path / "spike.csv"
    csv.write_bytes(_spike_csv(10 * 32.174, 0))
    pset = tmp_path / "p.json"
    pset.write_text(json.dumps(PSET))
    base = [sys.executable, "-m", "server.cli", "drive", str(csv), "--params", str(pset)]
    env = {k: v for k, v in os.environ.items() if not k.startswith("MOTIONTUNE_MAX_")}
    r = subprocess.run([*base, "--max-accel-g", "5"], cwd=REPO, capture_output=True, text=True, timeout=120 * timeout_factor(), env=env)
    assert r.returncode == 2 and "row 302" in r.stderr and "5 g" in r.stderr, r.stderr
    r = subprocess.run(base, cwd=REPO, capture_output=True, text=True, timeout=120 * timeout_factor(),
                       env={**env, "MOTIONTUNE_MAX_ACCEL_G": "5"})
    assert r.returncode == 2 and "5 g" in r.stderr, r.stderr
    r = subprocess.run(base, cwd=REPO, capture_output=True, text=True, timeout=120 * timeout_factor(), env=env)
    assert r.returncode == 0, r.stderr
