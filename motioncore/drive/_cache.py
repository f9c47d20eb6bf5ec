"""The kernel's on-disk numba cache keyed on every kernel file, not only the one a function is in.

numba keys a cached function on the contents of its own source file.  The drive's kernel is split over
several files (``_prims``, ``_legs``, ``_step``, ``_kernel``, ``_many``, ``config``): ``_kernel.run``
inlines ``_step._step``, so an edit of ``_step.py`` alone (or a ``git pull`` that changes only it)
would leave the cached ``run`` stale, and a process would load the old compiled drive.  The locators
here add a digest of all of ``motioncore/drive/*.py`` to the stamp of every function defined there,
so any change to any kernel file recompiles them all.  Importing this module installs them;
``motioncore/drive/__init__`` imports it before any kernel module.  Functions elsewhere keep numba's
own locators.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from numba.core import caching

__all__ = ["install", "sources_digest", "DRIVE_DIR"]

DRIVE_DIR = Path(__file__).resolve().parent


def sources_digest(directory: Path = DRIVE_DIR) -> str:
    """sha256 over the names and contents of the ``*.py`` files of ``directory``, in name order."""
    h = hashlib.sha256()
    for p in sorted(directory.glob("*.py")):
        h.update(p.name.encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


_DIGEST: str | None = None


def _digest() -> str:
    global _DIGEST
    if _DIGEST is None:
        _DIGEST = sources_digest()
    return _DIGEST


def _in_drive(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().parent == DRIVE_DIR
    except OSError:
        return False


class _DriveStampMixin:
    def get_source_stamp(self) -> Any:
        return (super().get_source_stamp(), _digest())  # type: ignore[misc]

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _in_drive(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class DriveUserProvidedLocator(_DriveStampMixin, caching.UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR`` set: numba's locator, with the kernel files' digest in the stamp."""


class DriveInTreeLocator(_DriveStampMixin, caching.InTreeCacheLocator):
    """The default ``__pycache__`` beside the sources, with the kernel files' digest in the stamp."""


def install() -> None:
    """Put the two locators first (idempotent), in numba's own order: a user cache dir, then in tree."""
    classes = caching.CacheImpl._locator_classes
    for cls in (DriveInTreeLocator, DriveUserProvidedLocator):
        if cls not in classes:
            classes.insert(0, cls)


install()
