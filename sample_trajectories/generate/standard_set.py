"""Make the hand-tuned-style "standard" parameter set for a trajectory (not the optimiser).

It imitates how motion engineers tune by hand, so that "standard versus optimised" is a fair,
reproducible comparison:

* start from a conservative set, G = 0.5 and Omega = 1.0 rad/s on every axis;
* tune one axis at a time, in the order surge, sway, heave, roll, pitch, yaw, each once;
* for that axis try round values only, G in {0.3, 0.4, ..., 0.8} and Omega in
  {0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 3.0} rad/s, the other axes held at their current
  values;
* keep the most faithful candidate by the engineer's eye — the best modified-Sinacori class
  first (high > medium > low), then the highest gain, then the lowest washout — whose travel on
  that axis stays within a conservative 85 % of the limit, during the run and during the
  simulator's settling tail after it, and that brings the cab back near neutral by the end of the
  tail (the engineer watches the cab return when the run ends; the whole drive, tilt included, is
  re-run for every candidate);
* if no candidate fits, keep the most conservative one (G = 0.3, Omega = 3.0).

E_MC is never looked at.  Usage::

    python sample_trajectories/generate/standard_set.py sample_trajectories/shuttle_approach_landing.csv \
        --simulator vms --out sample_trajectories/shuttle_standard.json
"""

from __future__ import annotations

import argparse
import json
import sys

import motioncore as mc
from motioncore import fidelity
from motioncore.units import AXES, ROTATIONAL

GAINS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
WASHOUTS = (0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 3.0)
MARGIN = 0.85
CLASS_RANK = {"high": 0, "medium": 1, "low": 2}


def hand_tune(traj: mc.Trajectory, sim: mc.Simulator, name: str = "standard") -> tuple[mc.ParameterSet, list[str]]:
    gains = [0.5] * 6
    washouts = [1.0] * 6
    log: list[str] = []
    for i, axis in enumerate(AXES):
        kind = "rotation" if axis in ROTATIONAL else "translation"
        candidates = sorted(((g, w) for g in GAINS for w in WASHOUTS),
                            key=lambda gw: (CLASS_RANK[fidelity.classify(gw[0], gw[1], kind)], -gw[0], gw[1]))
        chosen = (0.3, 3.0)
        travel = float("nan")
        for g, w in candidates:
            gains[i], washouts[i] = g, w
            m = mc.evaluate(mc.drive(traj, mc.ParameterSet(tuple(gains), tuple(washouts)), sim))
            used = max(m.travel[axis], m.travel_tail[axis])
            if used <= MARGIN and m.final_offset[axis] <= sim.neutral_tolerance:
                chosen, travel = (g, w), used
                break
        gains[i], washouts[i] = chosen
        log.append(f"{axis}: G={chosen[0]:g}, Omega={chosen[1]:g} rad/s "
                   f"({fidelity.classify(chosen[0], chosen[1], kind)} fidelity, travel {travel:.2f} of limit)")
    notes = ("Hand-tuning imitation (sample_trajectories/generate/standard_set.py): one axis at a time, "
             "round values, best Sinacori class then highest G then lowest Omega within 85% travel (run and settling tail) and back near neutral. "
             + "; ".join(log))
    return mc.ParameterSet(tuple(gains), tuple(washouts), name=name, notes=notes), log


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trajectory")
    ap.add_argument("--simulator", default="vms")
    ap.add_argument("--name", default="standard")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    traj = mc.read_trajectory(a.trajectory)
    ps, log = hand_tune(traj, mc.load_simulator(a.simulator), a.name)
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(ps.to_dict(), f, indent=2)
        f.write("\n")
    print("\n".join(log), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
