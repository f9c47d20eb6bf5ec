"""The uvicorn configuration's connection limits and timeouts.

uvicorn's keep-alive timeout only runs between requests, so a client that opens a connection and
sends its headers slowly (or never) would hold it for good.  ``GuardedH11Protocol`` adds a
header-read timeout: a connection whose request line and headers are not complete within
``HEADER_TIMEOUT_S`` of its opening (or of the end of its previous response) is closed.

``uvicorn_limits()`` gives the rest: the keep-alive timeout, a cap on concurrent connections
(``limit_concurrency``: past it new requests get a 503), the listen backlog and a cap on the size
of a request's headers.
"""

from __future__ import annotations

import asyncio
from typing import Any

from uvicorn.protocols.http.h11_impl import H11Protocol

__all__ = ["GuardedH11Protocol", "uvicorn_limits", "HEADER_TIMEOUT_S", "KEEP_ALIVE_S", "MAX_CONNECTIONS"]

HEADER_TIMEOUT_S = 10.0
"""Seconds a connection may take to send a complete request head."""
KEEP_ALIVE_S = 5
"""Seconds an idle keep-alive connection is kept."""
MAX_CONNECTIONS = 512
"""Concurrent connections and tasks; past it a request is answered 503 at once."""
MAX_HEADER_BYTES = 64 * 1024


class GuardedH11Protocol(H11Protocol):
    """h11 with a header-read timeout (see the module doc)."""

    header_timeout_s = HEADER_TIMEOUT_S

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._head_timer: asyncio.TimerHandle | None = None
        self._timed_cycle: Any = None
        self._arm()

    def _arm(self) -> None:
        self._disarm()
        self._timed_cycle = self.cycle
        self._head_timer = self.loop.call_later(self.header_timeout_s, self._head_timeout)

    def _disarm(self) -> None:
        t = getattr(self, "_head_timer", None)
        if t is not None:
            t.cancel()
            self._head_timer = None

    def _head_timeout(self) -> None:
        self._head_timer = None
        if self.cycle is self._timed_cycle and not self.transport.is_closing():
            self.transport.close()  # no complete request head in time

    def handle_events(self) -> None:
        super().handle_events()
        if getattr(self, "_head_timer", None) is not None and self.cycle is not self._timed_cycle:
            self._disarm()  # a request head arrived

    def handle_websocket_upgrade(self, event: Any) -> None:
        # the connection becomes a websocket: the head arrived, and the transport is no longer this
        # protocol's to close (uvicorn upgrades before making a request cycle, so handle_events alone
        # would leave the timer armed and close a live websocket after header_timeout_s)
        self._disarm()
        super().handle_websocket_upgrade(event)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm()  # the next request's head must come in time too

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)


def uvicorn_limits() -> dict[str, Any]:
    """Keyword arguments for ``uvicorn.Config``."""
    return {"http": GuardedH11Protocol, "timeout_keep_alive": KEEP_ALIVE_S, "limit_concurrency": MAX_CONNECTIONS,
            "backlog": 256, "h11_max_incomplete_event_size": MAX_HEADER_BYTES}
