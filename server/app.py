"""The FastAPI application: routes mounted, lifespan starts the store, the job runner and the viewer.

``create_app(settings)`` builds the app; :func:`server.serve.serve` runs it under uvicorn (the
``motiontune serve`` command).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from . import hardening
from .api import api_router
from .api.live import WATCH_PATHS as _LIVE_WATCH
from .api.trajectories import UPLOAD_BODY_LIMIT
from .concurrency import configure_heavy_threads
from .pages import pages_router, vendor_plotly
from .security import JSON_BODY_LIMIT, BodyLimit, TokenMiddleware
from .services import Services
from .settings import Settings
from .state import AppState
from .store import Store
from .viewer_proxy import router as viewer_proxy_router

__all__ = ["create_app", "JSON_BODY_LIMIT"]

log = logging.getLogger("motiontune")

def _lifespan(settings: Settings) -> Any:
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        from .jobs import start_manager
        from .memory import configure_allocator
        from .seed import seed_store

        configure_allocator()  # large arrays unmapped when freed: memory returns to idle
        store = Store(settings.data_dir).open()
        hardening.startup_checks(store)  # a full or read-only disk: said so, reads still served
        n = store.mark_unfinished_interrupted()
        if n:
            log.warning("%d job(s) left running by a previous server are now 'interrupted'", n)
        hardening.seed_safely(lambda: seed_store(store, settings.samples_dir))
        st = AppState(settings, store, Services(store))
        st.jobs = start_manager(store, settings)
        if settings.viewer:
            try:
                from .viewer import CabViewer

                st.viewer = CabViewer(st.services, host=settings.viewer_host, port=settings.viewer_port,
                                      public_host=settings.public_host)
                st.viewer.start()
            except Exception as e:  # noqa: BLE001 - the API must come up even if the viewer cannot
                log.warning("3D viewer not started: %s", e)
                st.viewer = None
        if settings.live is not None:
            from .live.hub import LiveHub

            st.live = LiveHub(settings.live, st.services, st.viewer)  # opens the input and output named at start
            st.live.start()
        if settings.web_dir is not None:
            vendor_plotly(settings.web_dir)
        if settings.warm_up:
            threading.Thread(target=_warm_up, name="motiontune-warmup", daemon=True).start()
        app.state.mt = st
        try:
            yield
        finally:
            if st.live is not None:
                st.live.stop()  # parks a running session first
            if st.viewer is not None:
                st.viewer.stop()
            st.jobs.shutdown()
            store.close()

    return lifespan


def _warm_up() -> None:
    """Compile (or load from cache) the drive kernel so the first /api/drive is fast."""
    try:
        import numpy as np

        import motioncore as mc

        t = np.arange(0, 2.01, 0.01)
        a = np.zeros((t.size, 6))
        a[:, 2] = -mc.G0
        mc.drive(mc.Trajectory(t, a), mc.ParameterSet.uniform(0.75, 0.3), mc.load_simulator("vms"))
    except Exception as e:  # noqa: BLE001
        log.warning("warm-up failed: %s", e)


def create_app(settings: Settings) -> FastAPI:
    """The motiontune app for ``settings`` (:meth:`server.settings.Settings.from_env` builds them: the
    caller's values, else the ``MOTIONTUNE_*`` variables, else the defaults; docs/settings.md).

    The lifespan opens the store in ``settings.data_dir``, seeds it from ``samples_dir``, starts the job
    manager (``max_running`` / ``max_queued``; a ``dask_scheduler`` for group jobs) and, with ``viewer``,
    the 3D viewer; a ``token`` guards every route (server.security); ``allowed_hosts`` and ``bound_host``
    are the names accepted in ``Host`` besides loopback."""
    configure_heavy_threads(settings.heavy_threads)
    app = FastAPI(title="motiontune", summary="Motion-cueing parameter tuning for flight simulators",
                  lifespan=_lifespan(settings), docs_url=None, redoc_url=None)  # offline docs: hardening
    app.include_router(api_router)
    app.include_router(pages_router)
    app.include_router(viewer_proxy_router)  # /viewer/ page and /viewer websocket relay
    hardening.install_routes(app)  # /docs, /redoc from local files; JSON for every error
    if settings.web_dir is not None and settings.web_dir.is_dir():
        app.mount("/", StaticFiles(directory=settings.web_dir, html=True), name="web")
    hardening.install_inner(app)  # JSON nesting depth / lone surrogates, inside the body bound
    app.add_middleware(BodyLimit, default=JSON_BODY_LIMIT,
                       per_path={("POST", "/api/trajectories"): UPLOAD_BODY_LIMIT})
    if settings.token:
        # nothing is read before auth; with a live session its watch (GET state and events) is open
        watch = _LIVE_WATCH if settings.live is not None else frozenset()
        app.add_middleware(TokenMiddleware, token=settings.token, open_get=watch)
    hardening.install_outer(app, settings.allowed_hosts, settings.bound_host)  # outermost: Host, Origin, security headers
    return app


# --------------------------------------------------------------------------------------------
