"""Groups: a unique name, a description and an ordered list of member trajectories, each with a
``held_out`` flag (reported, not tuned) and a weight in the robust mean (``groups`` + ``group_members``).

The members come checked (:func:`server.groups.check_group`); the store keeps the rules of the stored
data inside the write transaction: every member is a stored trajectory, a name is taken once."""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import motioncore as mc

from ._db import Conflict, NotFound
from ._trajectories import Trajectories, arrays_to_blob


@dataclass(frozen=True)
class GroupMember:
    trajectory: str
    held_out: bool = False
    weight: float = 1.0


class Groups(Trajectories):
    def has_trajectory(self, tid: str) -> bool:
        return bool(self._query("SELECT 1 FROM trajectories WHERE id=?", (tid,)))

    @staticmethod
    def _write_members(c: sqlite3.Connection, gid: str, members: Sequence[GroupMember]) -> None:
        c.execute("DELETE FROM group_members WHERE group_id=?", (gid,))
        c.executemany("INSERT INTO group_members(group_id, position, trajectory_id, held_out, weight) "
                      "VALUES(?,?,?,?,?)",
                      [(gid, k, m.trajectory, int(m.held_out), m.weight) for k, m in enumerate(members)])

    @staticmethod
    def _keep_rules(c: sqlite3.Connection, name: str, members: Sequence[GroupMember], own_id: str | None) -> None:
        """Inside the write transaction: every member a stored trajectory, the name not another group's."""
        for i, m in enumerate(members):
            if c.execute("SELECT 1 FROM trajectories WHERE id=?", (m.trajectory,)).fetchone() is None:
                raise NotFound("trajectory", m.trajectory, f"members[{i}].trajectory")
        row = c.execute("SELECT id FROM groups WHERE name=?", (name,)).fetchone()
        if row is not None and row["id"] != own_id:
            raise Conflict(f"name: a group named {name!r} already exists (id {row['id']!r})")

    def add_group(self, name: str, description: str, members: Sequence[GroupMember], origin: str = "user",
                  new_trajectories: Sequence[tuple[mc.Trajectory, str, bool]] = ()) -> str:
        """Create a group of checked ``members`` (:func:`server.groups.check_group`); returns its id.
        ``new_trajectories`` ((trajectory, filename, held_out), ...) are stored first and appended as members
        (weight 1), in the same transaction: a failure stores nothing."""
        now = time.time()
        blobs = [(t, fn, held, arrays_to_blob(t.time, t.accel)) for t, fn, held in new_trajectories]
        with self._tx() as c:
            mem = list(members)
            for t, fn, held, blob in blobs:
                tid = self._unique_id(c, "trajectories", t.name, "trajectory")
                c.execute("INSERT INTO trajectories(id, name, filename, created, duration_s, rate_hz, n, warnings, "
                          "data) VALUES(?,?,?,?,?,?,?,?,?)",
                          (tid, t.name, fn, now, t.duration_s, t.rate_hz, t.n, json.dumps(list(t.warnings)), blob))
                mem.append(GroupMember(tid, held))
            self._keep_rules(c, name, mem, None)
            gid = self._unique_id(c, "groups", name, "group")
            c.execute("INSERT INTO groups(id, name, description, origin, created, updated) VALUES(?,?,?,?,?,?)",
                      (gid, name, description, origin, now, now))
            self._write_members(c, gid, mem)
        return gid

    def put_group(self, gid: str, name: str, description: str, members: Sequence[GroupMember]) -> None:
        """Replace a group's name, description and checked members."""
        with self._tx() as c:
            if c.execute("SELECT 1 FROM groups WHERE id=?", (gid,)).fetchone() is None:
                raise NotFound("group", gid)
            self._keep_rules(c, name, members, gid)
            c.execute("UPDATE groups SET name=?, description=?, updated=? WHERE id=?",
                      (name, description, time.time(), gid))
            self._write_members(c, gid, list(members))

    def _group_rows(self, where: str, args: tuple[Any, ...]) -> list[dict[str, Any]]:
        with self._lock:
            try:
                groups = self._query(f"SELECT * FROM groups {where} ORDER BY created, id", args)  # noqa: S608
            except sqlite3.OperationalError:
                if self.read_only:  # a read-only data dir from a version before groups: it has none
                    return []
                raise
            out = []
            for g in groups:
                rows = self._query(
                    "SELECT m.trajectory_id, m.held_out, m.weight, t.name, t.filename, t.duration_s, t.rate_hz, t.n "
                    "FROM group_members m JOIN trajectories t ON t.id = m.trajectory_id "
                    "WHERE m.group_id=? ORDER BY m.position", (g["id"],))
                members = [{"trajectory": r["trajectory_id"], "name": r["name"], "filename": r["filename"],
                            "held_out": bool(r["held_out"]), "weight": float(r["weight"]),
                            "duration_s": r["duration_s"], "rate_hz": r["rate_hz"], "n": r["n"]} for r in rows]
                out.append({"id": g["id"], "name": g["name"], "description": g["description"], "origin": g["origin"],
                            "created": g["created"], "updated": g["updated"], "members": members,
                            "n_tuning": sum(not m["held_out"] for m in members),
                            "n_held_out": sum(m["held_out"] for m in members)})
            return out

    def list_groups(self) -> list[dict[str, Any]]:
        return self._group_rows("", ())

    def get_group(self, gid: str) -> dict[str, Any]:
        rows = self._group_rows("WHERE id=?", (gid,))
        if not rows:
            raise NotFound("group", gid)
        return rows[0]

    def find_group(self, ref: str) -> dict[str, Any]:
        """A group by id, else by name (the CLI's NAME)."""
        rows = self._group_rows("WHERE id=?", (ref,)) or self._group_rows("WHERE name=?", (ref,))
        if not rows:
            raise NotFound("group", ref)
        return rows[0]

    def delete_group(self, gid: str, with_trajectories: bool = False) -> list[str]:
        """Delete a group (its trajectories stay, unless ``with_trajectories``: then those that are in no
        other group go too).  Returns the ids of the trajectories deleted."""
        with self._tx() as c:
            tids = [str(r["trajectory_id"]) for r in
                    c.execute("SELECT trajectory_id FROM group_members WHERE group_id=?", (gid,)).fetchall()]
            if c.execute("DELETE FROM groups WHERE id=?", (gid,)).rowcount == 0:
                raise NotFound("group", gid)
            # its members went with it (ON DELETE CASCADE, foreign keys on at open)
            gone: list[str] = []
            if with_trajectories:
                for tid in tids:
                    if c.execute("SELECT 1 FROM group_members WHERE trajectory_id=?", (tid,)).fetchone() is None:
                        c.execute("DELETE FROM trajectories WHERE id=?", (tid,))
                        gone.append(tid)
            return gone
