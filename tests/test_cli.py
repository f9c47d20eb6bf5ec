"""The motiontune command line, run as a user runs it (a subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SHUTTLE = "sample_trajectories/shuttle_approach_landing.csv"
STANDARD = "sample_trajectories/shuttle_standard.json"


def run(*args: str, cwd: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "server.cli", *args], capture_output=True, text=True, timeout=120,
                          cwd=cwd)


def test_drive_prints_metrics_and_writes_csv(tmp_path: Path) -> None:
    out = tmp_path / "out.csv"
    p = run("drive", SHUTTLE, "--params", STANDARD, "--out", str(out))
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert set(m) == {"emc", "rms", "travel", "feasible"}
    assert set(m["rms"]) == {"surge", "sway", "heave", "roll", "pitch", "yaw"}
    assert m["feasible"] is True and m["emc"] > 0
    header = out.read_text().splitlines()[0]
    assert header.startswith("time [s],desired_surge [m/s^2]") and "cab_pitch [rad]" in header
    assert len(out.read_text().splitlines()) == 9501 + 1


def test_drive_pure_filter_and_simulator_file(tmp_path: Path) -> None:
    import motioncore as mc

    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps(mc.load_simulator("hexapod").to_dict()))
    a = json.loads(run("drive", SHUTTLE, "--params", STANDARD, "--simulator", str(sim)).stdout)
    b = json.loads(run("drive", SHUTTLE, "--params", STANDARD, "--simulator", "hexapod", "--pure-filter").stdout)
    assert a["emc"] != b["emc"]


def test_fidelity_commands() -> None:
    p = run("fidelity", "boundary", "--axis", "translation", "--level", "high", "--omega", "0.3")
    assert json.loads(p.stdout) == pytest.approx(0.719, abs=1e-3)
    p = run("fidelity", "boundary", "--axis", "rotation", "--level", "medium", "--omega", "1.0")
    assert p.stdout.strip() == "null"
    p = run("fidelity", "classify", "--axis", "rotation", "--gain", "0.75", "--omega", "0.3")
    assert json.loads(p.stdout) == "high"


@pytest.mark.parametrize(
    "args,needle",
    [
        (("drive", "missing.csv", "--params", STANDARD), "cannot read"),
        (("drive", SHUTTLE, "--params", "pyproject.toml"), "not valid JSON"),
        (("drive", SHUTTLE, "--params", STANDARD, "--simulator", "nosuchsim"), "unknown simulator"),
        (("fidelity", "classify", "--axis", "translation", "--gain", "x", "--omega", "1"), "not a number"),
        (("fidelity", "boundary", "--axis", "translation", "--level", "high", "--omega", "-2"), "omega"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--weights", "surge=abc"), "not a number"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--margin", "1.5"), "margin"),
        (("nosuchcommand",), "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(args: tuple[str, ...], needle: str) -> None:
    p = run(*args)
    assert p.returncode == 2
    assert needle in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "Traceback" not in p.stderr


def test_bad_csv_message_names_row_and_column(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    lines = Path(SHUTTLE).read_text().splitlines()[:400]
    lines[10] = lines[10].replace(",", ",oops", 1)
    bad.write_text("\n".join(lines))
    p = run("drive", str(bad), "--params", STANDARD)
    assert p.returncode == 2 and "row 11" in p.stderr and "column 'surge [ft/s^2]'" in p.stderr


def test_optimize_writes_best_set_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "best.json"
    p = run("optimize", "sample_trajectories/double_pulse_surge.csv", "--start", STANDARD, "--margin", "0.85",
            "--seed", "4", "--weights", "surge=10,pitch=5", "--out", str(out))
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    for k in ("emc", "rms", "travel", "feasible", "params", "evaluations", "iterations", "wall_s", "seed", "start"):
        assert k in m
    assert m["seed"] == 4 and m["feasible"] and max(m["travel"].values()) <= 0.85 + 1e-9
    assert m["emc"] <= m["start"]["emc"]
    best = json.loads(out.read_text())
    assert set(best["axes"]) == {"surge", "sway", "heave", "roll", "pitch", "yaw"}
    assert "best E_MC" in p.stderr  # the progress bar
    # the written set reproduces the reported metrics through `drive`
    d = json.loads(run("drive", "sample_trajectories/double_pulse_surge.csv", "--params", str(out)).stdout)
    assert d["rms"] == pytest.approx(m["rms"])
