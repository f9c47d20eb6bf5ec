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
