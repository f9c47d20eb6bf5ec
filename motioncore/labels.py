"""User-facing labels for the optimiser's internal names, and its "worst constraint" in words.

The optimiser names searched parameters ``surge.gain``, ``tilt.surge.max_tilt_rad``,
``initial_position.heave`` and constraints ``travel.pitch``, ``leg_stroke.leg3``,
``no_worse.roll`` ...; every constraint is a value that is ``<= 0`` when met, a fraction of its
limit (``travel.pitch = -0.026``: pitch travel at 97.4 % of its limit).  These functions say the
same for a person: :func:`parameter_label`, :func:`constraint_label`, :func:`worst_constraint_text`,
and :func:`labelled` adds them to an optimisation result's JSON (``labels`` and ``summary``), which
the server's job results carry.
"""

from __future__ import annotations

import math
import re
from typing import Any

__all__ = ["parameter_label", "constraint_label", "worst_constraint_text", "labelled"]

_PARAM_FIELDS = {"gain": "gain G", "washout": "washout frequency \u03a9 (rad/s)",
                 "lowpass_omega_rad_s": "tilt low-pass frequency (rad/s)", "max_tilt_rad": "largest tilt angle (rad)"}
_CONSTRAINTS = {
    "travel": "{a} travel during the run",
    "travel_tail": "{a} travel during the settling tail",
    "final_offset": "{a} offset from neutral at the end",
    "position_limited": "{a} position limiter acting",
    "leg_stroke": "{a} stroke during the run",
    "leg_stroke_tail": "{a} stroke during the settling tail",
    "leg_velocity": "{a} velocity",
    "leg_acceleration": "{a} acceleration",
    "no_worse": "{a} RMS error no worse than the start set's",
    "keep_cues": "{a} cue kept (Sinacori gain K at least the floor x the start set's)",
    "fidelity": "{a} fidelity class at least the one asked",
}


def _axis(a: str) -> str:
    m = re.fullmatch(r"leg(\d)", a)
    return f"leg {m.group(1)}" if m else a


def parameter_label(name: str) -> str:
    """``"surge.gain"`` -> ``"surge gain G"``; ``"tilt.surge.max_tilt_rad"`` -> ``"surge tilt:
    largest tilt angle (rad)"``; ``"initial_position.heave"`` -> ``"heave initial position (m or
    rad)"``; an unknown name is returned as it is."""
    parts = name.split(".")
    if len(parts) == 2 and parts[0] == "initial_position":
        return f"{parts[1]} initial position (m or rad)"
    if len(parts) == 2 and parts[1] in _PARAM_FIELDS:
        return f"{parts[0]} {_PARAM_FIELDS[parts[1]]}"
    if len(parts) == 3 and parts[0] == "tilt" and parts[2] in _PARAM_FIELDS:
        return f"{parts[1]} tilt: {_PARAM_FIELDS[parts[2]]}"
    return name


def constraint_label(name: str) -> str:
    """``"travel.pitch"`` -> ``"pitch travel during the run"``, ``"leg_stroke.leg3"`` -> ``"leg 3
    stroke during the run"``; an unknown name is returned as it is."""
    kind, _, axis = name.partition(".")
    tpl = _CONSTRAINTS.get(kind)
    return tpl.format(a=_axis(axis)) if tpl and axis else name


def worst_constraint_text(value: float | None, name: str | None = None) -> str | None:
    """The worst (largest) constraint value in words: ``-0.0262`` -> ``"every limit met; the
    tightest has 2.6 % to spare"``; ``0.15`` -> ``"a limit is exceeded by 15 %"``; None for no value."""
    if value is None or not math.isfinite(value):
        return None
    what = f" ({constraint_label(name)})" if name else ""
    if value <= 0:
        return f"every limit met; the tightest{what} has {-100 * value:.1f} % to spare"
    return f"a limit{what} is exceeded by {100 * value:.1f} %"


_DOTTED = re.compile(r"\b[a-z_]+(?:\.[a-z0-9_]+)+\b")
_WORST = re.compile(r"worst constraint ([+-]?\d+(?:\.\d+)?)")


def _plain(message: str, params: set[str], cons: set[str]) -> str:
    def name(m: re.Match[str]) -> str:
        s = m.group(0)
        if s in params:
            return parameter_label(s)
        if s in cons:
            return constraint_label(s)
        return s

    out = _WORST.sub(lambda m: worst_constraint_text(float(m.group(1))) or m.group(0), message)
    return _DOTTED.sub(name, out)


def labelled(result: dict[str, Any]) -> dict[str, Any]:
    """An optimisation result's JSON (``OptimizationResult.to_dict()``) with ``labels`` (``parameters``
    and ``constraints``: internal name -> label, for every name the result uses, and ``at_bounds``:
    the labels of the parameters that ended at a search bound) and ``summary``: its message with
    every internal name replaced by its label and the worst constraint said in words."""
    rules = result.get("rules") or {}
    params = set(rules.get("parameters") or []) | set(result.get("at_bounds") or [])
    cons = set(rules.get("constraints") or [])
    labels = {"parameters": {p: parameter_label(p) for p in sorted(params)},
              "constraints": {c: constraint_label(c) for c in sorted(cons)},
              "at_bounds": [parameter_label(p) for p in result.get("at_bounds") or []]}
    return {**result, "labels": labels, "summary": _plain(str(result.get("message", "")), params, cons)}
