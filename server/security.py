"""Access control and browser hardening, as ASGI middlewares.

``SameOriginMiddleware`` (outermost):

- **Host allow-list**: the request's ``Host`` must name the address the connection came in on,
  ``localhost``, ``127.0.0.1``, ``[::1]`` or a configured name (``--allow-host`` /
  ``MOTIONTUNE_ALLOWED_HOSTS``); otherwise 400.  A DNS-rebinding page reaches this server under
  its own host name, so it is refused here.
- **Same origin on writes**: every state-changing request (not GET/HEAD/OPTIONS) and every
  websocket handshake is refused (403) when it carries a foreign ``Origin`` (scheme, host and port
  differ from the request's own) or ``Sec-Fetch-Site: cross-site``; requests with neither
  (command-line clients) pass.
- **Headers on every response**: a Content-Security-Policy chosen by route (the dashboard, the
  API docs, the relayed 3D viewer page, everything else), ``frame-ancestors 'self'``,
  ``X-Frame-Options: SAMEORIGIN``, ``X-Content-Type-Options: nosniff`` and
  ``Referrer-Policy: same-origin``.

``TokenMiddleware``: when a token is configured every route requires it, in any of

- header ``Authorization: Bearer <token>`` (scripts, fetch);
- cookie ``motiontune_token`` (the page and ``EventSource``); the server sets it, percent-encoded
  so any printable token survives (``;``, ``"``, ``\\``, non-ASCII), when the page is opened as
  ``/?token=<token>`` and redirects to the same path on the same origin;
- query ``?token=<token>`` (percent-encoded UTF-8).

Without a valid token: 401 ``{"detail": ...}`` (API) or a short HTML page (browser paths).
"""

from __future__ import annotations

import hmac
import ipaddress
from collections.abc import Iterable
from urllib.parse import quote, unquote, unquote_to_bytes, urlsplit

from starlette.datastructures import Headers, MutableHeaders
from starlette.exceptions import HTTPException
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["TokenMiddleware", "BodyLimit", "SameOriginMiddleware", "COOKIE_NAME", "MIN_EXPOSED_TOKEN_LEN",
           "check_token", "csp_for", "REFUSAL_HEADERS", "JSON_BODY_LIMIT", "is_json_body"]

COOKIE_NAME = "motiontune_token"
MIN_EXPOSED_TOKEN_LEN = 16
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


# --------------------------------------------------------------------------------------------
# tokens
def check_token(token: str, exposed: bool) -> str | None:
    """Why ``token`` is not acceptable (None when it is): printable, no surrounding blanks, and at
    least 16 characters when the server is exposed beyond loopback."""
    if not token:
        return "the access token is empty"
    if not token.isprintable():
        return "the access token contains a non-printable character"
    if token != token.strip():
        return "the access token starts or ends with a blank"
    if exposed and len(token) < MIN_EXPOSED_TOKEN_LEN:
        return (f"the access token is {len(token)} characters long; off loopback at least "
                f"{MIN_EXPOSED_TOKEN_LEN} are required")
    return None


def _same_origin_path(path: str) -> str:
    """A redirect target that stays on this origin: one leading slash, no backslashes (which browsers
    read as slashes), so ``//evil.example/`` becomes ``/evil.example/``."""
    p = path.replace("\\", "/")
    p = "/" + p.lstrip("/")
    return quote(p, safe="/-._~!$&'()*+,;=:@%")


class TokenMiddleware:
    def __init__(self, app: ASGIApp, token: str, open_get: frozenset[str] = frozenset()) -> None:
        self.app = app
        self._token = token.encode("utf-8")
        self._open_get = open_get   # exact paths a GET/HEAD may read without the token (the live watch)

    def _ok(self, candidate: bytes | None) -> bool:
        return candidate is not None and hmac.compare_digest(candidate, self._token)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        bearer: bytes | None = None
        cookie_header = b""
        for k, v in scope.get("headers", ()):
            if k == b"authorization" and v[:7].lower() == b"bearer ":
                bearer = v[7:].strip()
            elif k == b"cookie":
                cookie_header += (b"; " if cookie_header else b"") + v
        cookie = _cookie(cookie_header, COOKIE_NAME)
        if self._ok(bearer) or self._ok(cookie) or (
                scope["type"] == "http" and scope.get("method") in ("GET", "HEAD")
                and scope.get("path") in self._open_get):
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "/")
        qs: bytes = scope.get("query_string", b"")
        qtok = _query_value(qs, b"token")
        response: Response
        if scope["type"] == "http" and self._ok(qtok) and scope.get("method") in ("GET", "HEAD"):
            # the link form: set the cookie, and land on the same path and query without the token
            rest = _query_without(qs, b"token")
            target = _same_origin_path(path) + ("?" + rest.decode("latin-1") if rest else "")
            response = RedirectResponse(target, status_code=303)
            secure = scope.get("scheme") == "https"
            response.set_cookie(COOKIE_NAME, quote(self._token, safe=""), httponly=True, samesite="strict",
                                secure=secure, max_age=30 * 24 * 3600, path="/")
        elif scope["type"] == "http" and qtok is not None:
            # never a write authorised by a URL (it ends up in histories and logs): header or cookie
            response = JSONResponse({"detail": "?token= is accepted on GET only (it sets the cookie, then "
                                               "redirects): send 'Authorization: Bearer <token>' or the "
                                               f"{COOKIE_NAME} cookie with a {scope.get('method')} request"
                                     if self._ok(qtok) else "the access token in ?token= is wrong"},
                                    status_code=401, headers={"WWW-Authenticate": "Bearer"})
        elif path.startswith("/api/") or path in ("/openapi.json",):
            response = JSONResponse({"detail": "an access token is required: send 'Authorization: Bearer "
                                               "<token>' or open the page as /?token=<token>"}, status_code=401,
                                    headers={"WWW-Authenticate": "Bearer"})
        else:
            response = HTMLResponse("<!doctype html><title>motiontune</title><p>This server needs an access "
                                    "token: open it as <code>/?token=&lt;token&gt;</code>.</p>", status_code=401)
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008})
            return
        await response(scope, receive, send)


def _query_value(qs: bytes, name: bytes) -> bytes | None:
    """The first value of ``name`` in a query string, percent-decoded to raw bytes (UTF-8 or not)."""
    for part in qs.split(b"&"):
        k, _, v = part.partition(b"=")
        if unquote_to_bytes(k.replace(b"+", b" ")) == name:
            return unquote_to_bytes(v.replace(b"+", b" "))
    return None


def _query_without(qs: bytes, name: bytes) -> bytes:
    """The query string with every ``name=...`` part removed, the others kept as sent."""
    keep = [part for part in qs.split(b"&")
            if part and unquote_to_bytes(part.partition(b"=")[0].replace(b"+", b" ")) != name]
    return b"&".join(keep)


def _cookie(header: bytes, name: str) -> bytes | None:
    """The (percent-decoded, raw bytes) value of cookie ``name``; quotes of an old-style value dropped."""
    key = name.encode()
    for part in header.split(b";"):
        k, _, v = part.strip().partition(b"=")
        if k == key:
            v = v.strip()
            if len(v) >= 2 and v[:1] == b'"' and v[-1:] == b'"':
                v = v[1:-1]
            return unquote(v.decode("latin-1"), encoding="utf-8", errors="surrogateescape").encode(
                "utf-8", errors="surrogateescape")
    return None


# --------------------------------------------------------------------------------------------
# same origin + security headers
_DASHBOARD_CSP = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
                  "img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; frame-src 'self'; "
                  "worker-src 'self' blob:; object-src 'none'; base-uri 'self'; form-action 'self'; "
                  "frame-ancestors 'self'")
"""The page and its modules: scripts from this origin only (plotly's vendored bundle included; it
sets inline styles, hence ``style-src 'unsafe-inline'``); images as data:/blob: for plot export."""
_DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
             "img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; worker-src 'self' blob:; "
             "object-src 'none'; base-uri 'self'; form-action 'self'; frame-ancestors 'self'")
"""Swagger UI / ReDoc: their bootstrap is an inline script; everything else from this origin."""
_VIEWER_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline' 'unsafe-eval' 'wasm-unsafe-eval' blob:; "
               "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data: blob:; "
               "connect-src 'self' data: blob:; worker-src 'self' blob:; object-src 'none'; base-uri 'self'; "
               "form-action 'self'; frame-ancestors 'self'")
"""viser's self-contained client (inline, self-decompressing bundle, WebAssembly, workers): scripts as
it needs them, but nothing loaded or connected to off this origin."""
_API_CSP = "default-src 'none'; frame-ancestors 'self'; base-uri 'none'; form-action 'none'"
"""JSON, downloads, event streams: nothing to run."""
REFUSAL_HEADERS = {"Content-Security-Policy": _API_CSP, "X-Content-Type-Options": "nosniff",
                   "X-Frame-Options": "SAMEORIGIN", "Referrer-Policy": "same-origin"}
"""The headers of every API answer, on refusals made before the app (Host, Origin, protocol limits)."""

DOCS_PATHS = ("/docs", "/redoc", "/docs/oauth2-redirect")


def csp_for(path: str) -> str:
    if path.startswith("/viewer"):
        return _VIEWER_CSP
    if path in DOCS_PATHS or path.startswith("/docs/"):
        return _DOCS_CSP
    if path.startswith("/api/") or path == "/openapi.json":
        return _API_CSP
    return _DASHBOARD_CSP


def _norm_host(name: str) -> str:
    """Lower-case host without port or brackets; IPv6 in compressed form."""
    h = name.strip().lower().rstrip(".")
    if h.startswith("["):
        h = h[1:].split("]", 1)[0]
    try:
        return ipaddress.ip_address(h).compressed
    except ValueError:
        return h


def _split_host_header(value: str) -> tuple[str, int | None] | None:
    """(host, port) of a Host header, or None when it is malformed."""
    v = value.strip()
    if not v or any(c in v for c in "/\\@?# \t"):
        return None
    try:
        u = urlsplit("//" + v)
        port = u.port
    except ValueError:
        return None
    if u.hostname is None:
        return None
    return _norm_host(u.hostname), port


_LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


class SameOriginMiddleware:
    """Host allow-list, same-origin writes and websockets, and the security headers (see module doc)."""

    def __init__(self, app: ASGIApp, allowed_hosts: Iterable[str] = (), bound_host: str | None = None) -> None:
        self.app = app
        names = {_norm_host(h) for h in allowed_hosts if h}
        names |= _LOOPBACK_NAMES
        if bound_host and bound_host not in ("0.0.0.0", "::", ""):
            names.add(_norm_host(bound_host))
        self.allowed = frozenset(names)

    def _host_ok(self, host: str, scope: Scope) -> bool:
        if host in self.allowed:
            return True
        server = scope.get("server")
        # the local address the connection came in on (covers a 0.0.0.0 bind reached by its IP)
        if not server:
            return False
        return host == _norm_host(str(server[0]))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        typ = scope["type"]
        if typ not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        raw_host = headers.get("host")
        host_port: tuple[str, int | None] | None = None
        if raw_host is not None:
            host_port = _split_host_header(raw_host)
            if host_port is None or not self._host_ok(host_port[0], scope):
                shown = raw_host if raw_host.isprintable() and len(raw_host) <= 100 else repr(raw_host[:100])
                await self._refuse(scope, receive, send, 400,
                                   f"host {shown!r} is not served here (a DNS-rebinding page?); open the "
                                   "server by its address or localhost, or add the name with --allow-host")
                return
        method = scope.get("method", "GET") if typ == "http" else "WEBSOCKET"
        if method not in SAFE_METHODS:
            why = self._cross_site(headers, scope, raw_host)
            if why is not None:
                await self._refuse(scope, receive, send, 403, f"cross-site request refused: {why}")
                return
        if typ == "websocket":
            await self.app(scope, receive, send)
            return
        csp = csp_for(scope.get("path", "/"))

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                h = MutableHeaders(scope=message)
                h.setdefault("content-security-policy", csp)
                h.setdefault("x-content-type-options", "nosniff")
                h.setdefault("x-frame-options", "SAMEORIGIN")
                h.setdefault("referrer-policy", "same-origin")
            await send(message)

        await self.app(scope, receive, send_with_headers)

    @staticmethod
    def _cross_site(headers: Headers, scope: Scope, raw_host: str | None) -> str | None:
        site = headers.get("sec-fetch-site")
        if site is not None and site.strip().lower() == "cross-site":
            return "Sec-Fetch-Site is cross-site"
        origin = headers.get("origin")
        if origin is None:
            return None
        o = origin.strip()
        if o.lower() == "null":
            return "Origin is null (a sandboxed or file page)"
        try:
            u = urlsplit(o)
            oport = u.port
        except ValueError:
            return "Origin is malformed"
        if u.scheme not in ("http", "https", "ws", "wss") or not u.hostname:
            return "Origin is malformed"
        scheme = scope.get("scheme", "http")
        own_secure = scheme in ("https", "wss")
        o_secure = u.scheme in ("https", "wss")
        default = 443 if o_secure else 80
        if raw_host is None:
            return "Origin given without Host"
        hp = _split_host_header(raw_host)
        if hp is None:
            return "Host is malformed"
        own_port = hp[1] if hp[1] is not None else (443 if own_secure else 80)
        if (_norm_host(u.hostname), oport or default, o_secure) != (hp[0], own_port, own_secure):
            shown = o if o.isprintable() and len(o) <= 100 else repr(o[:100])
            return f"Origin {shown} is not this server"
        return None

    @staticmethod
    async def _refuse(scope: Scope, receive: Receive, send: Send, status: int, detail: str) -> None:
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": detail[:120]})
            return
        await JSONResponse({"detail": detail}, status_code=status, headers=REFUSAL_HEADERS)(scope, receive, send)


# --------------------------------------------------------------------------------------------
JSON_BODY_LIMIT = 1024 * 1024
"""Every request body but a multipart upload: 1 MB."""


def is_json_body(scope: Scope) -> bool:
    """Whether a request's body is read as JSON: its Content-Type names JSON, or it has none
    (FastAPI then reads JSON too)."""
    ctype = b""
    for k, v in scope.get("headers", ()):
        if k == b"content-type":
            ctype = v.lower()
    return not ctype.strip() or b"json" in ctype


class BodyLimit:
    """Bound request bodies: a declared ``Content-Length`` past the route's bound gets a JSON 413
    before any of the body is read, and the bytes actually received are counted too (chunked
    uploads), raising a 413 ``HTTPException`` that the app renders as ``{"detail": ...}``.

    A route's larger bound (``per_path``, the upload) applies to ``multipart/form-data`` bodies only:
    any other body there is bounded by ``default`` (a JSON body is 1 MB wherever it arrives)."""

    def __init__(self, app: ASGIApp, default: int, per_path: dict[tuple[str, str], int]) -> None:
        self.app = app
        self.default = default
        self.per_path = per_path

    def _limit(self, scope: Scope) -> int:
        limit = self.per_path.get((scope.get("method", "GET"), scope.get("path", "")))
        if limit is None:
            return self.default
        ctype = Headers(scope=scope).get("content-type", "").lower()
        return limit if ctype.startswith("multipart/form-data") else self.default

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self._limit(scope)
        detail = f"request body larger than the {limit / 2**20:.0f} MB allowed here"
        raw = Headers(scope=scope).get("content-length")
        if raw is not None:
            n = int(raw) if raw.isascii() and raw.isdigit() and len(raw) <= 18 else -1
            if n < 0:
                await JSONResponse({"detail": "invalid Content-Length (fix: send a decimal byte count)"},
                                   status_code=400)(scope, receive, send)
                return
            if n > limit:
                await JSONResponse({"detail": f"request body is {n / 2**20:.1f} MB, larger than the "
                                              f"{limit / 2**20:.0f} MB allowed here"}, status_code=413)(
                    scope, receive, send)
                return
        total = 0

        async def counted() -> Message:
            nonlocal total
            msg = await receive()
            if msg["type"] == "http.request":
                total += len(msg.get("body", b""))
                if total > limit:
                    raise HTTPException(413, detail)
            return msg

        await self.app(scope, counted, send)
