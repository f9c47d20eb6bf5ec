"""``motiontune serve``: the app under uvicorn, beside the CLI that calls it (:mod:`server.cli`).

- a non-loopback ``host`` needs an access token (else exit 2 before anything is created);
- one server per data directory (:mod:`server.datalock`);
- uvicorn's connection limits and header-read timeout (:mod:`server.httpserver`);
- SIGTERM / SIGINT shut down gracefully and exit 0 (:mod:`server.lifecycle`);
- once listening it prints the dashboard, API-docs and 3D-viewer addresses.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import logging
import os
import sys
from typing import Any
from urllib.parse import quote

from .app import create_app
from .datalock import DataDirBusy, DataDirLock
from .httpserver import uvicorn_limits
from .security import check_token
from .settings import Settings
from .state import AppState

__all__ = ["serve", "is_loopback", "check_dask_setting"]


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_dask_setting(address: str | None, timeout: float) -> str | None:
    """Why the Dask setting cannot be used (one line), or None.  Only the form is checked here: the
    cluster is reached by each group job, so a scheduler started after the server is found."""
    if address is None:
        return None
    if "://" not in address or not address.split("://", 1)[1]:
        return f"--dask-scheduler: {address!r} is not an address like tcp://HOST:8786"
    if not (timeout > 0):
        return f"--dask-connect-timeout must be > 0, got {timeout}"
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        return "--dask-scheduler needs the optional 'dask' extra (pip install 'motiontune[dask]')"
    return None


def serve(host: str = "127.0.0.1", port: int = 8000, data_dir: str | os.PathLike[str] = "data",
          token: str | None = None, viewer_port: int = 0, allowed_hosts: tuple[str, ...] = (),
          dask_scheduler: str | None = None, dask_connect_timeout: float = 10.0,
          max_accel_g: float | None = None, max_angular_accel_deg_s2: float | None = None,
          token_file: str | None = None, live: Any = None) -> int:
    """Run the server (blocking); returns the process exit code.

    A non-loopback ``host`` needs a token (``--token`` or ``MOTIONTUNE_TOKEN``): without one it
    refuses to start (exit 2).  ``dask_scheduler`` (``--dask-scheduler`` or
    ``MOTIONTUNE_DASK_SCHEDULER``, ``tcp://HOST:PORT``): group optimise jobs evaluate their members on
    that Dask cluster; a malformed address, or no ``distributed`` installed, refuses to start (exit 2).
    ``max_accel_g`` / ``max_angular_accel_deg_s2`` (or ``MOTIONTUNE_MAX_ACCEL_G`` /
    ``MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2``; default 100 g, 10,000 deg/s^2): the physical bounds uploads
    are refused beyond (422, naming the row and column); not a positive number, exit 2.
    ``token_file``: where the token was read from (``--token-file``); the startup lines then show the
    dashboard's address without the token, and say how to open it.  The connection limits of
    :mod:`server.httpserver` can be lowered for tests with ``MOTIONTUNE_BODY_GRACE_S``,
    ``MOTIONTUNE_MIN_BODY_RATE``, ``MOTIONTUNE_HEADER_TIMEOUT_S``, ``MOTIONTUNE_MAX_CONNECTIONS`` and
    ``MOTIONTUNE_MAX_CONNECTIONS_PER_CLIENT`` (not a positive number: exit 2).
    """
    import uvicorn

    try:
        settings = Settings.from_env(
            data_dir=data_dir, token=token, viewer_host="127.0.0.1", viewer_port=viewer_port, allowed_hosts=allowed_hosts,
            bound_host=host, dask_scheduler=dask_scheduler, dask_connect_timeout=dask_connect_timeout,
            max_accel_g=max_accel_g, max_angular_accel_deg_s2=max_angular_accel_deg_s2, live=live)
    except ValueError as e:  # a bound, an HTTP limit or the thread count refused
        sys.stderr.write(f"motiontune serve: {e}\n")
        return 2
    token = settings.token
    if not is_loopback(host) and not token:
        sys.stderr.write(f"motiontune serve: refusing to bind {host} without an access token "
                         "(give --token or set MOTIONTUNE_TOKEN)\n")
        return 2
    if not (0 <= port <= 65535) or not (0 <= viewer_port <= 65535):
        sys.stderr.write("motiontune serve: ports must be in 0..65535\n")
        return 2
    why = check_dask_setting(settings.dask_scheduler, settings.dask_connect_timeout)
    if why:
        sys.stderr.write(f"motiontune serve: {why}\n")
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
    app = create_app(dataclasses.replace(settings, public_host=shown))

    config = uvicorn.Config(app, host=host, port=port, log_level="warning", access_log=False,
                            timeout_graceful_shutdown=3, **uvicorn_limits(**settings.http_limits))  # timeouts, connection caps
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
        st: AppState | None = getattr(app.state, "mt", None)
        base = f"http://{shown}:{bound}"
        if token and token_file:
            # the secret stays in its file (not in the terminal, a log or a shell history)
            print(f"motiontune dashboard: {base}/  (needs the token in {token_file}: open {base}/?token=<that "
                  "token> once in the browser, which keeps it as a cookie; scripts send 'Authorization: "
                  "Bearer <token>')", flush=True)
        else:
            q = f"/?token={quote(token, safe='')}" if token else "/"
            print(f"motiontune dashboard: {base}{q}", flush=True)
        print(f"motiontune API docs:  http://{shown}:{bound}/docs", flush=True)
        if st is not None and st.viewer is not None and st.viewer.url:
            # the relay (token, Host and Origin checked), not viser's own port, which serves only its
            # static client and refuses every websocket but the relay's
            print(f"motiontune 3D viewer: http://{shown}:{bound}/viewer/", flush=True)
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
