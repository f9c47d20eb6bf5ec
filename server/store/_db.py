"""The store's connection, schema and errors: one SQLite file (WAL), one connection behind a lock.

The store raises storage errors only (:class:`StoreError`: :class:`NotFound`, :class:`Conflict`), plus SQLite's
and the OS's own errors; ``server/errors.py`` answers them over HTTP, the CLI as a usage error.
"""

from __future__ import annotations

import errno
import logging
import re
import sqlite3
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Self

log = logging.getLogger("motiontune.store")

DB_FILENAME = "motiontune.sqlite3"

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


class StoreError(Exception):
    """A refusal of the store (not a failure of the disk): :class:`NotFound` or :class:`Conflict`."""


class NotFound(StoreError, KeyError):
    """No record with that id: ``what`` (``"trajectory"``, ``"parameter set"``, ``"simulator"``, ``"group"``,
    ``"job"``) and ``id``; ``str()`` is the message the API answers 404 with.  ``field``, when a caller
    named the request field that held the id (:meth:`at`), leads the message (``"params: parameter set
    'x' not found"``)."""

    def __init__(self, what: str, id: str, field: str | None = None) -> None:  # noqa: A002 - the record's id
        super().__init__(id)
        self.what = what
        self.id = id
        self.field = field

    def at(self, field: str) -> NotFound:
        """The same error, naming the request field that held the id."""
        return NotFound(self.what, self.id, field)

    def __str__(self) -> str:
        msg = f"{self.what} {self.id!r} not found"
        return f"{self.field}: {msg}" if self.field else msg


class Conflict(StoreError):
    """The write would break a rule of the stored data (a group's name taken, a trajectory still a group
    member); ``str()`` is the one-line message (the API answers 409)."""


class StorageUnavailable(RuntimeError):
    """The data directory can be neither written nor read: the server cannot start."""


def disk_full(exc: BaseException) -> bool:
    """Whether a storage failure is a full disk (or quota)."""
    if isinstance(exc, OSError):
        return exc.errno in (errno.ENOSPC, errno.EDQUOT)
    if isinstance(exc, sqlite3.Error):
        return "full" in str(exc).lower() or getattr(exc, "sqlite_errorcode", None) == sqlite3.SQLITE_FULL
    return False


def slugify(name: str, fallback: str = "item") -> str:
    """A short lower-case slug: letters, digits and single dashes, at most 48 characters."""
    s = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:48].strip("-")
    return s or fallback


class Db:
    """The connection: open (read-only when the data directory cannot be written), transactions, write
    hooks, meta keys.  The record kinds (trajectories, groups, documents, jobs) build on it."""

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
    def open(self) -> Self:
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
        kind = "full" if disk_full(cause) else "not writable"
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
