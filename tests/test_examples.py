"""The examples are code that runs."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np


def test_illustrative_example_writes_figure_data(tmp_path: Path) -> None:
    mod = runpy.run_path("examples/01_illustrative_example.py")
    out = mod["main"](str(tmp_path))
    data = np.loadtxt(out / "illustrative_translational.csv", delimiter=",", skiprows=1)
    assert data.shape[1] == 5 and data.shape[0] == 3001
    # desired pulse peak 0.15 g in ft/s^2; produced surge never above G * desired
    assert abs(np.max(data[:, 1]) - 0.15 * 32.174) < 0.01
    assert np.max(data[:, 2]) <= 0.75 * np.max(data[:, 1]) + 1e-6
    assert (out / "illustrative_example.html").stat().st_size > 100_000


def test_robust_example_quick_writes_doc_that_matches_redriven_numbers(tmp_path: Path) -> None:
    """examples/03_robust.py --quick (a tiny search): the page is written, and the per-member figures it
    reports are those of driving the reported set on the member again."""
    import motioncore as mc

    mod = runpy.run_path("examples/03_robust.py")
    out, js = tmp_path / "robust.md", tmp_path / "robust.json"
    data = mod["main"](["--quick", "--out", str(out), "--json", str(js)])
    text = out.read_text()
    assert "Quick mode" in text and "## The paper's 85 % rule" in text and "h02_held_out_late_gentle" in text
    labels = [r["set"] for r in data["results"]]
    assert labels == ["single", "single at 85 %", "robust mean", "robust worst", "robust cvar 0.8",
                      "robust mean at 90 %"]
    assert "Robust tuning and a margin do different jobs" in text
    sim = mc.load_simulator("vms")
    res = data["results"][2]
    row = res["members"][-1]
    assert row["held_out"] and row["member"] == "h02_held_out_late_gentle"
    tr = mc.read_trajectory("sample_trajectories/families/shuttle_approach/h02_held_out_late_gentle.csv")
    m = mc.evaluate(mc.drive(tr, mc.ParameterSet.from_dict(res["params"]), sim), None, 1.0)
    assert m.emc == row["emc"] and m.feasible == row["feasible"]
    assert max(m.travel.values()) == row["travel"]
