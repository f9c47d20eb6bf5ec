"""Foreign-log import through column mappings (motioncore.importers; product spec section 3)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mt_testutil import examples

from motioncore.importers import PRESETS, LogMapping, import_log, load_mapping
from motioncore.trajectory import MAX_BYTES, TrajectoryError, read_trajectory
from motioncore.units import DEG, FT, G0

DATA = Path(__file__).parent / "data"
FG = DATA / "flightgear_log.csv"
JSB = DATA / "jsbsim_log.csv"

FG_MAPPING = {
    "time": {"column": "t", "unit": "s"},
    "surge": {"column": "ax", "unit": "g"},
    "sway": {"column": "ay", "unit": "g"},
    "heave": {"column": "az", "unit": "g"},
    "roll": {"column": "p", "unit": "deg/s", "kind": "rate"},
    "pitch": {"column": "q", "unit": "deg/s", "kind": "rate"},
    "yaw": {"column": "r", "unit": "deg/s", "kind": "rate"},
}


def small_log(n: int = 301, dt: float = 0.01, extra: str = "") -> str:
    lines = ["t,ax,ay,az,p,q,r" + extra]
    for i in range(n):
        t = i * dt
        lines.append(f"{t:.4f},0.01,0.0,-1.0,{math.sin(t):.6f},0.0,0.0" + ("," if extra else ""))
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# presets and real logs


def test_presets_validate_and_round_trip() -> None:
    assert set(PRESETS) >= {"jsbsim", "flightgear"}
    for name in PRESETS:
        m = load_mapping(name)
        assert isinstance(m, LogMapping)
        assert load_mapping(m.to_dict()) == m
    assert load_mapping("JSBSim").channels["roll"].column == "accelerations/pdot-rad_sec2"


def test_flightgear_log_duplicates_empty_column_and_rates() -> None:
    traj = read_trajectory(FG, mapping="flightgear")
    # 304 data rows: 2 exact duplicates and 1 same-time row dropped, 50 Hz, 6 s
    assert traj.n == 301
    assert traj.rate_hz == pytest.approx(50.0)
    assert traj.duration_s == pytest.approx(6.0)
    w = " | ".join(traj.warnings)
    assert "dropped 2 exact duplicate row(s) (first at row 3)" in w
    assert "repeat the previous time with different values" in w and "first at row 5" in w
    assert "inferred ft/s^2" in w and "'Acceleration_Z'" in w
    # the first row of time 0 is kept (not the -31.0 one)
    assert traj.accel[0, 2] == pytest.approx(-30.674 * FT)
    assert traj.accel[:, 2].mean() == pytest.approx(-G0, rel=0.05)
    # rates in deg/s differentiated against the analytic derivative (see generate/flightgear_log.py)
    roll_acc = traj.accel[:, 3] / DEG
    expected = 10.0 * np.pi * np.cos(np.pi * traj.time)
    assert np.max(np.abs(roll_acc - expected)) < 0.02 * 10.0 * np.pi
    assert np.allclose(traj.accel[:, 4] / DEG, 0.5, atol=1e-6)
    assert np.allclose(traj.accel[:, 5], 0.0)


def test_committed_jsbsim_log_is_specific_force() -> None:
    traj = read_trajectory(JSB, mapping="jsbsim")
    assert traj.rate_hz == pytest.approx(100.0)
    assert traj.duration_s == pytest.approx(4.0)
    # trimmed level flight in the c172x: heave about -1 g (specific force, z down)
    assert np.median(traj.accel[:, 2]) == pytest.approx(-G0, rel=0.03)
    assert np.max(np.abs(traj.accel[50:, 3])) > 0.05  # the aileron input shows in roll


def test_log_written_by_jsbsim_during_the_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    jsbsim = pytest.importorskip("jsbsim", reason="jsbsim (optional extra) is not installed")
    monkeypatch.chdir(tmp_path)  # the c172x model's own <output> file lands here
    log = tmp_path / "rest.csv"
    directive = tmp_path / "out.xml"
    props = "".join(f"<property>{p}</property>" for p in (
        "accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2", "accelerations/a-pilot-z-ft_sec2",
        "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2"))
    directive.write_text(f'<?xml version="1.0"?><output name="{log}" type="CSV" rate="100">{props}</output>')
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.load_model("c172x")
    fdm.disable_output()
    fdm.set_output_directive(str(directive))
    fdm.enable_output()
    fdm.set_dt(0.01)
    fdm.load_ic("reset_at_rest", True)
    fdm.run_ic()
    for _ in range(500):
        fdm.run()
    del fdm
    traj = import_log(log.read_bytes(), "jsbsim", name="rest")
    assert traj.duration_s == pytest.approx(5.0, abs=0.02)
    # at rest on the gear, after settling: a-pilot is specific force, heave = -g, rest ~0
    settled = traj.time > 4.0
    assert np.median(traj.accel[settled, 2]) == pytest.approx(-G0, abs=0.05)
    assert np.max(np.abs(traj.accel[settled, :2])) < 0.2
    assert np.max(np.abs(traj.accel[settled, 3:])) < 0.05


# --------------------------------------------------------------------------------------------
# mapping forms


def test_mapping_from_json_file_and_text(tmp_path: Path) -> None:
    p = tmp_path / "map.json"
    p.write_text(json.dumps(FG_MAPPING))
    a = import_log(small_log(), str(p))
    b = import_log(small_log(), json.dumps(FG_MAPPING))
    c = import_log(small_log().encode(), FG_MAPPING)
    assert np.array_equal(a.accel, b.accel) and np.array_equal(a.accel, c.accel)
    assert c.accel[0, 2] == pytest.approx(-G0)
    assert np.allclose(c.accel[20:-20, 3], np.cos(c.time[20:-20]) * DEG, atol=1e-5)


def test_heave_plus_g_scale_and_smoothing_window() -> None:
    m = {**FG_MAPPING, "heave": {"column": "az", "unit": "g", "kind": "accel+g", "scale": -1},
         "rate_smoothing_s": 0.2, "resample_hz": 50}
    traj = import_log(small_log(), m)
    assert traj.accel[0, 2] == pytest.approx(1.0 * G0 - G0)  # -(-1 g) read as A+g -> f_z = 0
    assert traj.rate_hz == pytest.approx(50.0)
    w = " | ".join(traj.warnings)
    assert "0.2 s window" in w and "multiplied by -1" in w and "resampled" in w


def test_jittery_sampling_is_resampled_with_a_warning() -> None:
    rng = np.random.default_rng(1)
    t = np.cumsum(np.full(400, 0.01) + rng.uniform(-0.002, 0.002, 400))
    rows = "\n".join(f"{x:.5f},0,0,-1,0,0,0" for x in t)
    traj = import_log("t,ax,ay,az,p,q,r\n" + rows + "\n", FG_MAPPING)
    assert any("non-uniform" in w for w in traj.warnings)
    assert np.allclose(np.diff(traj.time), traj.dt)


def test_unmapped_columns_are_ignored_and_upward_heave_is_flagged() -> None:
    text = small_log(extra=",comment").replace("-1.0,", "1.0,")
    traj = import_log(text, FG_MAPPING)
    assert any("scale\": -1" in w for w in traj.warnings)


# --------------------------------------------------------------------------------------------
# malformed input through the mapping path: TrajectoryError naming row, column and fix


def err(data: str | bytes, mapping: object = FG_MAPPING) -> TrajectoryError:
    with pytest.raises(TrajectoryError) as ei:
        import_log(data, mapping)  # type: ignore[arg-type]
    e = ei.value
    assert e.fix, f"no fix in {e}"
    return e


def test_mapped_empty_column_is_an_error_naming_it() -> None:
    m = {**FG_MAPPING, "roll": {"column": "Flaps", "unit": "deg/s", "kind": "rate"}}
    e = err(FG.read_text(), {**PRESETS["flightgear"], "roll": m["roll"]})
    assert e.column == "Flaps" and "empty" in e.problem


@pytest.mark.parametrize(
    ("mutate", "row", "column", "words"),
    [
        (lambda s: s.replace("0.0500,0.01", "0.0500,abc"), 7, "ax", "not a number"),
        (lambda s: s.replace("0.0500,0.01", "0.0500,nan"), 7, "ax", "not finite"),
        (lambda s: s.replace("0.0500,0.01", "0.0500,"), 7, "ax", "empty"),
        (lambda s: s.replace("t,ax", "t,axx"), 1, "ax", "not in the log"),
        (lambda s: s.replace("0.0500,", "0.0300,"), 7, "t", "goes back"),
    ],
)
def test_malformed_cells(mutate, row, column, words) -> None:  # type: ignore[no-untyped-def]
    e = err(mutate(small_log()))
    assert (e.row, e.column) == (row, column)
    assert words in str(e)


def test_short_long_empty_and_binary_inputs() -> None:
    assert "shorter than 2 s" in str(err(small_log(n=100)))
    assert "empty" in str(err(""))
    assert "no data rows" in str(err("t,ax,ay,az,p,q,r\n"))
    e = err(b"t,ax,ay,az,p,q,r\n0,0,0,-1,0,0,0\n\xff\xfe\n")
    assert "UTF-8" in str(e) and e.row == 3
    assert "NUL" in str(err("t,ax\x00\n"))
    with pytest.raises(TrajectoryError, match="larger than 50 MB"):
        import_log(b" " * (50 * 1024 * 1024 + 1), FG_MAPPING, max_bytes=MAX_BYTES)


def test_unit_inference_failure_names_heave_column() -> None:
    m = {**FG_MAPPING, **{k: {"column": c} for k, c in (("surge", "ax"), ("sway", "ay"), ("heave", "az"))}}
    text = small_log().replace("-1.0,", "-5.0,")
    e = err(text, m)
    assert e.column == "az" and "inferred" in e.problem


@pytest.mark.parametrize(
    ("mapping", "column", "words"),
    [
        ({k: v for k, v in FG_MAPPING.items() if k != "yaw"}, "yaw", "no entry for channel yaw"),
        ({**FG_MAPPING, "srge": {}}, "srge", "unknown key"),
        ({**FG_MAPPING, "surge": {"column": "ax", "unit": "furlong"}}, "surge", "not accepted"),
        ({**FG_MAPPING, "surge": {"column": "ax", "kind": "rate"}}, "surge", "not allowed"),
        ({**FG_MAPPING, "roll": {"unit": "deg/s"}}, "roll", "no column name"),
        ({**FG_MAPPING, "rate_smoothing_s": -1}, "rate_smoothing_s", "positive"),
        ({**FG_MAPPING, "pitch": 3}, "pitch", "must be an object"),
    ],
)
def test_bad_mappings(mapping, column, words) -> None:  # type: ignore[no-untyped-def]
    e = err(small_log(), mapping)
    assert e.column == column and words in str(e)


def test_bad_mapping_specs(tmp_path: Path) -> None:
    assert "neither a preset nor a mapping file" in str(err(small_log(), "xplane"))
    bad = tmp_path / "bad.json"
    bad.write_text('{"time": {"column": "t",}}')
    e = err(small_log(), str(bad))
    assert "not valid JSON" in str(e) and e.row == 1
    assert "JSON object" in str(err(small_log(), str(_write(tmp_path, "[1, 2]"))))   # a mapping file holding a list


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "list.json"
    p.write_text(text)
    return p


# --------------------------------------------------------------------------------------------
# fuzz: nothing but TrajectoryError, ever

cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6),
                  st.sampled_from(["", "0", "-1", "1e400", "0.01"]))


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    header=st.lists(st.sampled_from(["t", "ax", "ay", "az", "p", "q", "r", "x", ""]), min_size=1, max_size=9),
    rows=st.lists(st.lists(cells, min_size=0, max_size=9), max_size=30),
    sep=st.sampled_from([",", ";", "\t"]),
)
def test_fuzz_only_trajectory_error(header: list[str], rows: list[list[str]], sep: str) -> None:
    text = sep.join(header) + "\n" + "\n".join(sep.join(r) for r in rows)
    try:
        traj = import_log(text, FG_MAPPING)
    except TrajectoryError:
        return
    assert np.all(np.isfinite(traj.accel))


@settings(max_examples=examples(100), deadline=None)
@given(data=st.binary(max_size=300), mapping=st.one_of(
    st.sampled_from(["jsbsim", "flightgear", "", "{", "{}"]),
    st.dictionaries(st.sampled_from(["time", "surge", "heave", "rate_smoothing_s", "bogus"]),
                    st.one_of(st.none(), st.integers(), st.text(max_size=4),
                              st.dictionaries(st.sampled_from(["column", "unit", "kind", "scale"]),
                                              st.one_of(st.text(max_size=4), st.floats(), st.none()))),
                    max_size=5)))
def test_fuzz_bytes_and_mappings(data: bytes, mapping: object) -> None:
    try:
        import_log(data, mapping)  # type: ignore[arg-type]
    except TrajectoryError as e:
        assert str(e)


# --------------------------------------------------------------------------------------------
# the shared CSV layer as the importers use it (issues 10 and 14)


@pytest.mark.parametrize("sep,name", [(";", "';'"), ("\t", "tabs")])
def test_semicolon_and_tab_logs_are_read_and_reported(sep: str, name: str) -> None:
    comma = import_log(small_log(), FG_MAPPING)
    other = import_log(small_log().replace(",", sep), FG_MAPPING)
    np.testing.assert_array_equal(other.accel, comma.accel)
    assert f"columns are separated by {name} (detected from the header)" in other.warnings


def test_the_wrong_preset_or_a_canonical_file_gets_a_hint() -> None:
    e = err(FG.read_bytes(), "jsbsim")
    assert e.row == 1 and "mapping preset 'flightgear'" in e.fix and "--mapping flightgear" in e.fix
    canonical = (Path(__file__).parents[1] / "sample_trajectories" / "double_pulse_surge.csv").read_bytes()
    assert "read it without a mapping" in err(canonical, "flightgear").fix


def test_every_problem_of_a_log_in_one_message() -> None:
    e = err(small_log(n=100).replace("t,ax", "t,axx"))
    assert [p.problem.split(" (")[0] for p in e.problems] == ["the column mapped to surge is not in the log",
                                                              "the trajectory lasts 0.99 s, shorter than 2 s"]
    assert (e.row, e.column) == (1, "ax")
    # a header problem and a bad cell in a column that is read (one that is not read does not matter)
    e = err(small_log().replace("t,ax", "t,axx").replace("0.0500,0.01,0.0", "0.0500,0.01,abc"))
    assert [(p.row, p.column) for p in e.problems] == [(1, "ax"), (7, "ay")]
    assert "'abc' is not a number" in str(e)
    e = err(small_log().replace("t,ax", "t,axx").replace("0.0500,0.01", "0.0500,abc"))
    assert [(p.row, p.column) for p in e.problems] == [(1, "ax")]


def test_limits_and_bounds_through_a_mapping_name_the_log_column() -> None:
    with pytest.raises(TrajectoryError, match=r"^row 12: more than 10 data rows"):
        import_log(small_log(), FG_MAPPING, max_rows=10)
    text = small_log().replace("0.0500,0.01,", "0.0500,200,")  # 200 g surge at row 7
    e = err(text)
    assert (e.row, e.column) == (7, "ax") and "beyond the physical bound of 100 g" in e.problem
    assert import_log(text, FG_MAPPING, max_accel_g=None).accel[5, 0] == pytest.approx(200 * G0)


def test_a_log_from_a_file_object_or_a_path_is_streamed(tmp_path: Path) -> None:
    ref = import_log(JSB.read_bytes(), "jsbsim")
    with open(JSB, "rb") as f:
        np.testing.assert_array_equal(import_log(f, "jsbsim").accel, ref.accel)
    np.testing.assert_array_equal(read_trajectory(JSB, "jsbsim", reader="reference").accel, ref.accel)
    np.testing.assert_array_equal(read_trajectory(JSB, "jsbsim").accel, ref.accel)
