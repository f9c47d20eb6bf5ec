"""Simulators: the motion base's travel limits per axis, tilt channel, actuators, the hexapod's geometry, and the shipped ones (:class:`Simulator`, :func:`load_simulator`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..hexapod import HexapodGeometry
from ..units import AXES, ROTATIONAL
from ._common import LIMITER_MODES, FloatArray, _check_keys, _num, _vec3


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AxisLimits:
    """Travel limits of one axis, SI: m, m/s, m/s^2, m/s^3 (rad... for rotational axes).

    ``jerk`` = inf means no jerk limiting.
    """

    position: float
    velocity: float
    acceleration: float
    jerk: float = math.inf


@dataclass(frozen=True)
class TiltChannel:
    """Residual-tilt channel of one horizontal axis (surge -> pitch tilt, sway -> roll tilt).

    The scaled specific force is low-passed (2nd order, ``lowpass_omega_rad_s``,
    ``lowpass_damping``), turned into a target tilt ``asin(lp/g)`` clipped at ``max_tilt_rad``,
    and followed with the tilt rate bounded by ``rate_limit_rad_s`` and the tilt angular
    acceleration by ``accel_limit_rad_s2`` (so the false rotational cue is of physical size).

    The demand is saturated *before* the low-pass, smoothly: linear up to ``saturation_knee`` x
    g sin(max tilt), then a tanh knee that approaches g sin(max tilt) (docs/drive.md, step 2).
    A clip after the low-pass would make the tilt's angular acceleration jump each time the
    target entered or left the clip.
    """

    enabled: bool = True
    lowpass_omega_rad_s: float = 1.0
    lowpass_damping: float = 1.0
    rate_limit_rad_s: float = 3.0 * math.pi / 180
    accel_limit_rad_s2: float = 8.0 * math.pi / 180
    max_tilt_rad: float = 11.0 * math.pi / 180
    saturation_knee: float = 0.8


@dataclass(frozen=True)
class ActuatorAxis:
    """One axis of the motion base's actuator model: position in, position out through
    1 / (s^2/wn^2 + 2 zeta s/wn + 1) (unit DC gain)."""

    natural_frequency_rad_s: float
    damping: float


@dataclass(frozen=True)
class BaseModel:
    """The motion base after the drive (docs/drive.md, 'Base model'): the commanded pose is delayed by
    ``delay_s`` (a whole number of drive steps), then each axis with an entry in ``actuator`` (surge..yaw;
    None = ideal) follows it through its 2nd-order bandwidth.  The produced cues, the legs and the
    travel sums are then the base's actual motion."""

    delay_s: float = 0.0
    actuator: tuple[ActuatorAxis | None, ...] = (None,) * 6

    def to_dict(self) -> dict[str, Any]:
        return {"delay_s": self.delay_s,
                "actuator": {a: asdict(ax) for a, ax in zip(AXES, self.actuator, strict=True) if ax is not None}}

    @classmethod
    def from_dict(cls, d: Any) -> BaseModel:
        if not isinstance(d, Mapping):
            raise ValueError("base_model must be an object {delay_s, actuator} (or null for none)")
        _check_keys(d, {"delay_s", "actuator"}, "base_model")
        delay = _num(d, "delay_s", "base_model") if "delay_s" in d else 0.0
        act_d = d.get("actuator", {}) or {}
        if not isinstance(act_d, Mapping):
            raise ValueError("base_model.actuator must be an object of axes (surge..yaw)")
        _check_keys(act_d, set(AXES), "base_model.actuator")
        act: list[ActuatorAxis | None] = []
        for a in AXES:
            ad = act_d.get(a)
            if ad is None:
                act.append(None)
                continue
            if not isinstance(ad, Mapping):
                raise ValueError(f"base_model.actuator.{a} must be an object {{natural_frequency_rad_s, damping}}")
            _check_keys(ad, {"natural_frequency_rad_s", "damping"}, f"base_model.actuator.{a}")
            for req in ("natural_frequency_rad_s", "damping"):
                if req not in ad:
                    raise ValueError(f"base_model.actuator.{a}: missing field {req!r}")
            act.append(ActuatorAxis(_num(ad, "natural_frequency_rad_s", f"base_model.actuator.{a}"),
                                    _num(ad, "damping", f"base_model.actuator.{a}")))
        return cls(delay, tuple(act))


_TRANS_SUFFIX = {"position": "position_m", "velocity": "velocity_m_s", "acceleration": "acceleration_m_s2",
                 "jerk": "jerk_m_s3"}
_ROT_SUFFIX = {"position": "position_rad", "velocity": "velocity_rad_s", "acceleration": "acceleration_rad_s2",
               "jerk": "jerk_rad_s3"}


@dataclass(frozen=True)
class Simulator:
    """Hardware and fixed drive settings.  All SI.

    Attributes
    ----------
    limits : per axis (surge..yaw) :class:`AxisLimits`
    long_axis : ``"sway"`` or ``"surge"`` — which horizontal rail is the long one (documentation,
        3D envelope; the two tilt channels carry the axis-specific dynamics)
    pilot_offset_m : (3,) pilot station relative to the cab's centre of rotation, body axes, m
    tilt : residual-tilt channels for ``"surge"`` (pitch tilt) and ``"sway"`` (roll tilt)
    turn_coordination : remove the gravity carried by cab tilt/roll from the translational demand
    offset_compensation : subtract the pilot-offset false cue from the translational demand
    damping : washout-filter damping ratio zeta
    limiter_mode : ``"optimizer"`` (position limiting off; the optimiser enforces travel),
        ``"operational"`` (all limits enforced) or ``"off"``
    rate_hz : drive rate, Hz
    braking_fraction : fraction of the acceleration limit used to brake before a position limit
    kinematics : ``"full"`` (rotations, Euler kinematics) or ``"linear"`` (small-angle: each axis
        independent — used by the pure-filter mode)
    initial_position_m : (3,) cab rail position (surge, sway, heave) at the start of a run, m; the
        washout returns the cab towards the zero pose from there
    settling_tail_s : after the trajectory the drive continues on a rest input (desired
        accelerations 0, heave -g) for this long; travel limits must hold during it too
    neutral_tolerance : the cab must end the tail within this fraction of every limit of the
        zero pose (rotations by their total angle, washout + tilt)
    hexapod : optional six-actuator geometry (:class:`~motioncore.hexapod.HexapodGeometry`); with
        one, feasibility is in leg space (stroke x margin, leg velocity and acceleration) and the
        per-axis ``limits`` are for reference and the limiter's velocity/acceleration stages;
        ``pilot_offset_m`` must then be the geometry's pilot point relative to its centre of rotation
    """

    name: str
    limits: tuple[AxisLimits, ...]
    long_axis: str = "sway"
    pilot_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tilt_surge: TiltChannel = field(default_factory=TiltChannel)
    tilt_sway: TiltChannel = field(default_factory=TiltChannel)
    turn_coordination: bool = True
    offset_compensation: bool = False
    damping: float = 0.7
    limiter_mode: str = "optimizer"
    rate_hz: float = 100.0
    braking_fraction: float = 0.8
    kinematics: str = "full"
    initial_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    settling_tail_s: float = 30.0
    neutral_tolerance: float = 0.05
    notes: str = ""
    hexapod: HexapodGeometry | None = None
    base_model: BaseModel | None = None

    def __post_init__(self) -> None:
        if len(self.limits) != 6:
            raise ValueError("limits needs 6 axes")
        for a, lim in zip(AXES, self.limits, strict=True):
            for k in ("position", "velocity", "acceleration"):
                v = getattr(lim, k)
                if not (math.isfinite(v) and v > 0):
                    raise ValueError(f"limits.{a}.{k} must be positive and finite, got {v}")
            if not lim.jerk > 0:
                raise ValueError(f"limits.{a}.jerk must be positive (or null for none)")
        if self.long_axis not in ("surge", "sway"):
            raise ValueError(f"long_axis must be 'surge' or 'sway', got {self.long_axis!r}")
        if self.limiter_mode not in LIMITER_MODES:
            raise ValueError(f"limiter_mode must be one of {LIMITER_MODES}, got {self.limiter_mode!r}")
        if self.kinematics not in ("full", "linear"):
            raise ValueError(f"kinematics must be 'full' or 'linear', got {self.kinematics!r}")
        if not (0.05 <= self.damping <= 2.0):
            raise ValueError(f"damping = {self.damping} is outside [0.05, 2]")
        if not (10.0 <= self.rate_hz <= 2000.0):
            raise ValueError(f"rate_hz = {self.rate_hz} is outside [10, 2000]")
        if not (0.05 <= self.braking_fraction <= 1.0):
            raise ValueError(f"braking_fraction = {self.braking_fraction} is outside [0.05, 1]")
        if len(self.pilot_offset_m) != 3 or not all(math.isfinite(v) and abs(v) < 100 for v in self.pilot_offset_m):
            raise ValueError("pilot_offset_m must be 3 finite numbers (m), each |r| < 100")
        if len(self.initial_position_m) != 3 or not all(math.isfinite(v) for v in self.initial_position_m):
            raise ValueError("initial_position_m must be 3 finite numbers (m)")
        for a, x0, lim in zip(AXES[:3], self.initial_position_m, self.limits[:3], strict=True):
            if abs(x0) > lim.position:
                raise ValueError(f"initial_position_m.{a} = {x0:g} m is outside the position limit +-{lim.position:g} m")
        if not (0.0 <= self.settling_tail_s <= 600.0):
            raise ValueError(f"settling_tail_s = {self.settling_tail_s} is outside [0, 600]")
        if not (0.0 < self.neutral_tolerance <= 1.0):
            raise ValueError(f"neutral_tolerance = {self.neutral_tolerance} is outside (0, 1]")
        for nm, tc, rot in (("tilt.surge", self.tilt_surge, 4), ("tilt.sway", self.tilt_sway, 3)):
            if not (0.01 <= tc.lowpass_omega_rad_s <= 50):
                raise ValueError(f"{nm}.lowpass_omega_rad_s = {tc.lowpass_omega_rad_s} is outside [0.01, 50]")
            if not (0.1 <= tc.lowpass_damping <= 5):
                raise ValueError(f"{nm}.lowpass_damping = {tc.lowpass_damping} is outside [0.1, 5]")
            for k in ("rate_limit_rad_s", "accel_limit_rad_s2"):
                if not getattr(tc, k) > 0:
                    raise ValueError(f"{nm}.{k} must be positive")
            if not (0 < tc.max_tilt_rad < math.pi / 2):
                raise ValueError(f"{nm}.max_tilt_rad must be in (0, pi/2)")
            if tc.enabled and tc.max_tilt_rad > self.limits[rot].position * (1 + 1e-9):
                raise ValueError(f"{nm}.max_tilt_rad = {tc.max_tilt_rad:g} rad exceeds the {AXES[rot]} position "
                                 f"limit {self.limits[rot].position:g} rad")
            if not (0.0 <= tc.saturation_knee < 1.0):
                raise ValueError(f"{nm}.saturation_knee = {tc.saturation_knee} is outside [0, 1)")
        if self.base_model is not None:
            bm = self.base_model
            if len(bm.actuator) != 6:
                raise ValueError("base_model.actuator needs 6 axes (None for an ideal one)")
            steps = bm.delay_s * self.rate_hz
            if not (0.0 <= bm.delay_s <= 1.0):
                raise ValueError(f"base_model.delay_s = {bm.delay_s} is outside [0, 1] s")
            if abs(steps - round(steps)) > 1e-6:
                raise ValueError(f"base_model.delay_s = {bm.delay_s} s is not a whole number of drive steps "
                                 f"(1/rate_hz = {1 / self.rate_hz:g} s): use a multiple of it")
            for a, ax in zip(AXES, bm.actuator, strict=True):
                if ax is None:
                    continue
                if not (0.0 < ax.natural_frequency_rad_s <= 2 * math.pi * self.rate_hz):
                    raise ValueError(f"base_model.actuator.{a}.natural_frequency_rad_s = {ax.natural_frequency_rad_s}"
                                     f" is outside (0, 2 pi rate_hz = {2 * math.pi * self.rate_hz:g}]")
                if not (0.05 <= ax.damping <= 5.0):
                    raise ValueError(f"base_model.actuator.{a}.damping = {ax.damping} is outside [0.05, 5]")
        if self.hexapod is not None:
            if not isinstance(self.hexapod, HexapodGeometry):
                raise ValueError("hexapod must be a HexapodGeometry")
            want = self.hexapod.pilot_offset_m
            if max(abs(a - b) for a, b in zip(self.pilot_offset_m, want, strict=True)) > 1e-9:
                raise ValueError(f"pilot_offset_m = {list(self.pilot_offset_m)} disagrees with the hexapod geometry: "
                                 f"hexapod.pilot_point_m - hexapod.centre_of_rotation_m = {list(want)} (leave "
                                 f"pilot_offset_m out and it is derived)")

    # convenience -----------------------------------------------------------------------
    def position_limits(self) -> FloatArray:
        """(6,) position limits, m or rad."""
        return np.array([lim.position for lim in self.limits])

    def pure_filter(self) -> Simulator:
        """This simulator with tilt, coordination, limiter, pilot offset off and small-angle kinematics.

        Every axis is then exactly H(s) = G s^2 / (s^2 + 2 zeta Omega s + Omega^2).  A hexapod keeps its
        legs (its pilot point moves to the centre of rotation).
        """
        hexa = self.hexapod
        if hexa is not None:
            hexa = replace(hexa, pilot_point_m=hexa.centre_of_rotation_m.copy())
        return replace(
            self,
            hexapod=hexa,
            name=f"{self.name}-pure-filter",
            pilot_offset_m=(0.0, 0.0, 0.0),
            tilt_surge=replace(self.tilt_surge, enabled=False),
            tilt_sway=replace(self.tilt_sway, enabled=False),
            turn_coordination=False,
            offset_compensation=False,
            limiter_mode="off",
            kinematics="linear",
        )

    # JSON --------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        lim: dict[str, Any] = {}
        for a, li in zip(AXES, self.limits, strict=True):
            suf = _ROT_SUFFIX if a in ROTATIONAL else _TRANS_SUFFIX
            lim[a] = {suf[k]: (None if (k == "jerk" and math.isinf(v)) else v) for k, v in asdict(li).items()}
        return {
            "name": self.name,
            "limits": lim,
            "long_axis": self.long_axis,
            "pilot_offset_m": list(self.pilot_offset_m),
            "tilt": {"surge": asdict(self.tilt_surge), "sway": asdict(self.tilt_sway)},
            "turn_coordination": self.turn_coordination,
            "offset_compensation": self.offset_compensation,
            "damping": self.damping,
            "limiter_mode": self.limiter_mode,
            "rate_hz": self.rate_hz,
            "braking_fraction": self.braking_fraction,
            "kinematics": self.kinematics,
            "initial_position_m": dict(zip(AXES[:3], self.initial_position_m, strict=True)),
            "settling_tail_s": self.settling_tail_s,
            "neutral_tolerance": self.neutral_tolerance,
            "notes": self.notes,
            **({"hexapod": self.hexapod.to_dict()} if self.hexapod is not None else {}),
            **({"base_model": self.base_model.to_dict()} if self.base_model is not None else {}),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Simulator:
        top = {"name", "limits", "long_axis", "pilot_offset_m", "tilt", "turn_coordination", "offset_compensation",
               "damping", "limiter_mode", "rate_hz", "braking_fraction", "kinematics", "notes",
               "initial_position_m", "settling_tail_s", "neutral_tolerance", "hexapod", "base_model"}
        _check_keys(d, top, "simulator")
        for req in ("name", "limits"):
            if req not in d:
                raise ValueError(f"simulator: missing field {req!r}")
        limits_d = d["limits"]
        _check_keys(limits_d, set(AXES), "limits")
        limits = []
        for a in AXES:
            if a not in limits_d:
                raise ValueError(f"limits: missing axis {a!r}")
            suf = _ROT_SUFFIX if a in ROTATIONAL else _TRANS_SUFFIX
            ad = limits_d[a]
            _check_keys(ad, set(suf.values()), f"limits.{a}")
            vals = {k: _num(ad, s, f"limits.{a}", lo=0.0, lo_open=True) for k, s in suf.items() if k != "jerk"}
            j = ad.get(suf["jerk"])
            jerk = math.inf if j is None else _num(ad, suf["jerk"], f"limits.{a}", lo=0.0, lo_open=True)
            limits.append(AxisLimits(vals["position"], vals["velocity"], vals["acceleration"], jerk))
        kw: dict[str, Any] = {}
        tilt = d.get("tilt", {})
        _check_keys(tilt, {"surge", "sway"}, "tilt")
        tfields = set(TiltChannel.__dataclass_fields__)
        for ax in ("surge", "sway"):
            if ax in tilt:
                td = tilt[ax]
                _check_keys(td, tfields, f"tilt.{ax}")
                tk: dict[str, Any] = {}
                for k in tfields:
                    if k in td:
                        if k == "enabled":
                            if not isinstance(td[k], bool):
                                raise ValueError(f"tilt.{ax}.enabled must be true or false")
                            tk[k] = td[k]
                        else:
                            tk[k] = _num(td, k, f"tilt.{ax}")
                kw[f"tilt_{ax}"] = TiltChannel(**tk)
        for b in ("turn_coordination", "offset_compensation"):
            if b in d:
                if not isinstance(d[b], bool):
                    raise ValueError(f"{b} must be true or false")
                kw[b] = d[b]
        for f in ("damping", "rate_hz", "braking_fraction", "settling_tail_s", "neutral_tolerance"):
            if f in d:
                kw[f] = _num(d, f, "simulator")
        for s in ("long_axis", "limiter_mode", "kinematics", "notes"):
            if s in d:
                if not isinstance(d[s], str):
                    raise ValueError(f"{s} must be a string")
                kw[s] = d[s]
        if "pilot_offset_m" in d:
            po = d["pilot_offset_m"]
            if not (isinstance(po, list) and len(po) == 3 and all(isinstance(v, int | float) and not isinstance(v, bool) for v in po)):
                raise ValueError("pilot_offset_m must be a list of 3 numbers (m)")
            kw["pilot_offset_m"] = tuple(float(v) for v in po)
        if "initial_position_m" in d:
            kw["initial_position_m"] = _vec3(d["initial_position_m"], "initial_position_m")
        if d.get("hexapod") is not None:
            geo = HexapodGeometry.from_dict(d["hexapod"])
            kw["hexapod"] = geo
            kw.setdefault("pilot_offset_m", geo.pilot_offset_m)
        if d.get("base_model") is not None:
            kw["base_model"] = BaseModel.from_dict(d["base_model"])
        name = d["name"]
        if not isinstance(name, str) or not name:
            raise ValueError("simulator name must be a non-empty string")
        return cls(name=name, limits=tuple(limits), **kw)


def shipped_simulators() -> list[str]:
    """Names of the simulator configs shipped in ``motioncore/data``."""
    files = resources.files("motioncore") / "data"
    return sorted(p.name[: -len(".sim.json")] for p in files.iterdir() if p.name.endswith(".sim.json"))


def load_simulator(src: str | os.PathLike[str] | Mapping[str, Any]) -> Simulator:
    """A :class:`Simulator` from a shipped name (``"vms"``, ``"hexapod"``), a JSON path or a dict."""
    if isinstance(src, Mapping):
        return Simulator.from_dict(src)
    s = str(src)
    if s in shipped_simulators():
        text = (resources.files("motioncore") / "data" / f"{s}.sim.json").read_text(encoding="utf-8")
        return Simulator.from_dict(json.loads(text))
    p = Path(s)
    if not p.exists():
        raise ValueError(f"unknown simulator {s!r}: not a shipped name ({', '.join(shipped_simulators())}) nor a file")
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"simulator {s!r} is not valid JSON: {e}") from None
    return Simulator.from_dict(d)
