"""The FastAPI application: routes mounted, lifespan starts the store, the job runner and the viewer.

``create_app(data_dir)`` builds the app; :func:`server.serve.serve` runs it under uvicorn (the
``motiontune serve`` command).
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from motioncore.trajectory import MAX_ACCEL_G, MAX_ANGULAR_ACCEL_DEG_S2

from . import hardening
from .api import api_router
from .api.live import WATCH_PATHS as _LIVE_WATCH
from .api.trajectories import UPLOAD_BODY_LIMIT
from .pages import pages_router, vendor_plotly
from .security import JSON_BODY_LIMIT, BodyLimit, TokenMiddleware
from .services import Services, bound_setting
from .state import AppState, Settings
from .store import Store
from .viewer_proxy import router as viewer_proxy_router

__all__ = ["create_app", "JSON_BODY_LIMIT"]

log = logging.getLogger("motiontune")

REPO_ROOT = Path(__file__).resolve().parent.parent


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


def create_app(data_dir: str | os.PathLike[str], token: str | None = None, viewer: bool = True, *,
               viewer_host: str = "127.0.0.1", viewer_port: int = 0, public_host: str = "127.0.0.1",
               web_dir: str | os.PathLike[str] | None = None,
               samples_dir: str | os.PathLike[str] | None = None,
               max_running: int = 2, max_queued: int = 16, test_jobs: bool | None = None,
               warm_up: bool | None = None, allowed_hosts: tuple[str, ...] = (), bound_host: str | None = None,
               dask_scheduler: str | None = None, dask_connect_timeout: float = 10.0,
               max_accel_g: float | None = None, max_angular_accel_deg_s2: float | None = None,
               live: Any = None) -> FastAPI:
    """The motiontune app.

    Parameters
    ----------
    data_dir : where the SQLite file lives (created if missing)
    token : when set, every route (the API, the page, /docs) requires it (see :mod:`server.security`)
    viewer : start the viser 3D viewer in the lifespan
    web_dir, samples_dir : default to ``MOTIONTUNE_WEB_DIR`` / ``MOTIONTUNE_SAMPLES_DIR``, else the
        repository's ``web/`` and ``sample_trajectories/``
    max_running, max_queued : job bounds (past them ``POST /api/jobs`` answers 429)
    test_jobs : enable the ``sleep`` job kind (tests only; default from ``MOTIONTUNE_TEST_JOBS=1``)
    warm_up : load the drive kernel and warm the job workers in the background at startup (default on;
        ``MOTIONTUNE_WARM_UP=0`` turns it off: the test servers that do not test it, so they start cheaply)
    allowed_hosts, bound_host : names accepted in ``Host`` besides loopback (see :mod:`server.security`)
    dask_scheduler : a Dask scheduler address (``tcp://HOST:PORT``; default ``MOTIONTUNE_DASK_SCHEDULER``):
        group optimise jobs evaluate their members on that cluster (connected per job, in the job's
        worker process, ``dask_connect_timeout`` seconds to reach it); unset, everything runs in process
    max_accel_g, max_angular_accel_deg_s2 : the physical bounds uploads are checked against (g, deg/s^2;
        default ``MOTIONTUNE_MAX_ACCEL_G`` / ``MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2``, else 100 g and 10,000 deg/s^2)
    live : a :class:`server.live.config.LiveConfig` (``serve --live-input/--live-output``): the one live session
    """
    if test_jobs is None:
        test_jobs = os.environ.get("MOTIONTUNE_TEST_JOBS") == "1"
    if warm_up is None:
        warm_up = os.environ.get("MOTIONTUNE_WARM_UP", "1") != "0"
    settings = Settings(
        data_dir=Path(data_dir), token=token or None, viewer=viewer, viewer_host=viewer_host,
        viewer_port=viewer_port, public_host=public_host,
        web_dir=Path(web_dir or os.environ.get("MOTIONTUNE_WEB_DIR") or REPO_ROOT / "web"),
        samples_dir=Path(samples_dir or os.environ.get("MOTIONTUNE_SAMPLES_DIR") or REPO_ROOT / "sample_trajectories"),
        max_running=max_running, max_queued=max_queued, test_jobs=test_jobs, warm_up=warm_up,
        dask_scheduler=dask_scheduler or os.environ.get("MOTIONTUNE_DASK_SCHEDULER") or None,
        dask_connect_timeout=dask_connect_timeout,
        max_accel_g=bound_setting(max_accel_g, "MOTIONTUNE_MAX_ACCEL_G", MAX_ACCEL_G),
        max_angular_accel_deg_s2=bound_setting(max_angular_accel_deg_s2, "MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2",
                                               MAX_ANGULAR_ACCEL_DEG_S2), live=live)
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
    hardening.install_outer(app, allowed_hosts, bound_host)  # outermost: Host, Origin, security headers
    return app


# --------------------------------------------------------------------------------------------
