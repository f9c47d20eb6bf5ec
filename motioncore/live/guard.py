"""The envelope guard: every outgoing command checked against the base's envelope, independent of the drive.

It knows nothing of the drive's filters: only the last command it let through, the sample interval
and the limits.  For each axis (x, y, z, roll, pitch, yaw; positions relative to the base's neutral)
it checks the position, the velocity and the acceleration implied by the command by finite
differences of the commands sent, and for a hexapod the six leg lengths and leg speeds (inverse
kinematics of :mod:`motioncore.hexapod`, not the drive's legs).  A command outside is clamped:

1. the velocity to ``[v_prev - a_max dt, v_prev + a_max dt]`` and to ``+-v_max``;
2. the position to ``+-p_max``;
3. for a hexapod with a leg beyond its stroke or speed, the previous command is held.

Each clamp is an :class:`GuardEvent`; the caller parks the session on the first one.  Positions and
leg lengths are checked at the simulator's limits themselves; velocities, accelerations and leg
speeds at the limits times ``slack`` (default 1.05), because finite differences of the commands
differ slightly from the drive's own rates, which its limiter holds at the limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from ..hexapod import HexapodGeometry, leg_lengths
from ..params import Simulator

__all__ = ["EnvelopeGuard", "GuardEvent", "POSITION", "VELOCITY", "ACCELERATION", "LEG_LENGTH", "LEG_SPEED",
           "AXIS_NAMES"]

FloatArray = npt.NDArray[np.float64]
POSITION, VELOCITY, ACCELERATION, LEG_LENGTH, LEG_SPEED = 1, 2, 4, 8, 16
AXIS_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
_KIND = {POSITION: "position", VELOCITY: "velocity", ACCELERATION: "acceleration", LEG_LENGTH: "leg length",
         LEG_SPEED: "leg speed"}


@dataclass(frozen=True)
class GuardEvent:
    t: float
    kind: str
    axis: str
    value: float
    limit: float

    def as_dict(self) -> dict[str, object]:
        return {"t": round(self.t, 6), "kind": self.kind, "axis": self.axis, "value": self.value, "limit": self.limit}


class EnvelopeGuard:
    """``check(cmd, t)`` clamps ``cmd`` (6,) in place and returns the violation mask (0: inside)."""

    def __init__(self, position: FloatArray, velocity: FloatArray, acceleration: FloatArray, dt: float,
                 hexapod: HexapodGeometry | None = None, slack: float = 1.05, max_events: int = 1000) -> None:
        self.p = np.asarray(position, dtype=np.float64).copy()      # positions: the limits themselves
        self.v = np.asarray(velocity, dtype=np.float64) * slack
        self.a = np.asarray(acceleration, dtype=np.float64) * slack
        if self.p.shape != (6,) or not (np.all(self.p > 0) and np.all(self.v > 0) and np.all(self.a > 0)):
            raise ValueError("guard limits must be 6 positive values per kind")
        self.dt = float(dt)
        self.hexapod = hexapod
        self.slack = slack
        if hexapod is not None:
            lo, hi = hexapod.leg_length_limits_m
            self.leg_lo, self.leg_hi = lo, hi                         # the stroke itself
            self.leg_v = hexapod.leg_velocity_m_s * slack
        self.x_prev = np.zeros(6)
        self.v_prev = np.zeros(6)
        self.legs_prev: FloatArray | None = None if hexapod is None else leg_lengths(hexapod, np.zeros(6))[0]
        self.events: list[GuardEvent] = []
        self.n_events = 0
        self.max_events = max_events
        self.checked = 0
        self._ev_kind = np.zeros(18, dtype=np.int64)     # at most 3 events per axis per check
        self._ev_axis = np.zeros(18, dtype=np.int64)
        self._ev_val = np.zeros(18)
        self._ev_lim = np.zeros(18)

    @classmethod
    def for_simulator(cls, sim: Simulator, dt: float, slack: float = 1.05) -> EnvelopeGuard:
        lim = sim.limits
        return cls(np.array([a.position for a in lim]), np.array([a.velocity for a in lim]),
                   np.array([a.acceleration for a in lim]), dt, sim.hexapod, slack)

    def reset(self, pose: FloatArray | None = None) -> None:
        """Start from ``pose`` (default neutral) at rest."""
        self.x_prev[:] = 0.0 if pose is None else pose
        self.v_prev[:] = 0.0
        self.legs_prev = None if self.hexapod is None else leg_lengths(self.hexapod, self.x_prev)[0]

    def _event(self, t: float, kind: int, axis: str, value: float, limit: float) -> None:
        self.n_events += 1
        if len(self.events) < self.max_events:
            self.events.append(GuardEvent(t, _KIND[kind], axis, float(value), float(limit)))

    def check(self, cmd: FloatArray, t: float = 0.0) -> int:
        self.checked += 1
        dt = self.dt
        xp, vp = self.x_prev, self.v_prev
        # the per-axis checks, compiled (no allocation): events come back in the preallocated arrays
        hexa = self.hexapod is not None
        n = _check_axes(cmd, xp, vp, self.p, self.v, self.a, dt, self._ev_kind, self._ev_axis, self._ev_val,
                        self._ev_lim, not hexa)
        mask = 0
        for i in range(n):
            kind = int(self._ev_kind[i])
            mask |= kind
            self._event(t, kind, AXIS_NAMES[int(self._ev_axis[i])], float(self._ev_val[i]), float(self._ev_lim[i]))
        if self.hexapod is not None:
            legs = leg_lengths(self.hexapod, cmd)[0]
            bad = 0
            if np.any(legs < self.leg_lo) or np.any(legs > self.leg_hi):
                i = int(np.argmax(np.maximum(self.leg_lo - legs, legs - self.leg_hi)))
                self._event(t, LEG_LENGTH, f"leg {i + 1}", float(legs[i]),
                            self.leg_lo if legs[i] < self.leg_lo else self.leg_hi)
                bad = LEG_LENGTH
            elif self.legs_prev is not None:
                sp = np.abs(legs - self.legs_prev) / dt
                if np.any(sp > self.leg_v):
                    i = int(np.argmax(sp))
                    self._event(t, LEG_SPEED, f"leg {i + 1}", float(sp[i]), self.leg_v)
                    bad = LEG_SPEED
            if bad:
                mask |= bad
                cmd[:] = xp    # the previous command was inside: hold it
                legs = leg_lengths(self.hexapod, cmd)[0]
            self.legs_prev = legs
            np.subtract(cmd, xp, out=vp)
            vp /= dt
            xp[:] = cmd
        return mask


@njit(cache=True)
def _check_axes(cmd: FloatArray, xp: FloatArray, vp: FloatArray, p: FloatArray, vmax: FloatArray,
                amax: FloatArray, dt: float, ev_kind: npt.NDArray[np.int64], ev_axis: npt.NDArray[np.int64],
                ev_val: FloatArray, ev_lim: FloatArray, commit: bool) -> int:  # pragma: no cover - compiled
    """Clamp ``cmd`` axis by axis (non-finite or absurd -> held; velocity within the acceleration step and
    +-vmax; position within +-p); the events in ``ev_*``; returns their count.  ``commit``: the clamped
    command becomes the previous one (``xp``, ``vp``) here; otherwise the caller does it after its leg check."""
    n = 0
    for k in range(6):
        x = cmd[k]
        if not (np.isfinite(x) and abs(x) < 1e3):      # NaN, inf or absurd: hold the last command
            ev_kind[n], ev_axis[n], ev_val[n], ev_lim[n] = POSITION, k, x, p[k]
            n += 1
            x = xp[k]
        v = (x - xp[k]) / dt
        amax_dt = amax[k] * dt
        lo = max(-vmax[k], vp[k] - amax_dt)
        hi = min(vmax[k], vp[k] + amax_dt)
        if v < lo or v > hi:
            if abs(v) > vmax[k]:
                ev_kind[n], ev_axis[n], ev_val[n], ev_lim[n] = VELOCITY, k, v, vmax[k]
            else:
                ev_kind[n], ev_axis[n], ev_val[n], ev_lim[n] = ACCELERATION, k, (v - vp[k]) / dt, amax[k]
            n += 1
            v = min(max(v, lo), hi)
            x = xp[k] + v * dt
        if abs(x) > p[k]:
            ev_kind[n], ev_axis[n], ev_val[n], ev_lim[n] = POSITION, k, x, p[k]
            n += 1
            x = p[k] if x > 0 else -p[k]
        cmd[k] = x
    if commit:
        for k in range(6):
            vp[k] = (cmd[k] - xp[k]) / dt
            xp[k] = cmd[k]
    return n
