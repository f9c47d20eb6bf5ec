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
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.types import ASGIApp, Receive, Scope, Send

__all__ = ["TokenMiddleware", "COOKIE_NAME"]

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
            response = RedirectResponse(path if not path.startswith("/api/") else path, status_code=303)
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
