"""Per-member reports of a family: one parameter set driven on every member.

:func:`member_report` is the one per-member figure set (E_MC, RMS, travel, travel in the tail, feasible at
the margin and at the simulator's real limits) used by ``POST /api/groups/{id}/evaluate``, the CLI's
held-out report and the job worker's; :func:`group_report` adds the weighted mean over the tuning members
(held-out members are reported, never averaged).  Pure core work: numpy and the drive, SI figures.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .drive import drive
from .metrics import evaluate
from .params import ParameterSet, Simulator
from .trajectory import Trajectory
from .units import AXES

__all__ = ["member_report", "group_report"]


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def member_report(traj: Trajectory, params: ParameterSet, sim: Simulator, weights: Any,
                  margin: float) -> dict[str, Any]:
    """One member driven with ``params``: emc, rms (SI), travel, travel_tail (fractions of the limit),
    max_travel (the largest of both over the axes), feasible (at ``margin``), violations,
    feasible_at_limits (at margin 1.0: the simulator's real limits); for a hexapod also legs."""
    res = drive(traj, params, sim)
    m = evaluate(res, weights, margin)
    # within the simulator's real limits (margin 1.0): a member past a tuning margin below 1 may still fit
    at_limits = m if margin >= 1.0 else evaluate(res, weights, 1.0)
    both = [*m.travel.values(), *m.travel_tail.values()]
    out: dict[str, Any] = {"emc": _finite(m.emc), "rms": {k: _finite(v) for k, v in m.rms.items()},
                           "travel": {k: _finite(v) for k, v in m.travel.items()},
                           "travel_tail": {k: _finite(v) for k, v in m.travel_tail.items()},
                           "max_travel": _finite(max(both)) if both else None,
                           "feasible": bool(m.feasible), "violations": list(m.violations),
                           "feasible_at_limits": bool(at_limits.feasible)}
    if m.legs is not None:
        out["legs"] = m.legs
    return out


def group_report(members: Sequence[Mapping[str, Any]], trajs: Sequence[Trajectory], params: ParameterSet,
                 sim: Simulator, weights: Any, margin: float) -> dict[str, Any]:
    """Every member's :func:`member_report` (in order, with its trajectory id, name, held_out and
    weight) and the weighted mean over the tuning (not held-out) members: ``mean.emc``, ``mean.rms``
    per axis; ``worst_emc`` and ``max_travel`` over the tuning members; ``feasible`` (every tuning
    member) and ``held_out_feasible`` (every held-out one; null when none is held out)."""
    rows: list[dict[str, Any]] = []
    for mem, traj in zip(members, trajs, strict=True):
        r = {"trajectory": mem["trajectory"], "name": mem.get("name", mem["trajectory"]),
             "held_out": bool(mem.get("held_out", False)), "weight": float(mem.get("weight", 1.0))}
        r.update(member_report(traj, params, sim, weights, margin))
        rows.append(r)
    tuning = [r for r in rows if not r["held_out"]]
    held = [r for r in rows if r["held_out"]]
    wsum = sum(r["weight"] for r in tuning)

    def wmean(get: Any) -> float | None:
        vals = [(r["weight"], get(r)) for r in tuning]
        if wsum <= 0 or any(v is None for _, v in vals):
            return None
        return float(sum(w * v for w, v in vals) / wsum)

    mean = {"emc": wmean(lambda r: r["emc"]),
            "rms": {a: wmean(lambda r, a=a: r["rms"][a]) for a in AXES}}
    emcs = [r["emc"] for r in tuning if r["emc"] is not None]
    travels = [r["max_travel"] for r in tuning if r["max_travel"] is not None]
    return {"members": rows, "mean": mean, "worst_emc": max(emcs) if emcs else None,
            "max_travel": max(travels) if travels else None,
            "feasible": all(r["feasible"] for r in tuning),
            "held_out_feasible": all(r["feasible"] for r in held) if held else None,
            "margin": margin, "params": params.to_dict(), "simulator": sim.name,
            "units": {"emc": "-", "rms": "SI: m/s^2 (surge, sway, heave), rad/s^2 (roll, pitch, yaw)",
                      "travel": "fraction of the travel limit", "mean": "weighted by the members' weights, "
                                                                         "tuning members only"}}
