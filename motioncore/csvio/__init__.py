"""The shared CSV layer: bytes, text or a binary stream -> header + numeric table, with row/column errors.

Used by the canonical reader (:mod:`motioncore.trajectory`) and the importers
(:mod:`motioncore.importers`); neither parses CSV itself.  This module knows nothing about
channels or units beyond splitting a header cell into name and bracketed unit.

Grammar (both readers below implement exactly this):

- The input is UTF-8 (a leading byte-order mark is dropped); NUL is refused.  Lines end at
  ``\\n``, ``\\r\\n`` or a lone ``\\r``; rows are numbered as lines of the file, from 1.
- A line holding only spaces, tabs and separators is blank, one whose first non-blank character
  is ``#`` is a comment; both are skipped.  The first other line is the header.
- The separator is ``,``; a header without a comma that holds a tab or a ``;`` makes that the
  separator (the caller is told, to report it).  A cell may be quoted (``"..."``, ``""`` for a
  quote) but must close on its line.
- A numeric cell is an ASCII decimal number, optionally signed, with an optional exponent, and
  spaces or tabs around it: ``-8.1``, ``.5``, ``3.``, ``1e-3``.  Nothing else is a number: not
  ``nan``/``inf`` (refused as not finite), not ``1_000``, not non-ASCII digits, not a decimal
  comma.  A number too large for a float (``1e400``) is refused too.

Two readers implement the grammar and are kept as twins (``tests/test_csv_parser_fuzz.py``):

``reader="fast"`` (the default)
    Streams the input in blocks of about :data:`BLOCK_BYTES`.  A block of plain ASCII lines
    (no quote, no ``#``, rows of the header's width) is checked with numpy on its bytes and
    converted by ``np.loadtxt`` in C: no Python object per cell.  Any block that is not plain
    or fails to convert goes through the row-by-row rules below, which find each bad
    cell's exact row and column (or read the oddities, such as quoted cells, that are valid).
    Values land in one preallocated float64 table.  With a row limit, a file with more line
    breaks than the limit is validated first without storing anything.
``reader="reference"``
    The plain row-by-row reader: the whole input, ``bytes.splitlines``, ``str.split``/``csv``
    and ``float`` per cell, Python lists.  The fast reader's fallback applies the same per-line
    rules to a block.

Limits are parameters, not properties of the library: ``max_bytes`` (None = unlimited; the
server passes its upload limit :data:`UPLOAD_MAX_BYTES`) is checked before reading when the
size is known and while reading otherwise; ``max_rows`` (None = unlimited; the server passes
:data:`UPLOAD_MAX_ROWS`) is checked at the row that exceeds it.

The package's private modules, by concept (import from ``motioncore.csvio``, not from them):
``_errors`` (the limits and :class:`TrajectoryError`), ``_cells`` (header cells, numbers, the
header / layout / table values), ``_input`` (bytes, text or a stream as UTF-8 blocks; delimiter,
quoted cells), ``_rules`` (the row-by-row rules: the reference reader and the fallback) and
``_fast`` (the numpy block reader).  :func:`read_table` here runs one of them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

from ._cells import Header, Layout, Table, parse_number, split_header
from ._errors import (
    _BOM,
    BLOCK_BYTES,
    MAX_BAD_ROWS,
    MAX_HEADER_CELLS,
    UPLOAD_MAX_BYTES,
    UPLOAD_MAX_ROWS,
    FloatArray,
    IntArray,
    TrajectoryError,
    delimiter_name,
    size_error,
)
from ._fast import _FastReader, _Sink
from ._input import Source, _blocks, _Input
from ._rules import _Rules

__all__ = [
    "TrajectoryError",
    "MAX_BAD_ROWS",
    "UPLOAD_MAX_BYTES",
    "UPLOAD_MAX_ROWS",
    "MAX_HEADER_CELLS",
    "BLOCK_BYTES",
    "Header",
    "Layout",
    "Table",
    "Source",
    "read_table",
    "split_header",
    "size_error",
    "parse_number",
    "drop_consecutive_duplicates",
    "delimiter_name",
]


# --------------------------------------------------------------------------------------------
# entry point


def read_table(source: Source, layout: Callable[[Header], Layout], *, max_bytes: int | None = None,
               max_rows: int | None = None, reader: Literal["fast", "reference"] = "fast",
               block_bytes: int = BLOCK_BYTES) -> Table:
    """Read the header and the numeric table of the columns ``layout(header)`` asks for.

    Parameters
    ----------
    source : bytes, text or a binary file object (read in blocks, never whole).
    layout : called once with the :class:`Header`; returns the :class:`Layout`.  It may raise a
        :class:`TrajectoryError` to stop; problems it only records are the caller's business.
    max_bytes : refuse inputs larger than this many bytes (None: no limit).
    max_rows : refuse more data rows than this, at the row that exceeds it (None: no limit).
    reader : ``"fast"`` or ``"reference"`` (the row-by-row twin; see the module docstring).
    block_bytes : the fast reader's block size (tests use small blocks).

    Raises
    ------
    TrajectoryError
        The problems in file order, each naming its row (line) and column: every row with a bad
        cell or width is collected (the first few listed, then how many more) and reported once the
        file is read, together with the problem that stopped reading, if any (a row limit, bytes
        that are not UTF-8 text, or :data:`MAX_BAD_ROWS` bad rows).
    """
    inp = _Input(source, max_bytes)
    if reader == "reference":
        return _read_reference(inp, layout, max_rows)
    if reader != "fast":
        raise ValueError(f"reader must be 'fast' or 'reference', got {reader!r}")
    capacity: int | None = None
    chosen: list[tuple[Header, Layout]] = []

    def layout_once(h: Header) -> Layout:
        if not chosen:
            chosen.append((h, layout(h)))
        return chosen[0][1]

    if inp.rewindable:
        capacity = inp.count_breaks() + 1
        if max_rows is not None and capacity > max_rows + 1:
            # likely too many rows: validate without storing (raises at the first problem or at
            # the row over the limit), then read for real with the exact row count
            rules = _Rules(layout_once, max_rows)
            _run(inp, rules, None, block_bytes, store=False)
            capacity = rules.count
            inp.rewind()
    rules = _Rules(layout_once, max_rows)
    return _run(inp, rules, capacity, block_bytes, store=True)


def _run(inp: _Input, rules: _Rules, capacity: int | None, block_bytes: int, *, store: bool) -> Table:
    fast = _FastReader(rules, lambda k: _Sink(k, capacity, store and k > 0))
    for block, line0 in _blocks(inp, block_bytes):
        fast.block(block, line0)
    rules.raise_bad()
    if rules.header is None or rules.count == 0:
        raise rules.no_rows_error()
    values, lines = fast.sink.result()
    return Table(rules.header, rules.layout.columns, values, lines, fast.fast_rows)


def _read_reference(inp: _Input, layout: Callable[[Header], Layout], max_rows: int | None) -> Table:
    data = inp.read_all()
    if data.startswith(_BOM):
        data = data[3:]
    rules = _Rules(layout, max_rows)
    rows: list[list[float]] = []
    lines: list[int] = []
    for i, raw in enumerate(data.splitlines(), start=1):
        vals = rules.line(raw, i)
        if vals is not None:
            rows.append(vals)
            lines.append(i)
    rules.raise_bad()
    if rules.header is None or not rows:
        raise rules.no_rows_error()
    values = np.asarray(rows, dtype=np.float64).reshape(len(rows), len(rules.layout.columns))
    return Table(rules.header, rules.layout.columns, values, np.asarray(lines, dtype=np.int64))


# --------------------------------------------------------------------------------------------
# de-duplication


def drop_consecutive_duplicates(values: FloatArray, lines: IntArray) -> tuple[FloatArray, IntArray, int, int | None]:
    """Drop rows equal in every column to the row before: (values, lines, number dropped, first line dropped)."""
    if values.shape[0] < 2:
        return values, lines, 0, None
    same = np.all(values[1:] == values[:-1], axis=1)
    n = int(np.count_nonzero(same))
    if not n:
        return values, lines, 0, None
    keep = np.concatenate([[True], ~same])
    first = int(lines[1:][same][0])
    return values[keep], lines[keep], n, first
