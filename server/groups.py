"""Trajectory groups beyond the store: family manifests, their seeding, and per-member reports.

A *family* is a directory ``sample_trajectories/families/<name>/`` holding member CSVs and a manifest
``family.json``::

    {"name": "shuttle approach", "description": "...",
     "members": [{"file": "m01.csv", "name": "m01_nominal", "held_out": false, "seed": 1, ...}, ...]}

(``name`` defaults to the file's stem; any other key of a member, e.g. what varies, is kept out of the
store).  Each member is stored as the trajectory ``<family name> / <member name>``.  :func:`seed_families`
makes each family a group once per data dir (``meta`` key ``seeded-family:<dir name>``, so a family
that ships after a data dir was first seeded is added on the next start, and a deleted one stays
deleted).

:func:`member_report` is the one per-member figure set (E_MC, RMS, travel, travel in the tail,
feasible) used by ``POST /api/groups/{id}/evaluate``, the CLI's held-out report and the job
worker's; :func:`group_report` adds the weighted mean over the tuning members (held-out members are
reported, never averaged).  Plain Python + motioncore (the job worker imports it).
"""

from __future__ import annotations

import json
import logging
import math
import sqlite3
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import motioncore as mc

if TYPE_CHECKING:
    from .store import Store

__all__ = ["FamilyManifest", "read_family", "seed_families", "member_report", "group_report", "MANIFEST"]

log = logging.getLogger("motiontune.groups")

MANIFEST = "family.json"


@dataclass(frozen=True)
class FamilyManifest:
    name: str
    description: str
    members: tuple[tuple[Path, bool, str], ...]
    """(CSV path, held_out, member name: the manifest's ``name`` or the file's stem) in the manifest's order."""


def read_family(directory: Path) -> FamilyManifest:
    """A family's manifest, checked (``ValueError`` naming the field); the member files must exist."""
    p = directory / MANIFEST
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{p}: not readable JSON ({e})") from None
    if not isinstance(d, dict):
        raise ValueError(f"{p}: a JSON object is expected")
    name = d.get("name", directory.name)
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{p}: name: a non-empty string")
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise ValueError(f"{p}: description: a string")
    members = d.get("members")
    if not isinstance(members, list) or not members:
        raise ValueError(f"{p}: members: a non-empty list")
    out: list[tuple[Path, bool, str]] = []
    for i, m in enumerate(members):
        if not isinstance(m, dict) or not isinstance(m.get("file"), str):
            raise ValueError(f"{p}: members[{i}].file: required, a CSV file name")
        f = directory / m["file"]
        if Path(m["file"]).is_absolute() or ".." in Path(m["file"]).parts or not f.is_file():
            raise ValueError(f"{p}: members[{i}].file: {m['file']!r} is not a file in {directory}")
        held = m.get("held_out", False)
        if not isinstance(held, bool):
            raise ValueError(f"{p}: members[{i}].held_out: true or false")
        nm = m.get("name", f.stem)
        if not isinstance(nm, str) or not nm.strip():
            raise ValueError(f"{p}: members[{i}].name: a non-empty string")
        out.append((f, held, nm.strip()))
    return FamilyManifest(name.strip(), desc, tuple(out))


def seed_families(store: Store, samples_dir: Path | None) -> int:
    """Each ``samples_dir/families/*/family.json`` becomes a group (members uploaded as trajectories,
    held-out flags kept), once per data dir.  A broken family is skipped with a log line, one that cannot
    be stored now (a full disk) is retried at the next start; returns the number of groups added."""
    if samples_dir is None or not (samples_dir / "families").is_dir():
        return 0
    added = 0
    for man in sorted((samples_dir / "families").glob(f"*/{MANIFEST}")):
        key = f"seeded-family:{man.parent.name}"
        if store.get_meta(key) is not None:
            continue
        try:
            fam = read_family(man.parent)
            trajs = [(mc.parse_trajectory(f.read_bytes(), name=f"{fam.name} / {nm}"), f.name, held)
                     for f, held, nm in fam.members]
        except (ValueError, OSError) as e:
            log.warning("seed: family %s skipped: %s", man.parent.name, str(e).splitlines()[0])
            continue
        if any(g["name"] == fam.name for g in store.list_groups()):
            store.set_meta(key, "a group of that name existed")
            continue
        try:  # one transaction: the family's trajectories and its group, or nothing
            gid = store.add_group(fam.name, fam.description, [], origin="seed", new_trajectories=trajs)
            store.set_meta(key, gid)
        except (sqlite3.Error, OSError) as e:
            log.warning("seed: family %s not stored now (retried at the next start): %s", man.parent.name, e)
            continue
        log.info("seeded family %s as group %r (%d members)", man.parent.name, gid, len(trajs))
        added += 1
    if added:
        store.truncate_wal()  # a family is one large transaction: give its log's disk space back
    return added


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def member_report(traj: mc.Trajectory, params: mc.ParameterSet, sim: mc.Simulator, weights: Any,
                  margin: float) -> dict[str, Any]:
    """One member driven with ``params``: emc, rms (SI), travel, travel_tail (fractions of the limit),
    max_travel (the largest of both over the axes), feasible (at ``margin``), violations,
    feasible_at_limits (at margin 1.0: the simulator's real limits); for a hexapod also legs."""
    res = mc.drive(traj, params, sim)
    m = mc.evaluate(res, weights, margin)
    # within the simulator's real limits (margin 1.0): a member past a tuning margin below 1 may still fit
    at_limits = m if margin >= 1.0 else mc.evaluate(res, weights, 1.0)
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


def group_report(members: Sequence[Mapping[str, Any]], trajs: Sequence[mc.Trajectory], params: mc.ParameterSet,
                 sim: mc.Simulator, weights: Any, margin: float) -> dict[str, Any]:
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
            "rms": {a: wmean(lambda r, a=a: r["rms"][a]) for a in mc.AXES}}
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
