"""The server's error tree: what a request can fail with, and the HTTP status it answers.

::

    ApiError                 detail (one line), status, headers
      +-- ApiNotFound        404  unknown id
      +-- ApiInvalid         422  invalid input (also 400 / 413 where the request itself is malformed / too large)
      +-- ApiConflict        409  the resource is in the wrong state (a finished job cancelled again)
      +-- ApiBusy            429  too many jobs (also 503: the job runner / viewer is not running)

Every layer below the routes (services, jobs, validation) raises these; one FastAPI exception
handler (:func:`server.errors.install_error_handlers`) turns any of them — and the store's own
``NotFound`` — into ``{"detail": ...}`` with the status and headers.  Plain Python, no web
imports: the job package (imported by spawned worker processes) uses it too.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

__all__ = ["ApiError", "ApiNotFound", "ApiInvalid", "ApiConflict", "ApiBusy"]


class ApiError(Exception):
    """A request that cannot be served.  ``status`` defaults to the class's; a subclass may allow a
    few others (``statuses``)."""

    status: int = 500
    statuses: ClassVar[frozenset[int]] = frozenset()

    def __init__(self, detail: str, *, status: int | None = None, headers: Mapping[str, str] | None = None) -> None:
        super().__init__(detail)
        if status is not None and status != type(self).status and status not in self.statuses:
            raise ValueError(f"{type(self).__name__} cannot answer {status}")
        self.detail = detail
        self.status = type(self).status if status is None else status
        self.headers = dict(headers) if headers else None


class ApiNotFound(ApiError):
    status = 404


class ApiInvalid(ApiError, ValueError):
    status = 422
    statuses = frozenset({400, 413})


class ApiConflict(ApiError):
    status = 409


class ApiBusy(ApiError):
    status = 429
    statuses = frozenset({503})
