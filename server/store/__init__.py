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
trajectory that is a member of a group cannot be deleted (:class:`Conflict` naming the group): a group's
robust result must not change under it.  The request's checks live in :mod:`server.groups`.

The store raises storage errors only: :class:`NotFound` and :class:`Conflict` (both :class:`StoreError`),
and SQLite's / the OS's own; :mod:`server.errors` answers them over HTTP.

Schema migrations are additive (``CREATE TABLE IF NOT EXISTS``): a data dir made by an earlier
version opens with everything intact and gains the new tables; ``meta.schema_version`` records the
version that last opened it (:data:`SCHEMA_VERSION`).

One module per record kind: ``_db`` (connection, schema, errors), ``_trajectories``, ``_groups``,
``_documents`` (parameter sets, simulators), ``_jobs``; :class:`Store` is all of them.
"""

from __future__ import annotations

from ._db import (
    DB_FILENAME,
    SCHEMA_VERSION,
    Conflict,
    NotFound,
    StorageUnavailable,
    StoreError,
    disk_full,
    slugify,
)
from ._documents import Documents
from ._groups import GroupMember, Groups
from ._jobs import JOB_STATUSES, TERMINAL_STATUSES, Jobs
from ._trajectories import TrajectoryMeta

__all__ = ["Store", "StoreError", "NotFound", "Conflict", "StorageUnavailable", "DB_FILENAME", "slugify",
           "TERMINAL_STATUSES", "JOB_STATUSES", "SCHEMA_VERSION", "GroupMember", "TrajectoryMeta", "disk_full"]


class Store(Groups, Documents, Jobs):
    """The SQLite store.  Thread-safe; open with :meth:`open`, close with :meth:`close`."""
