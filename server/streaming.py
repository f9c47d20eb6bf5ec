"""JSON with large numeric arrays, streamed in chunks: no Python list of the whole series.

``json_stream(obj)`` yields the JSON text of ``obj`` (dicts, lists, scalars, numpy arrays as
leaves) piece by piece; an array goes out ``CHUNK`` values at a time (rounded to ``decimals``),
so a 2 M-point read holds a few hundred kB of text at a time besides the arrays themselves.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import msgspec
import numpy as np

__all__ = ["json_stream", "CHUNK"]

CHUNK = 32_768


def _array(a: np.ndarray, decimals: int | None) -> Iterator[bytes]:
    flat = np.asarray(a, dtype=np.float64).ravel()
    yield b"["
    for i in range(0, flat.size, CHUNK):
        part = flat[i:i + CHUNK]
        if decimals is not None:
            part = np.round(part, decimals)
        text = msgspec.json.encode(part.tolist())  # floats of one chunk only; NaN/inf -> null
        if i:
            yield b","
        yield text[1:-1]
    yield b"]"


def json_stream(obj: Any, decimals: int | None = None) -> Iterator[bytes]:
    if isinstance(obj, np.ndarray):
        yield from _array(obj, decimals)
    elif isinstance(obj, dict):
        yield b"{"
        for j, (k, v) in enumerate(obj.items()):
            yield (b"," if j else b"") + msgspec.json.encode(str(k)) + b":"
            yield from json_stream(v, decimals)
        yield b"}"
    elif isinstance(obj, list | tuple):
        yield b"["
        for j, v in enumerate(obj):
            if j:
                yield b","
            yield from json_stream(v, decimals)
        yield b"]"
    else:
        yield msgspec.json.encode(obj)
