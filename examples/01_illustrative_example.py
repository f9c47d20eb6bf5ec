"""01 — The paper's illustrative example (Bilimoria & Reardon 2015, Figs. 3 and 4).

A double pulse (motioncore.signals.DOUBLE_PULSE: +0.15 g for 4 s from t = 2 s, then -0.15 g for
4 s, 0.2 s ramps) on surge, then on sway, then on heave (A + g); rotational inputs zero;
G = 0.75 and Omega = 0.3 rad/s on all axes; the shipped VMS configuration.

Writes, into examples/output/ (or the folder given as the first argument):
  illustrative_translational.csv  — time, desired and produced surge/sway/heave+g (ft/s^2), Fig. 3
  illustrative_rotational.csv     — time, produced roll/pitch/yaw accelerations (deg/s^2), Fig. 4
  illustrative_example.html       — both figures (plotly, self-contained)

Run: .venv/bin/python examples/01_illustrative_example.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import motioncore as mc
from motioncore.signals import double_pulse_trajectory
from motioncore.units import DEG, FT

COLOURS = {"surge": "blue", "sway": "red", "heave": "green"}


def run() -> dict[str, mc.DriveResult]:
    sim = mc.load_simulator("vms")
    ps = mc.ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")
    return {ax: mc.drive(double_pulse_trajectory(ax), ps, sim) for ax in ("surge", "sway", "heave")}


def main(out_dir: str = "examples/output") -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = run()
    t = res["surge"].time
    trans = [t, res["surge"].desired[:, 0] / FT]
    head = ["time [s]", "desired [ft/s^2]"]
    for j, ax in enumerate(("surge", "sway", "heave")):
        y = res[ax].produced[:, j] + (mc.G0 if ax == "heave" else 0.0)
        trans.append(y / FT)
        head.append(f"{ax if ax != 'heave' else 'heave_plus_g'} produced [ft/s^2]")
    np.savetxt(out / "illustrative_translational.csv", np.column_stack(trans), delimiter=",",
               header=",".join(head), comments="", fmt="%.6g")
    rot = [t]
    rhead = ["time [s]"]
    for ax in ("surge", "sway", "heave"):
        for j, r in enumerate(("roll", "pitch", "yaw")):
            rot.append(res[ax].produced[:, 3 + j] / DEG)
            rhead.append(f"{r} produced, {ax} condition [deg/s^2]")
    np.savetxt(out / "illustrative_rotational.csv", np.column_stack(rot), delimiter=",",
               header=",".join(rhead), comments="", fmt="%.6g")

    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, subplot_titles=(
        "Fig. 3 — translational accelerations (ft/s², heave as A + g)",
        "Fig. 4 — rotational accelerations (deg/s²)"))
    fig.add_trace(go.Scatter(x=t, y=trans[1], name="desired", line={"color": "black"}), 1, 1)
    for j, ax in enumerate(("surge", "sway", "heave")):
        fig.add_trace(go.Scatter(x=t, y=trans[2 + j], name=f"A_{ax}", line={"color": COLOURS[ax]}), 1, 1)
    fig.add_trace(go.Scatter(x=t, y=res["surge"].produced[:, 4] / DEG, name="A_pitch (surge condition)",
                             line={"color": "blue"}), 2, 1)
    fig.add_trace(go.Scatter(x=t, y=res["sway"].produced[:, 3] / DEG, name="A_roll (sway condition)",
                             line={"color": "red"}), 2, 1)
    fig.update_xaxes(title_text="time (s)", row=2, col=1)
    fig.update_layout(height=750, title="Illustrative example: G = 0.75, Ω = 0.3 rad/s, VMS")
    fig.write_html(out / "illustrative_example.html", include_plotlyjs=True)
    for ax in ("surge", "sway", "heave"):
        m = mc.evaluate(res[ax])
        print(f"{ax:5s} condition: E_MC {m.emc:8.3f}  travel {max(m.travel.values()):.2f} of the worst limit")
    return out


if __name__ == "__main__":
    main(*sys.argv[1:2])
