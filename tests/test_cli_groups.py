"""``motiontune group ...`` and ``motiontune optimize --group`` on a real store file; the held-out report
checked against ``motiontune drive``.  The group commands' main test runs them as a user does
(subprocesses); the others call the same ``main`` in this process (:func:`mt_testutil.run_cli`)."""

from __future__ import annotations

import json
import sqlite3
import subprocess
from pathlib import Path

import pytest
from mt_testutil import run_cli

import motioncore as mc

FAMILY = Path(__file__).resolve().parent / "data" / "families" / "test_pulses"
A, B, C = (str(FAMILY / f"pulse_{k}.csv") for k in "abc")



def run(*args: str, process: bool = False) -> subprocess.CompletedProcess[str]:
    return run_cli(*args, process=process)


def n_trajectories(data: Path) -> int:
    with sqlite3.connect(data / "motiontune.sqlite3") as con:
        return int(con.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0])


def test_group_create_list_show_delete(tmp_path: Path) -> None:
    data = tmp_path / "data"
    p = run("group", "list", "--data-dir", str(data))
    assert p.returncode == 2 and "no motiontune store" in p.stderr and not data.exists()
    p = run("group", "create", "pulses", A, B, "--held-out", C, "--description", "three", "--data-dir", str(data),
            process=True)
    assert p.returncode == 0, p.stderr
    g = json.loads(p.stdout)
    assert g["name"] == "pulses" and g["description"] == "three"
    assert [(m["filename"], m["held_out"]) for m in g["members"]] == [
        ("pulse_a.csv", False), ("pulse_b.csv", False), ("pulse_c.csv", True)]
    lines = run("group", "list", "--data-dir", str(data)).stdout.splitlines()
    assert [json.loads(x)["name"] for x in lines] == ["pulses"] and json.loads(lines[0])["n_held_out"] == 1
    shown = json.loads(run("group", "show", "pulses", "--data-dir", str(data)).stdout)
    assert shown["members"] == g["members"]
    assert n_trajectories(data) == 3
    # refusals: one line, exit 2, nothing stored (a bad CSV among good ones stores none of them)
    for args, text in [(("pulses", A), "a group named 'pulses' already exists"),
                       (("bad", A, str(FAMILY / "family.json")), "family.json"),
                       (("bad", "--held-out", A), "at least one member must not be held out"),
                       (("bad",), "give the member CSVs")]:
        p = run("group", "create", *args, "--data-dir", str(data))
        assert p.returncode == 2 and text in p.stderr and len(p.stderr.strip().splitlines()) == 1, (args, p.stderr)
    assert n_trajectories(data) == 3
    p = run("group", "show", "nope", "--data-dir", str(data))
    assert p.returncode == 2 and "group 'nope' not found" in p.stderr
    p = run("group", "delete", "pulses", "--data-dir", str(data))
    assert p.returncode == 0 and json.loads(p.stdout)["trajectories_deleted"] == []
    assert run("group", "list", "--data-dir", str(data)).stdout == "" and n_trajectories(data) == 3
    run("group", "create", "again", A, "--data-dir", str(data))
    p = run("group", "delete", "again", "--with-trajectories", "--data-dir", str(data))
    assert p.returncode == 0 and len(json.loads(p.stdout)["trajectories_deleted"]) == 1
    assert n_trajectories(data) == 3  # the new upload of A went; the three earlier ones stay


def test_optimize_group_refuses_bad_input(tmp_path: Path) -> None:
    out = str(tmp_path / "o.json")
    p = run("optimize", "--out", out)
    assert p.returncode == 2 and "--group" in p.stderr
    p = run("optimize", A, "--group", "x", "--out", out)
    assert p.returncode == 2 and "not both" in p.stderr
    p = run("optimize", "--group", "x", "--data-dir", str(tmp_path / "none"), "--out", out)
    assert p.returncode == 2 and "no motiontune store" in p.stderr


@pytest.mark.slow   # a robust optimisation of three members in a subprocess (full suite, not --fast)
def test_optimize_group_reports_every_member_and_the_held_out(tmp_path: Path) -> None:
    data = tmp_path / "data"
    assert run("group", "create", "pulses", A, B, "--held-out", C, "--data-dir", str(data)).returncode == 0
    out = tmp_path / "robust.json"
    p = run("optimize", "--group", "pulses", "--data-dir", str(data), "--margin", "0.9", "--out", str(out),
            "--units", "si", process=True)
    assert p.returncode in (0, 1), p.stderr
    res = json.loads(p.stdout)
    assert res["group"]["name"] == "pulses"
    assert [m["name"] for m in res["members"]] == ["pulse_a", "pulse_b"]  # the tuning members only
    assert res["robust"]["mode"] == "mean"
    (held,) = res["held_out"]
    assert held["name"] == "pulse_c" and held["held_out"] is True
    # the held-out figures are what `motiontune drive` gives for the result on that member
    d = run("drive", C, "--params", str(out), "--units", "si")
    assert d.returncode == 0, d.stderr
    dm = json.loads(d.stdout)
    assert held["emc"] == pytest.approx(dm["emc"], rel=1e-9)
    for a in mc.AXES:
        assert held["rms"][a] == pytest.approx(dm["rms"][a], rel=1e-9, abs=1e-12)
        assert held["travel"][a] == pytest.approx(dm["travel"][a], rel=1e-9, abs=1e-12)
    held_feasible = max([*dm["travel"].values(), *dm["travel_tail"].values()]) <= 0.9 + 1e-12
    assert res["held_out_feasible"] == held["feasible"]
    # and judged at the simulator's real limits (margin 1.0), whatever the tuning margin
    # (what `motiontune drive` says of the result on that member, at margin 1.0)
    assert held["feasible_at_limits"] == dm["feasible"]
    assert res["held_out_within_limits"] == held["feasible_at_limits"]
    assert p.returncode == (0 if res["feasible"] and held["feasible"] else 1)
    if held["feasible"]:
        assert held_feasible


def test_member_report_judges_the_real_limits_apart_from_the_margin() -> None:
    """A member past a tuning margin below 1 but inside the simulator's limits: feasible at the margin
    is False, feasible_at_limits True (the same as evaluate at margin 1.0)."""
    from motioncore.reports import member_report

    traj = mc.read_trajectory("sample_trajectories/double_pulse_surge.csv")
    params = mc.load_parameter_set("sample_trajectories/shuttle_standard.json")
    sim = mc.load_simulator("vms")
    r = member_report(traj, params, sim, None, 0.3)
    assert 0.3 < r["max_travel"] < 1.0
    assert r["feasible"] is False
    assert r["feasible_at_limits"] is mc.evaluate(mc.drive(traj, params, sim), None, 1.0).feasible is True
