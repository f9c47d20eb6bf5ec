"""Test signals for the drive: the paper's double pulse, steps and sines (SI)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .trajectory import Trajectory
from .units import AXES, G0

__all__ = ["double_pulse", "double_pulse_trajectory", "sine_trajectory", "DOUBLE_PULSE"]

FloatArray = npt.NDArray[np.float64]

DOUBLE_PULSE = {"amplitude_m_s2": 0.15 * G0, "start_s": 2.0, "width_s": 4.0, "ramp_s": 0.2, "duration_s": 30.0}
"""The double pulse used for the paper's illustrative example (its Fig. 3 gives only the shape):
+0.15 g for 4 s starting at t = 2 s, then -0.15 g for 4 s, with 0.2 s linear ramps, 30 s in all."""


def double_pulse(t: FloatArray, amplitude: float = DOUBLE_PULSE["amplitude_m_s2"], start: float = 2.0,
                 width: float = 4.0, ramp: float = 0.2) -> FloatArray:
    """A positive then a negative trapezoidal pulse of ``amplitude``, each ``width`` s long (flat
    top plus ramps), back to back from ``start``."""

    def trap(t0: float) -> FloatArray:
        up = np.clip((t - t0) / ramp, 0.0, 1.0)
        down = np.clip((t - (t0 + width - ramp)) / ramp, 0.0, 1.0)
        return np.asarray(up - down, dtype=np.float64)

    return np.asarray(amplitude * (trap(start) - trap(start + width)), dtype=np.float64)


def double_pulse_trajectory(axis: str, rate_hz: float = 100.0, **kw: float) -> Trajectory:
    """One of the paper's three illustrative conditions: the double pulse on ``axis`` (surge, sway
    or heave, where heave + g carries the pulse), all other channels at rest."""
    if axis not in ("surge", "sway", "heave"):
        raise ValueError(f"axis must be surge, sway or heave, got {axis!r}")
    dur = kw.pop("duration_s", DOUBLE_PULSE["duration_s"])
    t = np.arange(0.0, dur + 1e-9, 1.0 / rate_hz)
    a = np.zeros((t.size, 6))
    a[:, 2] = -G0
    a[:, AXES.index(axis)] += double_pulse(t, **kw)
    return Trajectory(t, a, f"double_pulse_{axis}")


def sine_trajectory(axis: str, omega: float, amplitude: float, duration_s: float,
                    rate_hz: float = 100.0) -> Trajectory:
    """A sine of ``omega`` rad/s on one channel (heave about -g), others at rest."""
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    a = np.zeros((t.size, 6))
    a[:, 2] = -G0
    a[:, AXES.index(axis)] += amplitude * np.sin(omega * t)
    return Trajectory(t, a, f"sine_{axis}_{omega:g}")
