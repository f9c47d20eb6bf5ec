"""The compiled drive's configuration: one numpy record (structured dtype) with named fields.

numba compiles a record's fields to fixed offsets, so the kernel reads ``cfg.tilt_omega[0]``
instead of ``cfg[TILT_X + 1]``.  :func:`pack_config` is the only place a
:class:`~motioncore.params.Simulator` (with a parameter set's overrides already applied) becomes
a record; the optimiser changes the fields it tunes on a batch of copies (``cfgs["tilt_omega"]``).

The kernel also fills a (N_SUMS,) float array of per-run sums (the metric and feasibility need
nothing else); its layout is the ``SUM_*`` offsets below, one block of 6 per quantity.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.linalg import expm

from ..params import Simulator

__all__ = ["CFG_DTYPE", "pack_config", "MODE_OFF", "MODE_OPTIMIZER", "MODE_OPERATIONAL",
           "FLAG_ACCEL", "FLAG_POSITION", "FLAG_JERK", "FLAG_VELOCITY", "FLAG_OVERRUN",
           "SUM_SQ", "SUM_MAX", "SUM_PLIM", "SUM_TAIL_MAX", "SUM_FINAL", "SUM_TAIL_PLIM", "SUM_LEG_STROKE",
           "SUM_LEG_TAIL_STROKE", "SUM_LEG_VEL", "SUM_LEG_ACC", "N_SUMS", "tail_steps", "STATE_DTYPE", "OUT_DTYPE",
           "WORK_SIZE", "base_work"]

MODE_OFF, MODE_OPTIMIZER, MODE_OPERATIONAL = 0, 1, 2
_MODES = {"off": MODE_OFF, "optimizer": MODE_OPTIMIZER, "operational": MODE_OPERATIONAL}

FLAG_ACCEL, FLAG_POSITION, FLAG_JERK, FLAG_VELOCITY, FLAG_OVERRUN = 1, 2, 4, 8, 16
"""Bits of ``DriveResult.limiter_flags``: which limiting function acted on an axis at a step.
``FLAG_OVERRUN`` (with ``FLAG_POSITION``): operational mode, the state could not be stopped inside the
travel limit within a_max and j_max (an impossible start); the limiter brakes as hard as it may and the
position is clipped (docs/drive.md, 'Limiter')."""

# Index 0 of every 2-vector is the surge channel (pitch tilt), index 1 the sway channel (roll tilt).
CFG_DTYPE = np.dtype([
    ("dt", np.float64),              # s
    ("zeta", np.float64),            # washout damping ratio
    ("coordinated", np.int64),       # 1: turn coordination (gravity carried by tilt removed)
    ("compensate", np.int64),        # 1: pilot-offset compensation before the washout
    ("mode", np.int64),              # MODE_OFF / MODE_OPTIMIZER / MODE_OPERATIONAL
    ("full_kinematics", np.int64),   # 1: Euler kinematics; 0: small-angle (pure filter)
    ("brake", np.float64),           # braking fraction of the acceleration limit
    ("pilot_offset", np.float64, (3,)),   # m, body axes
    ("x_init", np.float64, (3,)),    # initial cab rail position, m
    ("tilt_on", np.int64, (2,)),
    ("tilt_omega", np.float64, (2,)),     # low-pass frequency, rad/s
    ("tilt_zeta", np.float64, (2,)),      # low-pass damping
    ("tilt_rate", np.float64, (2,)),      # rad/s
    ("tilt_accel", np.float64, (2,)),     # rad/s^2
    ("tilt_max", np.float64, (2,)),       # rad
    ("tilt_knee", np.float64, (2,)),      # smooth-saturation knee, fraction of the max tilt's cue
    ("lim_pos", np.float64, (6,)),
    ("lim_vel", np.float64, (6,)),
    ("lim_acc", np.float64, (6,)),
    ("lim_jerk", np.float64, (6,)),       # 1e300 = none
    ("n_tail", np.int64),            # settling-tail steps after the trajectory
    # hexapod legs (docs/hexapod.md); all zero and unused when ``hexapod`` is 0
    ("hexapod", np.int64),           # 1: compute the six legs' length, rate and acceleration every step
    ("leg_a", np.float64, (6, 3)),   # base joints, base frame, m
    ("leg_q", np.float64, (6, 3)),   # platform joints relative to the centre of rotation, platform frame, m
    ("leg_p0", np.float64, (3,)),    # the centre of rotation at neutral, base frame, m
    ("leg_l0", np.float64, (6,)),    # neutral leg lengths, m
    ("leg_up", np.float64, (6,)),    # 1 / (l_max - l0): stroke use when longer than at neutral
    ("leg_dn", np.float64, (6,)),    # 1 / (l0 - l_min): stroke use when shorter
    # the base model (docs/drive.md, 'Base model'); unused when ``base_on`` is 0
    ("base_on", np.int64),           # 1: the produced cues, legs and sums are the base's actual motion
    ("base_delay", np.int64),        # transport delay, steps
    ("act_on", np.int64, (6,)),      # 1: the axis follows through its 2nd-order actuator
    ("act_wn", np.float64, (6,)),    # natural frequency, rad/s
    ("act_zeta", np.float64, (6,)),  # damping
    ("act_phi", np.float64, (6, 2, 2)),  # exact (zero-order-hold) step of (y, y') for a held input
    ("act_gam", np.float64, (6, 2)),
])

SUM_SQ = 0          # sum over the run of (produced - desired)^2 per axis
SUM_MAX = 6         # max |position| over the run per axis (m, rad; rotations: total angle)
SUM_PLIM = 12       # steps of the run at which position limiting acted, per axis
SUM_TAIL_MAX = 18   # max |position| over the settling tail
SUM_FINAL = 24      # |position| at the end of the tail
SUM_TAIL_PLIM = 30  # steps of the tail at which position limiting acted
SUM_LEG_STROKE = 36       # hexapod: max stroke use per leg over the run (fraction of the stroke from neutral)
SUM_LEG_TAIL_STROKE = 42  # hexapod: the same over the settling tail
SUM_LEG_VEL = 48          # hexapod: max |leg rate| over the run and the tail, m/s
SUM_LEG_ACC = 54          # hexapod: max |leg acceleration| over the run and the tail, m/s^2
N_SUMS = 60


def tail_steps(sim: Simulator) -> int:
    """Number of settling-tail steps for ``sim`` (its ``settling_tail_s`` at its drive rate)."""
    return int(round(sim.settling_tail_s * sim.rate_hz))


def pack_config(sim: Simulator) -> npt.NDArray[np.void]:
    """A (1,) record array describing ``sim`` for the compiled drive (pass it whole, not ``[0]``)."""
    c = np.zeros(1, dtype=CFG_DTYPE)
    r = c[0]
    r["dt"] = 1.0 / sim.rate_hz
    r["zeta"] = sim.damping
    r["coordinated"] = int(sim.turn_coordination)
    r["compensate"] = int(sim.offset_compensation)
    r["mode"] = _MODES[sim.limiter_mode]
    r["full_kinematics"] = int(sim.kinematics == "full")
    r["brake"] = sim.braking_fraction
    r["pilot_offset"] = sim.pilot_offset_m
    r["x_init"] = sim.initial_position_m
    for i, tc in enumerate((sim.tilt_surge, sim.tilt_sway)):
        r["tilt_on"][i] = int(tc.enabled)
        r["tilt_omega"][i] = tc.lowpass_omega_rad_s
        r["tilt_zeta"][i] = tc.lowpass_damping
        r["tilt_rate"][i] = tc.rate_limit_rad_s
        r["tilt_accel"][i] = tc.accel_limit_rad_s2
        r["tilt_max"][i] = tc.max_tilt_rad
        r["tilt_knee"][i] = tc.saturation_knee
    for i, lim in enumerate(sim.limits):
        r["lim_pos"][i] = lim.position
        r["lim_vel"][i] = lim.velocity
        r["lim_acc"][i] = lim.acceleration
        r["lim_jerk"][i] = lim.jerk if math.isfinite(lim.jerk) else 1e300
    r["n_tail"] = tail_steps(sim)
    bm = sim.base_model
    if bm is not None:
        dt = 1.0 / sim.rate_hz
        r["base_on"] = 1
        r["base_delay"] = int(round(bm.delay_s * sim.rate_hz))
        for i, ax in enumerate(bm.actuator):
            if ax is None:
                continue
            wn, z = ax.natural_frequency_rad_s, ax.damping
            # y'' = wn^2 (u - y) - 2 z wn y': the exact step over dt with u held, from the matrix
            # exponential of the augmented system [[A, B], [0, 0]]
            m = np.zeros((3, 3))
            m[0, 1] = 1.0
            m[1, 0], m[1, 1], m[1, 2] = -wn * wn, -2.0 * z * wn, wn * wn
            e = expm(m * dt)
            r["act_on"][i] = 1
            r["act_wn"][i] = wn
            r["act_zeta"][i] = z
            r["act_phi"][i] = e[:2, :2]
            r["act_gam"][i] = e[:2, 2]
    geo = sim.hexapod
    if geo is not None:
        lo, hi = geo.leg_length_limits_m
        l0 = geo.neutral_lengths
        r["hexapod"] = 1
        r["leg_a"] = geo.base_joints_m
        r["leg_q"] = geo.joints_about_cor
        r["leg_p0"] = geo.cor_neutral
        r["leg_l0"] = l0
        r["leg_up"] = 1.0 / (hi - l0)
        r["leg_dn"] = 1.0 / (l0 - lo)
    return c


STATE_DTYPE = np.dtype([
    ("k", np.int64),                 # steps taken (0: the next step starts from its own sample's steady state)
    ("x", np.float64, (3,)),         # cab rail position, m
    ("v", np.float64, (3,)),         # its velocity, m/s
    ("beta", np.float64, (3,)),      # rotational washout angles (roll, pitch, yaw; without the tilt), rad
    ("beta_rate", np.float64, (3,)),  # their rates, rad/s
    ("a_prev", np.float64, (6,)),    # the previous step's commanded accelerations (the jerk stage)
    ("tilt_lp", np.float64, (2,)),   # residual-tilt low-pass outputs (surge, sway channel), m/s^2
    ("tilt_lp_rate", np.float64, (2,)),
    ("tilt", np.float64, (2,)),      # tilt angles (pitch, roll), rad
    ("tilt_rate", np.float64, (2,)),  # tilt rates, rad/s
    ("blend_left", np.int64),        # steps left of a parameter switch in progress (0: none)
    ("blend_steps", np.int64),       # that switch's length in steps
])
"""The drive's filter and limiter state between two steps of a :class:`~motioncore.drive.DriveStream`
(the kernel's named tuple ``State`` holds the same quantities inside a step)."""

OUT_DTYPE = np.dtype([
    ("k", np.int64),                 # the step's index (0 = the first sample)
    ("time", np.float64),            # k dt, s
    ("position", np.float64, (6,)),  # x, y, z (m, z down), roll, pitch, yaw (rad) relative to neutral
    ("velocity", np.float64, (6,)),
    ("acceleration", np.float64, (6,)),
    ("produced", np.float64, (6,)),  # delivered at the pilot: specific force (m/s^2), body angular acc. (rad/s^2)
    ("desired", np.float64, (6,)),   # the sample fed
    ("tilt", np.float64, (2,)),      # residual-tilt angles (pitch, roll), rad
    ("flags", np.uint8, (6,)),       # limiter flags (FLAG_*)
    ("legs", np.float64, (6,)),      # hexapod leg lengths, m (zero for other simulators)
    ("leg_rate", np.float64, (6,)),
    ("leg_acceleration", np.float64, (6,)),
])
"""One step's outputs from :meth:`~motioncore.drive.DriveStream.step` (one record, reused)."""

WORK_SIZE = 63
"""Scratch floats of one stream step (the legs' one-step chunk buffers); a base model adds
:func:`base_work` floats after them (its state)."""


def base_work(cfg: npt.NDArray[np.void]) -> int:
    """Floats of base-model state for the record ``cfg[0]``: the actuators' (y, y') per axis, 18 of
    scratch, then the delay line of (base_delay + 1) commanded poses (position, velocity, acceleration; 18 each)."""
    c = cfg[0]
    return 0 if not c["base_on"] else 30 + 18 * (int(c["base_delay"]) + 1)
