"""Trajectories: parsed SI arrays as a compressed ``.npz`` blob, with metadata, warnings and the filename."""

from __future__ import annotations

import io
import json
import sqlite3
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

import motioncore as mc

from ._db import Conflict, Db, NotFound


def arrays_to_blob(time_s: np.ndarray, accel: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, time=time_s, accel=accel)
    return buf.getvalue()


def blob_to_arrays(blob: bytes) -> tuple[np.ndarray, np.ndarray]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        return np.asarray(z["time"], dtype=np.float64), np.asarray(z["accel"], dtype=np.float64)


@dataclass(frozen=True)
class TrajectoryMeta:
    id: str
    name: str
    filename: str
    created: float
    duration_s: float
    rate_hz: float
    n: int
    warnings: list[str]

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "name": self.name, "filename": self.filename, "created": self.created,
                "duration_s": self.duration_s, "rate_hz": self.rate_hz, "n": self.n,
                "channels": list(mc.AXES), "warnings": list(self.warnings)}


class Trajectories(Db):
    def add_trajectory(self, traj: mc.Trajectory, filename: str) -> TrajectoryMeta:
        blob = arrays_to_blob(traj.time, traj.accel)
        now = time.time()
        with self._tx() as c:
            tid = self._unique_id(c, "trajectories", traj.name, "trajectory")
            c.execute("INSERT INTO trajectories(id, name, filename, created, duration_s, rate_hz, n, warnings, data) "
                      "VALUES(?,?,?,?,?,?,?,?,?)",
                      (tid, traj.name, filename, now, traj.duration_s, traj.rate_hz, traj.n,
                       json.dumps(list(traj.warnings)), blob))
        return TrajectoryMeta(tid, traj.name, filename, now, traj.duration_s, traj.rate_hz, traj.n,
                              list(traj.warnings))

    @staticmethod
    def _tmeta(r: sqlite3.Row) -> TrajectoryMeta:
        return TrajectoryMeta(r["id"], r["name"], r["filename"], r["created"], r["duration_s"], r["rate_hz"],
                              r["n"], json.loads(r["warnings"]))

    def list_trajectories(self) -> list[TrajectoryMeta]:
        rows = self._query("SELECT id, name, filename, created, duration_s, rate_hz, n, warnings "
                           "FROM trajectories ORDER BY created, id")
        return [self._tmeta(r) for r in rows]

    def count_trajectories(self) -> int:
        return int(self._query("SELECT COUNT(*) AS k FROM trajectories")[0]["k"])

    def trajectory_meta(self, tid: str) -> TrajectoryMeta:
        rows = self._query("SELECT id, name, filename, created, duration_s, rate_hz, n, warnings "
                           "FROM trajectories WHERE id=?", (tid,))
        if not rows:
            raise NotFound("trajectory", tid)
        return self._tmeta(rows[0])

    def load_trajectory(self, tid: str) -> mc.Trajectory:
        rows = self._query("SELECT name, warnings, data FROM trajectories WHERE id=?", (tid,))
        if not rows:
            raise NotFound("trajectory", tid)
        t, a = blob_to_arrays(rows[0]["data"])
        return mc.Trajectory(t, a, rows[0]["name"], tuple(json.loads(rows[0]["warnings"])))

    def delete_trajectory(self, tid: str) -> None:
        """Delete a trajectory; refused (:class:`Conflict`, naming the groups) while it is a group member."""
        with self._tx() as c:
            groups = [str(r["name"]) for r in c.execute(
                "SELECT DISTINCT g.name FROM group_members m JOIN groups g ON g.id = m.group_id "
                "WHERE m.trajectory_id=? ORDER BY g.name", (tid,)).fetchall()]
            if groups:
                raise Conflict(f"trajectory {tid!r} is a member of the group{'s' if len(groups) > 1 else ''} "
                               f"{', '.join(repr(g) for g in groups)} (fix: remove it from the group or delete "
                               f"the group first)")
            if c.execute("DELETE FROM trajectories WHERE id=?", (tid,)).rowcount == 0:
                raise NotFound("trajectory", tid)
