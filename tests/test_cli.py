"""The motiontune command line: each command's main test runs it as a user does (a subprocess,
``process=True``); the others call the same ``main`` in this process (:func:`mt_testutil.run_cli`)."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from mt_testutil import run_cli

SHUTTLE = "sample_trajectories/shuttle_approach_landing.csv"
STANDARD = "sample_trajectories/shuttle_standard.json"


def run(*args: str, cwd: str | None = None, process: bool = False) -> subprocess.CompletedProcess[str]:
    return run_cli(*args, cwd=cwd, process=process)


AXES_ORDER = ("surge", "sway", "heave", "roll", "pitch", "yaw")
AXES = set(AXES_ORDER)
PULSE = "sample_trajectories/double_pulse_surge.csv"


def test_drive_prints_metrics_and_writes_csv(tmp_path: Path) -> None:
    out = tmp_path / "out.csv"
    p = run("drive", SHUTTLE, "--params", STANDARD, "--out", str(out), process=True)
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    # product spec section 5 fields, then the settling tail's and the units under their own names
    assert {"emc", "rms", "travel", "feasible", "travel_tail", "final_offset", "violations", "units",
            "schema_version"} <= set(m)
    for k in ("rms", "travel", "travel_tail", "final_offset"):
        assert set(m[k]) == AXES, k
        assert all(isinstance(v, float) for v in m[k].values()), k
    assert m["feasible"] is True and m["emc"] > 0 and m["violations"] == []
    assert max(m["travel_tail"].values()) <= 1 and max(m["final_offset"].values()) <= m["neutral_tolerance"]
    # paper units by default (as the input CSVs and the dashboard), every quantity labelled
    assert m["units"]["rms"] == {"surge": "ft/s^2", "sway": "ft/s^2", "heave": "ft/s^2", "roll": "deg/s^2",
                                 "pitch": "deg/s^2", "yaw": "deg/s^2"}
    assert "fraction" in m["units"]["travel_tail"] and "fraction" in m["units"]["final_offset"]
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["time [s]", "in_tail [0/1]", "desired_surge [ft/s^2]"] and "cab_pitch [deg]" in header
    assert all(h.endswith("]") for h in header)
    # the run (9501 samples at 100 Hz), then the 30 s settling tail, marked
    assert len(lines) == 1 + 9501 + 3000
    assert lines[9501].split(",")[1] == "0" and lines[9502].split(",")[1] == "1"
    si = tmp_path / "si.csv"
    run("drive", SHUTTLE, "--params", STANDARD, "--out", str(si), "--units", "si")
    assert "desired_surge [m/s^2]" in si.read_text().splitlines()[0]
    a = np.loadtxt(out, delimiter=",", skiprows=1)
    b = np.loadtxt(si, delimiter=",", skiprows=1)
    np.testing.assert_allclose(a[:, 2] * 0.3048, b[:, 2], rtol=1e-8)


def test_drive_pure_filter_and_simulator_file(tmp_path: Path) -> None:
    import motioncore as mc

    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps(mc.load_simulator("hexapod").to_dict()))
    a = json.loads(run("drive", SHUTTLE, "--params", STANDARD, "--simulator", str(sim)).stdout)
    b = json.loads(run("drive", SHUTTLE, "--params", STANDARD, "--simulator", "hexapod", "--pure-filter").stdout)
    assert a["emc"] != b["emc"]


@pytest.mark.parametrize("name", ["hexapod", "hexapod-ffs"])
def test_drive_on_a_hexapod_writes_leg_columns_that_match_the_pose(tmp_path: Path, name: str) -> None:
    import motioncore as mc
    from motioncore import hexapod as hx

    out = tmp_path / "legs.csv"
    m = json.loads(run("drive", "sample_trajectories/b737_crosswind_takeoff.csv", "--params", STANDARD,
                       "--simulator", name, "--out", str(out), "--units", "si").stdout)
    assert "leg1" in m["travel"] and m["legs"]["binding"]["leg"].startswith("leg")
    head = out.read_text().splitlines()[0].split(",")
    assert head[-6:] == [f"leg{i} [m]" for i in range(1, 7)]
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    cab = data[:, [head.index(f"cab_{a} [{'rad' if a in ('roll', 'pitch', 'yaw') else 'm'}]") for a in mc.AXES]]
    # the cab columns are the platform centroid's displacement from neutral and its angles: the legs
    # follow from them with the published geometry alone (centre of rotation at the centroid)
    geo = mc.load_simulator(name).hexapod
    assert geo is not None
    at_centroid = hx.HexapodGeometry(geo.base_joints_m, geo.platform_joints_m, geo.neutral_position_m,
                                     geo.leg_length_limits_m, 1.0, 1.0)
    np.testing.assert_allclose(hx.leg_lengths(at_centroid, cab), data[:, -6:], atol=2e-8)


def test_drive_on_a_hexapod_writes_the_smallest_leg_margin(tmp_path: Path) -> None:
    import motioncore as mc

    out = tmp_path / "legs.csv"
    run("drive", "sample_trajectories/b737_crosswind_takeoff.csv", "--params", STANDARD, "--simulator", "hexapod",
        "--out", str(out))  # paper units: the leg columns stay in metres
    head = out.read_text().splitlines()[0].split(",")
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    legs = data[:, [head.index(f"leg{i} [m]") for i in range(1, 7)]]
    m = data[:, head.index("min leg margin [m]")]
    pct = data[:, head.index("min leg margin [%]")]
    which = data[:, head.index("min margin leg [1-6]")]
    geo = mc.load_simulator("hexapod").hexapod
    assert geo is not None
    lo, hi = geo.leg_length_limits_m
    # independently: the distance of each leg column to the nearer limit, the smallest per row
    dist = np.minimum(legs - lo, hi - legs)
    np.testing.assert_allclose(m, dist.min(axis=1), atol=2e-8)
    np.testing.assert_allclose(pct, 100 * dist.min(axis=1) / (hi - lo), atol=1e-5)
    assert np.array_equal(which, np.argmin(dist, axis=1) + 1)
    assert data[:, head.index("in_tail [0/1]")].max() == 1      # the tail rows carry it too


def test_drive_and_optimize_help_list_the_shipped_simulators() -> None:
    import motioncore as mc

    for cmd in ("drive", "optimize", "omct", "tradeoff", "optimize-batch"):
        text = "".join(run(cmd, "--help").stdout.split())   # no whitespace: immune to argparse's wrapping
        assert f"shippedname({','.join(mc.shipped_simulators())})" in text, cmd
        assert "hexapod-ffs" in text


def test_drive_units_paper_converts_rms_and_sensed_signals_only() -> None:
    si = json.loads(run("drive", PULSE, "--params", STANDARD, "--units", "si").stdout)
    paper = json.loads(run("drive", PULSE, "--params", STANDARD, "--units", "paper").stdout)
    assert paper["units"]["rms"]["surge"] == "ft/s^2" and paper["units"]["rms"]["pitch"] == "deg/s^2"
    assert paper["rms"]["surge"] == pytest.approx(si["rms"]["surge"] / 0.3048, rel=1e-12)
    assert paper["rms"]["pitch"] == pytest.approx(si["rms"]["pitch"] * 180 / math.pi, rel=1e-12)
    # fractions of the limit and E_MC have no unit: the same numbers in both systems
    for k in ("emc", "travel", "travel_tail", "final_offset", "feasible", "violations"):
        assert paper[k] == si[k], k
    assert paper["units"]["travel"] == si["units"]["travel"]
    # the sensed signals too: specific force in ft/s^2, angular rate in deg/s (the error itself has no unit)
    ps, pp = si["perceived"], paper["perceived"]
    assert paper["units"]["perceived"]["rms"]["surge"] == "ft/s^2" and paper["units"]["perceived"]["rms"]["pitch"] == "deg/s"
    assert pp["rms"]["surge"] == pytest.approx(ps["rms"]["surge"] / 0.3048, rel=1e-12)
    assert pp["thresholds"]["pitch"] == pytest.approx(ps["thresholds"]["pitch"] * 180 / math.pi, rel=1e-12)
    assert pp["error"] == ps["error"]


def _strict(text: str) -> dict[str, object]:
    def refuse(c: str) -> None:
        raise AssertionError(f"not strict JSON: {c}")

    return json.loads(text, parse_constant=refuse)  # type: ignore[no-any-return]


def test_drive_without_settling_tail_prints_strict_json(tmp_path: Path) -> None:
    import motioncore as mc

    sim = mc.load_simulator("vms").to_dict()
    sim["settling_tail_s"] = 0
    path = tmp_path / "notail.sim.json"
    path.write_text(json.dumps(sim))
    p = run("drive", PULSE, "--params", STANDARD, "--simulator", str(path))
    assert p.returncode == 0, p.stderr
    m = _strict(p.stdout)
    assert m["settling_tail_s"] == 0 and m["neutral_tolerance"] is None  # no end-of-tail check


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
        (("fidelity", "classify", "--axis", "translation", "--gain", "-0.75", "--omega", "1"),
         "gain = -0.75 is outside (0, 2]"),
        (("fidelity", "classify", "--axis", "rotation", "--gain", "0", "--omega", "1"), "gain = 0 is outside"),
        (("fidelity", "classify", "--axis", "rotation", "--gain", "0.5", "--omega", "25"),
         "omega = 25 rad/s is outside [0, 20]"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--weights", "surge=abc"), "not a number"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--margin", "1.5"), "margin"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--method", "newton"), "--method: invalid choice"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--min-fidelity", "surge=ultra"), "level must be one of"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--min-fidelity", "warp=high"), "unknown axis 'warp'"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--min-fidelity", "surge"), "AXIS=LEVEL"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--per-axis-tolerance", "-0.1"), "per-axis-tolerance"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--per-axis-tolerance", "lots"), "not a number"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--extended"), "unrecognized arguments: --extended"),
        (("optimize", SHUTTLE, "--out", "/tmp/x.json", "--cue-floor", "1.5"), "--cue-floor: cue_floor must be in (0, 1]"),
        (("tradeoff", SHUTTLE, "--start", STANDARD, "--cue-floor", "0"), "--cue-floor: cue_floor must be in (0, 1]"),
        (("optimize-batch", "sample_trajectories", "--out", "/tmp/x", "--cue-floor", "2"), "--cue-floor"),
        (("drive", SHUTTLE, "--params", STANDARD, "--units", "furlongs"), "--units: invalid choice"),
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
    p = run("drive", str(bad), "--params", STANDARD, process=True)   # exit 2 from the process itself
    assert p.returncode == 2 and "row 11" in p.stderr and "column 'surge [ft/s^2]'" in p.stderr


def test_optimize_writes_best_set_and_reports(tmp_path: Path) -> None:
    out = tmp_path / "best.json"
    args = ("optimize", PULSE, "--start", STANDARD, "--margin", "0.85", "--seed", "4", "--generations", "40", "--weights",
            "surge=10,pitch=5", "--out", str(out))
    p = run(*args, process=True)
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    # product spec section 5 fields
    for k in ("emc", "rms", "travel", "feasible", "params", "evaluations", "iterations", "wall_s", "seed", "start"):
        assert k in m, k
    # ... and everything of the optimiser's result
    for k in ("schema_version", "status", "message", "method", "metrics", "start_metrics", "at_bounds", "rules",
              "history", "provenance", "simulator", "units", "travel_tail", "final_offset", "violations"):
        assert k in m, k
    assert m["seed"] == 4 and m["feasible"] and max(m["travel"].values()) <= 0.85 + 1e-9
    assert max(m["travel_tail"].values()) <= 0.85 + 1e-9 and m["violations"] == []
    assert m["status"] in ("converged", "max_iterations") and m["method"] == "global"
    assert m["emc"] <= m["start"]["emc"] and m["start"] == m["start_metrics"]
    assert m["emc"] == m["metrics"]["emc"] and m["rms"] == m["metrics"]["rms"]
    assert isinstance(m["at_bounds"], list) and all(isinstance(a, str) and "." in a for a in m["at_bounds"])
    assert set(m["at_bounds"]) <= set(m["rules"]["parameters"])
    # the default per-axis rule: on exactly when the start set is feasible at this margin; the JSON says why
    rule = m["rules"]["no_worse"]
    assert rule["active"] is m["start"]["feasible"] and rule["reason"].startswith("default")
    if rule["active"]:
        assert set(rule["axes"]) == AXES
        for a in AXES:  # ... and it held
            assert m["rms"][a] <= m["start"]["rms"][a] * (1 + 1e-6) + 1e-12, a
    else:
        assert rule["axes"] == [] and "not feasible" in rule["reason"]
    assert m["rules"]["tune_tilt"] is True and m["rules"]["tune_initial_position"] is False
    # provenance names the command as it was typed
    prov = m["provenance"]
    assert prov["command"] == "motiontune " + " ".join(args)
    assert prov["seed"] == 4 and prov["simulator"] == "vms" and len(prov["trajectory_hash"]) == 16
    assert m["units"]["rms"]["surge"] == "ft/s^2" and m["units"]["wall_s"] == "s"
    # the written set: section 4 form with its tilt, schema_version and provenance
    best = json.loads(out.read_text())
    assert set(best["axes"]) == AXES
    assert set(best["tilt"]) == {"surge", "sway"} and best["tilt"] == m["params"]["tilt"]
    assert best["schema_version"] == m["schema_version"] and best["provenance"] == prov
    assert "best E_MC" in p.stderr  # the progress bar
    # parameters at a bound are a warning line on stderr
    warn = [ln for ln in p.stderr.splitlines() if ln.startswith("warning: at a search bound")]
    assert len(warn) == (1 if m["at_bounds"] else 0)
    if m["at_bounds"]:
        assert all(a in warn[0] for a in m["at_bounds"])
    # the written set reproduces the reported metrics through `drive` (tilt included)
    d = json.loads(run("drive", PULSE, "--params", str(out)).stdout)
    assert d["rms"] == pytest.approx(m["rms"])
    assert d["travel_tail"] == pytest.approx(m["travel_tail"])


def test_optimize_default_per_axis_rule_holds(tmp_path: Path) -> None:
    """At margin 1 the standard set is feasible on the pulse: the rule is on and no axis gets worse."""
    p = run("optimize", PULSE, "--start", STANDARD, "--seed", "1", "--generations", "40", "--out", str(tmp_path / "b.json"))
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert m["start"]["feasible"] is True
    rule = m["rules"]["no_worse"]
    assert rule == {"active": True, "axes": sorted(AXES, key=list(AXES_ORDER).index), "tolerance": 0.0,
                    "reason": rule["reason"]} and "default" in rule["reason"]
    for a in AXES:
        assert m["rms"][a] <= m["start"]["rms"][a] * (1 + 1e-6) + 1e-12, a
    assert "per-axis rule (no worse than the start set): on" in p.stderr


def test_optimize_local_method_and_rules_off(tmp_path: Path) -> None:
    out = tmp_path / "best.json"
    p = run("optimize", PULSE, "--start", STANDARD, "--method", "local", "--no-per-axis", "--per-axis-tolerance",
            "0.1", "--min-fidelity", "surge=medium,pitch=high", "--no-tune-tilt", "--out", str(out))
    assert p.returncode in (0, 1), p.stderr
    m = json.loads(p.stdout)
    assert m["method"] == "local" and m["provenance"]["method"] == "local"
    assert m["status"] in ("converged", "max_iterations", "infeasible")
    rule = m["rules"]["no_worse"]
    assert rule["active"] is False and rule["axes"] == [] and "off" in rule["reason"]
    assert m["rules"]["min_fidelity"] == {"surge": "medium", "pitch": "high"}
    assert "fidelity.surge" in m["rules"]["constraints"] and "no_worse.surge" not in m["rules"]["constraints"]
    assert m["rules"]["tune_tilt"] is False and not any(n.startswith("tilt.") for n in m["rules"]["parameters"])
    assert "tilt" not in m["params"] and "tilt" not in json.loads(out.read_text())
    assert "per-axis rule (no worse than the start set): off" in p.stderr
    assert isinstance(m["at_bounds"], list)


@pytest.mark.slow   # 40 generations of the global search (in the full suite, not --fast)
def test_optimize_initial_position(tmp_path: Path) -> None:
    out = tmp_path / "best.json"
    p = run("optimize", PULSE, "--start", STANDARD, "--tune-initial-position", "--generations", "40", "--out", str(out))
    assert p.returncode in (0, 1), p.stderr
    m = json.loads(p.stdout)
    assert m["rules"]["tune_initial_position"] is True and m["rules"]["tune_tilt"] is True
    assert {"initial_position.surge", "initial_position.sway", "initial_position.heave"} <= set(m["rules"]["parameters"])
    best = json.loads(out.read_text())
    assert set(best["initial_position_m"]) == {"surge", "sway", "heave"} and "tilt" in best
    d = json.loads(run("drive", PULSE, "--params", str(out)).stdout)
    assert d["emc"] == pytest.approx(m["emc"])


@pytest.mark.slow   # 40 generations of the global search (in the full suite, not --fast)
def test_optimize_family_robust_worst_reports_members(tmp_path: Path) -> None:
    """Two members (the surge double pulse and a 1.6x stronger one): one set feasible on both, the
    per-member report in the CLI's units, reproduced member by member through `drive`."""
    import motioncore as mc

    tr = mc.read_trajectory(PULSE)
    acc = tr.accel.copy()
    acc[:, 0] *= 1.6
    strong = tmp_path / "strong.csv"
    mc.write_trajectory(mc.Trajectory(tr.time, acc, name="strong"), strong)
    out = tmp_path / "robust.json"
    # --no-keep-cues: no set keeps half the start set's surge K within the strong member's travel (the
    # subject here is the family report)
    p = run("optimize", PULSE, str(strong), "--robust", "worst", "--margin", "0.85", "--seed", "2", "--generations", "40",
            "--no-keep-cues", "--out", str(out))
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert m["robust"]["mode"] == "worst" and m["feasible"] is True and len(m["members"]) == 2
    assert m["emc"] == pytest.approx(max(x["emc"] for x in m["members"]))
    assert m["provenance"]["trajectories"] == [x["name"] for x in m["members"]]
    for x, path in zip(m["members"], (PULSE, str(strong)), strict=True):
        assert x["feasible"] and max(x["travel"].values()) <= 0.85 + 1e-9 and x["weight"] == 0.5
        d = json.loads(run("drive", path, "--params", str(out)).stdout)   # paper units, as the members'
        assert d["emc"] == pytest.approx(x["emc"], rel=1e-9)
        assert d["rms"] == pytest.approx(x["rms"], rel=1e-9)
        assert d["travel"] == pytest.approx(x["travel"], rel=1e-9)
    assert m["travel"]["surge"] == pytest.approx(max(x["travel"]["surge"] for x in m["members"]))


SWAY = "sample_trajectories/double_pulse_sway.csv"


@pytest.mark.parametrize(("files", "extra", "message"), [
    ((PULSE,), ("--robust", "cvar"), "--robust needs two or more trajectories"),
    ((PULSE, SWAY), ("--cvar-level", "1.5"), "--cvar-level: cvar_level must be in (0, 1)"),
    ((PULSE, SWAY), ("--cvar-level", "0"), "--cvar-level: cvar_level must be in (0, 1)"),
    ((PULSE, SWAY), ("--robust", "median"), "invalid choice"),
    ((PULSE, PULSE), (), "a trajectory is given twice"),
    ((SWAY, "nope.csv"), (), "trajectory nope.csv"),
])
def test_optimize_family_bad_input(files: tuple[str, ...], extra: tuple[str, ...], message: str,
                                   tmp_path: Path) -> None:
    p = run("optimize", *files, *extra, "--out", str(tmp_path / "x.json"))
    assert p.returncode == 2 and message in p.stderr, p.stderr
    assert not (tmp_path / "x.json").exists()


def _walk_parsers(parser: argparse.ArgumentParser, name: str = "motiontune"
                  ) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _walk_parsers(sub, f"{name} {sub_name}")


def test_every_option_has_a_help_line_stating_its_default() -> None:
    """Each option with a value has help; one with a default (not a flag) says what the default is."""
    from server.cli import build_parser

    missing = []
    for cmd, parser in _walk_parsers(build_parser()):
        for a in parser._actions:
            if not a.option_strings or a.help == argparse.SUPPRESS or isinstance(a, argparse._HelpAction):
                continue
            if not a.help:
                missing.append(f"{cmd} {a.option_strings[0]}: no help")
            elif a.nargs != 0 and not a.required and a.default is not None and "default" not in a.help:
                missing.append(f"{cmd} {a.option_strings[0]}: default {a.default!r} not stated")
    assert not missing, missing


# ------------------------------------------------------------------------ omct --amplitudes
def test_omct_amplitudes_file_is_the_input_table(tmp_path: Path) -> None:
    from motioncore.omct import FREQUENCIES_RAD_S, default_amplitude

    deg = math.pi / 180.0
    table = {"1": [10.0 * deg] * 12, "4": [0.02 * 9.80665] * 12}   # SI: rad for test 1, m/s^2 for test 4
    f = tmp_path / "amps.json"
    f.write_text(json.dumps(table))
    p = run("omct", "--params", STANDARD, "--amplitudes", str(f), "--units", "si", process=True)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    t = {x["number"]: x for x in d["tests"]}
    assert t[1]["amplitude"] == pytest.approx(table["1"], rel=1e-12)
    assert t[4]["amplitude"] == pytest.approx(table["4"], rel=1e-12)
    # tests 7 and 9 have no row: the defaults, not test 1's or test 4's table
    assert t[7]["amplitude"] == pytest.approx([default_amplitude(7, w) for w in FREQUENCIES_RAD_S], rel=1e-12)
    assert t[9]["amplitude"] == pytest.approx([default_amplitude(9, w) for w in FREQUENCIES_RAD_S], rel=1e-12)
    # 10 deg of pitch at every frequency drives the pitch acceleration limiter (the defaults do not)
    assert any(t[1]["nonlinear"][8:]) and not any(t[7]["nonlinear"])
    assert any("limiter acceleration pitch" in r for r in t[1]["nonlinear_reasons"][-1])
    # --units paper prints the same table in deg (the file is SI either way)
    p = run("omct", "--params", STANDARD, "--amplitudes", str(f))
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["tests"][0]["amplitude"] == pytest.approx([10.0] * 12, rel=1e-12)


def test_omct_help_documents_amplitudes() -> None:
    p = run("omct", "--help")
    assert p.returncode == 0
    h = " ".join(p.stdout.split())
    assert "--amplitudes FILE" in h and "SI" in h and "m/s^2" in h and "rad for tests 1-3, 7-8" in h
    assert "default: min(1 deg" in h


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ('{"11": [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]}',
         "amplitudes: unknown test number '11'"),
        ('{"pitch": [0.01]}', "amplitudes: unknown test number 'pitch'"),
        ('{"2": [0.01, 0.01]}', "amplitudes.2 must be a list of 12 amplitudes"),
        ('{"2": 0.01}', "amplitudes.2 must be a list of 12 amplitudes"),
        ('{"5": [0.1, 0.1, 0.1, -0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}', "amplitudes.5[3] = -0.1"),
        ('{"5": [0.1, 0.1, 0.1, true, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}', "amplitudes.5[3] = True"),
        ('{"5": [0.1, 0.1, 0.1, "x", 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]}', "m/s^2, at 0.398 rad/s"),
        ("[0.01, 0.02]", "amplitudes must be a JSON object"),
        ("{not json", "invalid JSON"),
        (None, "No such file"),
    ],
)
def test_omct_bad_amplitudes_exit_2_naming_the_field(tmp_path: Path, content: str | None, needle: str) -> None:
    f = tmp_path / "amps.json"
    if content is not None:
        f.write_text(content)
    p = run("omct", "--params", STANDARD, "--amplitudes", str(f))
    assert p.returncode == 2, p.stdout
    assert needle in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""


def test_cue_options_reach_the_optimiser(tmp_path: Path) -> None:
    """--no-keep-cues / --cue-floor on optimize and optimize-batch land in the result's rules and options."""
    p = run("optimize", PULSE, "--start", STANDARD, "--no-keep-cues", "--cue-floor", "0.7", "--population", "8",
            "--generations", "3", "--out", str(tmp_path / "b.json"))
    assert p.returncode in (0, 1), p.stderr
    m = json.loads(p.stdout)
    assert m["rules"]["keep_cues"]["active"] is False and m["rules"]["keep_cues"]["cue_floor"] == 0.7
    assert m["options"]["keep_cues"] is False and m["options"]["population"] == 8
    assert isinstance(m["cues_lost"], list) and set(m["cues"]) == AXES
    if m["cues_lost"]:
        assert "warning: cues lost" in p.stderr and "--no-keep-cues" in p.stderr
    p = run("optimize", PULSE, "--start", STANDARD, "--population", "8", "--generations", "3",
            "--out", str(tmp_path / "c.json"))
    m = json.loads(p.stdout)
    assert m["rules"]["keep_cues"]["active"] is True and m["rules"]["keep_cues"]["cue_floor"] == 0.5
    assert {f"keep_cues.{a}" for a in AXES} <= set(m["rules"]["constraints"])
    src = tmp_path / "in"
    src.mkdir()
    (src / "pulse.csv").write_text(Path(PULSE).read_text(encoding="utf-8"), encoding="utf-8")
    p = run("optimize-batch", str(src), "--out", str(tmp_path / "out"), "--cue-floor", "0.6", "--population", "8",
            "--generations", "2")
    assert p.returncode in (0, 1), p.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))
    assert summary["options"]["cue_floor"] == 0.6 and summary["options"]["keep_cues"] is True
