"""Packing of a :class:`~motioncore.params.Simulator` into the flat float array the compiled loop reads.

One layout, used by the compiled kernel and checked by the reference implementation's tests.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..params import Simulator

__all__ = ["pack_config", "CFG_SIZE", "MODE_OFF", "MODE_OPTIMIZER", "MODE_OPERATIONAL",
           "FLAG_ACCEL", "FLAG_POSITION", "FLAG_JERK", "FLAG_VELOCITY"]

# indices into the packed config
DT, ZETA, COORD, COMP, MODE, BRAKE, FULLKIN = 0, 1, 2, 3, 4, 5, 6
RP = 7  # 3 values: pilot offset, m, body axes
TILT_X = 10  # 6 values: enabled, omega, zeta, rate, accel, max (surge channel -> pitch tilt)
TILT_Y = 16  # same for the sway channel -> roll tilt
LIM = 22  # 6 axes x (position, velocity, acceleration, jerk)
CFG_SIZE = LIM + 24

MODE_OFF, MODE_OPTIMIZER, MODE_OPERATIONAL = 0.0, 1.0, 2.0
_MODES = {"off": MODE_OFF, "optimizer": MODE_OPTIMIZER, "operational": MODE_OPERATIONAL}

FLAG_ACCEL, FLAG_POSITION, FLAG_JERK, FLAG_VELOCITY = 1, 2, 4, 8
"""Bits of ``DriveResult.limiter_flags``: which limiting function acted on an axis at a step."""


def pack_config(sim: Simulator) -> npt.NDArray[np.float64]:
    """Flat (CFG_SIZE,) float64 array describing ``sim`` for the compiled drive."""
    c = np.zeros(CFG_SIZE, dtype=np.float64)
    c[DT] = 1.0 / sim.rate_hz
    c[ZETA] = sim.damping
    c[COORD] = 1.0 if sim.turn_coordination else 0.0
    c[COMP] = 1.0 if sim.offset_compensation else 0.0
    c[MODE] = _MODES[sim.limiter_mode]
    c[BRAKE] = sim.braking_fraction
    c[FULLKIN] = 1.0 if sim.kinematics == "full" else 0.0
    c[RP:RP + 3] = sim.pilot_offset_m
    for base, tc in ((TILT_X, sim.tilt_surge), (TILT_Y, sim.tilt_sway)):
        c[base:base + 6] = (1.0 if tc.enabled else 0.0, tc.lowpass_omega_rad_s, tc.lowpass_damping,
                            tc.rate_limit_rad_s, tc.accel_limit_rad_s2, tc.max_tilt_rad)
    for i, lim in enumerate(sim.limits):
        c[LIM + 4 * i:LIM + 4 * i + 4] = (lim.position, lim.velocity, lim.acceleration,
                                          lim.jerk if math.isfinite(lim.jerk) else 1e300)
    return c
