"""Errors at the boundary: input validation helpers and JSON answers for every failure.

- the one handler of the error tree (:mod:`server.apierror`): every ``ApiError`` — and the store's
  refusals (``NotFound`` 404, ``Conflict`` 409), translated here and nowhere else — answers ``{"detail": ...}`` with its status and
  headers; request-validation errors and ``HTTPException`` answer the same shape.
- ``valid_id`` / ``valid_job_id``: ids and job numbers checked before they reach the store
  (length, printable characters, no lone surrogates; job numbers ASCII digits within SQLite's
  integer range), so a strange id is a 404/422, never a 500.
- ``check_json_depth``: a JSON text nested deeper than ``MAX_JSON_DEPTH`` is refused before it is
  parsed (Python's parser would recurse); the depth is counted by vectorised byte operations
  (``json_depth``), and ``JsonDepthMiddleware`` reads at most a few large bodies at once and checks
  and parses each in a thread.
- ``StorageError`` handling: SQLite / OS errors from the store become ``{"detail": ...}`` with 507
  (disk full), 503 (read-only or locked data directory) or 500, and a line in the log.
- a last-resort handler turns any other exception into a JSON 500.
"""

from __future__ import annotations

import asyncio
import errno
import json
import logging
import re
import sqlite3
import unicodedata
from typing import Any

import msgspec
import numpy as np
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from .apierror import ApiConflict, ApiError, ApiInvalid, ApiNotFound
from .store import Conflict, NotFound, StoreError, disk_full

__all__ = ["valid_id", "valid_job_id", "check_json_depth", "storage_status", "storage_message", "api_error_of",
           "error_response", "install_error_handlers", "MAX_ID_LEN", "MAX_JSON_DEPTH", "JsonDepthMiddleware",
           "json_depth", "check_json_body", "check_and_parse_json", "PARSED_JSON_KEY", "lone_surrogate_escape", "name_problem", "valid_name"]

log = logging.getLogger("motiontune")

MAX_ID_LEN = 200
MAX_JOB_ID = 2**63 - 1
MAX_JSON_DEPTH = 64


def _shown(s: str) -> str:
    r = repr(s[:60])
    return r if len(s) <= 60 else r + "..."


def valid_id(value: Any, what: str = "id") -> str:
    """``value`` if it can name a stored object: a string of 1..200 printable characters with no lone
    surrogates; else ``ApiInvalid`` (422)."""
    if not isinstance(value, str):
        raise ApiInvalid(f"{what}: must be a string")
    if not value or len(value) > MAX_ID_LEN:
        raise ApiInvalid(f"{what}: must be 1 to {MAX_ID_LEN} characters long")
    if not value.isprintable():
        raise ApiInvalid(f"{what}: {_shown(value)} contains a non-printable character")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise ApiInvalid(f"{what}: {_shown(value)} is not valid text (a lone surrogate)") from None
    return value


BIDI_CONTROLS = frozenset("\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
"""Bidirectional formatting characters: they reorder how a name reads (``Trojan Source``)."""


def name_problem(value: str) -> str | None:
    """Why ``value`` cannot be a name (one phrase), or None: control characters (NUL, tab, newline,
    ...), line or paragraph separators, bidirectional overrides / isolates / marks and lone
    surrogates are refused; letters, symbols, emoji (joiners included) and spaces pass."""
    for ch in value:
        cat = unicodedata.category(ch)
        if ch in BIDI_CONTROLS:
            return f"contains the bidirectional control character U+{ord(ch):04X}"
        if cat == "Cc":
            return f"contains the control character U+{ord(ch):04X}"
        if cat in ("Zl", "Zp"):
            return f"contains the line separator U+{ord(ch):04X}"
        if cat == "Cs":
            return "is not valid text (a lone surrogate)"
    return None


def valid_name(value: str, what: str = "name") -> str:
    """``value`` if it can be a stored name (:func:`name_problem`); else ``ApiInvalid`` (422)."""
    why = name_problem(value)
    if why is not None:
        raise ApiInvalid(f"{what}: {_shown(value)} {why} (fix: plain text only)")
    return value


def valid_job_id(value: str) -> int:
    """A job number: ASCII digits within SQLite's integer range; else ``ApiNotFound`` (404, no such job)."""
    if not (value.isascii() and value.isdigit()) or len(value) > 19 or int(value) > MAX_JOB_ID:
        raise ApiNotFound(f"job {_shown(value)} not found (job ids are integers)")
    return int(value)


def json_depth(data: bytes) -> int:
    """The deepest nesting of ``[`` / ``{`` in a JSON text, strings skipped (escapes honoured),
    without parsing it: vectorised over the bytes (a 1 MB body takes milliseconds, and holds no
    Python object per element).  On text that is not JSON the figure is that of its valid prefix
    (where any parser stops)."""
    a = np.frombuffer(data, np.uint8)
    quotes = np.flatnonzero(a == 0x22)
    backslash = a == 0x5C
    if quotes.size and backslash.any():
        # a quote preceded by an odd run of backslashes is escaped
        idx = np.arange(a.size, dtype=np.int64)
        last_other = np.maximum.accumulate(np.where(backslash, -1, idx))
        prev = quotes - 1
        run = np.where(prev >= 0, prev - last_other[np.maximum(prev, 0)], 0)
        quotes = quotes[run % 2 == 0]
    brackets = np.flatnonzero((a == 0x5B) | (a == 0x7B) | (a == 0x5D) | (a == 0x7D))
    if brackets.size == 0:
        return 0
    brackets = brackets[np.searchsorted(quotes, brackets) % 2 == 0]  # an even number of quotes before it
    if brackets.size == 0:
        return 0
    c = a[brackets]
    step = np.where((c == 0x5B) | (c == 0x7B), 1, -1).astype(np.int32)
    return int(np.cumsum(step).max(initial=0))


def check_json_depth(text: str | bytes, limit: int = MAX_JSON_DEPTH, what: str = "JSON") -> None:
    """Refuse (``ApiInvalid`` 422) JSON nested deeper than ``limit``, without parsing it."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    if json_depth(data) > limit:
        raise ApiInvalid(f"{what}: nested deeper than {limit} levels")


# --------------------------------------------------------------------------------------------
def storage_status(exc: BaseException) -> int | None:
    """HTTP status of a storage failure (507 full, 503 read-only / busy, 500 other), None if not one."""
    if disk_full(exc):
        return 507
    if isinstance(exc, OSError):
        if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
            return 503
        return 500
    if isinstance(exc, sqlite3.Error):
        msg = str(exc).lower()
        if "readonly" in msg or "read-only" in msg or "locked" in msg or "busy" in msg:
            return 503
        return 500
    return None


def storage_message(exc: BaseException) -> str:
    status = storage_status(exc)
    if status == 507:
        return "the data directory's disk is full: nothing was saved (fix: free some space, then retry)"
    if status == 503:
        return f"the data directory cannot be written ({exc}): nothing was saved (fix: make it writable)"
    return f"storage error: {exc}".splitlines()[0]


_MAYBE_SURROGATE = re.compile(rb"\\u[dD][89a-fA-F]")


_ESCAPED_BACKSLASH = re.compile(rb"\\\\")
_SURROGATE_PAIR = re.compile(rb"\\u[dD][89abAB][0-9a-fA-F]{2}\\u[dD][c-fC-F][0-9a-fA-F]{2}")
_SURROGATE_ESCAPE = re.compile(rb"\\u[dD][89a-fA-F][0-9a-fA-F]{2}")


def lone_surrogate_escape(body: bytes) -> str | None:
    """The first ``\\uD800``-style escape in a JSON text that is not half of a valid pair, or None.
    Regular expressions only (linear, compiled): escaped backslashes (``\\\\``, which pair off from
    the left inside a string) are blanked first, so ``"\\\\ud800"`` (a backslash, then text) is no
    surrogate; then every valid high+low pair; what surrogate escape remains is lone."""
    if not _MAYBE_SURROGATE.search(body):
        return None
    # each replaced by a placeholder, not removed: removing would join its neighbours into a new "pair"
    t = _SURROGATE_PAIR.sub(b"_", _ESCAPED_BACKSLASH.sub(b"_", body))
    m = _SURROGATE_ESCAPE.search(t)
    return m.group(0).decode("ascii") if m else None


def check_json_body(body: bytes, limit: int = MAX_JSON_DEPTH) -> None:
    """The JSON guard's checks on a request body, by compiled code only (numpy, regular
    expressions): nesting depth, and no lone surrogate escape (``ApiInvalid`` naming which)."""
    check_json_depth(body, limit, "request body")
    lone = lone_surrogate_escape(body)
    if lone is not None:
        raise ApiInvalid(f"request body: {lone!r} is not valid text (a lone surrogate)")


PARSED_JSON_KEY = "motiontune.json"
"""Where :class:`JsonDepthMiddleware` leaves a large body it has parsed (the ASGI scope), for
:class:`server.api._route.JsonRoute` to use instead of parsing it again on the event loop."""


def check_and_parse_json(body: bytes, limit: int = MAX_JSON_DEPTH) -> Any:
    """:func:`check_json_body`, then the body parsed (msgspec's compiled reader; what it refuses but
    Python's accepts, ``NaN`` or integers past 64 bits, by ``json.loads``).  Malformed JSON gives
    ``_UNPARSED``: the route then raises the same 422 it always did."""
    check_json_body(body, limit)
    try:
        return msgspec.json.decode(body)
    except (msgspec.DecodeError, RecursionError):
        try:
            return json.loads(body)
        except ValueError:
            return _UNPARSED


_UNPARSED = object()


class JsonDepthMiddleware:
    """Refuse a JSON request body nested deeper than ``MAX_JSON_DEPTH``, or with a lone surrogate,
    with a 422, before FastAPI parses it.

    Only JSON bodies (a JSON Content-Type, or none) are buffered here; ``BodyLimit`` bounds them to
    1 MB wherever they arrive.  A body over ``OFFLOOP_BYTES`` (declared, or sent chunked) is read only
    while it holds one of ``LARGE_BODY_SLOTS``; until then the server does not read it (uvicorn's
    flow control leaves it in the socket, and the body-rate clock of
    :class:`server.httpserver.GuardedH11Protocol` does not run for a paused read), so however many
    arrive at once the event loop reads and parses at most that many.  The checks and the parse of
    such a body run in a worker thread; the parsed value is left in the scope under
    ``PARSED_JSON_KEY``.  (The parsers hold the GIL, so a thread alone would not free the loop: the
    slots bound how much of its time large bodies take.)"""

    OFFLOOP_BYTES = 64 * 1024
    LARGE_BODY_SLOTS = 2
    _slots: asyncio.Semaphore | None = None
    _slots_loop: asyncio.AbstractEventLoop | None = None

    def __init__(self, app: Any, limit: int = MAX_JSON_DEPTH) -> None:
        self.app = app
        self.limit = limit

    def _large_slot(self) -> asyncio.Semaphore:
        loop = asyncio.get_running_loop()
        if self._slots is None or self._slots_loop is not loop:
            self._slots, self._slots_loop = asyncio.Semaphore(self.LARGE_BODY_SLOTS), loop
        return self._slots

    def _is_large(self, scope: Any) -> bool:
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                return not (v.isdigit() and int(v) <= self.OFFLOOP_BYTES)
            if k == b"transfer-encoding":
                return True
        return False

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("method") in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        ctype = b""
        for k, v in scope.get("headers", ()):
            if k == b"content-type":
                ctype = v.lower()
        if ctype and b"json" not in ctype:  # FastAPI reads a body without Content-Type as JSON too
            await self.app(scope, receive, send)
            return
        if self._is_large(scope):
            async with self._large_slot():
                got = await self._read(scope, receive, send)
                if got is None:
                    return
                messages, data = got
                try:
                    parsed = await asyncio.to_thread(check_and_parse_json, data, self.limit)
                except ApiError as e:
                    await error_response(e)(scope, receive, send)
                    return
            if parsed is not _UNPARSED:
                scope[PARSED_JSON_KEY] = parsed
        else:
            got = await self._read(scope, receive, send)
            if got is None:
                return
            messages, data = got
            try:
                check_json_body(data, self.limit)
            except ApiError as e:
                await error_response(e)(scope, receive, send)
                return
        it = iter(messages)

        async def replay() -> Any:
            try:
                return next(it)
            except StopIteration:
                return await receive()

        await self.app(scope, replay, send)

    @staticmethod
    async def _read(scope: Any, receive: Any, send: Any) -> tuple[list[Any], bytes] | None:
        """The body's messages and bytes; None when it was refused here (past ``BodyLimit``'s bound)."""
        messages: list[Any] = []
        body = bytearray()
        while True:
            try:
                msg = await receive()
            except StarletteHTTPException as e:  # BodyLimit: the body is past its bound
                await JSONResponse({"detail": e.detail}, status_code=e.status_code)(scope, receive, send)
                return None
            messages.append(msg)
            if msg["type"] != "http.request":
                break
            body += msg.get("body", b"")
            if not msg.get("more_body", False):
                break
        return messages, bytes(body)


# --------------------------------------------------------------------------------------------
def api_error_of(exc: Exception) -> ApiError:
    """The ``ApiError`` an exception answers as: itself, or a refusal of the store: ``NotFound`` (its
    message names the kind and the id, ``"trajectory 'x' not found"``, after the request field when a
    caller named one) as ``ApiNotFound``, ``Conflict`` as ``ApiConflict``."""
    if isinstance(exc, ApiError):
        return exc
    if isinstance(exc, NotFound):
        return ApiNotFound(str(exc))
    if isinstance(exc, Conflict):
        return ApiConflict(str(exc))
    raise TypeError(f"not an API error: {type(exc).__name__}")


def error_response(exc: ApiError) -> JSONResponse:
    return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=exc.headers)


async def _api_error(request: Request, exc: Exception) -> JSONResponse:
    """The one handler of the error tree (registered for ``ApiError`` and the store's ``StoreError``)."""
    return error_response(api_error_of(exc))


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    parts = []
    for err in exc.errors()[:5]:
        # a key the client sent is echoed in the location: quote it when it is not printable
        loc = ".".join(str(x) if str(x).isprintable() else repr(x) for x in err.get("loc", ()) if x not in ("body",))
        parts.append(f"{loc}: {err.get('msg', 'invalid')}" if loc else str(err.get("msg", "invalid")))
    detail = " ".join(("; ".join(parts) or "invalid request").split())  # always one line
    return JSONResponse({"detail": detail}, status_code=422)


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    """Starlette's own errors (404 no such route, 405, the body limit's 413) in the same shape."""
    assert isinstance(exc, StarletteHTTPException)
    detail = exc.detail
    if exc.status_code == 413 and detail == "Content Too Large":
        limit = request.scope.get("starlette.max_body_size")
        detail = (f"request body larger than {limit / 2**20:.0f} MB" if isinstance(limit, int)
                  else "request body too large")
    return JSONResponse({"detail": detail}, status_code=exc.status_code, headers=getattr(exc, "headers", None))


async def _storage_error(request: Request, exc: Exception) -> JSONResponse:
    status = storage_status(exc) or 500
    log.error("storage error on %s %s: %s", request.method, request.url.path, exc)
    return JSONResponse({"detail": storage_message(exc)}, status_code=status)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    if storage_status(exc) is not None:
        return await _storage_error(request, exc)
    if isinstance(exc, RecursionError):
        return JSONResponse({"detail": "input nested too deeply"}, status_code=422)
    if isinstance(exc, UnicodeError):
        return JSONResponse({"detail": "input is not valid text (a lone surrogate or bad encoding)"},
                            status_code=422)
    log.error("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return JSONResponse({"detail": f"internal error: {type(exc).__name__} (see the server log)"}, status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    """Every error answers ``{"detail": "one line"}``."""
    app.add_exception_handler(ApiError, _api_error)
    app.add_exception_handler(StoreError, _api_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(sqlite3.Error, _storage_error)
    app.add_exception_handler(OSError, _storage_error)
    app.add_exception_handler(Exception, _unexpected)
