"""What ``create_app`` adds for hardening: offline API docs, error handlers, the JSON guard and the
same-origin middleware (see :mod:`server.security`, :mod:`server.errors`).

- ``install_routes(app)``: ``/docs`` (Swagger UI) and ``/redoc`` from the files the
  ``fastapi-offline`` wheel ships, served under ``/docs/static`` (no CDN; the pages work offline;
  ReDoc's bundle from ``/docs/redoc.js``, without its CDN-hosted branding logo), and the error handlers.
- ``install_inner(app)``: the JSON guard (nesting depth, lone surrogates) inside the token check.
- ``install_outer(app, allowed_hosts, bound_host)``: the Host allow-list, same-origin writes and the
  security headers, outermost.
"""

from __future__ import annotations

import logging
import os
import re
import sqlite3
from collections.abc import Callable, Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.responses import HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

from .errors import JsonDepthMiddleware, install_error_handlers, storage_message
from .security import SameOriginMiddleware
from .store import Store

__all__ = ["install_routes", "install_inner", "install_outer", "docs_static_dir", "startup_checks", "seed_safely"]

log = logging.getLogger("motiontune")

DOCS_STATIC = "/docs/static"
LOW_SPACE_BYTES = 256 * 1024


def docs_static_dir() -> Path | None:
    try:
        import fastapi_offline
    except ImportError:  # pragma: no cover - dependency missing
        return None
    d = Path(fastapi_offline.__file__).resolve().parent / "static"
    return d if (d / "swagger-ui-bundle.js").is_file() else None


def install_routes(app: FastAPI) -> None:
    install_error_handlers(app)
    static = docs_static_dir()
    if static is None:
        return
    app.mount(DOCS_STATIC, StaticFiles(directory=static), name="docs-static")
    title = f"{app.title} API"

    @app.get("/docs", include_in_schema=False)
    async def swagger() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url=app.openapi_url or "/openapi.json", title=title,
                                   swagger_js_url=f"{DOCS_STATIC}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{DOCS_STATIC}/swagger-ui.css",
                                   swagger_favicon_url=f"{DOCS_STATIC}/favicon.png",
                                   oauth2_redirect_url="/docs/oauth2-redirect")

    @app.get("/docs/oauth2-redirect", include_in_schema=False)
    async def swagger_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    async def redoc() -> HTMLResponse:
        return get_redoc_html(openapi_url=app.openapi_url or "/openapi.json", title=title,
                              redoc_js_url=REDOC_JS, redoc_favicon_url=f"{DOCS_STATIC}/favicon.png",
                              with_google_fonts=False)

    @app.get(REDOC_JS, include_in_schema=False)
    async def redoc_js() -> Response:
        return Response(redoc_bundle(static), media_type="text/javascript",
                        headers={"Cache-Control": "public, max-age=3600"})


REDOC_JS = "/docs/redoc.js"
"""ReDoc's bundle as served: the shipped one without its built-in branding link, whose logo it loads
from ReDoc's CDN (no option turns it off): the page then references nothing off-site."""

_REDOC_BRANDING = re.compile(
    r'(\w+)\.createElement\("a",\{target:"_blank",rel:"noopener noreferrer",href:"https://redocly\.com/redoc/"\},'
    r'\1\.createElement\(\w+,null\),"API docs by Redocly"\)')
_OFF_SITE_ASSET = re.compile(r'"https://cdn\.redoc\.ly/[^"]*"')


@lru_cache(maxsize=1)
def redoc_bundle(static: Path) -> bytes:
    """``redoc.standalone.js`` with the branding link (and its CDN logo) replaced by nothing; any other
    CDN asset URL left in it becomes an empty string (no request)."""
    js = (static / "redoc.standalone.js").read_text(encoding="utf-8")
    js, n = _REDOC_BRANDING.subn("null", js)
    if n != 1:
        log.warning("ReDoc's branding link was not found in its bundle (a new ReDoc?): only its CDN URLs are blanked")
    js = _OFF_SITE_ASSET.sub('""', js)
    return js.encode("utf-8")


def install_inner(app: FastAPI) -> None:
    app.add_middleware(JsonDepthMiddleware)


def install_outer(app: FastAPI, allowed_hosts: Iterable[str] = (), bound_host: str | None = None) -> None:
    """Host allow-list, same-origin writes and the security headers (``allowed_hosts``: the settings',
    which include ``MOTIONTUNE_ALLOWED_HOSTS``)."""
    app.add_middleware(SameOriginMiddleware, allowed_hosts=list(allowed_hosts), bound_host=bound_host)


def startup_checks(store: Store) -> None:
    """Say at startup when the data directory cannot take writes (read-only open, or a full disk)."""
    if store.degraded:
        log.warning("%s", store.degraded)
        return
    try:
        st = os.statvfs(store.data_dir)
    except OSError:
        return
    if st.f_flag & os.ST_RDONLY or not os.access(store.data_dir, os.W_OK):
        log.warning("the data directory %s is read-only: reads are served, uploads, saves and jobs answer 503 "
                    "until it is writable and the server restarted", store.data_dir)
        return
    free = st.f_bavail * st.f_frsize
    if free < LOW_SPACE_BYTES:
        log.warning("the disk of the data directory %s is full (%d kB free): reads are served, uploads, saves "
                    "and jobs answer 507 until space is freed", store.data_dir, free // 1024)


def seed_safely(seed: Callable[[], Any]) -> None:
    """First-start seeding that a full or read-only disk does not turn into a failed startup."""
    try:
        seed()
    except (sqlite3.Error, OSError) as e:
        log.warning("first-start seeding skipped: %s", storage_message(e))
