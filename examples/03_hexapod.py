"""Box versus legs: tuning the small hexapod against its actuators, not against a per-axis box.

For each trajectory, optimise twice with the same defaults (global method, tilt tuned, seed 0, the
paper's illustrative start): once with the per-axis box of the ``hexapod`` simulator (its geometry
removed: every single-axis excursion is a limit, as the old config did) and once in leg space (the
shipped simulator).  Then re-drive both results on the hexapod and report each one's leg use.

Run from the repository root::

    .venv/bin/python examples/03_hexapod.py                  # the B737 take-off (JSBSim), table only
    .venv/bin/python examples/03_hexapod.py --all            # also the other flown samples
    .venv/bin/python examples/03_hexapod.py --plot           # also docs/img/hexapod_box_vs_legs.png
    .venv/bin/python examples/03_hexapod.py --excursions     # the excursion table of docs/hexapod.md

The plot needs matplotlib (not a project dependency), imported only with ``--plot``.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import motioncore as mc  # noqa: E402
from motioncore import hexapod as hx  # noqa: E402
from motioncore.metrics import LEGS  # noqa: E402

SAMPLES = {
    "b737_crosswind_takeoff": "B737 crosswind take-off (JSBSim)",
    "c172_roll_rudder": "C172 roll and rudder (JSBSim)",
    "f16_roll_pull": "F-16 roll and pull (JSBSim)",
    "shuttle_outer_glide_jsbsim": "Shuttle outer glide and preflare (JSBSim)",
}


def compare(name: str, seed: int = 0) -> dict[str, Any]:
    traj = mc.read_trajectory(ROOT / "sample_trajectories" / f"{name}.csv")
    hexa = mc.load_simulator("hexapod")
    box = replace(hexa, hexapod=None, name="hexapod-box")
    out: dict[str, Any] = {"trajectory": name}
    for kind, sim in (("box", box), ("legs", hexa)):
        r = mc.optimize(traj, sim, seed=seed)
        res = mc.drive(traj, r.params, hexa)
        m = mc.evaluate(res)
        assert m.legs is not None
        use = hx.stroke_use(hexa.hexapod, np.vstack([res.leg_length, res.tail_leg_length]))  # type: ignore[arg-type]
        out[kind] = {
            "emc": r.metrics.emc, "feasible_as_tuned": r.feasible, "feasible_in_leg_space": m.feasible,
            "per_axis_travel": {a: m.travel[a] for a in mc.AXES},
            "leg_stroke": max(max(m.legs["stroke"].values()), max(m.legs["stroke_tail"].values())),
            "leg_velocity": max(m.legs["velocity"].values()),
            "leg_acceleration": max(m.legs["acceleration"].values()),
            "binding": m.legs["binding"], "violations": list(m.violations),
            "params": r.params.to_dict(),
            "_time": np.r_[res.time, res.tail_time], "_use": use, "_t_end": float(res.time[-1]),
            "_position": np.vstack([res.position, res.tail_position]),
        }
    return out


def table(rows: list[dict[str, Any]]) -> str:
    head = ("| trajectory | tuned against | E_MC | max per-axis travel (box) | max leg stroke use | leg rate / limit "
            "| leg accel / limit | binding leg | feasible on the legs |\n|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for row in rows:
        for kind in ("box", "legs"):
            d = row[kind]
            b = d["binding"]
            ax = max(d["per_axis_travel"], key=lambda a: d["per_axis_travel"][a])
            lines.append(f"| {SAMPLES.get(row['trajectory'], row['trajectory'])} | {kind} | {d['emc']:.3f} "
                         f"| {d['per_axis_travel'][ax]:.3f} ({ax}) | {d['leg_stroke']:.3f} | {d['leg_velocity']:.3f} "
                         f"| {d['leg_acceleration']:.3f} | {b['leg']} {b['quantity']} at {b['time_s']:.2f} s "
                         f"| {'yes' if d['feasible_in_leg_space'] else 'no'} |")
    return "\n".join(lines)


def plot(row: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    box, legs = row["box"], row["legs"]
    fig, axes = plt.subplots(3, 1, figsize=(9.5, 9.0), sharex=True, constrained_layout=True)
    lim = mc.load_simulator("hexapod").position_limits()
    for ax, d, title in ((axes[0], box, "tuned against the per-axis box"), (axes[1], legs, "tuned in leg space")):
        for i, leg in enumerate(LEGS):
            ax.plot(d["_time"], d["_use"][:, i], lw=1.1, label=leg)
        ax.axhline(1.0, color="k", ls="--", lw=1)
        ax.axvspan(d["_t_end"], d["_time"][-1], color="0.92", zorder=0)
        ax.set_ylabel("leg stroke use\n(1 = end stop)")
        ax.set_title(f"{SAMPLES[row['trajectory']]}, small hexapod: {title} "
                     f"(E_MC {d['emc']:.2f}, max stroke use {d['leg_stroke']:.2f})", fontsize=10)
        ax.set_ylim(0, max(1.5, float(np.max(box["_use"])) * 1.05))
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=6, fontsize=8, loc="upper left")
    axes[0].text(box["_t_end"] + 0.5, 1.3, "settling tail (rest)", fontsize=8, color="0.4")
    for a, j in (("surge", 0), ("heave", 2), ("pitch", 4)):
        axes[2].plot(box["_time"], np.abs(box["_position"][:, j]) / lim[j], lw=1.1, label=f"|{a}| / single-axis limit")
    axes[2].axhline(1.0, color="k", ls="--", lw=1)
    axes[2].set_ylabel("box set: per-axis\ntravel / limit")
    axes[2].set_xlabel("time, s")
    axes[2].set_title("the box set's per-axis travel: every axis within its single-axis limit", fontsize=10)
    axes[2].set_ylim(0, 1.15)
    axes[2].legend(fontsize=8, loc="upper right")
    axes[2].grid(alpha=0.3)
    fig.savefig(path, dpi=110)


# the vendor-class single-axis excursions of domain section 9.3 (6DOF2000E class): [negative, positive]
VENDOR_CLASS = {"surge": (0.241, 0.259), "sway": (0.259, 0.259), "heave": (0.178, 0.178),
                "roll": (21.0, 21.0), "pitch": (22.0, 22.0), "yaw": (22.0, 22.0)}   # m, deg


def excursion_table() -> str:
    """The markdown table of docs/hexapod.md ('Shipped'): the shipped ``hexapod``'s single-axis
    excursions (motioncore.hexapod.single_axis_excursions) against the vendor class, and the worst
    relative error per axis."""
    geo = mc.load_simulator("hexapod").hexapod
    assert geo is not None
    ex = hx.single_axis_excursions(geo)
    lines = ["| axis | vendor class (§9.3) | this geometry (−/+) | worst error |", "|---|---|---|---|"]
    for i, axis in enumerate(mc.AXES):
        rot = i >= 3
        got = np.degrees(ex[i]) if rot else ex[i]
        ref = np.array(VENDOR_CLASS[axis])
        err = float(np.max(np.abs(got - ref) / ref)) * 100
        u, f = ("°", "{:.1f}") if rot else (" m", "{:.3f}")
        vendor = (f"±{f.format(ref[0])}{u}" if ref[0] == ref[1]
                  else f"−{f.format(ref[0])} / +{f.format(ref[1])}{u}")
        if abs(got[0] - got[1]) < 0.5 * 10 ** (-1 if rot else -3):
            mine = f"±{f.format(got[0])}{u}"
        elif axis == "heave":   # z down: negative heave is up
            mine = f"−{f.format(got[0])} (up) / +{f.format(got[1])} (down){u}"
        else:
            mine = f"−{f.format(got[0])} / +{f.format(got[1])}{u}"
        lines.append(f"| {axis} | {vendor} | {mine} | {err:.1f} % |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="also the other flown samples")
    ap.add_argument("--plot", action="store_true", help="write docs/img/hexapod_box_vs_legs.png (needs matplotlib)")
    ap.add_argument("--json", default=None, help="write the figures (no histories) to this JSON")
    ap.add_argument("--write-sets", action="store_true",
                    help="write the first trajectory's two optimised sets to sample_trajectories/"
                         "<name>_hexapod_{box,legs}.json (checked by tests/test_hexapod.py)")
    ap.add_argument("--excursions", action="store_true",
                    help="print only the single-axis excursion table of docs/hexapod.md (no optimisation)")
    args = ap.parse_args(argv)
    if args.excursions:
        print(excursion_table())
        return []
    names = list(SAMPLES) if args.all else ["b737_crosswind_takeoff"]
    rows = [compare(n) for n in names]
    print(table(rows))
    if args.json:
        clean = [{k: ({kk: vv for kk, vv in v.items() if not kk.startswith("_")} if isinstance(v, dict) else v)
                  for k, v in row.items()} for row in rows]
        Path(args.json).write_text(json.dumps(clean, indent=1) + "\n")
    if args.write_sets:
        for kind in ("box", "legs"):
            d = dict(rows[0][kind]["params"], name=f"{rows[0]['trajectory']}-hexapod-{kind}")
            d["notes"] = (f"examples/03_hexapod.py: optimised on the small hexapod against its "
                          f"{'per-axis box' if kind == 'box' else 'legs'} (seed 0, defaults)")
            path = ROOT / "sample_trajectories" / f"{rows[0]['trajectory']}_hexapod_{kind}.json"
            path.write_text(json.dumps(d, indent=1) + "\n")
            print(f"wrote {path}")
    if args.plot:
        path = ROOT / "docs" / "img" / "hexapod_box_vs_legs.png"
        plot(rows[0], path)
        print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
