"""Giving memory back to the OS after large requests (issue: hardening, "memory returns to idle").

CPython frees a parsed upload's arrays, but glibc's malloc keeps the pages: its mmap threshold grows
dynamically each time a large block is freed (so the next large arrays come from the heap, which is
trimmed only at its top), and every thread that parsed has its own arena. Two remedies, both no-ops
off glibc:

* :func:`configure_allocator` fixes the mmap threshold (1 MiB) at server start, so every large
  array is its own mapping and is unmapped when freed;
* :func:`release_memory` runs ``gc.collect()`` (a refused parse's frames can sit in a reference
  cycle with the arrays they hold) and then ``malloc_trim(0)`` after a large request, returning free
  pages of every arena.

And :func:`drop_frames`: an exception that travels on after a large parse (a refusal, a store fault)
must not carry the frames, and with them the arrays, of the code that raised it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import logging
import sys
from functools import lru_cache
from typing import Any, TypeVar

log = logging.getLogger("motiontune.memory")

E = TypeVar("E", bound=BaseException)

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 1 << 20
TRIM_THRESHOLD_BYTES = 8 << 20


@lru_cache(maxsize=1)
def _libc() -> Any | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.malloc_trim  # noqa: B018  (glibc only; musl has none)
        libc.mallopt  # noqa: B018
    except (OSError, AttributeError):
        return None
    return libc


def configure_allocator() -> bool:
    """Fix glibc's mmap and trim thresholds; True when applied."""
    libc = _libc()
    if libc is None:
        return False
    ok = bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    log.debug("allocator thresholds fixed: %s", ok)
    return ok


def release_memory() -> None:
    """Free what only reference cycles still hold (``gc.collect()``), then return the allocator's free
    pages to the OS (``malloc_trim(0)``)."""
    gc.collect()
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)


def drop_frames(exc: E) -> E:
    """``exc`` with no traceback on it or on any exception of its chain (``__cause__``/``__context__``),
    so that raising it on keeps no frame, nor the locals (parsed arrays, blobs) of those frames; the
    messages stay."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        e.__traceback__ = None
        e = e.__cause__ if e.__cause__ is not None else e.__context__
    return exc
