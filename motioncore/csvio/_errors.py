"""The CSV layer's limits and its one error, :class:`TrajectoryError` (row, column, fix; several problems reported together)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

UPLOAD_MAX_BYTES = 50 * 1024 * 1024
"""The product's upload limit (section 3), for the server to pass as ``max_bytes``."""
UPLOAD_MAX_ROWS = 2_000_000
"""The product's row limit for uploads (section 3), for the server to pass as ``max_rows``."""
MAX_HEADER_CELLS = 10_000
"""More header cells than this is not a trajectory or a log (and would cost memory to analyse)."""
BLOCK_BYTES = 2 * 1024 * 1024
"""Bytes per block of the fast reader (blocks end at a line break)."""

_BOM = b"\xef\xbb\xbf"
_SHOWN_PROBLEMS = 6
MAX_BAD_ROWS = 100
"""Rows with a bad cell or width are collected and reported together; after this many the reader stops
(a file that bad is the wrong file, and reading it on row by row would cost time for nothing)."""


# --------------------------------------------------------------------------------------------
# errors


class TrajectoryError(ValueError):
    """A trajectory file or table cannot be used.

    Attributes ``row`` (1-based line in the file, or None) and ``column`` (name, or None)
    locate the problem; ``fix`` says how to correct it.  ``str(err)`` is one line.

    One error may carry several problems of the same file (``more``): ``row``, ``column``,
    ``problem`` and ``fix`` are the first one's, :attr:`problems` lists them all and the message
    joins them with ``"; also "``.
    """

    def __init__(self, problem: str, *, row: int | None = None, column: str | None = None, fix: str = "",
                 more: Sequence[TrajectoryError] = ()):
        self.problem = problem
        self.row = row
        self.column = column
        self.fix = fix
        # fresh single-problem copies: a raised error's traceback (and the frames, with the arrays of a
        # refused parse, it holds) is not kept alive by the error that combines it
        self.more: tuple[TrajectoryError, ...] = tuple(
            TrajectoryError(p.problem, row=p.row, column=p.column, fix=p.fix) for m in more for p in m.problems)
        msg = self.single_message()
        if self.more:
            shown = [m.single_message() for m in self.more[: _SHOWN_PROBLEMS - 1]]
            msg = "; also ".join([msg, *shown])
            hidden = len(self.more) - len(shown)
            if hidden:
                msg += f"; and {hidden} more problem(s)"
        super().__init__(msg)

    def single_message(self) -> str:
        """The message of the first problem alone."""
        where = []
        if self.row is not None:
            where.append(f"row {self.row}")
        if self.column is not None:
            where.append(f"column {self.column!r}")
        msg = (", ".join(where) + ": " if where else "") + self.problem
        if self.fix:
            msg += f" (fix: {self.fix})"
        return msg

    @property
    def problems(self) -> tuple[TrajectoryError, ...]:
        """Every problem, each as a single-problem error, first one first."""
        first = self if not self.more else TrajectoryError(self.problem, row=self.row, column=self.column, fix=self.fix)
        return (first, *self.more)

    @classmethod
    def combine(cls, errors: Sequence[TrajectoryError]) -> TrajectoryError:
        """One error holding every problem of ``errors`` (which must not be empty), in order."""
        flat = [p for e in errors for p in e.problems]
        if len(flat) == 1:
            return flat[0]
        first = flat[0]
        return cls(first.problem, row=first.row, column=first.column, fix=first.fix, more=flat[1:])

    def with_columns(self, rename: Callable[[str], str]) -> TrajectoryError:
        """The same problems with every column name passed through ``rename``."""
        return TrajectoryError.combine([
            TrajectoryError(p.problem, row=p.row, column=None if p.column is None else rename(p.column), fix=p.fix)
            for p in self.problems])

    def __reduce__(self) -> tuple[object, ...]:  # keep the attributes across processes
        return (_rebuild_error, (self.problem, self.row, self.column, self.fix, self.more))


def _rebuild_error(problem: str, row: int | None, column: str | None, fix: str,
                   more: tuple[TrajectoryError, ...]) -> TrajectoryError:
    return TrajectoryError(problem, row=row, column=column, fix=fix, more=more)


def _mb(n: int) -> str:
    mb = n / 2**20
    return f"{mb:g} MB" if mb == round(mb, 1) else f"{mb:.1f} MB"


def size_error(size: int | None, max_bytes: int) -> TrajectoryError:
    """The one message for an input over the byte limit (``size`` None: not known yet)."""
    limit = _mb(max_bytes)
    if size is None:
        return TrajectoryError(f"the file is larger than {limit}", fix="decimate it or split it")
    shown = f"{size / 2**20:.1f} MB"
    if shown == limit or f"{max_bytes / 2**20:.1f} MB" == shown:
        shown = f"{size:,} bytes"
    return TrajectoryError(f"the file is {shown}, larger than {limit}", fix="decimate it or split it")


def _count_text(n: int) -> str:
    return f"{n // 1_000_000} million" if n >= 1_000_000 and n % 1_000_000 == 0 else f"{n:,}"


def _row_limit_error(max_rows: int, line: int) -> TrajectoryError:
    return TrajectoryError(f"more than {_count_text(max_rows)} data rows", row=line,
                           fix="decimate the file or split it")


def delimiter_name(delim: str) -> str:
    """``','`` -> ``"','"``, ``'\\t'`` -> ``"tabs"``."""
    return "tabs" if delim == "\t" else repr(delim)
