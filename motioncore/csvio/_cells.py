"""Cells of the CSV grammar: header cells split into name and unit, numbers parsed with exact errors, and the header / layout / table values the readers exchange."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ._errors import FloatArray, IntArray, TrajectoryError, delimiter_name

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
