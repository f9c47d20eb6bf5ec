"""The row-by-row rules of the CSV grammar: the reference reader, and the fast reader's fallback for a block that is not plain."""

from __future__ import annotations

from collections.abc import Callable

from ._cells import _BLANKS, Header, Layout, _is_number_like, parse_number
from ._errors import (
    _SHOWN_PROBLEMS,
    MAX_BAD_ROWS,
    MAX_HEADER_CELLS,
    TrajectoryError,
    _row_limit_error,
    delimiter_name,
)
from ._input import _detect_delimiter, _split_quoted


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
