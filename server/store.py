"""SQLite persistence: trajectories, groups of trajectories, parameter sets, simulators and jobs, in one file.

One database file (``motiontune.sqlite3``) in the data dir, WAL journal, ``synchronous=NORMAL``
(a committed transaction survives a process kill; WAL makes readers never block the writer).
One connection guarded by a lock: every call is a short transaction, so contention is low and
any thread (route worker threads, the job runner's callback thread) may call in.

Trajectories are stored parsed: their SI arrays (time (N,), accel (N, 6)) as a compressed
``.npz`` blob, with metadata, warnings and the original filename.  Parameter sets and
simulators are stored as their product-spec section 4 JSON.  IDs are short slugs made from
the name (``shuttle-approach``, ``shuttle-approach-2``, ...); job IDs are integers as strings.

Groups (``groups`` + ``group_members``): a unique name, a description and an ordered list of member
trajectories, each with a ``held_out`` flag (reported, not tuned) and a weight in the robust mean.  A
trajectory that is a member of a group cannot be deleted (:class:`~server.apierror.ApiConflict`
naming the group): a group's robust result must not change under it.

Schema migrations are additive (``CREATE TABLE IF NOT EXISTS``): a data dir made by an earlier
version opens with everything intact and gains the new tables; ``meta.schema_version`` records the
version that last opened it (:data:`SCHEMA_VERSION`).
"""

from __future__ import annotations

import io
import json
import logging
import re
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import motioncore as mc

from .apierror import ApiConflict, ApiInvalid

log = logging.getLogger("motiontune.store")

__all__ = ["Store", "NotFound", "StorageUnavailable", "DB_FILENAME", "slugify", "TERMINAL_STATUSES", "JOB_STATUSES",
           "SCHEMA_VERSION", "GroupMember"]

DB_FILENAME = "motiontune.sqlite3"
JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
TERMINAL_STATUSES = frozenset({"done", "failed", "cancelled", "interrupted"})

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trajectories (
    id TEXT PRIMARY KEY, name TEXT NOT NULL, filename TEXT NOT NULL, created REAL NOT NULL,
    duration_s REAL NOT NULL, rate_hz REAL NOT NULL, n INTEGER NOT NULL,
    warnings TEXT NOT NULL, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS parameter_sets (
    id TEXT PRIMARY KEY, name TEXT NOT NULL, body TEXT NOT NULL, origin TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS simulators (
    id TEXT PRIMARY KEY, name TEXT NOT NULL, body TEXT NOT NULL, origin TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS jobs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, status TEXT NOT NULL,
    request TEXT NOT NULL, progress TEXT, result TEXT, error TEXT,
    created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS groups (
    id TEXT PRIMARY KEY, name TEXT NOT NULL UNIQUE, description TEXT NOT NULL, origin TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS group_members (
    group_id TEXT NOT NULL REFERENCES groups(id) ON DELETE CASCADE, position INTEGER NOT NULL,
    trajectory_id TEXT NOT NULL REFERENCES trajectories(id), held_out INTEGER NOT NULL, weight REAL NOT NULL,
    PRIMARY KEY (group_id, position), UNIQUE (group_id, trajectory_id));
CREATE INDEX IF NOT EXISTS group_members_trajectory ON group_members(trajectory_id);
"""
SCHEMA_VERSION = 2
"""1: trajectories, parameter sets, simulators, jobs; 2: + groups, group_members (additive)."""
MAX_GROUP_MEMBERS = 1000


class NotFound(KeyError):
    """No record with that id: ``what`` (``"trajectory"``, ``"parameter set"``, ``"simulator"``,
    ``"job"``) and ``id``; ``str()`` is the message the API answers 404 with."""

    def __init__(self, what: str, id: str) -> None:  # noqa: A002 - the record's id
        super().__init__(id)
        self.what = what
        self.id = id

    def __str__(self) -> str:
        return f"{self.what} {self.id!r} not found"


class StorageUnavailable(RuntimeError):
    """The data directory can be neither written nor read: the server cannot start."""


_KIND = {"parameter_sets": "parameter set", "simulators": "simulator"}
"""Document table -> the kind named in a ``NotFound``."""


def _job_number_ok(jid: str) -> bool:
    """ASCII digits within SQLite's integer range (``"²"`` is a digit to ``str.isdigit``)."""
    return jid.isascii() and jid.isdigit() and len(jid) <= 19 and int(jid) <= 2**63 - 1


def slugify(name: str, fallback: str = "item") -> str:
    """A short lower-case slug: letters, digits and single dashes, at most 48 characters."""
    s = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:48].strip("-")
    return s or fallback


def _arrays_to_blob(time_s: np.ndarray, accel: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, time=time_s, accel=accel)
    return buf.getvalue()


def _blob_to_arrays(blob: bytes) -> tuple[np.ndarray, np.ndarray]:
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


@dataclass(frozen=True)
class GroupMember:
    trajectory: str
    held_out: bool = False
    weight: float = 1.0


class Store:
    """The SQLite store.  Thread-safe; open with :meth:`open`, close with :meth:`close`."""

    def __init__(self, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        self.path = self.data_dir / DB_FILENAME
        self._lock = threading.RLock()
        self._conn: sqlite3.Connection | None = None
        self.read_only = False
        """Opened read-only because the data directory could not be written (full or read-only disk)."""
        self.degraded: str | None = None
        """Why writes are expected to fail (set at open), or None."""
        self._after_write: list[Callable[[], None]] = []
        self._in_hook = threading.local()

    # lifecycle -------------------------------------------------------------------------
    def open(self) -> Store:
        """Open (creating the file and schema if needed).  When the data directory cannot be written
        (a full or read-only disk) but the database exists, it is opened read-only instead: reads are
        served, writes fail with a storage error (see :mod:`server.errors`) and ``degraded`` says why."""
        try:
            self.data_dir.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=10.0)
            try:
                conn.row_factory = sqlite3.Row
                conn.execute("PRAGMA journal_mode=WAL")
                conn.execute("PRAGMA synchronous=NORMAL")
                conn.execute("PRAGMA foreign_keys=ON")
                conn.executescript(_SCHEMA)
                conn.execute("INSERT INTO meta(key, value) VALUES('schema_version', ?) ON CONFLICT(key) DO UPDATE "
                             "SET value=excluded.value WHERE CAST(value AS INTEGER) < CAST(excluded.value AS INTEGER)",
                             (str(SCHEMA_VERSION),))
            except BaseException:
                conn.close()
                raise
        except (sqlite3.Error, OSError) as e:
            conn = self._open_read_only(e)
        self._conn = conn
        return self

    def _open_read_only(self, cause: BaseException) -> sqlite3.Connection:
        from .errors import storage_status

        kind = "full" if storage_status(cause) == 507 else "not writable"
        if not self.path.is_file():
            raise StorageUnavailable(f"the data directory {self.data_dir} is {kind} ({cause}) and holds no "
                                     f"database yet: nothing to serve (fix: free some space or choose a "
                                     f"writable --data-dir)") from cause
        last: BaseException = cause
        for query in ("mode=ro", "mode=ro&immutable=1"):
            try:
                conn = sqlite3.connect(f"{self.path.resolve().as_uri()}?{query}", uri=True,
                                       check_same_thread=False, isolation_level=None, timeout=10.0)
                conn.row_factory = sqlite3.Row
                conn.execute("SELECT COUNT(*) FROM jobs").fetchone()
            except sqlite3.Error as e:
                last = e
                continue
            self.read_only = True
            self.degraded = (f"the data directory {self.data_dir} is {kind} ({cause}): serving reads only; "
                             f"uploads, saves and jobs fail until it is fixed and the server restarted")
            return conn
        raise StorageUnavailable(f"the data directory {self.data_dir} is {kind} and its database cannot be read "
                                 f"({last})") from cause

    def on_write(self, hook: Callable[[], None]) -> None:
        """Call ``hook`` after each successful write transaction (not from within a hook)."""
        self._after_write.append(hook)

    def _run_hooks(self) -> None:
        if not self._after_write or getattr(self._in_hook, "on", False):
            return
        self._in_hook.on = True
        try:
            for h in list(self._after_write):
                try:
                    h()
                except Exception:  # noqa: BLE001 - a hook must not fail the write that succeeded
                    log.exception("store write hook failed")
        finally:
            self._in_hook.on = False

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            if self._conn is None:
                raise RuntimeError("store is not open")
            c = self._conn
            c.execute("BEGIN IMMEDIATE")
            try:
                yield c
                c.execute("COMMIT")
            except BaseException:
                # a failed COMMIT (disk full) leaves the transaction open: always roll back, so the
                # next write starts clean once space is back
                if c.in_transaction:
                    try:
                        c.execute("ROLLBACK")
                    except sqlite3.Error:
                        log.warning("rollback after a failed write also failed")
                raise
        self._run_hooks()

    def _query(self, sql: str, args: tuple[Any, ...] = ()) -> list[sqlite3.Row]:
        with self._lock:
            if self._conn is None:
                raise RuntimeError("store is not open")
            return list(self._conn.execute(sql, args).fetchall())

    def truncate_wal(self) -> None:
        """Checkpoint and truncate the write-ahead log (after a large write such as seeding a family, the
        log would otherwise keep its size on disk).  Best effort: a failure is logged."""
        with self._lock:
            if self._conn is None or self.read_only:
                return
            try:
                self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchall()
            except sqlite3.Error as e:
                log.warning("could not truncate the write-ahead log: %s", e)

    # meta ------------------------------------------------------------------------------
    def get_meta(self, key: str) -> str | None:
        rows = self._query("SELECT value FROM meta WHERE key=?", (key,))
        return str(rows[0]["value"]) if rows else None

    def set_meta(self, key: str, value: str) -> None:
        with self._tx() as c:
            c.execute("INSERT INTO meta(key, value) VALUES(?, ?) ON CONFLICT(key) DO UPDATE SET value=excluded.value",
                      (key, value))

    @staticmethod
    def _unique_id(c: sqlite3.Connection, table: str, name: str, fallback: str) -> str:
        base = slugify(name, fallback)
        cand, k = base, 2
        while c.execute(f"SELECT 1 FROM {table} WHERE id=?", (cand,)).fetchone() is not None:  # noqa: S608
            cand = f"{base}-{k}"
            k += 1
        return cand

    # trajectories ----------------------------------------------------------------------
    def add_trajectory(self, traj: mc.Trajectory, filename: str) -> TrajectoryMeta:
        blob = _arrays_to_blob(traj.time, traj.accel)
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
        t, a = _blob_to_arrays(rows[0]["data"])
        return mc.Trajectory(t, a, rows[0]["name"], tuple(json.loads(rows[0]["warnings"])))

    def delete_trajectory(self, tid: str) -> None:
        """Delete a trajectory; refused (``ApiConflict``, 409, naming the groups) while it is a group member."""
        with self._tx() as c:
            groups = [str(r["name"]) for r in c.execute(
                "SELECT DISTINCT g.name FROM group_members m JOIN groups g ON g.id = m.group_id "
                "WHERE m.trajectory_id=? ORDER BY g.name", (tid,)).fetchall()]
            if groups:
                raise ApiConflict(f"trajectory {tid!r} is a member of the group{'s' if len(groups) > 1 else ''} "
                                  f"{', '.join(repr(g) for g in groups)} (fix: remove it from the group or delete "
                                  f"the group first)")
            if c.execute("DELETE FROM trajectories WHERE id=?", (tid,)).rowcount == 0:
                raise NotFound("trajectory", tid)

    # groups ------------------------------------------------------------------------------
    @staticmethod
    def _check_group(c: sqlite3.Connection, name: Any, description: Any, members: Any,
                     own_id: str | None = None) -> tuple[str, str, list[GroupMember]]:
        """Validate a group's fields against the store (inside the write transaction)."""
        if not isinstance(name, str) or not name.strip():
            raise ApiInvalid("name: required, a non-empty string")
        name = name.strip()
        if len(name) > 200:
            raise ApiInvalid("name: at most 200 characters")
        if description is None:
            description = ""
        if not isinstance(description, str) or len(description) > 10_000:
            raise ApiInvalid("description: a string of at most 10000 characters")
        if not isinstance(members, list | tuple) or not members:
            raise ApiInvalid("members: at least one member is required ([{\"trajectory\": ID, \"held_out\": false}])")
        if len(members) > MAX_GROUP_MEMBERS:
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
            if c.execute("SELECT 1 FROM trajectories WHERE id=?", (tid,)).fetchone() is None:
                raise ApiInvalid(f"members[{i}].trajectory: no trajectory {tid!r} in the store")
            held = m.get("held_out", False)
            if not isinstance(held, bool):
                raise ApiInvalid(f"members[{i}].held_out: true or false")
            w = m.get("weight", 1.0)
            if isinstance(w, bool) or not isinstance(w, int | float) or not np.isfinite(w) or w <= 0:
                raise ApiInvalid(f"members[{i}].weight: a finite number > 0, got {w!r}")
            seen.add(tid)
            out.append(GroupMember(tid, held, float(w)))
        if all(m.held_out for m in out):
            raise ApiInvalid("members: at least one member must not be held out (the tuning members)")
        row = c.execute("SELECT id FROM groups WHERE name=?", (name,)).fetchone()
        if row is not None and row["id"] != own_id:
            raise ApiConflict(f"name: a group named {name!r} already exists (id {row['id']!r})")
        return name, description, out

    @staticmethod
    def _write_members(c: sqlite3.Connection, gid: str, members: list[GroupMember]) -> None:
        c.execute("DELETE FROM group_members WHERE group_id=?", (gid,))
        c.executemany("INSERT INTO group_members(group_id, position, trajectory_id, held_out, weight) "
                      "VALUES(?,?,?,?,?)",
                      [(gid, k, m.trajectory, int(m.held_out), m.weight) for k, m in enumerate(members)])

    def add_group(self, name: Any, description: Any, members: Any, origin: str = "user",
                  new_trajectories: list[tuple[mc.Trajectory, str, bool]] | None = None) -> str:
        """Create a group; returns its id.  ``members``: ``[{"trajectory": id, "held_out": bool,
        "weight": float}]`` (ids in the store).  ``new_trajectories`` ((trajectory, filename, held_out), ...)
        are stored first and appended as members, in the same transaction: a failure stores nothing."""
        now = time.time()
        blobs = [(t, fn, held, _arrays_to_blob(t.time, t.accel)) for t, fn, held in (new_trajectories or [])]
        with self._tx() as c:
            mem = list(members or [])
            for t, fn, held, blob in blobs:
                tid = self._unique_id(c, "trajectories", t.name, "trajectory")
                c.execute("INSERT INTO trajectories(id, name, filename, created, duration_s, rate_hz, n, warnings, "
                          "data) VALUES(?,?,?,?,?,?,?,?,?)",
                          (tid, t.name, fn, now, t.duration_s, t.rate_hz, t.n, json.dumps(list(t.warnings)), blob))
                mem.append({"trajectory": tid, "held_out": held})
            nm, desc, checked = self._check_group(c, name, description, mem)
            gid = self._unique_id(c, "groups", nm, "group")
            c.execute("INSERT INTO groups(id, name, description, origin, created, updated) VALUES(?,?,?,?,?,?)",
                      (gid, nm, desc, origin, now, now))
            self._write_members(c, gid, checked)
        return gid

    def put_group(self, gid: str, name: Any, description: Any, members: Any) -> None:
        """Replace a group's name, description and members (validated as for :meth:`add_group`)."""
        with self._tx() as c:
            if c.execute("SELECT 1 FROM groups WHERE id=?", (gid,)).fetchone() is None:
                raise NotFound("group", gid)
            nm, desc, checked = self._check_group(c, name, description, members, own_id=gid)
            c.execute("UPDATE groups SET name=?, description=?, updated=? WHERE id=?", (nm, desc, time.time(), gid))
            self._write_members(c, gid, checked)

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

    # parameter sets and simulators (same shape) ----------------------------------------
    def _add_doc(self, table: str, body: dict[str, Any], origin: str, fallback: str,
                 doc_id: str | None = None) -> str:
        now = time.time()
        with self._tx() as c:
            did = doc_id if doc_id is not None else self._unique_id(c, table, str(body.get("name", "")), fallback)
            c.execute(f"INSERT INTO {table}(id, name, body, origin, created, updated) VALUES(?,?,?,?,?,?)",  # noqa: S608
                      (did, str(body.get("name", did)), json.dumps(body), origin, now, now))
        return did

    def _doc_row(self, r: sqlite3.Row) -> dict[str, Any]:
        return {"id": r["id"], "name": r["name"], "origin": r["origin"], "created": r["created"],
                "updated": r["updated"], "body": json.loads(r["body"])}

    def _list_docs(self, table: str) -> list[dict[str, Any]]:
        return [self._doc_row(r) for r in self._query(f"SELECT * FROM {table} ORDER BY created, id")]  # noqa: S608

    def _get_doc(self, table: str, did: str) -> dict[str, Any]:
        rows = self._query(f"SELECT * FROM {table} WHERE id=?", (did,))  # noqa: S608
        if not rows:
            raise NotFound(_KIND[table], did)
        return self._doc_row(rows[0])

    def _put_doc(self, table: str, did: str, body: dict[str, Any]) -> None:
        with self._tx() as c:
            n = c.execute(f"UPDATE {table} SET body=?, name=?, updated=? WHERE id=?",  # noqa: S608
                          (json.dumps(body), str(body.get("name", did)), time.time(), did)).rowcount
            if n == 0:
                raise NotFound(_KIND[table], did)

    def _delete_doc(self, table: str, did: str) -> None:
        with self._tx() as c:
            if c.execute(f"DELETE FROM {table} WHERE id=?", (did,)).rowcount == 0:  # noqa: S608
                raise NotFound(_KIND[table], did)

    def add_parameter_set(self, ps: mc.ParameterSet, origin: str = "user", doc_id: str | None = None,
                          meta: dict[str, Any] | None = None) -> str:
        """Store ``ps`` (its section 4 JSON, plus ``meta``: an optimiser's schema_version / provenance)."""
        return self._add_doc("parameter_sets", {**ps.to_dict(), **(meta or {})}, origin, "params", doc_id)

    def list_parameter_sets(self) -> list[dict[str, Any]]:
        return self._list_docs("parameter_sets")

    def get_parameter_set(self, did: str) -> dict[str, Any]:
        return self._get_doc("parameter_sets", did)

    def put_parameter_set(self, did: str, ps: mc.ParameterSet, meta: dict[str, Any] | None = None) -> None:
        self._put_doc("parameter_sets", did, {**ps.to_dict(), **(meta or {})})

    def delete_parameter_set(self, did: str) -> None:
        self._delete_doc("parameter_sets", did)

    def add_simulator(self, sim: mc.Simulator, origin: str = "user", doc_id: str | None = None) -> str:
        return self._add_doc("simulators", sim.to_dict(), origin, "simulator", doc_id)

    def list_simulators(self) -> list[dict[str, Any]]:
        return self._list_docs("simulators")

    def get_simulator(self, did: str) -> dict[str, Any]:
        return self._get_doc("simulators", did)

    def find_simulator_by_name(self, name: str) -> dict[str, Any] | None:
        rows = self._query("SELECT * FROM simulators WHERE name=? ORDER BY created LIMIT 1", (name,))
        return self._doc_row(rows[0]) if rows else None

    def put_simulator(self, did: str, sim: mc.Simulator) -> None:
        self._put_doc("simulators", did, sim.to_dict())

    def delete_simulator(self, did: str) -> None:
        self._delete_doc("simulators", did)

    # jobs --------------------------------------------------------------------------------
    def add_job(self, kind: str, request: dict[str, Any]) -> str:
        now = time.time()
        with self._tx() as c:
            cur = c.execute("INSERT INTO jobs(kind, status, request, progress, created, updated) "
                            "VALUES(?, 'queued', ?, ?, ?, ?)", (kind, json.dumps(request), "{}", now, now))
            return str(cur.lastrowid)

    @staticmethod
    def _job_row(r: sqlite3.Row) -> dict[str, Any]:
        return {"id": str(r["id"]), "kind": r["kind"], "status": r["status"],
                "request": json.loads(r["request"]),
                "progress": json.loads(r["progress"]) if r["progress"] else {},
                "result": json.loads(r["result"]) if r["result"] else None,
                "error": r["error"], "created": r["created"], "updated": r["updated"]}

    def get_job(self, jid: str) -> dict[str, Any]:
        if not _job_number_ok(jid):
            raise NotFound("job", jid)
        rows = self._query("SELECT * FROM jobs WHERE id=?", (int(jid),))
        if not rows:
            raise NotFound("job", jid)
        return self._job_row(rows[0])

    def list_jobs(self, limit: int = 200) -> list[dict[str, Any]]:
        return [self._job_row(r) for r in self._query("SELECT * FROM jobs ORDER BY id DESC LIMIT ?", (limit,))]

    def update_job(self, jid: str, *, status: str | None = None, progress: dict[str, Any] | None = None,
                   result: dict[str, Any] | None = None, error: str | None = None,
                   only_if: tuple[str, ...] | None = None) -> bool:
        """Update fields of a job; with ``only_if`` only when its status is one of those. True if updated."""
        sets: list[str] = ["updated=?"]
        args: list[Any] = [time.time()]
        if status is not None:
            sets.append("status=?")
            args.append(status)
        if progress is not None:
            sets.append("progress=?")
            args.append(json.dumps(progress))
        if result is not None:
            sets.append("result=?")
            args.append(json.dumps(result))
        if error is not None:
            sets.append("error=?")
            args.append(error)
        if not _job_number_ok(jid):
            return False
        sql = f"UPDATE jobs SET {', '.join(sets)} WHERE id=?"  # noqa: S608
        args.append(int(jid))
        if only_if:
            sql += f" AND status IN ({','.join('?' * len(only_if))})"
            args.extend(only_if)
        with self._tx() as c:
            return c.execute(sql, tuple(args)).rowcount > 0

    def mark_unfinished_interrupted(self) -> int:
        """At startup: jobs left queued or running by a previous process become 'interrupted' — or
        'failed' when their final progress was recorded but not their result (the final write failed,
        e.g. on a full disk).  On a store that cannot be written, nothing changes (logged) and 0 is
        returned."""
        now = time.time()
        try:
            with self._tx() as c:
                failed = c.execute(
                    "UPDATE jobs SET status='failed', updated=?, "
                    "error=COALESCE(error, 'the job finished but its result could not be saved') "
                    "WHERE status='running' AND progress IS NOT NULL AND json_valid(progress) "
                    "AND json_extract(progress, '$.final') = 1", (now,)).rowcount
                n = c.execute("UPDATE jobs SET status='interrupted', updated=?, "
                              "error=COALESCE(error, 'the server stopped while this job was queued or running') "
                              "WHERE status IN ('queued', 'running')", (now,)).rowcount
        except (sqlite3.Error, OSError) as e:
            log.warning("could not mark the previous server's unfinished jobs: %s", e)
            return 0
        if failed:
            log.warning("%d job(s) whose result could not be saved are now 'failed'", failed)
        return int(n) + int(failed)
