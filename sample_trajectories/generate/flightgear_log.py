"""Write tests/data/flightgear_log.csv: a small FlightGear-style log with known analytic signals.

Run from the repository root::

    python sample_trajectories/generate/flightgear_log.py

Columns ``Time,Acceleration_X,Acceleration_Y,Acceleration_Z,Roll_rate,Pitch_rate,Yaw_rate,Flaps``
at 50 Hz for 6 s: accelerations in ft/s^2 without units in the header (the importer infers
ft/s^2 from the 1-g level of heave), rates in deg/s, and the messes of a real log: the first
row written three times, a fourth row at the same time with different values (a logger
catching up at start-up), and an empty ``Flaps`` column.

Analytic signals (t in s): Roll_rate = 10 sin(pi t) deg/s, so roll acceleration = 10 pi cos(pi t)
deg/s^2; Pitch_rate = 2 + 0.5 t deg/s (pitch acceleration 0.5 deg/s^2); Yaw_rate = 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    t = np.arange(301) / 50.0
    ax = 2.0 + 0.5 * np.sin(0.7 * t)
    ay = 0.3 * np.sin(1.3 * t)
    az = -32.174 + 1.5 * np.cos(0.9 * t)
    roll = 10.0 * np.sin(np.pi * t)
    pitch = 2.0 + 0.5 * t
    yaw = np.zeros_like(t)
    lines = ["Time,Acceleration_X,Acceleration_Y,Acceleration_Z,Roll_rate,Pitch_rate,Yaw_rate,Flaps"]
    rows = [f"{t[i]:.2f},{ax[i]:.5f},{ay[i]:.5f},{az[i]:.5f},{roll[i]:.5f},{pitch[i]:.5f},{yaw[i]:.5f},"
            for i in range(t.size)]
    lines += [rows[0], rows[0], rows[0], f"{t[0]:.2f},0.00000,0.00000,-31.00000,0.00000,0.00000,0.00000,"]
    lines += rows[1:]
    out = ROOT / "tests" / "data" / "flightgear_log.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
