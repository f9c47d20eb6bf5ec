"""Jobs: kind, status, request, progress, result and error; ids are integers as strings."""

from __future__ import annotations

import json
import sqlite3
import time
from typing import Any

from ._db import Db, NotFound, log

JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
TERMINAL_STATUSES = frozenset({"done", "failed", "cancelled", "interrupted"})


def _job_number_ok(jid: str) -> bool:
    """ASCII digits within SQLite's integer range (``"²"`` is a digit to ``str.isdigit``)."""
    return jid.isascii() and jid.isdigit() and len(jid) <= 19 and int(jid) <= 2**63 - 1

class Jobs(Db):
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
