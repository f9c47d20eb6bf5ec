"""The application's shared objects, hung on ``app.state.mt`` by the lifespan."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

from fastapi import Depends, Request

from .services import Services
from .store import Store

if TYPE_CHECKING:
    from .jobs import JobManager
    from .live.config import LiveConfig
    from .live.hub import LiveHub
    from .viewer import CabViewer

__all__ = ["AppState", "Settings", "get_state", "StateDep"]


@dataclass
class Settings:
    data_dir: Path
    token: str | None = None
    viewer: bool = True
    viewer_host: str = "127.0.0.1"
    viewer_port: int = 0
    public_host: str = "127.0.0.1"
    web_dir: Path | None = None
    samples_dir: Path | None = None
    max_running: int = 2
    max_queued: int = 16
    test_jobs: bool = False
    warm_up: bool = True
    dask_scheduler: str | None = None
    """``--dask-scheduler`` / ``MOTIONTUNE_DASK_SCHEDULER``: group optimise jobs run their members' evaluations there."""
    dask_connect_timeout: float = 10.0
    max_accel_g: float = 100.0
    """``--max-accel-g`` / ``MOTIONTUNE_MAX_ACCEL_G``: uploads with |specific force| beyond it are refused (422)."""
    max_angular_accel_deg_s2: float = 10_000.0
    """``--max-angular-accel-deg-s2`` / ``MOTIONTUNE_MAX_ANGULAR_ACCEL_DEG_S2``: the same for angular acceleration."""
    live: LiveConfig | None = None
    """``--live-input`` / ``--live-output`` / ``--live-config``: the one live session's input and output
    (server/live/config.py); the page can start and park it, never name an address."""
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class AppState:
    settings: Settings
    store: Store
    services: Services
    jobs: JobManager | None = None
    viewer: CabViewer | None = None
    live: LiveHub | None = None


def get_state(request: Request) -> AppState:
    st: AppState = request.app.state.mt
    return st


StateDep = Annotated[AppState, Depends(get_state)]
