"""Parameter sets: the per-axis washout gains and break frequencies, tilt coordination and limiter, read from and written to JSON (:class:`ParameterSet`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..units import AXES
from ._common import FloatArray, _check_keys, _num, _vec3
from ._simulator import Simulator

PARAMS_SCHEMA_VERSION = 2
"""Version of the parameter-set JSON (2: optional tilt, initial_position_m, provenance)."""

TILT_TUNABLE = ("lowpass_omega_rad_s", "max_tilt_rad")
"""The residual-tilt settings a parameter set may carry (and the optimiser tunes), per horizontal axis."""


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParameterSet:
    """Six attenuation gains and six washout frequencies, in axis order surge..yaw.

    Attributes
    ----------
    gains : (6,) G, dimensionless, 0 < G <= 1 (up to 2 with ``allow_gain_above_one``)
    washouts : (6,) Omega, rad/s, 0 <= Omega <= 20
    tilt : optional residual-tilt settings per horizontal axis, ``{"surge": {"lowpass_omega_rad_s":
        1.2, "max_tilt_rad": 0.2}, "sway": {...}}`` (either axis, either field), applied over the
        simulator's own tilt channels by :meth:`apply`
    initial_position_m : optional (3,) cab rail position at the start of a run (surge, sway,
        heave), m, applied over the simulator's
    provenance : optional record of how an optimiser made the set (command, seed, version,
        trajectory hash, simulator); kept as given, written back with a ``schema_version``
    """

    gains: tuple[float, ...]
    washouts: tuple[float, ...]
    name: str = "parameters"
    notes: str = ""
    allow_gain_above_one: bool = False
    tilt: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    initial_position_m: tuple[float, float, float] | None = None
    provenance: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        g = tuple(float(x) for x in self.gains)
        w = tuple(float(x) for x in self.washouts)
        if len(g) != 6 or len(w) != 6:
            raise ValueError("a parameter set needs 6 gains and 6 washout frequencies")
        gmax = 2.0 if self.allow_gain_above_one else 1.0
        for a, gi, wi in zip(AXES, g, w, strict=True):
            if not (math.isfinite(gi) and 0.0 < gi <= gmax):
                raise ValueError(f"axes.{a}.gain = {gi:g} is outside (0, {gmax:g}]")
            if not (math.isfinite(wi) and 0.0 <= wi <= 20.0):
                raise ValueError(f"axes.{a}.washout = {wi:g} rad/s is outside [0, 20]")
        object.__setattr__(self, "gains", g)
        object.__setattr__(self, "washouts", w)
        _check_keys(self.tilt, {"surge", "sway"}, "tilt")
        tilt: dict[str, dict[str, float]] = {}
        for ax, td in self.tilt.items():
            _check_keys(td, set(TILT_TUNABLE), f"tilt.{ax}")
            tilt[ax] = {}
            for k in TILT_TUNABLE:
                if k in td:
                    hi = 50.0 if k == "lowpass_omega_rad_s" else math.pi / 2
                    tilt[ax][k] = _num(td, k, f"tilt.{ax}", lo=0.0, hi=hi, lo_open=True)
        object.__setattr__(self, "tilt", tilt)
        if self.initial_position_m is not None:
            object.__setattr__(self, "initial_position_m", _vec3(self.initial_position_m, "initial_position_m"))

    def apply(self, sim: Simulator) -> Simulator:
        """``sim`` with this set's tilt settings and initial position applied over its defaults.

        Validation of the result is the simulator's (e.g. a max tilt beyond the rotational limit).
        """
        if not self.tilt and self.initial_position_m is None:
            return sim
        kw: dict[str, Any] = {}
        for ax, td in self.tilt.items():
            kw[f"tilt_{ax}"] = replace(getattr(sim, f"tilt_{ax}"), **td)
        if self.initial_position_m is not None:
            kw["initial_position_m"] = self.initial_position_m
        return replace(sim, **kw)

    @classmethod
    def uniform(cls, gain: float, washout: float, name: str = "uniform") -> ParameterSet:
        return cls((gain,) * 6, (washout,) * 6, name)

    @classmethod
    def from_vector(cls, x: FloatArray, name: str = "parameters", notes: str = "") -> ParameterSet:
        """From ``x = (G_surge..G_yaw, Omega_surge..Omega_yaw)`` (the paper's P_mot order)."""
        return cls(tuple(float(v) for v in x[:6]), tuple(float(v) for v in x[6:12]), name, notes)

    def with_extras(self, tilt: Mapping[str, Mapping[str, float]] | None = None,
                    initial_position_m: tuple[float, float, float] | None = None) -> ParameterSet:
        """A copy carrying these tilt settings / initial position (None keeps the current ones)."""
        return replace(self, tilt=dict(self.tilt) if tilt is None else tilt,
                       initial_position_m=self.initial_position_m if initial_position_m is None
                       else initial_position_m)

    def vector(self) -> FloatArray:
        """``(G_surge..G_yaw, Omega_surge..Omega_yaw)``, shape (12,)."""
        return np.array(self.gains + self.washouts, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "name": self.name,
            "axes": {a: {"gain": g, "washout": w} for a, g, w in zip(AXES, self.gains, self.washouts, strict=True)},
            "notes": self.notes,
        }
        if self.allow_gain_above_one:
            d["allow_gain_above_one"] = True
        if self.tilt:
            d["tilt"] = {ax: dict(td) for ax, td in self.tilt.items()}
        if self.initial_position_m is not None:
            d["initial_position_m"] = dict(zip(AXES[:3], self.initial_position_m, strict=True))
        if self.provenance is not None:
            d["provenance"] = dict(self.provenance)
            d["schema_version"] = PARAMS_SCHEMA_VERSION
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ParameterSet:
        _check_keys(d, {"name", "axes", "notes", "allow_gain_above_one", "tilt", "initial_position_m", "provenance",
                        "schema_version"}, "parameter set")
        sv = d.get("schema_version", PARAMS_SCHEMA_VERSION)
        if isinstance(sv, bool) or not isinstance(sv, int) or not (1 <= sv <= PARAMS_SCHEMA_VERSION):
            raise ValueError(f"schema_version must be an integer 1..{PARAMS_SCHEMA_VERSION}, got {sv!r}")
        prov = d.get("provenance")
        if prov is not None and not isinstance(prov, Mapping):
            raise ValueError("provenance must be a JSON object")
        axes = d.get("axes")
        _check_keys(axes, set(AXES), "axes")
        assert isinstance(axes, Mapping)
        missing = [a for a in AXES if a not in axes]
        if missing:
            raise ValueError(f"axes: missing axis/axes {missing}")
        allow = bool(d.get("allow_gain_above_one", False))
        gmax = 2.0 if allow else 1.0
        g, w = [], []
        for a in AXES:
            _check_keys(axes[a], {"gain", "washout"}, f"axes.{a}")
            g.append(_num(axes[a], "gain", f"axes.{a}", lo=0.0, hi=gmax, lo_open=True))
            w.append(_num(axes[a], "washout", f"axes.{a}", lo=0.0, hi=20.0))
        name = d.get("name", "parameters")
        notes = d.get("notes", "")
        if not isinstance(name, str) or not isinstance(notes, str):
            raise ValueError("name and notes must be strings")
        tilt = d.get("tilt", {})
        if tilt is None:
            tilt = {}
        ip = d.get("initial_position_m")
        return cls(tuple(g), tuple(w), name, notes, allow, tilt,
                   None if ip is None else _vec3(ip, "initial_position_m"),
                   None if prov is None else dict(prov))


def load_parameter_set(src: str | os.PathLike[str] | Mapping[str, Any]) -> ParameterSet:
    """A :class:`ParameterSet` from a JSON file path or an already-parsed dict."""
    if isinstance(src, Mapping):
        return ParameterSet.from_dict(src)
    p = Path(src)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise ValueError(f"cannot read parameter set {str(src)!r}: {e.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"parameter set {str(src)!r} is not valid JSON: {e}") from None
    ps = ParameterSet.from_dict(d)
    if "name" not in d:
        ps = replace(ps, name=p.stem)
    return ps
