"""The uvicorn configuration's connection limits and timeouts, enforced in the HTTP protocol.

uvicorn's keep-alive timeout only runs between requests, and its ``limit_concurrency`` counts every
connection alike, so one client that opens many connections and sends slowly (or never) would hold
the server.  ``GuardedH11Protocol`` adds, per connection:

- a **header-read timeout**: a connection whose request line and headers are not complete within
  ``HEADER_TIMEOUT_S`` of its opening (or of the end of its previous response) is closed;
- a **body-read rate**: from ``BODY_GRACE_S`` after a request's head on, its body must have arrived
  at ``MIN_BODY_RATE`` bytes/s on average (checked every second while the body is incomplete and the
  server is reading); a slower body is answered ``408`` and the connection closed (time the server
  itself paused reading, because the app had not yet taken the previous bytes, does not count);
- a **cap on a complete head**: a request line plus headers over ``MAX_HEADER_BYTES`` is answered
  ``431`` (h11's own bound covers only heads still incomplete, answered ``400``);
- the **concurrency caps**, replacing uvicorn's: past ``MAX_CONNECTIONS`` open connections (or tasks)
  in all, or ``MAX_CONNECTIONS_PER_CLIENT`` from one client address, a request is answered ``503`` at
  once and its connection closed; ``GET /api/health`` is always served (it reads two counters), so a
  monitor sees the server alive while the slots are taken.  A connection past its address' cap has
  ``OVER_CAP_HEAD_S`` (not ``HEADER_TIMEOUT_S``) to send its head, so one address cannot hold more
  than its share of the slots with silent connections.

Every refusal made here (400, 408, 431, 503) is ``{"detail": "..."}`` JSON with the security
headers of every API answer (:data:`server.security.REFUSAL_HEADERS`).

``uvicorn_limits()`` gives the ``uvicorn.Config`` arguments: this protocol (with the limits given,
defaults above; ``motiontune serve`` reads ``MOTIONTUNE_BODY_GRACE_S`` and friends, for tests), the
keep-alive timeout, the listen backlog and h11's bound on an incomplete head.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections import Counter
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import STATUS_PHRASES, H11Protocol

from .security import REFUSAL_HEADERS

__all__ = ["GuardedH11Protocol", "uvicorn_limits", "HEADER_TIMEOUT_S", "KEEP_ALIVE_S", "MAX_CONNECTIONS",
           "MAX_CONNECTIONS_PER_CLIENT", "BODY_GRACE_S", "MIN_BODY_RATE", "MAX_HEADER_BYTES"]

HEADER_TIMEOUT_S = 10.0
"""Seconds a connection may take to send a complete request head."""
BODY_GRACE_S = 10.0
"""Seconds after a request's head before its body's rate is checked."""
MIN_BODY_RATE = 16 * 1024
"""Bytes per second a request body must average, from ``BODY_GRACE_S`` on."""
KEEP_ALIVE_S = 5
"""Seconds an idle keep-alive connection is kept."""
MAX_CONNECTIONS = 512
"""Concurrent connections and tasks; past it a request is answered 503 at once."""
MAX_CONNECTIONS_PER_CLIENT = 128
"""Concurrent connections from one client address; past it its requests are answered 503."""
MAX_HEADER_BYTES = 64 * 1024
"""Bytes of a request line plus headers."""
OVER_CAP_HEAD_S = 2.0
"""Seconds a connection past its address' cap has to send its request head."""
HEALTH_PATH = "/api/health"


def _refusal(status: int, detail: str) -> tuple[int, list[tuple[bytes, bytes]], bytes]:
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
               (b"connection", b"close")]
    headers += [(k.lower().encode(), v.encode()) for k, v in REFUSAL_HEADERS.items()]
    return status, headers, body


def _head_bytes(event: h11.Request) -> int:
    """Bytes of a request head as sent: request line and header lines."""
    n = len(event.method) + len(event.target) + 12
    for k, v in event.headers.raw_items():
        n += len(k) + len(v) + 4
    return n + 2


class GuardedH11Protocol(H11Protocol):
    """h11 with the header and body timeouts, the head cap and the concurrency caps (module doc)."""

    header_timeout_s = HEADER_TIMEOUT_S
    body_grace_s = BODY_GRACE_S
    min_body_rate = MIN_BODY_RATE
    max_connections = MAX_CONNECTIONS
    max_per_client = MAX_CONNECTIONS_PER_CLIENT
    max_header_bytes = MAX_HEADER_BYTES
    _per_client: Counter[str] = Counter()
    """Open connections per client address (one server per process)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.limit_concurrency = None  # uvicorn's own check: replaced by _gate
        self._inner_app = self.app
        self.app = self._gate
        self._head_size = 0
        orig = self.conn.next_event

        def next_event() -> Any:  # the size of each request head, as h11 parses it
            ev = orig()
            if isinstance(ev, h11.Request):
                self._head_size = _head_bytes(ev)
            return ev

        self.conn.next_event = next_event  # type: ignore[method-assign]

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._head_timer: asyncio.TimerHandle | None = None
        self._body_timer: asyncio.TimerHandle | None = None
        self._timed_cycle: Any = None
        self._body_cycle: Any = None
        self._body_bytes = 0
        self._body_t0 = 0.0
        self._paused_s = 0.0
        self._addr = self.client[0] if self.client else ""
        self._per_client[self._addr] += 1
        self._counted = True
        # past its address' cap a connection must send its head at once (a health probe does): the
        # gate then answers it (503, or health); a silent one is closed, so one address cannot
        # hold more than its cap of slots for long
        self._over_cap = self._per_client[self._addr] > self.max_per_client
        self._arm(OVER_CAP_HEAD_S if self._over_cap else None)

    # -- limits, at the start of each request's ASGI task ---------------------------------------
    async def _gate(self, scope: Any, receive: Any, send: Any) -> None:
        refusal: tuple[int, list[tuple[bytes, bytes]], bytes] | None = None
        if scope["type"] == "http" and self._head_size > self.max_header_bytes:
            refusal = _refusal(431, f"request head is {self._head_size / 1024:.0f} kB, larger than the "
                                    f"{self.max_header_bytes // 1024} kB allowed")
        elif scope["type"] == "http" and scope.get("path") != HEALTH_PATH:
            # this connection and this task are counted already
            if len(self.connections) > self.max_connections or len(self.tasks) > self.max_connections:
                refusal = _refusal(503, f"the server is busy ({self.max_connections} connections open): "
                                        "retry in a moment")
            elif self._per_client[self._addr] > self.max_per_client:
                refusal = _refusal(503, f"too many connections from {self._addr} (at most "
                                        f"{self.max_per_client} at once): close some, then retry")
        if refusal is None:
            await self._inner_app(scope, receive, send)
            return
        status, headers, body = refusal
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body, "more_body": False})

    # -- header-read timer ----------------------------------------------------------------------
    def _arm(self, timeout_s: float | None = None) -> None:
        self._disarm()
        self._timed_cycle = self.cycle
        t = self.header_timeout_s if timeout_s is None else min(timeout_s, self.header_timeout_s)
        self._head_timer = self.loop.call_later(t, self._head_timeout)

    def _disarm(self) -> None:
        t = getattr(self, "_head_timer", None)
        if t is not None:
            t.cancel()
            self._head_timer = None

    def _head_timeout(self) -> None:
        self._head_timer = None
        if self.cycle is self._timed_cycle and not self.transport.is_closing():
            self.transport.close()  # no complete request head in time

    # -- body-read rate -------------------------------------------------------------------------
    def _arm_body(self) -> None:
        self._disarm_body()
        self._body_cycle = self.cycle
        self._body_bytes = 0
        self._paused_s = 0.0
        self._body_t0 = time.monotonic()
        self._body_timer = self.loop.call_later(self.body_grace_s, self._body_check)

    def _disarm_body(self) -> None:
        t = getattr(self, "_body_timer", None)
        if t is not None:
            t.cancel()
            self._body_timer = None

    def _body_check(self) -> None:
        self._body_timer = None
        cycle = self._body_cycle
        if cycle is None or cycle is not self.cycle or not cycle.more_body or self.transport.is_closing():
            return  # the body is complete (or the connection gone)
        now = time.monotonic()
        if self.flow.read_paused:  # the app has not taken what came: not the client's fault
            self._paused_s += 1.0
        elapsed = max(now - self._body_t0 - self._paused_s, 1e-9)
        if self.flow.read_paused or self._body_bytes >= self.min_body_rate * elapsed:
            self._body_timer = self.loop.call_later(1.0, self._body_check)
            return
        # too slow: answer 408 if the app has not answered yet, and close
        if not cycle.response_started:
            self._write_refusal(408, f"request body too slow: {self._body_bytes} bytes in {elapsed:.0f} s (at "
                                     f"least {self.min_body_rate // 1024} kB/s after the first "
                                     f"{self.body_grace_s:g} s)")
            cycle.response_started = True
            cycle.response_complete = True
        cycle.disconnected = True
        cycle.message_event.set()
        self.transport.close()

    def data_received(self, data: bytes) -> None:
        if getattr(self, "_body_timer", None) is not None:
            self._body_bytes += len(data)
        super().data_received(data)

    def handle_events(self) -> None:
        before = self.cycle
        super().handle_events()
        if getattr(self, "_head_timer", None) is not None and self.cycle is not self._timed_cycle:
            self._disarm()  # a request head arrived
        if self.cycle is not before and self.cycle is not None and self.cycle.more_body \
                and not self.transport.is_closing():
            self._arm_body()

    def handle_websocket_upgrade(self, event: Any) -> None:
        # the connection becomes a websocket: the head arrived, and the transport is no longer this
        # protocol's to close (uvicorn upgrades before making a request cycle, so handle_events alone
        # would leave the timer armed and close a live websocket after header_timeout_s)
        self._disarm()
        self._disarm_body()
        self._uncount()
        super().handle_websocket_upgrade(event)

    def send_400_response(self, msg: str) -> None:
        """A malformed request, or a head still incomplete past ``MAX_HEADER_BYTES``: JSON 400."""
        self._write_refusal(400, f"invalid HTTP request (malformed, or its head larger than "
                                 f"{self.max_header_bytes // 1024} kB)")
        self.transport.close()

    def _write_refusal(self, status: int, detail: str) -> None:
        """Answer ``status`` with :func:`_refusal`'s JSON, written by the protocol itself (no ASGI
        task: the request never reached the app, or the app is still waiting on its body)."""
        status, headers, body = _refusal(status, detail)
        try:
            out = self.conn.send(h11.Response(status_code=status, headers=headers, reason=STATUS_PHRASES[status]))
            out = (out or b"") + (self.conn.send(h11.Data(data=body)) or b"")
            out += self.conn.send(h11.EndOfMessage()) or b""
            self.transport.write(out)
        except h11.LocalProtocolError:
            pass  # a response was already begun on this connection: only closing is left

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._disarm_body()
        if not self.transport.is_closing():
            self._arm()  # the next request's head must come in time too

    def _uncount(self) -> None:
        if getattr(self, "_counted", False):
            self._counted = False
            self._per_client[self._addr] -= 1
            if self._per_client[self._addr] <= 0:
                del self._per_client[self._addr]

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        self._disarm_body()
        self._uncount()
        super().connection_lost(exc)


def uvicorn_limits(**limits: float) -> dict[str, Any]:
    """Keyword arguments for ``uvicorn.Config``; ``limits`` override the protocol's class defaults
    (the keys of ``Settings.http_limits``, server.settings)."""
    proto: type[GuardedH11Protocol] = GuardedH11Protocol
    if limits:
        unknown = set(limits) - {"body_grace_s", "min_body_rate", "header_timeout_s", "max_connections",
                                 "max_per_client"}
        if unknown:
            raise TypeError(f"unknown limits: {sorted(unknown)}")
        proto = type("ConfiguredH11Protocol", (GuardedH11Protocol,), dict(limits))
    return {"http": proto, "timeout_keep_alive": KEEP_ALIVE_S, "backlog": 256,
            "h11_max_incomplete_event_size": MAX_HEADER_BYTES}
