"""The server's settings: one frozen :class:`Settings`, built by :meth:`Settings.from_env`.

Every ``MOTIONTUNE_*`` environment variable is read here and nowhere else (``tests/test_layers.py``
checks it); docs/settings.md lists them.  Each setting comes from the caller (a command-line option, a
test), else its variable, else its default.  ``create_app(settings)`` and ``serve`` take the result;
the CLI's trajectory bounds use :func:`bound_setting`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .live.config import LiveConfig

__all__ = ["Settings", "bound_setting", "ENV_VARIABLES", "REPO_ROOT", "HTTP_LIMIT_VARIABLES"]

REPO_ROOT = Path(__file__).resolve().parent.parent

ENV_VARIABLES: dict[str, str] = {
    "token": "MOTIONTUNE_TOKEN",
    "allowed_hosts": "MOTIONTUNE_ALLOWED_HOSTS",
    "web_dir": "MOTIONTUNE_WEB_DIR",
    "samples_dir": "MOTIONTUNE_SAMPLES_DIR",
    "test_jobs": "MOTIONTUNE_TEST_JOBS",
    "warm_up": "MOTIONTUNE_WARM_UP",
    "dask_scheduler": "MOTIONTUNE_DASK_SCHEDULER",
    "max_accel_g": "MOTIONTUNE_MAX_ACCEL_G",
    "max_angular_accel_deg_s2": "MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2",
    "heavy_threads": "MOTIONTUNE_HEAVY_THREADS",
}
"""Settings field -> the environment variable it falls back to."""

HTTP_LIMIT_VARIABLES: dict[str, str] = {
    "body_grace_s": "MOTIONTUNE_BODY_GRACE_S",
    "min_body_rate": "MOTIONTUNE_MIN_BODY_RATE",
    "header_timeout_s": "MOTIONTUNE_HEADER_TIMEOUT_S",
    "max_connections": "MOTIONTUNE_MAX_CONNECTIONS",
    "max_per_client": "MOTIONTUNE_MAX_CONNECTIONS_PER_CLIENT",
}
"""``http_limits`` key (server.httpserver's protocol limits) -> its environment variable."""


@dataclass(frozen=True)
class Settings:
    """What a server runs with.  Build it with :meth:`from_env` (the environment's fallbacks and checks);
    the constructor takes the values as they are."""

    # --- storage and files ---------------------------------------------------------------------
    data_dir: Path = Path("data")
    """``--data-dir``: where the SQLite file lives (created if missing)."""
    web_dir: Path | None = REPO_ROOT / "web"
    """``MOTIONTUNE_WEB_DIR``: the dashboard's files (default the repository's ``web/``)."""
    samples_dir: Path | None = REPO_ROOT / "sample_trajectories"
    """``MOTIONTUNE_SAMPLES_DIR``: what the first start seeds (default ``sample_trajectories/``)."""

    # --- access ----------------------------------------------------------------------------------
    token: str | None = None
    """``--token`` / ``--token-file`` / ``MOTIONTUNE_TOKEN``: every route requires it when set."""
    allowed_hosts: tuple[str, ...] = ()
    """``--allow-host`` and ``MOTIONTUNE_ALLOWED_HOSTS`` (comma-separated): names accepted in ``Host``
    besides the address and loopback (server.security)."""
    bound_host: str | None = None
    """The interface the server binds (its own name is accepted in ``Host``)."""

    # --- the 3D viewer ---------------------------------------------------------------------------
    viewer: bool = True
    viewer_host: str = "127.0.0.1"
    viewer_port: int = 0
    public_host: str = "127.0.0.1"

    # --- jobs ------------------------------------------------------------------------------------
    max_running: int = 2
    max_queued: int = 16
    """Job bounds: past them ``POST /api/jobs`` answers 429."""
    test_jobs: bool = False
    """``MOTIONTUNE_TEST_JOBS=1``: the ``sleep`` job kind (tests only)."""
    warm_up: bool = True
    """``MOTIONTUNE_WARM_UP=0`` turns it off: load the drive kernel and warm the job workers in the
    background at startup (the test servers that do not test it start cheaply without)."""
    dask_scheduler: str | None = None
    """``--dask-scheduler`` / ``MOTIONTUNE_DASK_SCHEDULER``: group optimise jobs run their members' evaluations there."""
    dask_connect_timeout: float = 10.0

    # --- uploads and the heavy pool --------------------------------------------------------------
    max_accel_g: float = 100.0
    """``--max-accel-g`` / ``MOTIONTUNE_MAX_ACCEL_G``: uploads with |specific force| beyond it are refused (422)."""
    max_angular_accel_deg_s2: float = 10_000.0
    """``--max-angular-accel-deg-s2`` / ``MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2``: the same for angular acceleration."""
    heavy_threads: int = 1
    """``MOTIONTUNE_HEAVY_THREADS``: threads of the heavy pool (drive, scene, series; server.concurrency)."""

    # --- the HTTP protocol -----------------------------------------------------------------------
    http_limits: Mapping[str, float] = field(default_factory=dict)
    """The protocol limits set in the environment (:data:`HTTP_LIMIT_VARIABLES`; the rest keep
    server.httpserver's defaults); ``serve`` hands them to uvicorn."""

    # --- live ---------------------------------------------------------------------------------------
    live: LiveConfig | None = None
    """``serve --live-input`` / ``--live-output`` / ``--live-config``: the one live session's input and
    output (server/live/config.py); the page can start and park it, never name an address."""

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **given: Any) -> Settings:
        """Settings from ``given`` (a value of None is not given), else the environment ``env`` (default
        ``os.environ``), else the defaults.  ``ValueError`` naming the option or variable when a value is
        refused (a bound that is not a positive finite number, a bad HTTP limit or thread count)."""
        env = os.environ if env is None else env
        known = {f.name for f in fields(cls)}
        unknown = set(given) - known
        if unknown:
            raise TypeError(f"unknown settings: {', '.join(sorted(unknown))}")
        kw: dict[str, Any] = {k: v for k, v in given.items() if v is not None}

        def text(name: str) -> str | None:
            return env.get(ENV_VARIABLES[name]) or None

        kw["token"] = given.get("token") or text("token")
        env_hosts = [h.strip() for h in env.get(ENV_VARIABLES["allowed_hosts"], "").split(",") if h.strip()]
        kw["allowed_hosts"] = (*tuple(given.get("allowed_hosts") or ()), *env_hosts)
        for name in ("web_dir", "samples_dir"):
            value = given.get(name) or text(name)
            if value is not None:
                kw[name] = Path(value)
        if "data_dir" in kw:
            kw["data_dir"] = Path(kw["data_dir"])
        if given.get("test_jobs") is None:
            kw["test_jobs"] = env.get(ENV_VARIABLES["test_jobs"]) == "1"
        if given.get("warm_up") is None:
            kw["warm_up"] = env.get(ENV_VARIABLES["warm_up"], "1") != "0"
        kw["dask_scheduler"] = given.get("dask_scheduler") or text("dask_scheduler")
        kw["max_accel_g"] = bound_setting(given.get("max_accel_g"), ENV_VARIABLES["max_accel_g"],
                                          cls.max_accel_g, env)
        kw["max_angular_accel_deg_s2"] = bound_setting(given.get("max_angular_accel_deg_s2"),
                                                       ENV_VARIABLES["max_angular_accel_deg_s2"],
                                                       cls.max_angular_accel_deg_s2, env)
        if given.get("heavy_threads") is None:
            kw["heavy_threads"] = _threads(env, ENV_VARIABLES["heavy_threads"])
        if given.get("http_limits") is None:
            kw["http_limits"] = _http_limits(env)
        return cls(**kw)


def bound_setting(value: float | None, variable: str, default: float, env: Mapping[str, str] | None = None) -> float:
    """A physical bound: ``value`` (a command-line option), else the environment variable ``variable``,
    else ``default``; a positive finite number (ValueError otherwise, naming the option or the variable)."""
    env = os.environ if env is None else env
    what = variable
    if value is None:
        raw = env.get(variable, "").strip()
        if not raw:
            return default
        try:
            value = float(raw)
        except ValueError:
            raise ValueError(f"{variable}: {raw!r} is not a number") from None
    else:
        what = "--" + variable.removeprefix("MOTIONTUNE_").lower().replace("_", "-")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{what}: must be a positive finite number, got {value:g}")
    return float(value)


def _threads(env: Mapping[str, str], variable: str) -> int:
    raw = env.get(variable, "").strip()
    try:
        n = int(raw or 0)
    except ValueError:
        raise ValueError(f"{variable}: {raw!r} is not a whole number") from None
    if n < 0:
        raise ValueError(f"{variable}: must be 1 or more, got {n}")
    return n or 1  # 0 / unset: the default, one thread


def _http_limits(env: Mapping[str, str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for key, variable in HTTP_LIMIT_VARIABLES.items():
        raw = env.get(variable)
        if raw is None or raw == "":
            continue
        try:
            v = float(raw)
        except ValueError:
            raise ValueError(f"{variable}: {raw!r} is not a number") from None
        if not (v > 0 and v < 1e9):
            raise ValueError(f"{variable}: must be a positive number, got {raw!r}")
        out[key] = int(v) if key in ("max_connections", "max_per_client") else v
    return out
