"""Parameter sets and simulators: their product-spec section 4 JSON, the same table shape."""

from __future__ import annotations

import json
import sqlite3
import time
from typing import Any

import motioncore as mc

from ._db import Db, NotFound

_KIND = {"parameter_sets": "parameter set", "simulators": "simulator"}
"""Document table -> the kind named in a ``NotFound``."""


class Documents(Db):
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
