"""Trajectory groups beyond the store: the request's checks, family manifests and their seeding.

A *family* is a directory ``sample_trajectories/families/<name>/`` holding member CSVs and a manifest
``family.json``::

    {"name": "shuttle approach", "description": "...",
     "members": [{"file": "m01.csv", "name": "m01_nominal", "held_out": false, "seed": 1, ...}, ...]}

(``name`` defaults to the file's stem; any other key of a member, e.g. what varies, is kept out of the
store).  Each member is stored as the trajectory ``<family name> / <member name>``.  :func:`seed_families`
makes each family a group once per data dir (``meta`` key ``seeded-family:<dir name>``, so a family
that ships after a data dir was first seeded is added on the next start, and a deleted one stays
deleted).

:func:`check_group` checks a group's fields (name, description, members) as a request gives them, naming
the field (``ApiInvalid``); :func:`add_group` / :func:`put_group` check, then store (the store keeps the
rules of the stored data: members stored, a name taken once).  The API and the CLI create groups through
them.  The per-member reports are core work: :mod:`motioncore.reports`.
"""

from __future__ import annotations

import json
import logging
import sqlite3
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import motioncore as mc

from .apierror import ApiInvalid
from .store import GroupMember

if TYPE_CHECKING:
    from .store import Store

__all__ = ["FamilyManifest", "read_family", "seed_families", "check_group", "add_group", "put_group", "MANIFEST",
           "MAX_GROUP_MEMBERS"]

log = logging.getLogger("motiontune.groups")

MANIFEST = "family.json"
MAX_GROUP_MEMBERS = 1000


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
            gid = add_group(store, fam.name, fam.description, [], origin="seed", new_trajectories=trajs)
            store.set_meta(key, gid)
        except (sqlite3.Error, OSError) as e:
            log.warning("seed: family %s not stored now (retried at the next start): %s", man.parent.name, e)
            continue
        log.info("seeded family %s as group %r (%d members)", man.parent.name, gid, len(trajs))
        added += 1
    if added:
        store.truncate_wal()  # a family is one large transaction: give its log's disk space back
    return added


def check_group(name: Any, description: Any, members: Any, exists: Any,
                new_held: Sequence[bool] = ()) -> tuple[str, str, list[GroupMember]]:
    """A group's fields as a request gives them, checked: (name stripped, description, members).

    ``members``: ``[{"trajectory": id, "held_out": bool, "weight": float}]`` (or ids, or
    :class:`~server.store.GroupMember`); ``exists(id)`` says whether the store holds a trajectory;
    ``new_held``: the held-out flags of trajectories to be stored with the group (they count as members).
    A refusal is ``ApiInvalid`` naming the field (``members[2].weight: ...``)."""
    if not isinstance(name, str) or not name.strip():
        raise ApiInvalid("name: required, a non-empty string")
    name = name.strip()
    if len(name) > 200:
        raise ApiInvalid("name: at most 200 characters")
    if description is None:
        description = ""
    if not isinstance(description, str) or len(description) > 10_000:
        raise ApiInvalid("description: a string of at most 10000 characters")
    if members is None:
        members = []
    if not isinstance(members, list | tuple) or not (len(members) + len(new_held)):
        raise ApiInvalid("members: at least one member is required ([{\"trajectory\": ID, \"held_out\": false}])")
    if len(members) + len(new_held) > MAX_GROUP_MEMBERS:
        raise ApiInvalid(f"members: at most {MAX_GROUP_MEMBERS} members")
    out: list[GroupMember] = []
    seen: set[str] = set()
    for i, m in enumerate(members):
        if isinstance(m, GroupMember):
            m = {"trajectory": m.trajectory, "held_out": m.held_out, "weight": m.weight}
        if isinstance(m, str):
            m = {"trajectory": m}
        if not isinstance(m, dict):
            raise ApiInvalid(f"members[{i}]: an object {{\"trajectory\": ID, \"held_out\": false}}")
        extra = set(m) - {"trajectory", "held_out", "weight"}
        if extra:
            raise ApiInvalid(f"members[{i}]: unknown field(s) {', '.join(sorted(extra))} "
                             f"(a member has trajectory, held_out, weight)")
        tid = m.get("trajectory")
        if not isinstance(tid, str) or not tid:
            raise ApiInvalid(f"members[{i}].trajectory: required, a trajectory id")
        if tid in seen:
            raise ApiInvalid(f"members[{i}].trajectory: {tid!r} is already a member of this group")
        if not exists(tid):
            raise ApiInvalid(f"members[{i}].trajectory: no trajectory {tid!r} in the store")
        held = m.get("held_out", False)
        if not isinstance(held, bool):
            raise ApiInvalid(f"members[{i}].held_out: true or false")
        w = m.get("weight", 1.0)
        if isinstance(w, bool) or not isinstance(w, int | float) or not np.isfinite(w) or w <= 0:
            raise ApiInvalid(f"members[{i}].weight: a finite number > 0, got {w!r}")
        seen.add(tid)
        out.append(GroupMember(tid, held, float(w)))
    if all(m.held_out for m in out) and all(new_held):
        raise ApiInvalid("members: at least one member must not be held out (the tuning members)")
    return name, description, out


def add_group(store: Store, name: Any, description: Any, members: Any, origin: str = "user",
              new_trajectories: Sequence[tuple[mc.Trajectory, str, bool]] = ()) -> str:
    """Check a group's fields (:func:`check_group`) and store it; returns its id.  ``new_trajectories``
    ((trajectory, filename, held_out), ...) are stored with it, appended as members, in one transaction."""
    nm, desc, checked = check_group(name, description, members, store.has_trajectory,
                                    [held for _, _, held in new_trajectories])
    return store.add_group(nm, desc, checked, origin, new_trajectories)


def put_group(store: Store, gid: str, name: Any, description: Any, members: Any) -> None:
    """Check a group's fields (:func:`check_group`) and replace group ``gid``'s with them."""
    store.get_group(gid)  # an unknown group is a 404 before its fields are judged
    nm, desc, checked = check_group(name, description, members, store.has_trajectory)
    store.put_group(gid, nm, desc, checked)
