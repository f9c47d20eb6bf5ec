"""The optimiser's metadata on a parameter set: ``schema_version`` and ``provenance``.

Product spec section 4: "an optimiser's output also carries its provenance (command, seed,
version, trajectory hash, simulator) and a ``schema_version``".  The CLI's ``--out`` file and a
stored optimiser result carry them at the top level, next to ``name``, ``axes``, ``notes``,
``tilt`` and ``initial_position_m``.  The core's ``ParameterSet.from_dict`` validates the
numbers; the metadata is not part of the set's behaviour, so the server and the CLI split it off
before handing the rest to the core, and keep it alongside.

Import-light (no numpy, no motioncore at import time): the CLI imports it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from motioncore import ParameterSet

__all__ = ["META_KEYS", "split_meta", "load_parameter_set", "parameter_set_from_dict"]

META_KEYS = ("schema_version", "provenance")
"""Top-level keys of a parameter-set JSON that describe where it came from, not what it does."""


def split_meta(d: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the section 4 set without the metadata, the metadata) of a parameter-set JSON object.

    ``schema_version`` must be an integer and ``provenance`` an object when present (else
    ``ValueError`` naming the field).
    """
    core = {k: v for k, v in d.items() if k not in META_KEYS}
    meta = {k: d[k] for k in META_KEYS if k in d and d[k] is not None}
    sv = meta.get("schema_version")
    if sv is not None and (not isinstance(sv, int) or isinstance(sv, bool)):
        raise ValueError(f"schema_version must be an integer, got {sv!r}")
    pv = meta.get("provenance")
    if pv is not None and not isinstance(pv, Mapping):
        raise ValueError("provenance must be a JSON object")
    return core, meta


def parameter_set_from_dict(d: Mapping[str, Any]) -> ParameterSet:
    """``motioncore.ParameterSet.from_dict`` of ``d`` with the metadata keys split off."""
    import motioncore as mc

    if not isinstance(d, Mapping):
        raise ValueError("parameter set must be a JSON object")
    core, _ = split_meta(d)
    return mc.ParameterSet.from_dict(core)


def load_parameter_set(src: str | os.PathLike[str]) -> ParameterSet:
    """``motioncore.load_parameter_set`` that also reads an optimiser's output (with metadata)."""
    import motioncore as mc

    p = Path(src)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return mc.load_parameter_set(src)  # the core's own messages for unreadable / invalid files
    if not (isinstance(d, dict) and any(k in d for k in META_KEYS)):
        return mc.load_parameter_set(src)
    core, _ = split_meta(d)
    if "name" not in core:
        core["name"] = p.stem
    return mc.ParameterSet.from_dict(core)
