"""Canonical CSV reading and writing (product spec section 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motioncore as mc
from motioncore.trajectory import TrajectoryError, parse_trajectory, trajectory_to_csv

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
    with pytest.raises(TrajectoryError, match="larger than 50 MB"):
        parse_trajectory(b"x" * (50 * 1024 * 1024 + 1))
    long = [HEADER, "0,0,0,-32.174,0,0,0", f"{4 * 3600 + 1},0,0,-32.174,0,0,0"]
    with pytest.raises(TrajectoryError, match="longer than 4 h"):
        parse_trajectory("\n".join(long))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=2000))
def test_arbitrary_bytes_never_crash(data: bytes) -> None:
    try:
        parse_trajectory(HEADER.encode() + b"\n" + data)
    except TrajectoryError as e:
        assert str(e)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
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
