"""The vectorised CSV reader against its row-by-row twin (motioncore.csvio).

Property: for any input, any layout, any limit and any block size, ``read_table(reader="fast")``
and ``read_table(reader="reference")`` give the same header, the same values (bit for bit, NaN
for NaN), the same line numbers, or the same error (message, row and column).  The inputs are
mostly near-valid CSV so that both the vectorised path and the fallback are exercised; a second
property checks that plain numeric files really go through the vectorised path.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from mt_testutil import examples

from motioncore.csvio import Header, Layout, Table, TrajectoryError, read_table

# --------------------------------------------------------------------------------------------
# generators

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
number_text = st.one_of(
    finite.map(repr),
    finite.map(lambda x: f"{x:.10g}"),
    finite.map(lambda x: f"{x:.3e}"),
    st.integers(-10**20, 10**20).map(str),
    st.sampled_from(["0", "-0", "+1", ".5", "-.5", "5.", "1e5", "1E-05", "007", "1e-400", "1e308", "-32.174"]),
)
near_numbers = st.sampled_from([  # what a C float parser may take and the grammar does not (or the reverse)
    "\x0b1", "1\x0c", "\x1c2", "3\x1f", "\x0c-4.5", " 1.5 ", "\t2\t", "nan", "-inf", "Infinity", "1e400", "-1e999",
    "1_0", "0x10", "1e", "e5", ".", "-", "+", "1.2.3", "--1", "1 2", "+.5e-3", "1,5",
])
odd_cell = st.one_of(near_numbers, st.sampled_from([
    "", " ", "\t", "abc", "1;5", "\u0663", "\u0661.\u0662", "\uff11", '"1.5"', '" 2 "', '"a""b"', '"open', "#", "# c",
    "\xa01", "\u20031", "é",
]))
cells = st.one_of(number_text, number_text, number_text, odd_cell)
names = st.sampled_from(["time [s]", "t", "surge [g]", "ax", "heave", '"q [deg/s]"', "x y", "", "é", "1"])
newline = st.sampled_from(["\n"] * 8 + ["\r\n", "\r"])


@st.composite
def csv_inputs(draw: st.DrawFn) -> tuple[bytes, str]:
    delim = draw(st.sampled_from([",", ",", ",", ";", "\t"]))
    width = draw(st.integers(1, 5))
    header = delim.join(draw(st.lists(names, min_size=width, max_size=width)))
    if draw(st.integers(0, 9)) == 0:
        header = draw(st.sampled_from(["1,2,3", "", "#comment", "a;b,c", "a\tb"]))
    lines = [header]
    for _ in range(draw(st.integers(0, 25))):
        kind = draw(st.integers(0, 19))
        if kind == 0:
            lines.append(draw(st.sampled_from(["", "  ", delim * (width - 1), " \t" + delim, "# note", "  #x"])))
        elif kind == 4:  # a comment that has the cells of a row
            row = draw(st.lists(number_text, min_size=width, max_size=width))
            lines.append(draw(st.sampled_from(["#", " #", "\t# "])) + delim.join(row))
        elif kind == 1:  # wrong width
            lines.append(delim.join(draw(st.lists(cells, min_size=0, max_size=width + 2))))
        elif kind == 2:  # another separator
            lines.append(";".join(draw(st.lists(number_text, min_size=width, max_size=width))))
        else:
            row = draw(st.lists(number_text, min_size=width, max_size=width))
            if kind == 3:
                row[draw(st.integers(0, width - 1))] = draw(odd_cell)
            lines.append(delim.join(row))
    text = "".join(line + draw(newline) for line in lines)
    if draw(st.booleans()):
        text = text.rstrip("\r\n")
    data = text.encode("utf-8")
    damage = draw(st.integers(0, 14))
    if damage == 0:
        data = b"\xef\xbb\xbf" + data
    elif damage == 1 and data:
        at = draw(st.integers(0, len(data)))
        data = data[:at] + draw(st.sampled_from([b"\xff", b"\x00", b"\xc3", b"\xed\xa0\x80"])) + data[at:]
    return data, delim


@st.composite
def layouts(draw: st.DrawFn) -> tuple[str, list[int]]:
    kind = draw(st.sampled_from(["canonical", "log"]))
    picks = draw(st.lists(st.integers(0, 4), min_size=1, max_size=4))
    return kind, picks


def layout_function(kind: str, picks: list[int], calls: list[Header]) -> Any:
    def layout(h: Header) -> Layout:
        calls.append(h)
        width = len(h.cells)
        if kind == "canonical":
            return Layout(tuple(range(width)), exact_width=True, empty_ok=False)
        cols = tuple(p % width for p in picks)  # a log may map two channels to one column
        return Layout(cols, exact_width=False, empty_ok=True)
    return layout


class _Stream(io.RawIOBase):
    """A non-seekable binary stream returning short reads."""

    def __init__(self, data: bytes, step: int):
        self._data, self._pos, self._step = data, 0, step

    def readable(self) -> bool:
        return True

    def read(self, n: int = -1) -> bytes:
        n = self._step if n < 0 else min(n, self._step)
        out = self._data[self._pos : self._pos + n]
        self._pos += len(out)
        return out


def outcome(source: Any, kind: str, picks: list[int], *, reader: str, **kw: Any) -> tuple[Any, ...]:
    calls: list[Header] = []
    try:
        t = read_table(source, layout_function(kind, picks, calls), reader=reader, **kw)  # type: ignore[arg-type]
    except TrajectoryError as e:
        return ("error", str(e), e.row, e.column, len(calls) <= 1)
    assert len(calls) == 1
    return ("ok", t.header, t.columns, t.values.shape, t.values.tobytes(), t.lines.tolist())


def check_twins(data: bytes, kind: str, picks: list[int], block: int, max_rows: int | None,
                max_bytes: int | None, source_kind: str) -> tuple[Any, ...]:
    ref = outcome(data, kind, picks, reader="reference", max_rows=max_rows, max_bytes=max_bytes)
    if source_kind == "bytes":
        src: Any = data
    elif source_kind == "file":
        src = io.BytesIO(data)
    elif source_kind == "stream":
        src = _Stream(data, max(1, block // 3))
    else:
        try:
            src = data.decode("utf-8")
        except UnicodeDecodeError:
            src = data
    fast = outcome(src, kind, picks, reader="fast", max_rows=max_rows, max_bytes=max_bytes, block_bytes=block)
    if source_kind == "stream" and ref[0] == "error" and "larger than" in ref[1]:
        # a stream of unknown size is over the limit only once read that far: a problem before
        # that point comes first, and the size is not known, only that it is over the limit
        assert fast[0] == "error"
        if "larger than" not in fast[1]:
            assert fast == outcome(data, kind, picks, reader="reference", max_rows=max_rows), fast
        return ref
    assert fast == ref, f"\nfast: {fast}\nref:  {ref}"
    return ref


# --------------------------------------------------------------------------------------------
# properties


@settings(max_examples=examples(600), deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(inp=csv_inputs(), lay=layouts(), block=st.sampled_from([8, 16, 40, 128, 4096]),
       limit=st.one_of(st.none(), st.integers(0, 30)), size_cut=st.one_of(st.none(), st.integers(-3, 3)),
       source_kind=st.sampled_from(["bytes", "file", "stream", "str"]))
def test_fast_reader_is_the_twin_of_the_reference(inp: tuple[bytes, str], lay: tuple[str, list[int]], block: int,
                                                  limit: int | None, size_cut: int | None, source_kind: str) -> None:
    data, _ = inp
    max_bytes = None if size_cut is None else max(0, len(data) + size_cut)
    check_twins(data, lay[0], lay[1], block, limit, max_bytes, source_kind)


@st.composite
def one_odd_cell(draw: st.DrawFn) -> bytes:
    """A valid table with one odd cell (or comment) somewhere: where the fast path must not guess."""
    width = draw(st.integers(2, 5))
    n = draw(st.integers(1, 12))
    rows = [draw(st.lists(number_text, min_size=width, max_size=width)) for _ in range(n)]
    r, c = draw(st.integers(0, n - 1)), draw(st.integers(0, width - 1))
    rows[r][c] = draw(odd_cell)
    if draw(st.booleans()):
        rows[r][0] = "#" + rows[r][0]
    delim = draw(st.sampled_from([",", ";", "\t"]))
    head = delim.join(f"c{i}" for i in range(width))
    return (head + "\n" + "".join(delim.join(row) + "\n" for row in rows)).encode()


@settings(max_examples=examples(600), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=one_odd_cell(), lay=layouts(), block=st.sampled_from([8, 32, 4096]))
def test_one_odd_cell_anywhere(data: bytes, lay: tuple[str, list[int]], block: int) -> None:
    check_twins(data, lay[0], lay[1], block, None, None, "bytes")


@settings(max_examples=examples(300), deadline=None)
@given(token=st.text(alphabet="0123456789+-.eE \t", max_size=8), other=number_text)
def test_number_grammar_is_the_same_on_the_fast_path(token: str, other: str) -> None:
    # the cells the vectorised path sees without a fallback: only these bytes
    data = f"a,b\n{token},{other}\n{other},{token}\n".encode()
    for kind in ("canonical", "log"):
        check_twins(data, kind, [0, 1], 4096, None, None, "bytes")


@settings(max_examples=examples(150), deadline=None)
@given(rows=st.lists(st.lists(finite, min_size=3, max_size=3), min_size=1, max_size=200),
       fmt=st.sampled_from(["{!r}", "{:.10g}", "{:.4f}", "{:.6e}"]), block=st.sampled_from([64, 1024, 2**21]),
       crlf=st.booleans(), blank_every=st.sampled_from([0, 0, 3, 7]), blank=st.sampled_from(["", " \t", ",,", " , \t,"]),
       pad=st.sampled_from(["", " ", "\t"]))
def test_plain_numeric_files_go_through_the_vectorised_path(rows: list[list[float]], fmt: str, block: int,
                                                            crlf: bool, blank_every: int, blank: str,
                                                            pad: str) -> None:
    nl = "\r\n" if crlf else "\n"
    lines = ["time [s],x,y"]
    expect_lines = []
    for r in rows:
        if blank_every and len(lines) % blank_every == 0:
            lines.append(blank)
        lines.append(",".join(pad + fmt.format(v) + pad for v in r))
        expect_lines.append(len(lines))
    assume(all(np.isfinite(float(fmt.format(v))) for r in rows for v in r))
    t = read_table((nl.join(lines) + nl).encode(), lambda h: Layout((0, 1, 2)), block_bytes=block)
    assert t.fast_rows == len(rows)
    expect = np.array([[float(fmt.format(v)) for v in r] for r in rows])
    assert t.values.tobytes() == expect.tobytes()
    assert t.lines.tolist() == expect_lines
    # a log reading two of the columns, with text in the third, goes the same way
    text = "\n".join(f"{line},{'note' if i else 'comment'}" for i, line in enumerate(lines[:1] + [
        ln for ln in lines[1:] if ln != blank])) + "\n"
    t = read_table(text.encode(), lambda h: Layout((2, 0), exact_width=False, empty_ok=True), block_bytes=block)
    assert t.fast_rows == len(rows)
    assert t.values.tobytes() == expect[:, [2, 0]].copy().tobytes()


# --------------------------------------------------------------------------------------------
# examples that once mattered (kept, so that they are always tried)


@pytest.mark.parametrize("data", [
    b"a,b\n1,2\n\n3,4\n",                      # a blank line inside a fast block
    b"a,b\r\n1,2\r\n3,4\r\n",                  # CRLF
    b"a,b\r1,2\r3,4",                          # old Mac line ends, no final break
    b"a,b\n1,2\n3, x\n",                       # a bad cell
    b"a,b,c\n1,2,abc\n3,4,\n",                 # text in a column a log does not read
    b"a;b\n1,5;2\n",                           # decimal comma
    b'a,b\n"1",2\n3,4\n',                      # quoted cell
    b"a,b\n1,\xd9\xa3\n",                      # Arabic-Indic digit
    b"a,b\n1,1e308\n2,1e309\n",                # overflow
    b"a,b\n1,2\n3,4\n5,6\n7,8\n",              # row limit crossed in a clean block
])
@pytest.mark.parametrize("kind", ["canonical", "log"])
@pytest.mark.parametrize("block", [4, 9, 4096])
def test_examples(data: bytes, kind: str, block: int) -> None:
    for src in ("bytes", "file", "stream"):
        check_twins(data, kind, [1, 0], block, 3, None, src)


def test_limits_are_checked_while_reading_and_validate_first() -> None:
    rows = b"".join(b"%d,0\n" % i for i in range(1000))
    data = b"t,x\n" + rows
    with pytest.raises(TrajectoryError, match=r"row 12: more than 10 data rows"):
        read_table(data, lambda h: Layout((0, 1)), max_rows=10)
    with pytest.raises(TrajectoryError, match="larger than"):
        read_table(_Stream(data, 100), lambda h: Layout((0, 1)), max_bytes=1000)
    # a bad cell before the limit is the error, one after it is not reached
    bad_early = data.replace(b"5,0\n", b"5,x\n", 1)
    with pytest.raises(TrajectoryError, match=r"row 7, column 'x': 'x' is not a number"):
        read_table(bad_early, lambda h: Layout((0, 1)), max_rows=10)
    bad_late = data.replace(b"500,0\n", b"500,x\n", 1)
    with pytest.raises(TrajectoryError, match=r"row 12: more than 10 data rows"):
        read_table(bad_late, lambda h: Layout((0, 1)), max_rows=10)
    # many blank lines: over the limit in line breaks, not in rows
    padded = b"t,x\n" + b"\n" * 50 + b"1,0\n2,0\n"
    t = read_table(padded, lambda h: Layout((0, 1)), max_rows=10)
    assert isinstance(t, Table) and t.lines.tolist() == [52, 53]


def test_the_committed_samples_and_logs_take_the_vectorised_path() -> None:
    from pathlib import Path

    from motioncore.importers import _find_column, load_mapping

    root = Path(__file__).resolve().parents[1]
    for p in sorted((root / "sample_trajectories").glob("*.csv")):
        t = read_table(p.read_bytes(), lambda h: Layout(tuple(range(len(h.cells)))))
        assert t.fast_rows == t.values.shape[0] > 1000, p.name
        ref = read_table(p.read_bytes(), lambda h: Layout(tuple(range(len(h.cells)))), reader="reference")
        assert t.values.tobytes() == ref.values.tobytes() and t.lines.tolist() == ref.lines.tolist()
    m = load_mapping("jsbsim")
    with open(root / "tests" / "data" / "jsbsim_log.csv", "rb") as f:
        t = read_table(f, lambda h: Layout(tuple(_find_column(h.cells, c, m.channels[c].column) for c in m.channels),
                                           exact_width=False, empty_ok=True))
    assert t.fast_rows == t.values.shape[0] == 401
