"""First-start seeding of the store: sample trajectories, parameter sets and simulators.

Runs once per data dir (recorded in the ``meta`` table as ``seeded``):

- every ``sample_trajectories/*.csv`` that parses as a canonical trajectory (others are
  skipped with a log line saying why);
- every ``sample_trajectories/*.json`` that parses as a parameter set (section 4), or else as a
  simulator config; other JSON (column mappings, notes) is skipped;
- the shipped simulators (``vms``, ``hexapod``) under their own names as ids;
- the built-in parameter set ``paper-illustrative`` (G 0.75, Omega 0.3 rad/s on every axis);
- every family ``sample_trajectories/families/*/family.json`` as a group (:func:`server.groups.seed_families`:
  its members uploaded as trajectories, held-out flags kept; once per family, also into a store seeded
  before the family shipped).  The three double-pulse samples are *not* made a group: they are three
  different single-axis tests, not one task flown several times, and a robust mean over them means nothing.

The first screen compares the Shuttle's hand-tuned ``shuttle_standard.json`` (set A) with the
optimiser's ``shuttle_optimised.json`` (set B): they get the fixed ids in :data:`FIRST_SCREEN`,
which the dashboard looks for.  A shipped file that a store seeded before it existed is added
once later (recorded in ``meta`` as ``seeded:<id>``, so deleting it keeps it deleted).  Without
the optimised file the dashboard falls back to another set as B.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import motioncore as mc

from .store import NotFound, Store

__all__ = ["seed_store", "PAPER_ILLUSTRATIVE", "FIRST_SCREEN"]

log = logging.getLogger("motiontune.seed")

PAPER_ILLUSTRATIVE = mc.ParameterSet((0.75,) * 6, (0.3,) * 6, "paper-illustrative",
                                     "Built in: G 0.75 and Omega 0.3 rad/s on all six axes.")

FIRST_SCREEN = {"shuttle_standard.json": "shuttle-standard", "shuttle_optimised.json": "shuttle-optimised"}
"""Shipped parameter-set files -> the store ids the dashboard opens with (set A, set B)."""


def seed_store(store: Store, samples_dir: Path | None) -> dict[str, int]:
    """Seed an empty store once; returns counts of what was added (all zero if already seeded)."""
    from .groups import seed_families

    counts = {"trajectories": 0, "parameter_sets": 0, "simulators": 0, "skipped": 0, "groups": 0}
    if store.get_meta("seeded") is not None:
        counts["parameter_sets"] += _seed_first_screen_late(store, samples_dir)
        counts["groups"] += seed_families(store, samples_dir)
        return counts
    for name in mc.shipped_simulators():
        try:
            store.add_simulator(mc.load_simulator(name), origin="builtin", doc_id=name)
            counts["simulators"] += 1
        except Exception as e:  # noqa: BLE001 - a broken shipped file must not stop the server
            log.warning("seed: shipped simulator %s skipped: %s", name, e)
    store.add_parameter_set(PAPER_ILLUSTRATIVE, origin="builtin", doc_id="paper-illustrative")
    counts["parameter_sets"] += 1
    if samples_dir is not None and samples_dir.is_dir():
        for p in sorted(samples_dir.glob("*.csv")):
            try:
                traj = mc.parse_trajectory(p.read_bytes(), name=p.stem)
            except (ValueError, OSError) as e:
                log.warning("seed: %s skipped: %s", p.name, str(e).splitlines()[0] if str(e) else type(e).__name__)
                counts["skipped"] += 1
                continue
            store.add_trajectory(traj, p.name)
            counts["trajectories"] += 1
        for p in sorted(samples_dir.glob("*.json")):
            try:
                d = json.loads(p.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
                log.warning("seed: %s skipped: not readable JSON (%s)", p.name, e)
                counts["skipped"] += 1
                continue
            if not isinstance(d, dict):
                counts["skipped"] += 1
                continue
            try:
                ps = _parameter_set(d, p)
                doc_id = FIRST_SCREEN.get(p.name)
                store.add_parameter_set(ps, origin="seed", doc_id=doc_id)
                if doc_id is not None:
                    store.set_meta(f"seeded:{doc_id}", p.name)
                counts["parameter_sets"] += 1
                continue
            except ValueError:
                pass
            try:
                sim = mc.Simulator.from_dict(d)
                store.add_simulator(sim, origin="seed")
                counts["simulators"] += 1
            except ValueError as e:
                log.info("seed: %s is neither a parameter set nor a simulator (%s); skipped", p.name, e)
                counts["skipped"] += 1
    # recorded before the families: each family has its own meta key and is retried at the next start
    # if it cannot be stored now (a full disk), while the samples above must never be seeded twice
    store.set_meta("seeded", json.dumps(counts))
    counts["groups"] += seed_families(store, samples_dir)
    log.info("seeded the store: %s", counts)
    return counts


def _parameter_set(d: dict[str, object], p: Path) -> mc.ParameterSet:
    """A parameter set (with its optimiser provenance, if any) from a JSON object (``ValueError`` if it is none)."""
    ps = mc.ParameterSet.from_dict(d)
    if "name" not in d:
        ps = dataclasses.replace(ps, name=p.stem.removesuffix(".params"))
    return ps


def _seed_first_screen_late(store: Store, samples_dir: Path | None) -> int:
    """Add a first-screen set whose file shipped after this store was seeded (once per id)."""
    added = 0
    if samples_dir is None or not samples_dir.is_dir():
        return added
    for fname, doc_id in FIRST_SCREEN.items():
        p = samples_dir / fname
        if not p.is_file() or store.get_meta(f"seeded:{doc_id}") is not None:
            continue
        try:
            store.get_parameter_set(doc_id)
            store.set_meta(f"seeded:{doc_id}", fname)
            continue
        except NotFound:
            pass
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
            if not isinstance(d, dict):
                raise ValueError("not a JSON object")
            ps = _parameter_set(d, p)
        except (OSError, UnicodeDecodeError, ValueError) as e:
            log.warning("seed: %s skipped: %s", fname, e)
            continue
        store.add_parameter_set(ps, origin="seed", doc_id=doc_id)
        store.set_meta(f"seeded:{doc_id}", fname)
        log.info("seeded %s as parameter set %r", fname, doc_id)
        added += 1
    return added
