"""The application's shared objects, hung on ``app.state.mt`` by the lifespan."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

from fastapi import Depends, Request

from .services import Services
from .settings import Settings
from .store import Store

if TYPE_CHECKING:
    from .jobs import JobManager
    from .live.hub import LiveHub
    from .viewer import CabViewer

__all__ = ["AppState", "get_state", "StateDep"]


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
