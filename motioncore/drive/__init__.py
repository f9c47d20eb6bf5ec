"""The motion drive: desired pilot-station accelerations -> cab motion and produced accelerations.

Classical washout, VMS-like (docs/drive.md): per-axis gain and 2nd-order washout, residual tilt
for surge and sway with their own low-pass, rate and acceleration limits, turn coordination,
pilot-offset false cues with optional compensation, and an ALARMS-like limiter.

>>> import motioncore as mc
>>> traj = mc.read_trajectory("sample_trajectories/double_pulse_surge.csv")  # doctest: +SKIP
>>> res = mc.drive(traj, mc.ParameterSet.uniform(0.75, 0.3), mc.load_simulator("vms"))  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..params import ParameterSet, Simulator
from ..trajectory import Trajectory
from . import _kernel
from .config import CFG_SIZE, FLAG_ACCEL, FLAG_JERK, FLAG_POSITION, FLAG_VELOCITY, pack_config

__all__ = ["DriveResult", "drive", "drive_batch", "BatchSums", "FLAG_ACCEL", "FLAG_POSITION", "FLAG_JERK",
           "FLAG_VELOCITY"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class DriveResult:
    """What the drive produced, SI, at the drive rate.

    Attributes
    ----------
    time : (N,) s
    desired : (N, 6) desired pilot-station specific force (m/s^2; heave is f_z, -g at rest) and
        body angular acceleration (rad/s^2), axis order surge..yaw
    produced : (N, 6) the same quantities delivered at the pilot station in the cab
    position : (N, 6) cab rail position x, y, z (m, z down) and Euler angles roll, pitch, yaw (rad,
        washout + residual tilt)
    velocity, acceleration : (N, 6) their first and second derivatives (rail axes; Euler rates)
    tilt_pitch, tilt_roll : (N,) residual-tilt angles (rad) from the surge and sway channels
    limiter_flags : (N, 6) uint8 bit mask per axis: 1 acceleration, 2 position, 4 jerk, 8 velocity
    params, simulator : what produced it
    """

    time: FloatArray
    desired: FloatArray
    produced: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    tilt_pitch: FloatArray
    tilt_roll: FloatArray
    limiter_flags: npt.NDArray[np.uint8]
    params: ParameterSet
    simulator: Simulator
    name: str = "drive"

    @property
    def limiter_active(self) -> npt.NDArray[np.bool_]:
        """(N, 6) True where any limiting function acted (a false cue)."""
        return np.asarray(self.limiter_flags != 0)

    @property
    def position_limited(self) -> npt.NDArray[np.bool_]:
        """(N, 6) True where position limiting acted."""
        return np.asarray((self.limiter_flags & FLAG_POSITION) != 0)


def _prepare(traj: Trajectory, sim: Simulator) -> Trajectory:
    return traj.resampled(sim.rate_hz)


def drive(traj: Trajectory, params: ParameterSet, sim: Simulator) -> DriveResult:
    """Run the motion drive over a whole trajectory (resampled to ``sim.rate_hz`` if needed)."""
    tr = _prepare(traj, sim)
    u = np.ascontiguousarray(tr.accel)
    n = u.shape[0]
    cfg = pack_config(sim)
    # one block for the four (N, 6) histories: a single large allocation that the C allocator keeps
    # between calls, instead of four that it maps and unmaps (page faults cost as much as the drive)
    prod, pos, vel, acc = np.empty((4, n, 6))
    tilt = np.empty((n, 2))
    flags = np.zeros((n, 6), dtype=np.uint8)
    sums = np.zeros(19)
    g = np.asarray(params.gains, dtype=np.float64)
    w = np.asarray(params.washouts, dtype=np.float64)
    _kernel.run(u, g, w, cfg, True, prod, pos, vel, acc, tilt, flags, sums)
    return DriveResult(tr.time, u, prod, pos, vel, acc, tilt[:, 0].copy(), tilt[:, 1].copy(), flags, params, sim,
                       tr.name)


@dataclass(frozen=True)
class BatchSums:
    """Per-parameter-set sums from :func:`drive_batch`, each (M, 6).

    sq_error : sum over steps of (produced - desired)^2 per axis (SI units squared)
    max_position : max |position| per axis (m, rad)
    position_limited_steps : steps at which position limiting acted, per axis
    """

    sq_error: FloatArray
    max_position: FloatArray
    position_limited_steps: FloatArray


def drive_batch(traj: Trajectory, vectors: FloatArray, sim: Simulator,
                configs: FloatArray | None = None) -> BatchSums:
    """Drive M parameter vectors ``(G_surge..G_yaw, Omega_surge..Omega_yaw)`` (M, 12) in parallel.

    Only the sums the metric needs are kept (no time histories), so memory is O(M).
    ``configs`` (M, CFG_SIZE), if given, replaces the packed ``sim`` per set (the optimiser's
    extended mode varies the residual-tilt settings this way); the drive rate must stay ``sim``'s.
    """
    tr = _prepare(traj, sim)
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(vectors, dtype=np.float64)))
    if p.shape[1] != 12:
        raise ValueError(f"vectors must be (M, 12), got {p.shape}")
    if configs is None:
        cfgs = np.ascontiguousarray(np.broadcast_to(pack_config(sim), (p.shape[0], CFG_SIZE)))
    else:
        cfgs = np.ascontiguousarray(configs, dtype=np.float64)
        if cfgs.shape != (p.shape[0], CFG_SIZE):
            raise ValueError(f"configs must be ({p.shape[0]}, {CFG_SIZE}), got {cfgs.shape}")
    out = _kernel.run_batch(np.ascontiguousarray(tr.accel), p, cfgs)
    return BatchSums(out[:, 0:6], out[:, 6:12], out[:, 12:18])
