"""The committed sample trajectories: they parse, have the documented duration/rate and character."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motioncore.trajectory import Trajectory, parse_trajectory
from motioncore.units import DEG, G0

SAMPLES = Path(__file__).resolve().parents[1] / "sample_trajectories"

#: file -> documented duration, s (all at 100 Hz; see sample_trajectories/README.md)
DOCUMENTED = {
    "shuttle_approach_landing.csv": 95.0,
    "double_pulse_surge.csv": 30.0,
    "double_pulse_sway.csv": 30.0,
    "double_pulse_heave.csv": 30.0,
    "c172_roll_rudder.csv": 40.0,
    "b737_crosswind_takeoff.csv": 50.0,
    "f16_roll_pull.csv": 30.0,
}


def load(name: str) -> Trajectory:
    return parse_trajectory((SAMPLES / name).read_bytes(), name=name)


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_sample_parses_with_documented_duration_and_rate(name: str) -> None:
    traj = load(name)
    assert traj.duration_s == pytest.approx(DOCUMENTED[name], abs=1e-6)
    assert traj.rate_hz == pytest.approx(100.0, rel=1e-9)
    assert traj.warnings == ()
    assert np.all(np.isfinite(traj.accel))
    header = (SAMPLES / name).read_text().splitlines()[0]
    assert header == ("time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],"
                      "roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]")


def test_every_sample_is_documented() -> None:
    readme = (SAMPLES / "README.md").read_text()
    for p in SAMPLES.glob("*.csv"):
        assert p.name in DOCUMENTED, p.name
        assert p.name in readme, p.name


def window(traj: Trajectory, t0: float, t1: float) -> np.ndarray:
    return (traj.time >= t0) & (traj.time < t1)


def test_shuttle_has_the_fig6_character() -> None:
    tr = load("shuttle_approach_landing.csv")
    g = tr.accel[:, :3] / G0
    hpg = g[:, 2] + 1.0
    rot = tr.accel[:, 3:] / DEG
    # surge large and sustained (paper: > 0.35 g; here about -0.29 g on the outer glide slope)
    assert np.mean(g[window(tr, 0, 40), 0]) < -0.2
    # heave + g beyond 0.35 g for seconds in the preflare pull-up
    assert np.sum(np.abs(hpg[window(tr, 42, 56)]) > 0.35) * tr.dt > 3.0
    # sway small, its largest values at the touchdowns
    assert np.max(np.abs(g[:, 1])) < 0.05
    td = window(tr, 74.9, 77) | window(tr, 89.9, 92)
    assert np.max(np.abs(g[td, 1])) > 1.5 * np.max(np.abs(g[window(tr, 0, 74.9), 1]))
    # pitch spikes at preflare, main-gear touchdown, derotation and nose-gear touchdown
    for t0, t1 in ((42, 44), (74.9, 76.5), (82, 84), (89.5, 90.5)):
        assert np.max(np.abs(rot[window(tr, t0, t1), 1])) > 2.0, (t0, t1)
    assert np.max(np.abs(rot[window(tr, 0, 40), 1])) < 1.5
    # roll: ~1 deg/s^2 turbulence throughout (RMS 0.7), the largest spike at main-gear touchdown
    air = window(tr, 0, 74.9)
    assert np.sqrt(np.mean(rot[air, 0] ** 2)) == pytest.approx(0.7, rel=0.1)
    assert np.max(np.abs(rot[window(tr, 74.9, 77), 0])) > np.max(np.abs(rot[air, 0]))
    # yaw negligible: inside the 0.1 deg/s^2 canal threshold nearly all the time
    assert np.mean(np.abs(rot[:, 2]) < 0.1) > 0.95
    assert np.max(np.abs(rot[:, 2])) < 0.3


@pytest.mark.parametrize("axis", ["surge", "sway", "heave"])
def test_double_pulse(axis: str) -> None:
    tr = load(f"double_pulse_{axis}.csv")
    j = ("surge", "sway", "heave").index(axis)
    a = tr.accel.copy()
    a[:, 2] += G0
    pulse = a[:, j] / G0
    assert np.max(pulse) == pytest.approx(0.15, abs=1e-9)
    assert np.min(pulse) == pytest.approx(-0.15, abs=1e-9)
    assert np.all(pulse[window(tr, 2.2, 6.0)] == pytest.approx(0.15))
    assert np.all(pulse[window(tr, 6.2, 10.0)] == pytest.approx(-0.15))
    assert np.all(np.abs(pulse[tr.time <= 2.0]) < 1e-8) and np.all(np.abs(pulse[tr.time >= 10.2]) < 1e-8)
    others = np.delete(a, j, axis=1)
    assert np.all(np.abs(others) < 1e-8)


def test_jsbsim_flights_exercise_lateral_and_yaw() -> None:
    c172 = load("c172_roll_rudder.csv")
    b737 = load("b737_crosswind_takeoff.csv")
    f16 = load("f16_roll_pull.csv")
    deg = lambda tr, j: np.max(np.abs(tr.accel[:, j])) / DEG  # noqa: E731
    assert deg(c172, 3) > 20 and deg(c172, 5) > 5          # aileron doublet, rudder kick
    assert np.max(b737.accel[:, 0]) / G0 > 0.25             # take-off thrust
    assert deg(b737, 5) > 0.5 and deg(b737, 3) > 2           # crosswind: yaw and roll
    assert np.min(f16.accel[:, 2]) / G0 < -3.0              # the pull
    assert deg(f16, 3) > 100 and deg(f16, 5) > 5
    for tr in (c172, f16):  # trimmed flight at the start: heave about -1 g
        assert np.mean(tr.accel[:100, 2]) == pytest.approx(-G0, rel=0.05)
