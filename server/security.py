"""Access token: when configured, every route requires it.

Accepted forms, checked in constant time:

- header ``Authorization: Bearer <token>`` (scripts, fetch);
- cookie ``motiontune_token`` (the page and ``EventSource``, which cannot set headers); the server
  sets it when the page is opened as ``/?token=<token>`` and redirects to ``/`` so the token does
  not stay in the address bar or the history.

Without a valid token: 401 ``{"detail": ...}`` (API) or a short HTML page (browser paths).
"""

from __future__ import annotations

import hmac
from urllib.parse import parse_qs

from starlette.datastructures import Headers
from starlette.exceptions import HTTPException
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["TokenMiddleware", "BodyLimit", "COOKIE_NAME"]

COOKIE_NAME = "motiontune_token"


class TokenMiddleware:
    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app = app
        self._token = token.encode()

    def _ok(self, candidate: str | None) -> bool:
        return candidate is not None and hmac.compare_digest(candidate.encode(), self._token)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        auth = headers.get("authorization", "")
        bearer = auth[7:].strip() if auth.lower().startswith("bearer ") else None
        cookie = _cookie(headers.get("cookie", ""), COOKIE_NAME)
        if self._ok(bearer) or self._ok(cookie):
            await self.app(scope, receive, send)
            return
        path: str = scope.get("path", "/")
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        qtok = query.get("token", [None])[0]
        response: Response
        if scope["type"] == "http" and self._ok(qtok):
            response = RedirectResponse(path, status_code=303)
            secure = scope.get("scheme") == "https"
            response.set_cookie(COOKIE_NAME, qtok or "", httponly=True, samesite="strict", secure=secure,
                                max_age=30 * 24 * 3600)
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


def _cookie(header: str, name: str) -> str | None:
    for part in header.split(";"):
        k, _, v = part.strip().partition("=")
        if k == name:
            return v.strip().strip('"')
    return None


class BodyLimit:
    """Bound request bodies: a declared ``Content-Length`` past the route's bound gets a JSON 413
    before any of the body is read, and the bytes actually received are counted too (chunked
    uploads), raising a 413 ``HTTPException`` that the app renders as ``{"detail": ...}``."""

    def __init__(self, app: ASGIApp, default: int, per_path: dict[tuple[str, str], int]) -> None:
        self.app = app
        self.default = default
        self.per_path = per_path

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.per_path.get((scope.get("method", "GET"), scope.get("path", "")), self.default)
        detail = f"request body larger than the {limit / 2**20:.0f} MB allowed here"
        raw = Headers(scope=scope).get("content-length")
        if raw is not None:
            try:
                n = int(raw)
            except ValueError:
                n = -1
            if n < 0:
                await JSONResponse({"detail": "invalid Content-Length"}, status_code=400)(scope, receive, send)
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
