"""``motiontune serve``: the argument checks; :func:`server.serve.serve` runs the server."""

from __future__ import annotations

import argparse
from typing import Any

from ._common import UsageError, add_bound_options, finite


def register(sub: Any) -> None:
    s = sub.add_parser("serve", help="start the API, the dashboard and the 3D viewer")
    s.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1, loopback only)")
    s.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    s.add_argument("--data-dir", default="data", help="directory of the SQLite store (default ./data)")
    s.add_argument("--token", default=None, help="access token (or MOTIONTUNE_TOKEN, or --token-file, which keep "
                                                 "it out of ps); required off loopback, at least 16 characters there")
    s.add_argument("--token-file", default=None, help="read the access token from the first line of this file")
    s.add_argument("--allow-host", action="append", default=None, metavar="NAME",
                   help="a host name the server may be reached by besides its address and localhost (repeatable, "
                        "or comma-separated; also MOTIONTUNE_ALLOWED_HOSTS)")
    s.add_argument("--viewer-port", type=int, default=0, help="3D viewer port (default 0: a free one)")
    s.add_argument("--dask-scheduler", default=None, metavar="ADDR",
                   help="a Dask scheduler, e.g. tcp://HOST:8786 (or MOTIONTUNE_DASK_SCHEDULER): group optimise jobs "
                        "evaluate their members on that cluster (workers with the same environment)")
    s.add_argument("--dask-connect-timeout", type=finite, default=10.0, metavar="S",
                   help="seconds a group job waits to reach --dask-scheduler and find a worker (default 10)")
    add_bound_options(s, "uploads")
    from ..live.config import add_serve_arguments
    add_serve_arguments(s)                               # --live-input, --live-output ... (server/live/config.py)
    s.set_defaults(func=cmd_serve)


def cmd_serve(args: argparse.Namespace) -> int:
    from ..serve import serve

    token = args.token
    if args.token_file is not None:
        if token is not None:
            raise UsageError("give --token or --token-file, not both")
        try:
            with open(args.token_file, encoding="utf-8") as f:
                token = f.readline().rstrip("\r\n")
        except (OSError, UnicodeDecodeError) as e:
            raise UsageError(f"--token-file {args.token_file}: cannot read it ({e})") from None
        if not token:
            raise UsageError(f"--token-file {args.token_file}: its first line is empty")
    hosts = tuple(h.strip() for h in ",".join(args.allow_host or []).split(",") if h.strip())
    return serve(host=args.host, port=args.port, data_dir=args.data_dir, token=token,
                 viewer_port=args.viewer_port, allowed_hosts=hosts, dask_scheduler=args.dask_scheduler,
                 dask_connect_timeout=args.dask_connect_timeout, max_accel_g=args.max_accel_g,
                 max_angular_accel_deg_s2=args.max_angular_accel_deg_s2, token_file=args.token_file,
                 live=_live_config(args))


def _live_config(args: argparse.Namespace) -> Any:
    from ..live.config import config_from_args

    try:
        return config_from_args(args)
    except ValueError as e:
        raise UsageError(str(e)) from None
