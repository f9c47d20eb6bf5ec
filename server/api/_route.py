"""``JsonRoute``: the API's routes read JSON bodies with msgspec's compiled parser.

FastAPI parses a JSON body with ``json.loads`` on the event loop; for a 1 MB body of small numbers
that is tens of milliseconds of every other request's time (hundreds on a loaded machine).
``msgspec.json.decode`` reads the same text several times faster into the same Python objects.
What msgspec refuses but Python's reader accepts (``NaN`` / ``Infinity`` literals, integers past
64 bits) falls back to ``json.loads``, so what a body means never changes; malformed JSON still
raises ``json.JSONDecodeError``, which FastAPI answers as a 422.  (The JSON guard,
:class:`server.errors.JsonDepthMiddleware`, has already bounded its depth and size, and parsed a
large body in a worker thread: that value is used here, not parsed again.)
"""

from __future__ import annotations

import json
from collections.abc import Callable, Coroutine
from typing import Any

import msgspec
from fastapi import Request, Response
from fastapi.routing import APIRoute

from ..errors import PARSED_JSON_KEY

__all__ = ["JsonRoute"]


class _JsonRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json") and PARSED_JSON_KEY in self.scope:
            self._json = self.scope[PARSED_JSON_KEY]  # a large body, parsed off the event loop
        if not hasattr(self, "_json"):
            body = await self.body()
            try:
                self._json = msgspec.json.decode(body)
            except (msgspec.DecodeError, RecursionError):
                self._json = json.loads(body)  # Python's reading (NaN, big integers) or its error
        return self._json


class JsonRoute(APIRoute):
    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def route_handler(request: Request) -> Response:
            return await handler(_JsonRequest(request.scope, request.receive))

        return route_handler
