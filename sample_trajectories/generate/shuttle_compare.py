"""Compare the JSBSim-flown Shuttle glide and preflare with the synthesised profile over 0-55 s.

Run from the repository root::

    python sample_trajectories/generate/shuttle_compare.py            # the markdown table (numpy only)
    python sample_trajectories/generate/shuttle_compare.py --plot     # also sample_trajectories/shuttle_jsbsim_comparison.png

The plot needs matplotlib (``pip install matplotlib``; not a project dependency), imported only
when ``--plot`` is given.  Inputs are the committed CSVs ``shuttle_outer_glide_jsbsim.csv`` and
``shuttle_approach_landing.csv``, plus the synthesised profile without its turbulence
(``generate/shuttle.py``'s ``synthesise(turbulence=False)``), because the JSBSim flight is in still
air apart from the steady headwind.  Channels: surge and heave (as A_heave + g) in g, pitch
acceleration in deg/s^2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import shuttle as synth  # noqa: E402

from motioncore.trajectory import Trajectory, read_trajectory  # noqa: E402
from motioncore.units import DEG, G0  # noqa: E402

SAMPLES = ROOT / "sample_trajectories"
T_END = 55.0
T_PULL_UP = 45.36
#: (label, t0, t1): the glide, the preflare window as briefed, the pull-up itself
PHASES = (("glide 0-40 s", 0.0, 40.0), ("preflare 42-55 s", 42.0, 55.0), ("pull-up 45.4-55 s", T_PULL_UP, 55.0))
CHANNELS = (("surge [g]", 0), ("heave+g [g]", 1), ("pitch [deg/s^2]", 2))


def display(traj: Trajectory) -> np.ndarray:
    """(N, 3): surge g, heave + g in g, pitch acceleration deg/s^2, on 0-55 s."""
    m = traj.time <= T_END + 1e-9
    a = traj.accel[m]
    return np.column_stack([a[:, 0] / G0, (a[:, 2] + G0) / G0, a[:, 4] / DEG])


def sources() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    flown = read_trajectory(SAMPLES / "shuttle_outer_glide_jsbsim.csv")
    csv = read_trajectory(SAMPLES / "shuttle_approach_landing.csv")
    smooth, _ = synth.synthesise(turbulence=False)
    t = flown.time
    out = {"JSBSim (flown)": display(flown), "synthesised (CSV)": display(csv),
           "synthesised, no turbulence": display(smooth)}
    n = {v.shape[0] for v in out.values()}
    if n != {t.size}:
        raise RuntimeError(f"sample counts differ: {n}")
    return t, out


def _peak(x: np.ndarray) -> float:
    return float(x[np.argmax(np.abs(x))])


def table(t: np.ndarray, data: dict[str, np.ndarray]) -> str:
    ref = data["JSBSim (flown)"]
    head = ("| channel | source | " + " | ".join(f"{lab} mean / peak" for lab, _, _ in PHASES)
            + " | RMS diff. from JSBSim " + " / ".join(f"{t0:g}-{t1:g}" for _, t0, t1 in PHASES) + " / 0-55 s |")
    lines = [head, "|---|---|" + "---|" * (len(PHASES) + 1)]
    for name, j in CHANNELS:
        for src, a in data.items():
            cells = []
            for _, t0, t1 in PHASES:
                m = (t >= t0) & (t < t1)
                cells.append(f"{np.mean(a[m, j]):+.3f} / {_peak(a[m, j]):+.3f}")
            if src == "JSBSim (flown)":
                diff = "-"
            else:
                rms = [float(np.sqrt(np.mean((a[m, j] - ref[m, j]) ** 2)))
                       for m in [(t >= t0) & (t < t1) for _, t0, t1 in PHASES] + [t <= T_END]]
                diff = " / ".join(f"{r:.3f}" for r in rms)
            lines.append(f"| {name} | {src} | " + " | ".join(cells) + f" | {diff} |")
    return "\n".join(lines)


def plot(t: np.ndarray, data: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib  # lazily: only the plot needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {"JSBSim (flown)": {"color": "C0", "lw": 1.6},
             "synthesised (CSV)": {"color": "0.65", "lw": 0.8},
             "synthesised, no turbulence": {"color": "C3", "lw": 1.2, "ls": "--"}}
    fig, axes = plt.subplots(3, 1, figsize=(9.0, 8.0), sharex=True, constrained_layout=True)
    for ax, (name, j) in zip(axes, CHANNELS, strict=True):
        for src in ("synthesised (CSV)", "synthesised, no turbulence", "JSBSim (flown)"):
            ax.plot(t, data[src][:, j], label=src, **style[src])
        for x in (40.0, 42.0):
            ax.axvline(x, color="0.8", lw=0.8, ls=":")
        ax.axvline(T_PULL_UP, color="0.5", lw=0.8, ls=":")
        ax.set_ylabel(name)
        ax.grid(True, lw=0.3)
    axes[0].set_title("Shuttle outer glide slope and preflare: JSBSim Shuttle (edited: c.g. aft, speed-brake drag)"
                      " vs synthesised", fontsize=10)
    axes[0].legend(loc="lower left", fontsize=8)
    axes[1].text(T_PULL_UP + 0.3, 0.08, "pull-up 45.4 s", fontsize=8, color="0.4")
    axes[2].set_ylim(-2.0, 3.0)
    axes[2].set_xlabel("time [s]")
    axes[2].set_xlim(0.0, T_END)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", nargs="?", const=str(SAMPLES / "shuttle_jsbsim_comparison.png"), default=None,
                    metavar="PNG", help="also write the plot (default sample_trajectories/shuttle_jsbsim_comparison.png)")
    args = ap.parse_args()
    t, data = sources()
    print(table(t, data))
    if args.plot:
        plot(t, data, Path(args.plot))
        print(f"\nwrote {args.plot}")


if __name__ == "__main__":
    main()
