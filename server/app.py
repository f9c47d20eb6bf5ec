"""The FastAPI application: routes mounted, lifespan starts the store, the job runner and the viewer.

``create_app(data_dir)`` builds the app; ``serve(host, port, data_dir, token, viewer_port)`` runs it
under uvicorn (the ``motiontune serve`` command).
"""

from __future__ import annotations

import ipaddress
import logging
import os
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any
from urllib.parse import quote

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from . import hardening
from .api import api_router
from .api.trajectories import UPLOAD_BODY_LIMIT
from .datalock import DataDirBusy, DataDirLock
from .httpserver import uvicorn_limits
from .pages import pages_router, vendor_plotly
from .security import BodyLimit, TokenMiddleware, check_token
from .services import Services
from .state import AppState, Settings
from .store import Store
from .viewer_proxy import router as viewer_proxy_router

__all__ = ["create_app", "serve", "JSON_BODY_LIMIT"]

log = logging.getLogger("motiontune")

JSON_BODY_LIMIT = 1024 * 1024
"""Every request body except uploads: 1 MB."""
REPO_ROOT = Path(__file__).resolve().parent.parent


def _lifespan(settings: Settings) -> Any:
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        from .jobs import start_manager
        from .seed import seed_store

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
        if settings.web_dir is not None:
            vendor_plotly(settings.web_dir)
        if settings.warm_up:
            threading.Thread(target=_warm_up, name="motiontune-warmup", daemon=True).start()
        app.state.mt = st
        try:
            yield
        finally:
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
               warm_up: bool = True, allowed_hosts: tuple[str, ...] = (), bound_host: str | None = None) -> FastAPI:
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
    allowed_hosts, bound_host : names accepted in ``Host`` besides loopback (see :mod:`server.security`)
    """
    if test_jobs is None:
        test_jobs = os.environ.get("MOTIONTUNE_TEST_JOBS") == "1"
    settings = Settings(
        data_dir=Path(data_dir), token=token or None, viewer=viewer, viewer_host=viewer_host,
        viewer_port=viewer_port, public_host=public_host,
        web_dir=Path(web_dir or os.environ.get("MOTIONTUNE_WEB_DIR") or REPO_ROOT / "web"),
        samples_dir=Path(samples_dir or os.environ.get("MOTIONTUNE_SAMPLES_DIR") or REPO_ROOT / "sample_trajectories"),
        max_running=max_running, max_queued=max_queued, test_jobs=test_jobs, warm_up=warm_up)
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
        app.add_middleware(TokenMiddleware, token=settings.token)  # nothing is read before auth
    hardening.install_outer(app, allowed_hosts, bound_host)  # outermost: Host, Origin, security headers
    return app


# --------------------------------------------------------------------------------------------
# --------------------------------------------------------------------------------------------
def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(host: str = "127.0.0.1", port: int = 8000, data_dir: str | os.PathLike[str] = "data",
          token: str | None = None, viewer_port: int = 0, allowed_hosts: tuple[str, ...] = ()) -> int:
    """Run the server (blocking); returns the process exit code.

    A non-loopback ``host`` needs a token (``--token`` or ``MOTIONTUNE_TOKEN``): without one it
    refuses to start (exit 2).
    """
    import sys

    import uvicorn

    token = token or os.environ.get("MOTIONTUNE_TOKEN") or None
    if not is_loopback(host) and not token:
        sys.stderr.write(f"motiontune serve: refusing to bind {host} without an access token "
                         "(give --token or set MOTIONTUNE_TOKEN)\n")
        return 2
    if not (0 <= port <= 65535) or not (0 <= viewer_port <= 65535):
        sys.stderr.write("motiontune serve: ports must be in 0..65535\n")
        return 2
    why = check_token(token, exposed=not is_loopback(host)) if token else None
    if why:
        sys.stderr.write(f"motiontune serve: {why}\n")
        return 2
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    lock = DataDirLock(data_dir)  # one server per data dir (flock; released by the kernel on kill -9)
    try:
        lock.acquire(host=shown, port=port or None)
    except (DataDirBusy, OSError) as e:
        sys.stderr.write(f"motiontune serve: {e}\n")
        return 2
    # viser itself listens on loopback only; the page reaches it through /viewer on this port,
    # behind the same token check (server/viewer_proxy.py)
    app = create_app(data_dir, token=token, viewer_host="127.0.0.1", viewer_port=viewer_port, public_host=shown,
                     allowed_hosts=allowed_hosts, bound_host=host)

    config = uvicorn.Config(app, host=host, port=port, log_level="warning", access_log=False,
                            timeout_graceful_shutdown=3, **uvicorn_limits())  # timeouts, connection cap
    from .lifecycle import CleanExitServer

    server = CleanExitServer(config)  # SIGTERM / SIGINT: graceful shutdown, exit 0

    orig_startup = server.startup

    async def startup(sockets: Any = None) -> None:
        await orig_startup(sockets=sockets)
        bound = port
        for srv in getattr(server, "servers", []):
            for sock in getattr(srv, "sockets", []):
                bound = sock.getsockname()[1]
                break
        lock.update(port=bound)
        q = f"/?token={quote(token, safe='')}" if token else "/"
        st: AppState | None = getattr(app.state, "mt", None)
        print(f"motiontune dashboard: http://{shown}:{bound}{q}", flush=True)
        print(f"motiontune API docs:  http://{shown}:{bound}/docs", flush=True)
        if st is not None and st.viewer is not None and st.viewer.url:
            print(f"motiontune 3D viewer: {st.viewer.url}", flush=True)
        else:
            print("motiontune 3D viewer: not running", flush=True)

    server.startup = startup  # type: ignore[method-assign]
    try:
        server.run()
    except KeyboardInterrupt:
        pass
    finally:
        lock.release()
    return 0 if server.started else 1
