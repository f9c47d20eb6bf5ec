"""Shared CRUD for the two JSON-document resources (parameter sets and simulators)."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from fastapi import HTTPException
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from ..store import NotFound

__all__ = ["get_or_404", "export_response", "validate"]


async def get_or_404(getter: Callable[[str], dict[str, Any]], did: str, what: str) -> dict[str, Any]:
    try:
        return await run_in_threadpool(getter, did)
    except NotFound:
        raise HTTPException(404, f"{what} {did!r} not found") from None


def validate(parse: Callable[[Any], Any], body: Any, what: str) -> Any:
    try:
        return parse(body)
    except ValueError as e:
        raise HTTPException(422, f"{what}: {e}") from None


def export_response(doc: dict[str, Any], suffix: str) -> Response:
    filename = f"{doc['id']}{suffix}"
    return Response(json.dumps(doc["body"], indent=2) + "\n", media_type="application/json",
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})
