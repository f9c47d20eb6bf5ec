"""How ``motiontune serve`` stops: SIGTERM or SIGINT is the normal way to end the server.

uvicorn shuts down gracefully on either signal (the lifespan then marks running and queued jobs
'interrupted', stops the viewer and closes the store) and afterwards re-raises the signal, so
the process would end *by* the signal (exit status -15 / 130) although nothing went wrong.
:class:`CleanExitServer` keeps the graceful shutdown and drops the re-raise, so a stopped server
exits 0.  A second SIGINT still forces the exit, as in uvicorn.
"""

from __future__ import annotations

import logging
import signal
from types import FrameType

import uvicorn

__all__ = ["CleanExitServer"]

log = logging.getLogger("motiontune")


class CleanExitServer(uvicorn.Server):
    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        first = not self.should_exit
        super().handle_exit(sig, frame)
        self._captured_signals.clear()  # handled here: no re-raise after the graceful shutdown
        if first:
            log.info("%s received: shutting down", signal.Signals(sig).name)
