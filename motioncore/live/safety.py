"""The live session's safety state machine and its smooth ramps (pure: no clock, no socket).

States (docs/live.md has the diagram)::

    parked --(base READY, input fresh)--> engaging --(ramp to the drive's neutral done)--> running
    running --(no input for loss_timeout | park/SIGTERM | guard event)--> returning
    returning: the drive on rest input (washout to neutral) until every velocity is small,
               then a ramp to the base's neutral, then Disengage until the base reports READY --> parked
    any state --(base reports a fault)--> fault

:meth:`Safety.tick` is called once per output tick and says what to command (:class:`Mode`).
Ramps are cubic Hermite segments (position and velocity continuous at both ends, so a ramp never
jumps) whose duration makes the peak speed of every axis at most the configured speed and its
acceleration at most the configured ramp acceleration. A start faster than half the ramp speed (the
washout's 30 s timeout on a slow washout) is first braked to rest, every axis uniformly in the same
time and within its ramp acceleration; a Hermite from such a start would carry on in the direction of
the start velocity for a distance of about its speed times the (long) ramp time.
"""

from __future__ import annotations

import enum
import math

import numpy as np
import numpy.typing as npt

__all__ = ["Safety", "Mode", "Ramp", "STATES", "DEFAULT_SPEEDS", "DEFAULT_ACCELS"]

FloatArray = npt.NDArray[np.float64]
STATES = ("parked", "engaging", "running", "returning", "fault")
DEFAULT_SPEEDS = np.array([0.020, 0.020, 0.020, math.radians(1.0), math.radians(1.0), math.radians(1.0)])
"""Ramp speeds, 20 mm/s and 1 deg/s (domain.md section 11)."""
DEFAULT_ACCELS = np.array([0.5, 0.5, 0.5, math.radians(10.0), math.radians(10.0), math.radians(10.0)])
"""Ramp accelerations when the session gives none (a session passes its simulator's braking fraction
times its acceleration limits, the drive's own braking)."""


class Mode(enum.Enum):
    IDLE = "idle"            # not engaged: null command word, neutral pose
    ENGAGE = "engage"        # Engage command word, neutral pose (waiting for the base to report ENGAGED)
    RAMP = "ramp"            # the ramp's pose
    DRIVE = "drive"          # the drive fed the latest input
    REST = "rest"            # the drive fed rest input (washing out)
    DISENGAGE = "disengage"  # Disengage command word, the base's neutral
    DONE = "done"


class Ramp:
    """A move from (x0, v0) to (x1, 0), per axis: a uniform brake of v0 to rest when v0 is over half the
    ramp speed on some axis, then a cubic Hermite whose peak speed is <= ``speeds`` and acceleration
    <= ``accels``."""

    def __init__(self) -> None:
        self.t0 = 0.0
        self.T = 0.0
        self.T1 = 0.0                    # the brake's duration (0: none)
        self.x0 = np.zeros(6)
        self.v0 = np.zeros(6)
        self.xb = np.zeros(6)            # where the brake ends and the Hermite starts
        self.vh = np.zeros(6)            # the Hermite's start velocity (v0, or 0 after a brake)
        self.x1 = np.zeros(6)

    def start(self, t0: float, x0: FloatArray, v0: FloatArray, x1: FloatArray, speeds: FloatArray,
              accels: FloatArray | None = None) -> float:
        acc = DEFAULT_ACCELS if accels is None else np.asarray(accels, dtype=np.float64)
        self.t0 = t0
        self.x0[:] = x0
        self.v0[:] = v0
        self.x1[:] = x1
        speed0 = np.abs(self.v0)
        if np.any(speed0 > 0.5 * speeds):
            # brake first: every axis to rest in the same time T1, none harder than its ramp acceleration
            self.T1 = float(np.max(speed0 / acc))
            self.xb[:] = self.x0 + 0.5 * self.T1 * self.v0
            self.vh[:] = 0.0
        else:
            self.T1 = 0.0
            self.xb[:] = self.x0
            self.vh[:] = self.v0
        d = np.abs(self.x1 - self.xb)
        vh = np.abs(self.vh)
        # the Hermite speed is 6 (dx/T)(s - s^2) + v0 (1 - 4 s + 3 s^2): at most 1.5 |dx| / T + |v0|, so
        # T = 1.5 |dx| / (speed - |v0|) keeps every axis at or below its speed when |v0| <= speed / 2;
        # its acceleration is largest at an end, at most 6 |dx| / T^2 + 4 |v0| / T: T at or above the
        # root of a T^2 - 4 |v0| T - 6 |dx| = 0 keeps it within ``accels``
        room = np.maximum(speeds - vh, 0.5 * speeds)
        t_speed = 1.5 * d / room
        t_acc = (4.0 * vh + np.sqrt(16.0 * vh * vh + 24.0 * acc * d)) / (2.0 * acc)
        th = float(np.max(np.maximum(t_speed, t_acc))) if np.any(d > 0) or np.any(vh > 0) else 0.0
        self.T = self.T1 + th
        return self.T

    def done(self, t: float) -> bool:
        return t - self.t0 >= self.T

    def at(self, t: float, out: FloatArray) -> FloatArray:
        if self.T <= 0.0 or t - self.t0 >= self.T:
            out[:] = self.x1
            return out
        tau = max(0.0, t - self.t0)
        if tau < self.T1:                # the brake: v0 falls linearly to 0 over T1
            np.multiply(self.v0, tau - 0.5 * tau * tau / self.T1, out=out)
            out += self.x0
            return out
        th = self.T - self.T1
        s = (tau - self.T1) / th
        s2, s3 = s * s, s * s * s
        h00 = 2 * s3 - 3 * s2 + 1
        h10 = s3 - 2 * s2 + s
        h01 = -2 * s3 + 3 * s2
        np.multiply(self.xb, h00, out=out)
        out += (h10 * th) * self.vh
        out += h01 * self.x1
        return out


class Safety:
    """The session's state, advanced once per tick by :meth:`tick`; ``transitions`` records every change."""

    def __init__(self, drive_neutral: FloatArray, speeds: FloatArray = DEFAULT_SPEEDS, *, period: float,
                 accels: FloatArray | None = None, settle_velocity: FloatArray | None = None,
                 settle_timeout_s: float = 30.0, disengage_timeout_s: float = 10.0) -> None:
        self.neutral = np.asarray(drive_neutral, dtype=np.float64).copy()
        if not period > 0.0:
            raise ValueError("the command period must be positive")
        # ``pose`` in :meth:`tick` is the command sent one period before ``t``: a ramp starts there, so its
        # first command is one period along it (started at ``t``, it repeated the last pose: a velocity step
        # of v0 in one period, 12 m/s^2 from a 0.12 m/s sway after the washout timeout)
        self.period = float(period)
        self.base_neutral = np.zeros(6)
        self.speeds = np.asarray(speeds, dtype=np.float64)
        if self.speeds.shape != (6,) or not np.all(self.speeds > 0):
            raise ValueError("ramp speeds must be 6 positive values")
        self.accels = DEFAULT_ACCELS.copy() if accels is None else np.asarray(accels, dtype=np.float64)
        if self.accels.shape != (6,) or not np.all(self.accels > 0):
            raise ValueError("ramp accelerations must be 6 positive values")
        self.settle_v = (self.speeds * 0.1 if settle_velocity is None else np.asarray(settle_velocity))
        self.settle_timeout_s = settle_timeout_s
        self.disengage_timeout_s = disengage_timeout_s
        self.state = "parked"
        self.phase = ""
        self.reason = ""
        self.transitions: list[dict[str, object]] = []
        self.ramp = Ramp()
        self._t_phase = 0.0
        self._engaged_once = False
        self.ended = False

    def _to(self, t: float, state: str, reason: str) -> None:
        self.transitions.append({"t": round(t, 4), "from": self.state, "to": state, "reason": reason})
        self.state = state
        self.reason = reason

    def tick(self, t: float, *, input_fresh: bool, base_ready: bool, base_engaged: bool, base_fault: bool,
             stop: bool, guard_tripped: bool, pose: FloatArray, velocity: FloatArray) -> Mode:
        """``pose``/``velocity``: the last command sent and its rate (our frame, relative to the base's neutral)."""
        if self.ended:
            return Mode.DONE
        if base_fault and self.state != "fault":
            self._to(t, "fault", "the base reports a fault")
        st = self.state
        if st == "fault":
            self.ended = True
            return Mode.DONE
        if st == "parked":
            if stop or self._engaged_once:
                self.ended = True
                return Mode.DONE
            if base_ready and input_fresh:
                self._to(t, "engaging", "base ready, input arriving")
                self.phase = "engage"
                self._t_phase = t
            return Mode.IDLE
        if st == "engaging":
            if stop:
                self._start_return(t, "park requested while engaging", pose, velocity, settle=False)
                return self.tick_return(t, base_ready, pose, velocity)
            if self.phase == "engage":
                if base_engaged:
                    self._engaged_once = True
                    self._ramp(t, pose, np.zeros(6), self.neutral)
                else:
                    return Mode.ENGAGE
            if self.ramp.done(t):
                self._to(t, "running", "at the drive's neutral")
                self.phase = ""  # running has no phase (the page said "running (ramp)" for the whole flight)
                return Mode.DRIVE
            return Mode.RAMP
        if st == "running":
            if stop:
                self._start_return(t, "park requested", pose, velocity)
            elif guard_tripped:
                self._start_return(t, "envelope guard", pose, velocity)
            elif not input_fresh:
                self._start_return(t, "input lost", pose, velocity)
            else:
                return Mode.DRIVE
        return self.tick_return(t, base_ready, pose, velocity)

    def _start_return(self, t: float, reason: str, pose: FloatArray, velocity: FloatArray, settle: bool = True) -> None:
        self._to(t, "returning", reason)
        self._t_phase = t
        if settle:
            self.phase = "washout"
        else:
            self._ramp(t, pose, velocity, self.base_neutral)

    def _ramp(self, t: float, pose: FloatArray, velocity: FloatArray, target: FloatArray) -> None:
        """Enter the ramp phase: from the last command sent (``pose``, one period before ``t``) to ``target``."""
        self.phase = "ramp"
        self.ramp.start(t - self.period, pose, velocity, target, self.speeds, self.accels)

    def phase_left(self, t: float) -> float | None:
        """Seconds left at most in the current phase at command time ``t``: the washout until its timeout,
        a ramp until its end; None in the other phases."""
        if self.phase == "washout" and self.state == "returning":
            return max(0.0, self.settle_timeout_s - (t - self._t_phase))
        if self.phase == "ramp":
            return max(0.0, self.ramp.T - (t - self.ramp.t0))
        return None

    def tick_return(self, t: float, base_ready: bool, pose: FloatArray, velocity: FloatArray) -> Mode:
        if self.phase == "washout":
            slow = bool(np.all(np.abs(velocity) <= self.settle_v))
            if (slow and t - self._t_phase >= 0.2) or t - self._t_phase >= self.settle_timeout_s:
                self._ramp(t, pose, velocity, self.base_neutral)
            else:
                return Mode.REST
        if self.phase == "ramp":
            if not self.ramp.done(t):
                return Mode.RAMP
            self.phase = "disengage"
            self._t_phase = t
        if self.phase == "disengage":
            if (base_ready and t - self._t_phase > 0.05) or t - self._t_phase >= self.disengage_timeout_s:
                self._to(t, "parked", "base ready" if base_ready else "no READY from the base before the timeout")
                self.ended = True
                return Mode.DONE
            return Mode.DISENGAGE
        return Mode.DONE
