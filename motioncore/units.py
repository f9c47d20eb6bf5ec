"""Unit conversions and header-unit parsing, in one place.

The core computes in SI (m, s, rad, m/s^2, rad/s^2).  Every conversion between SI and the
display/file units (ft, deg, g) goes through this module: the CSV reader, the importers,
the server models and the reports all use it.
"""

from __future__ import annotations

import math

__all__ = [
    "G0",
    "FT",
    "DEG",
    "AXES",
    "TRANSLATIONAL",
    "ROTATIONAL",
    "ACCEL_UNITS",
    "ANGACC_UNITS",
    "RATE_UNITS",
    "unit_factor",
    "normalise_unit",
    "UNIT_SYSTEMS",
    "SYSTEM_UNITS",
    "system_unit",
    "axis_unit",
    "from_si",
]

G0: float = 9.80665
"""Standard gravity, m/s^2."""
FT: float = 0.3048
"""One foot in metres."""
DEG: float = math.pi / 180.0
"""One degree in radians."""

AXES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
"""Axis order used everywhere: translational x, y, z then rotational about x, y, z."""
TRANSLATIONAL: tuple[str, ...] = AXES[:3]
ROTATIONAL: tuple[str, ...] = AXES[3:]

#: factor to SI for translational specific-force units
ACCEL_UNITS: dict[str, float] = {"m/s^2": 1.0, "ft/s^2": FT, "g": G0}
#: factor to SI for angular-acceleration units
ANGACC_UNITS: dict[str, float] = {"rad/s^2": 1.0, "deg/s^2": DEG}
#: factor to SI for angular-rate units
RATE_UNITS: dict[str, float] = {"rad/s": 1.0, "deg/s": DEG}
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3}
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "ft": FT}
ANGLE_UNITS: dict[str, float] = {"rad": 1.0, "deg": DEG}

_ALIASES = {
    "m/s2": "m/s^2", "m/s/s": "m/s^2", "m/sec2": "m/s^2", "m/sec^2": "m/s^2", "mps2": "m/s^2",
    "ft/s2": "ft/s^2", "ft/sec2": "ft/s^2", "ft/sec^2": "ft/s^2", "ft/s/s": "ft/s^2", "fps2": "ft/s^2",
    "rad/s2": "rad/s^2", "rad/sec2": "rad/s^2", "rad/sec^2": "rad/s^2",
    "deg/s2": "deg/s^2", "deg/sec2": "deg/s^2", "deg/sec^2": "deg/s^2",
    "rad/sec": "rad/s", "deg/sec": "deg/s", "sec": "s", "g0": "g", "gs": "g",
}


def normalise_unit(unit: str) -> str:
    """Canonical spelling of a unit string (lower case, ``^`` for powers, ``s`` for seconds)."""
    u = unit.strip().lower().replace(" ", "").replace("²", "^2")
    return _ALIASES.get(u, u)


def unit_factor(unit: str, kind: str) -> float:
    """Factor that converts a value in ``unit`` to SI for a quantity of ``kind``.

    Parameters
    ----------
    unit : str
        Unit as written in a header, e.g. ``"ft/s^2"``.
    kind : {"accel", "angacc", "rate", "time", "length", "angle"}
        The physical quantity.

    Raises
    ------
    ValueError
        If the unit is not accepted for that quantity; the message lists the accepted ones.
    """
    tables = {
        "accel": ACCEL_UNITS,
        "angacc": ANGACC_UNITS,
        "rate": RATE_UNITS,
        "time": TIME_UNITS,
        "length": LENGTH_UNITS,
        "angle": ANGLE_UNITS,
    }
    if kind not in tables:
        raise ValueError(f"unknown quantity kind {kind!r}")
    table = tables[kind]
    u = normalise_unit(unit)
    if u not in table:
        raise ValueError(f"unit {unit!r} is not accepted here; use one of {', '.join(table)}")
    return table[u]


#: The unit systems of outputs (CLI ``--units``, reports): ``si``, or ``paper``, the paper's and the UI's
#: default display (ft/s^2, deg/s^2, deg/s, ft, deg).
UNIT_SYSTEMS: tuple[str, ...] = ("si", "paper")
#: Per unit system, the unit of each quantity kind (the kinds of :func:`unit_factor`).
SYSTEM_UNITS: dict[str, dict[str, str]] = {
    "si": {"accel": "m/s^2", "angacc": "rad/s^2", "rate": "rad/s", "length": "m", "angle": "rad", "time": "s"},
    "paper": {"accel": "ft/s^2", "angacc": "deg/s^2", "rate": "deg/s", "length": "ft", "angle": "deg", "time": "s"},
}


def system_unit(system: str, kind: str) -> str:
    """The unit of a quantity ``kind`` in a unit ``system`` (:data:`UNIT_SYSTEMS`), e.g. ``("paper", "angacc")``
    -> ``"deg/s^2"``; an unknown system or kind is a ValueError naming the accepted ones."""
    if system not in SYSTEM_UNITS:
        raise ValueError(f"unknown unit system {system!r}; use one of {', '.join(UNIT_SYSTEMS)}")
    units = SYSTEM_UNITS[system]
    if kind not in units:
        raise ValueError(f"unknown quantity kind {kind!r}")
    return units[kind]


def axis_unit(system: str, axis: str, translational: str = "accel", rotational: str = "angacc") -> str:
    """The unit of ``axis``' quantity in ``system``: ``translational`` kind for surge/sway/heave, ``rotational``
    for roll/pitch/yaw (e.g. ``rotational="rate"`` for a sensed angular rate)."""
    return system_unit(system, rotational if axis in ROTATIONAL else translational)


def from_si(value: float, kind: str, system: str) -> float:
    """An SI value of quantity ``kind`` in the unit ``system`` (``value / factor``; SI returns it unchanged)."""
    return value / unit_factor(system_unit(system, kind), kind)
