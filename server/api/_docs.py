"""Shared CRUD for the two JSON-document resources (parameter sets and simulators)."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from fastapi.responses import Response

from ..apierror import ApiInvalid

__all__ = ["export_response", "validate"]


def validate(parse: Callable[[Any], Any], body: Any, what: str) -> Any:
    try:
        return parse(body)
    except ValueError as e:
        raise ApiInvalid(f"{what}: {e}") from None


def export_response(doc: dict[str, Any], suffix: str) -> Response:
    filename = f"{doc['id']}{suffix}"
    return Response(json.dumps(doc["body"], indent=2) + "\n", media_type="application/json",
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})
