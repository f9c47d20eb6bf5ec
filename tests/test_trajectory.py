"""Canonical CSV reading and writing (product spec section 3)."""

from __future__ import annotations

import io
import json
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mt_testutil import examples, timeout_factor

import motioncore as mc
from motioncore.trajectory import MAX_BYTES, TrajectoryError, parse_trajectory, trajectory_to_csv

DATA = Path(__file__).parent / "data"

HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]"


def _csv(n: int = 301, dt: float = 0.01, header: str = HEADER, heave: float = -32.174) -> str:
    rows = [header]
    for i in range(n):
        rows.append(f"{i * dt:.4f},{math.sin(i * dt):.6f},0.02,{heave},0,0.1,0")
    return "\n".join(rows) + "\n"


def test_reads_canonical_units_into_si() -> None:
    tr = parse_trajectory(_csv())
    assert tr.n == 301 and tr.rate_hz == pytest.approx(100.0) and tr.duration_s == pytest.approx(3.0)
    assert tr.accel[0, 2] == pytest.approx(-32.174 * 0.3048)
    assert tr.accel[0, 4] == pytest.approx(0.1 * math.pi / 180)
    assert tr.warnings == ()


def test_round_trip_through_csv() -> None:
    tr = parse_trajectory(_csv())
    for units in ("paper", "si"):
        back = parse_trajectory(trajectory_to_csv(tr, units=units))
        np.testing.assert_allclose(back.accel, tr.accel, rtol=1e-8, atol=1e-9)
        np.testing.assert_allclose(back.time, tr.time)


def test_heave_plus_g_and_rates_and_case_insensitive_names() -> None:
    t = np.arange(0, 4.0001, 0.01)
    rows = ["TIME [s],Surge [m/s^2],SWAY [m/s^2],heave_plus_g [g],roll_rate [deg/s],pitch [rad/s^2],yaw [rad/s^2]"]
    rows += [f"{x:.2f},0,0,0.5,{10 * x:.6f},0,0" for x in t]
    tr = parse_trajectory("\n".join(rows))
    assert tr.accel[0, 2] == pytest.approx(0.5 * mc.G0 - mc.G0)
    # a rate ramp of 10 deg/s per second differentiates to 10 deg/s^2 everywhere
    np.testing.assert_allclose(tr.accel[:, 3], 10 * math.pi / 180, rtol=1e-6)
    assert any("differentiated" in w for w in tr.warnings)


@pytest.mark.parametrize("level,unit", [(-9.80665, "m/s^2"), (-32.174, "ft/s^2"), (-1.0, "g")])
def test_unit_inference_from_heave_level_is_reported(level: float, unit: str) -> None:
    header = "time [s],surge,sway,heave,roll,pitch,yaw"
    tr = parse_trajectory(_csv(header=header, heave=level))
    assert tr.accel[0, 2] == pytest.approx(-mc.G0, rel=1e-3)
    assert any(f"inferred {unit}" in w for w in tr.warnings)
    assert any("assumed deg/s^2" in w for w in tr.warnings)


def test_duplicates_dropped_and_jitter_resampled_with_warnings() -> None:
    lines = _csv().splitlines()
    lines.insert(5, lines[4])
    tr = parse_trajectory("\n".join(lines))
    assert tr.n == 301 and any("duplicate" in w for w in tr.warnings)
    rng = np.random.default_rng(0)
    t = np.cumsum(0.01 + rng.uniform(-0.002, 0.002, 400))
    rows = [HEADER] + [f"{x:.5f},1,0,-32.174,0,0,0" for x in t]
    tr = parse_trajectory("\n".join(rows))
    assert np.allclose(np.diff(tr.time), tr.dt) and any("resampled" in w for w in tr.warnings)


@pytest.mark.parametrize(
    "mutate,expect",
    [
        (lambda s: s.replace("0.02", "abc", 1), r"row 2, column 'sway \[ft/s\^2\]': 'abc' is not a number"),
        (lambda s: s.replace("0.02", "nan", 1), r"row 2.*not finite"),
        (lambda s: s.replace("0.02", "inf", 1), r"row 2.*not finite"),
        (lambda s: s.replace(",yaw [deg/s^2]", ",other"), r"missing channel yaw"),
        (lambda s: s.replace("0.0100,", "0.0000,", 1), r"row 3.*does not increase"),
        (lambda s: "\n".join(s.splitlines()[:100]), r"shorter than 2 s"),
        (lambda s: s.replace("surge [ft/s^2]", "surge [furlong]"), r"unit 'furlong' is not accepted"),
        (lambda s: s.replace(",0.02,", ",0.02,1,", 1), r"row 2: has 8 cells"),
        (lambda s: "", r"empty"),
        (lambda s: s.splitlines()[0], r"no data rows"),
        (lambda s: s.replace("time [s]", "t"), r"no time column"),
    ],
)
def test_bad_inputs_name_row_column_and_fix(mutate: object, expect: str) -> None:
    with pytest.raises(TrajectoryError, match=expect) as ei:
        parse_trajectory(mutate(_csv()))  # type: ignore[operator]
    assert "\n" not in str(ei.value)


def test_size_encoding_and_length_limits() -> None:
    with pytest.raises(TrajectoryError, match="not UTF-8"):
        parse_trajectory(_csv().encode("utf-16"))
    # the size limit is the caller's (the server passes its upload limit), checked before parsing
    big = b"x" * (50 * 1024 * 1024 + 1)
    with pytest.raises(TrajectoryError, match=r"^the file is 52,428,801 bytes, larger than 50 MB \(fix: decimate"):
        parse_trajectory(big, max_bytes=MAX_BYTES)
    with pytest.raises(TrajectoryError, match="larger than 50 MB"):
        parse_trajectory(big.decode(), max_bytes=MAX_BYTES)
    with pytest.raises(TrajectoryError, match="no time column"):  # no limit: parsed, and refused for what it is
        parse_trajectory(big)
    with pytest.raises(TrajectoryError, match=r"larger than 0.5 MB"):
        parse_trajectory(io.BytesIO(_csv(n=20_000).encode()), max_bytes=2**19)
    long = [HEADER, "0,0,0,-32.174,0,0,0", f"{4 * 3600 + 1},0,0,-32.174,0,0,0"]
    with pytest.raises(TrajectoryError, match="longer than 4 h"):
        parse_trajectory("\n".join(long))


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=2000))
def test_arbitrary_bytes_never_crash(data: bytes) -> None:
    try:
        parse_trajectory(HEADER.encode() + b"\n" + data)
    except TrajectoryError as e:
        assert str(e)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5)),
                         min_size=5, max_size=8), max_size=30))
def test_malformed_tables_never_crash(rows: list[list[object]]) -> None:
    text = HEADER + "\n" + "\n".join(",".join(str(c) for c in r) for r in rows)
    try:
        parse_trajectory(text)
    except TrajectoryError as e:
        assert str(e)


def test_read_trajectory_missing_file_is_clean_error(tmp_path: object) -> None:
    with pytest.raises(TrajectoryError, match="cannot read"):
        mc.read_trajectory("/nonexistent/x.csv")


# --------------------------------------------------------------------------------------------
# the shared CSV layer as the canonical reader uses it (issues 10 and 14)


def test_row_limit_is_a_parameter_checked_at_the_row() -> None:
    text = _csv()
    assert parse_trajectory(text).n == 301  # the library has no row limit of its own
    with pytest.raises(TrajectoryError, match=r"^row 102: more than 100 data rows \(fix: decimate") as ei:
        parse_trajectory(text, max_rows=100)
    assert ei.value.row == 102
    with pytest.raises(TrajectoryError, match="^row 4: more than 2 data rows"):
        parse_trajectory(io.BytesIO(text.encode()), max_rows=2)


@pytest.mark.parametrize("sep,name", [(";", "';'"), ("\t", "tabs")])
def test_semicolon_and_tab_files_are_read_and_reported(sep: str, name: str) -> None:
    comma = parse_trajectory(_csv())
    other = parse_trajectory(_csv().replace(",", sep))
    np.testing.assert_array_equal(other.accel, comma.accel)
    assert other.warnings == (f"columns are separated by {name}, not commas",)


def test_decimal_comma_and_mixed_separators_say_what_to_fix() -> None:
    text = _csv().replace(",", ";").replace("0.02", "0,02", 1)
    with pytest.raises(TrajectoryError, match=r"row 2, column 'sway \[ft/s\^2\]': '0,02' is not a number "
                                              r"\(fix: write a decimal point, not a decimal comma"):
        parse_trajectory(text)
    lines = _csv().splitlines()
    lines[3] = lines[3].replace(",", ";")
    with pytest.raises(TrajectoryError, match=r"row 4: has 1 cells but the header has 7 \(fix: the row seems "
                                              r"separated by ';' but the header by ','"):
        parse_trajectory("\n".join(lines))


@pytest.mark.parametrize("log,preset", [("jsbsim_log.csv", "jsbsim"), ("flightgear_log.csv", "flightgear")])
def test_a_known_log_without_mapping_names_the_preset(log: str, preset: str) -> None:
    with pytest.raises(TrajectoryError) as ei:
        mc.read_trajectory(DATA / log)
    msg = str(ei.value)
    # the recognised preset is said first (issue 26: not buried under the rest), then what is missing
    assert ei.value.problem.startswith("the file is not a canonical trajectory CSV")
    assert msg.index(f"mapping={preset}") < msg.index("missing channels surge, sway, heave")
    assert f"--mapping {preset}" in msg and f"mapping={preset} on upload" in msg
    assert "\n" not in msg
    assert mc.read_trajectory(DATA / log, mapping=preset).n > 100  # and with it, it reads


def test_every_problem_of_a_file_in_one_message() -> None:
    short_without_yaw = "\n".join(line.rsplit(",", 1)[0] for line in _csv(n=100).splitlines())
    with pytest.raises(TrajectoryError) as ei:
        parse_trajectory(short_without_yaw)
    e = ei.value
    assert [p.problem for p in e.problems] == ["missing channel yaw", "the trajectory lasts 0.99 s, shorter than 2 s"]
    assert (e.row, e.column) == (1, "yaw")  # the first problem's location
    assert str(e).startswith("row 1, column 'yaw': missing channel yaw (fix: add a column 'yaw [unit]'")
    assert "; also the trajectory lasts 0.99 s, shorter than 2 s (fix: give at least 2 s of samples)" in str(e)
    # a bad cell and a bad header: both
    bad = _csv().replace("surge [ft/s^2]", "surge [furlong]").replace("0.02", "abc", 1)
    with pytest.raises(TrajectoryError) as ei:
        parse_trajectory(bad)
    assert [(p.row, p.column) for p in ei.value.problems] == [(1, "surge [furlong]"), (2, "sway [ft/s^2]")]
    # errors survive a process boundary with their location
    back = pickle.loads(pickle.dumps(ei.value))
    assert str(back) == str(ei.value) and back.row == 1 and len(back.problems) == 2


@pytest.mark.parametrize("reader", ["fast", "reference"])
def test_every_bad_row_of_a_file_in_one_message(reader: str) -> None:
    lines = _csv(n=400).splitlines()
    lines[1] = lines[1].replace("0.02", "abc")  # row 2: a bad cell
    lines[2] = lines[2].replace("0.02", "")  # row 3: an empty cell
    lines[4] = lines[4] + ",7"  # row 5: one cell too many
    with pytest.raises(TrajectoryError) as ei:
        parse_trajectory("\n".join(lines) + "\n", reader=reader)  # type: ignore[arg-type]
    got = [(p.row, p.column) for p in ei.value.problems]
    assert got == [(2, "sway [ft/s^2]"), (3, "sway [ft/s^2]"), (5, None)]
    assert "row 2" in str(ei.value) and "row 3" in str(ei.value) and "row 5" in str(ei.value)
    # many bad rows: the first few, then how many more
    many = _csv(n=60).replace("0.02", "x")
    with pytest.raises(TrajectoryError) as ei:
        parse_trajectory(many, reader=reader)  # type: ignore[arg-type]
    probs = ei.value.problems
    assert [p.row for p in probs[:5]] == [2, 3, 4, 5, 6]
    assert probs[-1].problem == "55 more row(s) with a bad cell or width"
    # a file that is all bad stops reading after MAX_BAD_ROWS rows
    from motioncore.csvio import MAX_BAD_ROWS
    worse = _csv(n=MAX_BAD_ROWS + 500).replace("0.02", "x")
    with pytest.raises(TrajectoryError) as ei:
        parse_trajectory(worse, reader=reader)  # type: ignore[arg-type]
    last = ei.value.problems[-1]
    assert last.problem == f"reading stopped after {MAX_BAD_ROWS:,} bad rows" and last.row == MAX_BAD_ROWS + 1


def test_accelerations_beyond_a_physical_bound_are_refused_with_row_and_column() -> None:
    lines = _csv().splitlines()
    cells = lines[50].split(",")
    cells[1] = "1e308"
    lines[50] = ",".join(cells)
    huge = "\n".join(lines)
    with pytest.raises(TrajectoryError, match=r"^row 51, column 'surge \[ft/s\^2\]': 1e\+308 ft/s\^2, beyond the "
                                              r"physical bound of 100 g \(fix: check the column's unit"):
        parse_trajectory(huge)
    assert parse_trajectory(huge, max_accel_g=None).accel[49, 0] == pytest.approx(1e308 * 0.3048)
    # the bound is configurable, in g and in deg/s^2; heave's 1 g at rest counts as specific force
    with pytest.raises(TrajectoryError, match=r"row 2, column 'heave \[ft/s\^2\]'.*bound of 0.5 g"):
        parse_trajectory(_csv(), max_accel_g=0.5)
    with pytest.raises(TrajectoryError, match=r"row 2, column 'pitch \[deg/s\^2\]': 0.1 deg/s\^2, beyond .* 0.05 deg"):
        parse_trajectory(_csv(), max_angular_accel_deg_s2=0.05)
    assert parse_trajectory(_csv().replace(",0.1,", ",9999,")).accel[0, 4] == pytest.approx(9999 * math.pi / 180)
    with pytest.raises(TrajectoryError, match=r"row 2, column 'pitch \[deg/s\^2\]': 10001 deg/s\^2"):
        parse_trajectory(_csv().replace(",0.1,", ",10001,"))


def test_a_rate_whose_derivative_is_beyond_the_bound_names_its_row() -> None:
    t = np.arange(0, 4.0001, 0.01)
    rate = np.where(t < 2.0, 0.0, 500.0)  # a 500 deg/s step in one sample: 50,000 deg/s^2
    rows = ["time [s],surge [g],sway [g],heave [g],roll_rate [deg/s],pitch [deg/s^2],yaw [deg/s^2]"]
    rows += [f"{x:.2f},0,0,-1,{r:g},0,0" for x, r in zip(t, rate, strict=True)]
    with pytest.raises(TrajectoryError) as ei:
        parse_trajectory("\n".join(rows))
    e = ei.value
    assert e.column == "roll_rate [deg/s]" and "derivative" in e.problem and "10000 deg/s^2" in e.problem
    assert abs(e.row - 202) <= 5  # the step is at t = 2 s, line 202
    assert parse_trajectory("\n".join(rows), max_angular_accel_deg_s2=None).n == t.size


@pytest.mark.parametrize("cell", ["\u0663", "\u0661.\u0665", "\uff11", "1_000", "0x10", "1e5.0"])
def test_only_ascii_decimal_numerals_are_numbers(cell: str) -> None:
    with pytest.raises(TrajectoryError, match=r"row 2, column 'sway \[ft/s\^2\]': .* is not a number") as ei:
        parse_trajectory(_csv().replace("0.02", cell, 1))
    if not cell.isascii():
        assert "ASCII digits" in ei.value.fix


def test_content_as_bytes_text_and_streams_reads_the_same() -> None:
    text = _csv()
    ref = parse_trajectory(text.encode())

    class Pipe(io.RawIOBase):  # not seekable, short reads
        def __init__(self, data: bytes) -> None:
            self.buf = io.BytesIO(data)

        def readable(self) -> bool:
            return True

        def read(self, n: int = -1) -> bytes:
            return self.buf.read(min(n, 777) if n > 0 else 777)

    for src in (text, "\ufeff" + text, io.BytesIO(text.encode()), Pipe(text.replace("\n", "\r\n").encode()),
                b"\xef\xbb\xbf" + text.encode()):
        tr = parse_trajectory(src)  # type: ignore[arg-type]
        np.testing.assert_array_equal(tr.accel, ref.accel)
        np.testing.assert_array_equal(tr.time, ref.time)
    back = parse_trajectory(text, reader="reference")
    np.testing.assert_array_equal(back.accel, ref.accel)


def test_a_three_hour_100_hz_file_larger_than_the_upload_limit_reads_from_disk(tmp_path: Path) -> None:
    n = 3 * 3600 * 100 + 1
    t = np.arange(n) / 100.0
    table = np.column_stack([t, 3.0 * np.sin(t), 0.5 * np.cos(t), -32.174 + 0.1 * np.sin(3 * t), 0.2 * np.sin(t)])
    path = tmp_path / "three_hours.csv"
    with open(path, "w") as f:
        f.write(HEADER + "\n")
        np.savetxt(f, table, fmt="%.2f,%.9f,%.9f,%.9f,0,%.9f,0")
    assert path.stat().st_size > MAX_BYTES  # over the server's upload limit, which is not the library's
    tr = mc.read_trajectory(path)
    assert tr.n == n and tr.duration_s == pytest.approx(3 * 3600.0) and tr.rate_hz == pytest.approx(100.0)
    assert tr.accel[-1, 4] == pytest.approx(0.2 * math.sin(t[-1]) * math.pi / 180, abs=1e-9)
    with pytest.raises(TrajectoryError, match="larger than 50 MB"):
        mc.read_trajectory(path, max_bytes=MAX_BYTES)
    # and the user's way in: the command line drives it (the same file, so it is written once)
    res = subprocess.run([sys.executable, "-m", "server.cli", "drive", str(path), "--params",
                          "sample_trajectories/shuttle_standard.json"], capture_output=True, text=True, timeout=600 * timeout_factor(),
                         cwd=Path(__file__).parent.parent)
    assert res.returncode in (0, 1), res.stderr  # 1: infeasible (this made-up file overdrives the cab)
    out = json.loads(res.stdout)
    assert out["units"]["rms"]["surge"] == "ft/s^2" and math.isfinite(out["emc"])
    # the whole three hours were driven: the same E_MC as the library gives on what it read
    ps = mc.load_parameter_set("sample_trajectories/shuttle_standard.json")
    lib = mc.evaluate(mc.drive(tr, ps, ps.apply(mc.load_simulator("vms"))))
    assert out["emc"] == pytest.approx(lib.emc, rel=1e-9) and out["feasible"] == lib.feasible


@pytest.mark.parametrize("order", [[0, 1, 2, 3, 4, 5, 6], [3, 0, 6, 1, 5, 2, 4]])
def test_the_accel_table_written_over_the_read_table_is_the_same(order: list[int]) -> None:
    from motioncore.table import from_table

    header = ["time [s]", "surge [g]", "sway [m/s^2]", "heave_plus_g [ft/s^2]", "roll_rate [deg/s]", "pitch [rad/s^2]",
              "yaw", "note"]
    rng = np.random.default_rng(3)
    n = 150_001  # more than two chunks
    rows = np.column_stack([np.arange(n) * 0.01, rng.normal(0, 0.3, (n, 6)), rng.normal(0, 1, n)])
    perm = order + [7]
    header = [header[i] for i in perm]
    rows = np.ascontiguousarray(rows[:, perm])
    kept = rows.copy()
    a = from_table(header, rows)
    np.testing.assert_array_equal(rows, kept)  # not consumed: untouched
    b = from_table(header, rows, consume=True)
    assert np.array_equal(a.accel, b.accel) and np.array_equal(a.time, b.time) and a.warnings == b.warnings
    assert b.accel.flags.c_contiguous and b.accel.shape == (n, 6)


def test_the_format_page_examples_read() -> None:
    """docs/formats.md's examples are what the readers accept: the trajectory CSV, the mapping (on the
    FlightGear sample), the parameter set and the simulator."""
    import json
    import re

    import motioncore as mc
    from motioncore.importers import load_mapping

    repo = Path(__file__).resolve().parent.parent
    page = (repo / "docs" / "formats.md").read_text(encoding="utf-8")
    csv_block = re.search(r"```\n(time \[s\],.*?)```", page, re.S)
    assert csv_block is not None
    rows = csv_block.group(1).splitlines()
    t = [f"{0.01 * i:.2f}" for i in range(300)]
    text = rows[0] + "\n" + "".join(f"{x},{rows[1].split(',', 1)[1]}\n" for x in t)
    assert mc.parse_trajectory(text).n == 300
    mapping, pset, sim = (json.loads(b) for b in re.findall(r"```json\n(.*?)```", page, re.S))
    assert mc.read_trajectory(repo / "tests" / "data" / "flightgear_log.csv", mapping=load_mapping(mapping)).n > 100
    assert mc.ParameterSet.from_dict(pset).gains == (0.6,) * 6
    assert mc.Simulator.from_dict(sim).name == "vms"
