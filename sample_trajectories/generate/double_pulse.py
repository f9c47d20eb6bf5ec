"""The paper's illustrative double-pulse conditions #1-#3 (Bilimoria & Reardon 2015, Fig. 3).

Run from the repository root::

    python sample_trajectories/generate/double_pulse.py

writes ``double_pulse_surge.csv``, ``double_pulse_sway.csv`` and ``double_pulse_heave.csv``.

The pulse (the paper gives no numbers, so this is our choice): +0.15 g for 4 s, then -0.15 g
for 4 s, starting at t = 2 s; every edge is a 0.2 s C2 (quintic) ramp that starts at its nominal
edge time (2, 6 and 10 s); 30 s long, 100 Hz.  All
other channels zero; in the heave file the pulse is A_heave + g, so heave = -g + pulse.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from motioncore.trajectory import Trajectory, write_trajectory  # noqa: E402
from motioncore.units import G0  # noqa: E402

AMPLITUDE_G = 0.15
T_START, T_HALF, RAMP_S, DURATION_S, RATE_HZ = 2.0, 4.0, 0.2, 30.0, 100.0


def step(t: np.ndarray, t0: float) -> np.ndarray:
    x = np.clip((t - t0) / RAMP_S, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def pulse(t: np.ndarray) -> np.ndarray:
    """Double pulse in m/s^2: +A from T_START, -A from T_START + T_HALF, 0 after T_START + 2 T_HALF."""
    a = AMPLITUDE_G * G0
    return a * (step(t, T_START) - 2.0 * step(t, T_START + T_HALF) + step(t, T_START + 2 * T_HALF))


def main() -> None:
    t = np.round(np.arange(int(DURATION_S * RATE_HZ) + 1) / RATE_HZ, 10)
    for j, axis in enumerate(("surge", "sway", "heave")):
        accel = np.zeros((t.size, 6))
        accel[:, 2] = -G0
        accel[:, j] += pulse(t)
        out = ROOT / "sample_trajectories" / f"double_pulse_{axis}.csv"
        write_trajectory(Trajectory(t, accel, f"double_pulse_{axis}"), out)
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
