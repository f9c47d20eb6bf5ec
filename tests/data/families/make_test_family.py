"""Writes tests/data/families/test_pulses/: a 3-member test family (family.json manifest + CSVs).

A surge doublet (3 s forward, 3 s back) at three amplitudes; the middle one is held out (a robust set
tuned on the other two should fit it; a set tuned on the smallest alone need not).  Run from the repository root: ``python tests/data/families/make_test_family.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import motioncore as mc
from motioncore.trajectory import write_trajectory
from motioncore.units import FT

HERE = Path(__file__).resolve().parent / "test_pulses"
MEMBERS = [("pulse_a.csv", 1.0, False, 1), ("pulse_b.csv", 2.0, False, 2), ("pulse_c.csv", 1.5, True, 3)]


def main() -> None:
    HERE.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, 12.0, 0.02)
    for fname, amp_ft, _held, _seed in MEMBERS:
        a = np.zeros((t.size, 6))
        a[:, 2] = -mc.G0
        a[:, 0] = amp_ft * FT * ((t >= 1.0) & (t < 4.0)) - amp_ft * FT * ((t >= 4.0) & (t < 7.0))
        write_trajectory(mc.Trajectory(t, a, fname.removesuffix(".csv")), HERE / fname)
    manifest = {"name": "test pulses", "description": "tests only: a surge doublet at three amplitudes (1, 2 ft/s^2 tuned; 1.5 held out)",
                "members": [{"file": f, "held_out": h, "seed": s, "varies": f"surge amplitude {amp} ft/s^2"}
                            for f, amp, h, s in MEMBERS]}
    (HERE / "family.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
