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
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

__all__ = [
    "TrajectoryError",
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


# --------------------------------------------------------------------------------------------
# header cells and numbers


def split_header(cell: str) -> tuple[str, str | None]:
    """``'surge [ft/s^2]'`` -> ``('surge', 'ft/s^2')``; a missing unit gives None."""
    cell = cell.strip()
    if "[" in cell and cell.endswith("]"):
        name, unit = cell[:-1].split("[", 1)
        return name.strip().lower(), unit.strip()
    return cell.lower(), None


_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_BLANKS = " \t"


def _number_fix(token: str, delim: str) -> str:
    if any(not ch.isascii() and ch.isdigit() for ch in token):
        return "write the number with ASCII digits 0-9"
    if "," in token and delim != "," and _NUMBER.fullmatch(token.replace(",", ".", 1)):
        return "write a decimal point, not a decimal comma (e.g. 1.5, not 1,5)"
    for other in (";", "\t", ","):
        if other != delim and other in token:
            return (f"the row seems separated by {delimiter_name(other)} but the header by "
                    f"{delimiter_name(delim)}: use one separator throughout")
    return "write a plain decimal number such as -8.1"


def parse_number(cell: str, line: int, column: str, *, empty_ok: bool = False, delim: str = ",") -> float:
    """One numeric cell by the grammar of this module.

    An empty cell gives NaN when ``empty_ok`` (the importers report empty cells after reading)
    and is an error otherwise; anything that is not a finite ASCII decimal number raises a
    :class:`TrajectoryError` naming ``line`` and ``column``.
    """
    token = cell.strip(_BLANKS)
    if not token:
        if empty_ok:
            return math.nan
        raise TrajectoryError("the cell is empty", row=line, column=column, fix="fill in the value or remove the row")
    if _NUMBER.fullmatch(token):
        v = float(token)
        if math.isinf(v):
            raise TrajectoryError(f"{token[:40]!r} is too large for a number", row=line, column=column,
                                  fix="write the measured value")
        return v
    if _NONFINITE.fullmatch(token):
        raise TrajectoryError(f"{token!r} is not finite", row=line, column=column,
                              fix="replace NaN/inf with a measured value or remove the row")
    raise TrajectoryError(f"{token[:40]!r} is not a number", row=line, column=column, fix=_number_fix(token, delim))


def _is_number_like(cell: str) -> bool:
    token = cell.strip(_BLANKS)
    return bool(_NUMBER.fullmatch(token) or _NONFINITE.fullmatch(token))


# --------------------------------------------------------------------------------------------
# what the caller decides from the header, and what it gets back


@dataclass(frozen=True)
class Header:
    """The header row: its cells (stripped), its line and the separator detected from it."""

    cells: tuple[str, ...]
    line: int
    delimiter: str


@dataclass(frozen=True)
class Layout:
    """Which header columns to read and how strictly (returned by the caller's layout function).

    ``columns``: header indices to read, in the order of the table's columns.
    ``exact_width``: every row must have exactly one cell per header column (canonical CSV);
    otherwise (logs) a shorter row reads its missing cells as empty and a longer row is
    accepted when its extra cells are blank.
    ``empty_ok``: an empty cell reads as NaN for the caller to report (logs); otherwise it is an
    error at once.
    """

    columns: tuple[int, ...]
    exact_width: bool = True
    empty_ok: bool = False


@dataclass(frozen=True)
class Table:
    """The header and the numeric table of the columns read.

    ``values`` is (N, len(columns)) float64, NaN only for empty cells of an ``empty_ok``
    layout; ``lines`` (N,) gives each row's line in the file.  ``fast_rows`` counts the rows the
    vectorised path converted (the rest went row by row).
    """

    header: Header
    columns: tuple[int, ...]
    values: FloatArray
    lines: IntArray
    fast_rows: int = 0

    @property
    def names(self) -> tuple[str, ...]:
        """Header cells of the columns read, in table order."""
        return tuple(self.header.cells[i] for i in self.columns)


class _Readable(Protocol):
    def read(self, n: int = ..., /) -> bytes: ...


Source = bytes | bytearray | memoryview | str | _Readable
"""What the readers accept: content as bytes or text, or a binary file object (read in blocks)."""


# --------------------------------------------------------------------------------------------
# input: size limit, blocks, line breaks


class _Input:
    """A source as ``read(n)`` with the byte limit enforced; rewindable when it can be."""

    def __init__(self, source: Source, max_bytes: int | None):
        self.max_bytes = max_bytes
        self.total = 0
        self._data: bytes | bytearray | None = None
        self._file: _Readable | None = None
        self._start = 0
        self.size: int | None = None
        if isinstance(source, str):
            source = source.encode("utf-8", errors="surrogatepass")
        if isinstance(source, memoryview):
            source = source.tobytes()
        if isinstance(source, bytes | bytearray):
            self._data = source
            self.size = len(source)
        else:
            self._file = source
            try:
                if getattr(source, "seekable", lambda: False)():
                    seek = source.seek  # type: ignore[attr-defined]
                    self._start = int(source.tell())  # type: ignore[attr-defined]
                    self.size = int(seek(0, 2)) - self._start
                    seek(self._start)
            except (OSError, ValueError, AttributeError):
                self.size = None
        if max_bytes is not None and self.size is not None and self.size > max_bytes:
            raise size_error(self.size, max_bytes)
        self._pos = 0

    @property
    def rewindable(self) -> bool:
        return self._data is not None or self.size is not None

    def rewind(self) -> None:
        self._pos = 0
        self.total = 0
        if self._file is not None:
            self._file.seek(self._start)  # type: ignore[attr-defined]

    def read(self, n: int) -> bytes:
        if self._data is not None:
            chunk = bytes(self._data[self._pos : self._pos + n])
            self._pos += len(chunk)
        else:
            assert self._file is not None
            try:
                chunk = self._file.read(n)
            except OSError as e:
                raise TrajectoryError(f"cannot read the file: {e.strerror or e}", fix="check the file") from None
            if not isinstance(chunk, bytes | bytearray):
                raise TrajectoryError("the file was opened as text", fix="open it in binary mode ('rb')")
            chunk = bytes(chunk)
        self.total += len(chunk)
        if self.max_bytes is not None and self.total > self.max_bytes:
            raise size_error(self.size, self.max_bytes)
        return chunk

    def read_all(self) -> bytes:
        parts = []
        while chunk := self.read(BLOCK_BYTES):
            parts.append(chunk)
        return b"".join(parts)

    def count_breaks(self) -> int:
        """Line breaks in the input (an upper bound on its rows); leaves the input rewound."""
        if self._data is not None:
            return _breaks(self._data)
        n = 0
        while chunk := self.read(BLOCK_BYTES):
            n += _breaks(chunk) + 1  # + 1: a \r\n split between two reads
        self.rewind()
        return n


def _breaks(data: bytes | bytearray) -> int:
    return data.count(b"\n") + data.count(b"\r") - data.count(b"\r\n")


def _normalise_breaks(buf: bytes) -> bytes:
    if b"\r" in buf:
        buf = buf.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return buf


def _blocks(inp: _Input, block_bytes: int) -> Iterator[tuple[bytes, int]]:
    """(block, line number of its first line): whole lines, each ending with ``\\n``."""
    line = 1
    carry = b""
    first = True
    while True:
        chunk = inp.read(block_bytes)
        buf = carry + chunk if carry else chunk
        carry = b""
        if not chunk:  # end of input
            if first and buf.startswith(_BOM):
                buf = buf[3:]
            buf = _normalise_breaks(buf)
            if buf:
                yield (buf if buf.endswith(b"\n") else buf + b"\n"), line
            return
        if first:
            if len(buf) < len(_BOM):
                carry = buf
                continue
            if buf.startswith(_BOM):
                buf = buf[3:]
            first = False
        hold_cr = buf.endswith(b"\r")  # may be the first half of a \r\n split between reads
        if hold_cr:
            buf = buf[:-1]
        buf = _normalise_breaks(buf)
        cut = buf.rfind(b"\n") + 1
        if cut == 0:  # a line longer than the block: read on
            carry = buf + (b"\r" if hold_cr else b"")
            continue
        block, carry = buf[:cut], buf[cut:]
        if hold_cr:
            carry += b"\r"
        yield block, line
        line += block.count(b"\n")


# --------------------------------------------------------------------------------------------
# the per-line rules (the reference reader, and the fast reader's fallback)


def _detect_delimiter(text: str) -> str:
    if "," in text:
        return ","
    if "\t" in text:
        return "\t"
    if ";" in text:
        return ";"
    return ","


def _split_quoted(text: str, delim: str, line: int) -> list[str]:
    try:
        return next(csv.reader((text,), delimiter=delim, strict=True))
    except csv.Error as e:
        raise TrajectoryError(f"not valid CSV ({e})", row=line,
                              fix="close every quoted cell on its line, or remove the quotes") from None
    except StopIteration:  # pragma: no cover - one line always gives one row
        return [""]


class _Rules:
    """The grammar, one line at a time; holds the header, the layout and the row count."""

    def __init__(self, layout_of: Callable[[Header], Layout], max_rows: int | None):
        self.layout_of = layout_of
        self.max_rows = max_rows
        self.header: Header | None = None
        self.layout = Layout(())
        self.delim = ","
        self.width = 0
        self.count = 0
        self._blank = _BLANKS + ",;"
        self._order: tuple[int, ...] = ()
        self.bad: list[TrajectoryError] = []  # the first rows with a bad cell or width, in file order
        self.bad_rows = 0

    def fatal(self, err: TrajectoryError) -> TrajectoryError:
        """``err``, holding the bad rows found before it too."""
        return TrajectoryError.combine([*self.bad_summary(), err])

    def bad_summary(self) -> list[TrajectoryError]:
        """The bad rows found so far as problems (the first few, then how many more)."""
        if not self.bad_rows:
            return []
        extra = self.bad_rows - len(self.bad)
        return [*self.bad, TrajectoryError(f"{extra:,} more row(s) with a bad cell or width",
                                           fix="fix the rows listed first")] if extra else list(self.bad)

    def _bad_row(self, err: TrajectoryError, line: int) -> None:
        self.bad_rows += 1
        if len(self.bad) < _SHOWN_PROBLEMS - 1:  # a copy: the caught error's traceback holds the reader's frames
            self.bad.append(TrajectoryError(err.problem, row=err.row, column=err.column, fix=err.fix))
        if self.bad_rows >= MAX_BAD_ROWS:
            raise TrajectoryError.combine([*self.bad_summary(), TrajectoryError(
                f"reading stopped after {MAX_BAD_ROWS:,} bad rows", row=line,
                fix="check that this is the right file and its separator and columns")])

    def raise_bad(self) -> None:
        """Raise the bad rows found, if any (called once the whole file is read)."""
        if self.bad_rows:
            raise TrajectoryError.combine(self.bad_summary())

    def set_header(self, header: Header, layout: Layout) -> None:
        self.header = header
        self.layout = layout
        self.delim = header.delimiter
        self.width = len(header.cells)
        self._blank = _BLANKS + header.delimiter
        # parse left to right (the first bad cell of a row is its leftmost one)
        self._order = tuple(sorted(range(len(layout.columns)), key=lambda k: layout.columns[k]))

    def line(self, raw: bytes, line: int) -> list[float] | None:
        """The row's values (layout order), or None for a skipped line or the header."""
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise self.fatal(TrajectoryError("the file is not UTF-8 text", row=line,
                                             fix="save it as UTF-8 CSV (comma-separated)")) from None
        if "\x00" in text:
            raise self.fatal(TrajectoryError("the file contains NUL bytes; it is not CSV text", row=line,
                                             fix="save it as UTF-8 CSV"))
        if not text.strip(self._blank) or text.lstrip(_BLANKS).startswith("#"):
            return None
        if self.header is None:
            self._header(text, line)
            return None
        try:
            values = self._data(text, line)
        except TrajectoryError as e:  # collected: every bad row of the file in one message
            self._bad_row(e, line)
            return None
        self.count += 1
        if self.max_rows is not None and self.count > self.max_rows:
            raise self.fatal(_row_limit_error(self.max_rows, line))
        return values

    def _header(self, text: str, line: int) -> None:
        delim = _detect_delimiter(text)
        if text.count(delim) >= MAX_HEADER_CELLS:
            raise TrajectoryError(f"the header has more than {MAX_HEADER_CELLS:,} columns", row=line,
                                  fix="keep only the columns of the trajectory")
        cells = _split_quoted(text, delim, line) if '"' in text else text.split(delim)
        stripped = tuple(c.strip() for c in cells)
        if all(_is_number_like(c) for c in stripped):
            raise TrajectoryError("the first line has no column names", row=line,
                                  fix="add a header such as 'time [s],surge [ft/s^2],...'")
        header = Header(stripped, line, delim)
        self.set_header(header, self.layout_of(header))

    def _width_error(self, n: int, text: str, line: int) -> TrajectoryError:
        fix = "give every row one value per column"
        for other in (";", "\t", ","):
            if other != self.delim and text.count(other) + 1 == self.width:
                fix = (f"the row seems separated by {delimiter_name(other)} but the header by "
                       f"{delimiter_name(self.delim)}: use one separator throughout")
                break
        return TrajectoryError(f"has {n} cells but the header has {self.width}", row=line, fix=fix)

    def _data(self, text: str, line: int) -> list[float]:
        lay, width, delim = self.layout, self.width, self.delim
        if '"' in text:
            cells = _split_quoted(text, delim, line)
            n = len(cells)
            if n != width and (lay.exact_width or (n > width and any(c.strip(_BLANKS) for c in cells[width:]))):
                raise self._width_error(n, text, line)
        else:
            n = text.count(delim) + 1
            if n != width:
                if lay.exact_width:
                    raise self._width_error(n, text, line)
                if n > width:
                    cells = text.split(delim, width)
                    if cells[width].strip(self._blank):
                        raise self._width_error(n, text, line)
                    cells = cells[:width]
                else:
                    cells = text.split(delim)
            else:
                cells = text.split(delim)
        names = self.header.cells if self.header is not None else ()
        values = [0.0] * len(lay.columns)
        for k in self._order:
            i = lay.columns[k]
            values[k] = parse_number(cells[i] if i < len(cells) else "", line, names[i],
                                     empty_ok=lay.empty_ok, delim=delim)
        return values

    def no_rows_error(self) -> TrajectoryError:
        if self.header is None:
            return TrajectoryError("the file is empty", fix="upload a CSV with a header row and data rows")
        return TrajectoryError("there are no data rows", row=self.header.line + 1, fix="add data rows below the header")


# --------------------------------------------------------------------------------------------
# the fast reader


def _byte_table(delim: str) -> npt.NDArray[np.bool_]:
    ok = np.zeros(256, dtype=np.bool_)
    for ch in b"0123456789+-.eE \t\n":
        ok[ch] = True
    ok[ord(delim)] = True
    return ok


class _Sink:
    """The output table: preallocated from an upper bound when known, else grown by realloc."""

    def __init__(self, k: int, capacity: int | None, store: bool):
        self.k = k
        self.store = store
        self.n = 0
        cap = (capacity if capacity is not None else 65_536) if store else 0
        self.values: FloatArray = np.empty((max(cap, 1), k), dtype=np.float64)
        self.lines: IntArray = np.empty(max(cap, 1), dtype=np.int64)

    def _reserve(self, m: int) -> None:
        need = self.n + m
        cap = self.lines.shape[0]
        if need <= cap:
            return
        new = max(need, cap + cap // 2 + 1024)
        self.values.resize((new, self.k), refcheck=False)
        self.lines.resize(new, refcheck=False)

    def add(self, values: FloatArray, lines: IntArray) -> None:
        if not self.store:
            return
        m = lines.shape[0]
        self._reserve(m)
        self.values[self.n : self.n + m] = values
        self.lines[self.n : self.n + m] = lines
        self.n += m

    def result(self) -> tuple[FloatArray, IntArray]:
        if self.lines.shape[0] != self.n:  # shrink in place (realloc), no copy of the rows
            self.values.resize((self.n, self.k), refcheck=False)
            self.lines.resize(self.n, refcheck=False)
        return self.values, self.lines


class _FastReader:
    def __init__(self, rules: _Rules, make_sink: Callable[[int], _Sink]):
        self.rules = rules
        self.make_sink = make_sink
        self.sink = make_sink(0)
        self.fast_rows = 0
        self._ok: npt.NDArray[np.bool_] | None = None

    def _setup(self) -> None:
        r = self.rules
        self._ok = _byte_table(r.delim)
        self._dbyte = ord(r.delim)
        self._all = r.layout.columns == tuple(range(r.width))
        self._selected = np.asarray(sorted(set(r.layout.columns)), dtype=np.int64)
        self._usecols = None if self._all else list(r.layout.columns)
        self.sink = self.make_sink(len(r.layout.columns))

    def block(self, block: bytes, line0: int) -> None:
        r = self.rules
        if r.header is None:  # the header (and what precedes it) line by line
            pos = 0
            while r.header is None and pos < len(block):
                end = block.index(b"\n", pos)
                r.line(block[pos:end], line0)
                line0 += 1
                pos = end + 1
            if r.header is None:
                return
            block = block[pos:]
            self._setup()
            if not block:
                return
        if not self._fast(block, line0):
            self._slow(block, line0)

    def _slow(self, block: bytes, line0: int) -> None:
        rows: list[list[float]] = []
        lines: list[int] = []
        for i, raw in enumerate(block.split(b"\n")[:-1]):
            vals = self.rules.line(raw, line0 + i)
            if vals is not None:
                rows.append(vals)
                lines.append(line0 + i)
        if rows:
            self.sink.add(np.asarray(rows, dtype=np.float64).reshape(len(rows), -1),
                          np.asarray(lines, dtype=np.int64))

    def _fast(self, block: bytes, line0: int) -> bool:
        """Read a plain block with numpy; False (nothing stored) when it needs the per-line rules."""
        r = self.rules
        assert self._ok is not None
        if (len(block) > 4 * BLOCK_BYTES or not block.isascii() or b"\x00" in block or b'"' in block
                or b"#" in block):
            return False
        b = np.frombuffer(block, dtype=np.uint8)
        ends = np.flatnonzero(b == 10)
        starts = np.empty_like(ends)
        starts[0] = 0
        starts[1:] = ends[:-1] + 1
        delims = np.flatnonzero(b == self._dbyte)
        d_before_end = np.searchsorted(delims, ends)
        d_count = np.diff(d_before_end, prepend=0)
        blanks = np.flatnonzero((b == 32) | (b == 9)) if r.delim != "\t" else np.flatnonzero(b == 32)
        w_count = np.diff(np.searchsorted(blanks, ends), prepend=0)
        length = ends - starts
        data = length != d_count + w_count
        n = int(np.count_nonzero(data))
        if n == 0:
            return True
        if np.any(d_count[data] != r.width - 1):
            return False
        bad = ~self._ok[b]
        if bad.any():
            if self._all:
                return False
            pos = np.flatnonzero(bad)
            line_of = np.searchsorted(ends, pos)
            cell = np.searchsorted(delims, pos) - np.searchsorted(delims, starts[line_of])
            if np.isin(cell, self._selected).any():
                return False
        text = block if n == data.size else b[np.repeat(data, length + 1)].tobytes()
        try:
            values = np.loadtxt(io.StringIO(text.decode("ascii")), delimiter=r.delim, usecols=self._usecols,
                                dtype=np.float64, comments=None, ndmin=2, quotechar=None)
        except ValueError:
            return False
        if values.shape != (n, len(r.layout.columns)) or not np.isfinite(values).all():
            return False
        lines = line0 + np.flatnonzero(data).astype(np.int64)
        if r.max_rows is not None and r.count + n > r.max_rows:
            raise r.fatal(_row_limit_error(r.max_rows, int(lines[r.max_rows - r.count])))
        r.count += n
        self.fast_rows += n
        self.sink.add(values, lines)
        return True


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
