"""Print the channel characteristics of the sample trajectories (the numbers quoted in the README).

Run from the repository root::

    python sample_trajectories/generate/stats.py              # all sample files, markdown tables

Translational channels are shown in g with heave as A_heave + g (0 at rest, as the paper
plots it); rotational channels in deg/s^2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from motioncore.trajectory import Trajectory, read_trajectory  # noqa: E402
from motioncore.units import DEG, G0  # noqa: E402

LABELS = ("surge [g]", "sway [g]", "heave+g [g]", "roll [deg/s^2]", "pitch [deg/s^2]", "yaw [deg/s^2]")

#: Shuttle phases (s): outer glide slope, preflare pull-up (13 s from the 1,900 ft crossing at
#: 45.4 s, see generate/shuttle.py), inner glide slope + final flare, main gear on the ground
#: (incl. derotation), after nose-gear touchdown
SHUTTLE_PHASES = ((0.0, 40.0), (45.4, 58.4), (58.4, 74.9), (74.9, 89.9), (89.9, 95.0))


def display(traj: Trajectory) -> np.ndarray:
    """(N, 6) in the paper's display: g with heave + g, deg/s^2."""
    a = traj.accel.copy()
    a[:, 2] += G0
    a[:, :3] /= G0
    a[:, 3:] /= DEG
    return a


def overall_table(paths: list[Path]) -> str:
    out = ["| file | duration [s] | rate [Hz] | " + " | ".join(f"{lab} mean / peak" for lab in LABELS) + " |",
           "|---|---|---|" + "---|" * 6]
    for p in paths:
        tr = read_trajectory(p)
        a = display(tr)
        cells = [f"{np.mean(a[:, j]):+.3f} / {a[np.argmax(np.abs(a[:, j])), j]:+.3f}" for j in range(6)]
        out.append(f"| {p.name} | {tr.duration_s:g} | {tr.rate_hz:.6g} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def shuttle_table(path: Path) -> str:
    tr = read_trajectory(path)
    a = display(tr)
    out = ["| channel | " + " | ".join(f"{t0:g}-{t1:g} s mean / peak" for t0, t1 in SHUTTLE_PHASES)
           + " | RMS 0-75 s |", "|---|" + "---|" * (len(SHUTTLE_PHASES) + 1)]
    air = tr.time < 74.9
    for j, lab in enumerate(LABELS):
        cells = []
        for t0, t1 in SHUTTLE_PHASES:
            m = (tr.time >= t0) & (tr.time < t1)
            seg = a[m, j]
            cells.append(f"{np.mean(seg):+.3f} / {seg[np.argmax(np.abs(seg))]:+.3f}")
        rms = float(np.sqrt(np.mean(a[air, j] ** 2)))
        out.append(f"| {lab} | " + " | ".join(cells) + f" | {rms:.3f} |")
    h = a[:, 2]
    sustained = _longest_run(tr.time, np.abs(h) > 0.35)
    s_run = _longest_run(tr.time, np.abs(a[:, 0]) > 0.35)
    out.append("")
    out.append(f"longest stretch with |heave+g| > 0.35 g: {sustained:.2f} s; with |surge| > 0.35 g: {s_run:.2f} s; "
               f"yaw within the 0.1 deg/s^2 threshold {100 * np.mean(np.abs(a[:, 5]) < 0.1):.0f} % of the time")
    return "\n".join(out)


def _longest_run(t: np.ndarray, mask: np.ndarray) -> float:
    best = run = 0
    for v in mask:
        run = run + 1 if v else 0
        best = max(best, run)
    return best * float(t[1] - t[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path)
    args = ap.parse_args()
    paths = args.files or sorted((ROOT / "sample_trajectories").glob("*.csv"))
    print(overall_table(paths))
    shuttle = [p for p in paths if p.name == "shuttle_approach_landing.csv"]  # the JSBSim glide: shuttle_compare.py
    for p in shuttle:
        print(f"\n{p.name} by phase:\n")
        print(shuttle_table(p))


if __name__ == "__main__":
    main()
