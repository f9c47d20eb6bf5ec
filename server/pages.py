"""The page at ``/`` and the vendored plotly.js (the dashboard needs no CDN)."""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, Response

__all__ = ["pages_router", "vendor_plotly", "plotly_js_path"]

log = logging.getLogger("motiontune")

pages_router = APIRouter(include_in_schema=False)

_PLACEHOLDER = """<!doctype html><html><head><meta charset="utf-8"><title>motiontune</title></head>
<body><h1>motiontune</h1><p>The dashboard (web/index.html) is not installed.
The API is at <a href="/docs">/docs</a>.</p></body></html>"""


def plotly_js_path() -> Path | None:
    """``plotly.min.js`` from the installed plotly wheel's package data, if any."""
    try:
        import importlib.util

        spec = importlib.util.find_spec("plotly")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    p = Path(next(iter(spec.submodule_search_locations))) / "package_data" / "plotly.min.js"
    return p if p.is_file() else None


def vendor_plotly(web_dir: Path) -> None:
    """Copy plotly.min.js into ``web/vendor/`` unless a copy is already there (best effort)."""
    dst = web_dir / "vendor" / "plotly.min.js"
    if dst.exists():
        return
    src = plotly_js_path()
    if src is None or not web_dir.is_dir():
        return
    try:
        dst.parent.mkdir(exist_ok=True)
        shutil.copyfile(src, dst)
        log.info("vendored plotly.min.js into %s", dst)
    except OSError as e:
        log.info("could not vendor plotly.min.js into %s (%s); serving it from the plotly package", dst, e)


@pages_router.get("/")
async def index(request: Request) -> Response:
    st = getattr(request.app.state, "mt", None)
    web_dir = st.settings.web_dir if st is not None else None
    if web_dir is not None and (web_dir / "index.html").is_file():
        return FileResponse(web_dir / "index.html", media_type="text/html", headers={"Cache-Control": "no-cache"})
    return HTMLResponse(_PLACEHOLDER)


@pages_router.get("/vendor/plotly.min.js")
async def plotly_js(request: Request) -> Response:
    st = getattr(request.app.state, "mt", None)
    web_dir = st.settings.web_dir if st is not None else None
    if web_dir is not None and (web_dir / "vendor" / "plotly.min.js").is_file():
        return FileResponse(web_dir / "vendor" / "plotly.min.js", media_type="text/javascript")
    src = plotly_js_path()
    if src is None:
        return Response("plotly.js is not installed", status_code=404, media_type="text/plain")
    return FileResponse(src, media_type="text/javascript")
