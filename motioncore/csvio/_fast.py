"""The fast CSV reader: plain ASCII blocks checked on their bytes with numpy and converted by ``np.loadtxt`` into one preallocated table."""

from __future__ import annotations

import io
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from ._errors import BLOCK_BYTES, FloatArray, IntArray, _row_limit_error
from ._rules import _Rules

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
