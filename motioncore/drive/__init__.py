"""The motion drive: desired pilot-station accelerations -> cab motion and produced accelerations.

Classical washout, VMS-like (docs/drive.md): per-axis gain and 2nd-order washout, residual tilt
for surge and sway with their own low-pass, rate and acceleration limits, turn coordination,
pilot-offset false cues with optional compensation, and an ALARMS-like limiter.

>>> import motioncore as mc
>>> traj = mc.read_trajectory("sample_trajectories/double_pulse_surge.csv")  # doctest: +SKIP
>>> res = mc.drive(traj, mc.ParameterSet.uniform(0.75, 0.3), mc.load_simulator("vms"))  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from ..hexapod import stroke_margin
from ..params import ParameterSet, Simulator
from ..trajectory import Trajectory
from . import (
    _cache,  # noqa: F401  (first: installs the cache locators keyed on every kernel file)
    _kernel,
)
from .config import (
    CFG_DTYPE,
    FLAG_ACCEL,
    FLAG_JERK,
    FLAG_OVERRUN,
    FLAG_POSITION,
    FLAG_VELOCITY,
    N_SUMS,
    SUM_FINAL,
    SUM_LEG_ACC,
    SUM_LEG_STROKE,
    SUM_LEG_TAIL_STROKE,
    SUM_LEG_VEL,
    SUM_MAX,
    SUM_PLIM,
    SUM_SQ,
    SUM_TAIL_MAX,
    SUM_TAIL_PLIM,
    pack_config,
)

__all__ = ["DriveBuffers", "DriveResult", "DriveStream", "LegMargin", "drive", "drive_batch", "drive_batch_cut", "BatchSums", "FLAG_ACCEL", "FLAG_POSITION", "FLAG_JERK",
           "FLAG_VELOCITY", "FLAG_OVERRUN", "run_sums", "SumsExecutor", "LocalExecutor", "SumsTask"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LegMargin:
    """Per step of a hexapod drive, the smallest leg-stroke margin (:func:`motioncore.hexapod.stroke_margin`).

    margin_m : (N,) m, min over the legs of min(l - l_min, l_max - l); negative = beyond a limit
    margin_pct : (N,) the same as % of the full stroke l_max - l_min
    leg : (N,) int, the leg (1..6) with that margin
    """

    margin_m: FloatArray
    margin_pct: FloatArray
    leg: npt.NDArray[np.int64]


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
    params : the parameter set; simulator : the simulator with the set's tilt / initial-position
        overrides applied (what actually ran)
    tail_time : (Nt,) s, the settling tail after the run (``simulator.settling_tail_s``), on rest input
    tail_produced, tail_position : (Nt, 6) what the cab delivered and where it went during the tail
    tail_limiter_flags : (Nt, 6)
    leg_length, leg_rate, leg_acceleration : (N, 6) for a hexapod simulator, the six legs' length (m),
        rate (m/s) and acceleration (m/s^2) over the run (empty (0, 6) otherwise);
        ``tail_leg_length`` ... the same over the settling tail; :meth:`leg_margin` the smallest
        leg-stroke margin at each step (m, % of the stroke, which leg)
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
    tail_time: FloatArray = field(default_factory=lambda: np.zeros(0))
    tail_produced: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    tail_position: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    tail_limiter_flags: npt.NDArray[np.uint8] = field(default_factory=lambda: np.zeros((0, 6), dtype=np.uint8))
    leg_length: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    leg_rate: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    leg_acceleration: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    tail_leg_length: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    tail_leg_rate: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))
    tail_leg_acceleration: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))

    @property
    def limiter_active(self) -> npt.NDArray[np.bool_]:
        """(N, 6) True where any limiting function acted (a false cue)."""
        return np.asarray(self.limiter_flags != 0)

    @property
    def position_limited(self) -> npt.NDArray[np.bool_]:
        """(N, 6) True where position limiting acted."""
        return np.asarray((self.limiter_flags & FLAG_POSITION) != 0)

    def leg_margin(self, tail: bool = False) -> LegMargin | None:
        """For a hexapod simulator, at each step of the run (or of the settling tail, ``tail=True``) the
        smallest distance of any leg to one of its length limits; None for a per-axis simulator."""
        geo = self.simulator.hexapod
        if geo is None:
            return None
        ln = self.tail_leg_length if tail else self.leg_length
        if ln.shape[0] == 0:
            return LegMargin(np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64))
        m, pct, leg = stroke_margin(geo, ln)
        return LegMargin(m, pct, leg + 1)

    @property
    def final_position(self) -> FloatArray:
        """(6,) the pose at the last sample: the end of the tail (or of the run without one)."""
        last = self.tail_position if self.tail_position.shape[0] else self.position
        return np.asarray(last[-1], dtype=np.float64)


def _prepare(traj: Trajectory, sim: Simulator) -> Trajectory:
    return traj.resampled(sim.rate_hz)   # the trajectory itself when it is at the drive rate already


class DriveBuffers:
    """Output buffers for :func:`drive`, to reuse across calls (``drive(..., out=buffers)``).

    A drive's histories are views into these buffers: the next call with the same buffers overwrites the
    previous result (copy what you keep).  They grow to the largest run (+ settling tail) seen and are
    never shrunk; a drive of N steps then allocates no history and touches no fresh page, so its cost
    per step does not grow with N for want of memory (bench/bench_drive.py).  Without ``out``, each
    :func:`drive` makes its own, of the exact size.
    """

    def __init__(self, steps: int = 0, hexapod: bool = False) -> None:
        self._steps = 0
        self._rows = 0
        self._block = np.empty(0)
        self._tilt = np.empty(0)
        self._flags = np.empty(0, dtype=np.uint8)
        self.sums = np.empty(N_SUMS)
        if steps:
            self._grow(steps, 7 if hexapod else 4)

    def _grow(self, m: int, rows: int) -> None:
        self._steps, self._rows = max(m, self._steps), max(rows, self._rows)
        # one block for the (N, 6) histories (and the legs'): one large allocation, not four to seven
        self._block = np.empty(self._rows * self._steps * 6)
        self._tilt = np.empty(2 * self._steps)
        self._flags = np.empty(self._steps * 6, dtype=np.uint8)

    def take(self, m: int, hexapod: bool) -> tuple[FloatArray, FloatArray, npt.NDArray[np.uint8]]:
        """(block (rows, m, 6), tilt (2, m), flags (m, 6)), C-contiguous views for an m-step drive."""
        rows = 7 if hexapod else 4
        if m > self._steps or rows > self._rows:
            self._grow(m, rows)
        return (self._block[:rows * m * 6].reshape(rows, m, 6), self._tilt[:2 * m].reshape(2, m),
                self._flags[:m * 6].reshape(m, 6))


def drive(traj: Trajectory, params: ParameterSet, sim: Simulator, *, out: DriveBuffers | None = None) -> DriveResult:
    """Run the motion drive over a whole trajectory (resampled to ``sim.rate_hz`` if needed),
    then over the simulator's settling tail on rest input.

    The parameter set's optional tilt settings and initial position are applied over ``sim``.
    ``out``: buffers to reuse (:class:`DriveBuffers`); the result's histories are then views into
    them, valid until the next drive with the same buffers.
    """
    sim = params.apply(sim)
    tr = _prepare(traj, sim)
    u = np.ascontiguousarray(tr.accel)
    n = u.shape[0]
    cfg = _packed(sim)
    nt = int(cfg[0]["n_tail"])
    m = n + nt
    hexa = sim.hexapod is not None
    block, tilt, flags = (out or DriveBuffers()).take(m, hexa)
    sums = out.sums if out is not None else np.empty(N_SUMS)   # the kernel zeroes it
    prod, pos, vel, acc = block[0], block[1], block[2], block[3]
    g = np.asarray(params.gains, dtype=np.float64)
    w = np.asarray(params.washouts, dtype=np.float64)
    if hexa:
        llen, lrate, lacc = block[4], block[5], block[6]
    else:
        llen = lrate = lacc = _NO_LEGS
    _kernel.run(u, g, w, cfg, True, prod, pos, vel, acc, tilt, flags, sums, llen, lrate, lacc)
    t_end = float(tr.time[-1]) if n else 0.0
    legs: dict[str, FloatArray] = dict.fromkeys(_LEG_FIELDS, _NO_LEG_HISTORY)   # shared, empty: no allocation
    if hexa:
        legs = {"leg_length": llen[:n], "leg_rate": lrate[:n], "leg_acceleration": lacc[:n],
                "tail_leg_length": llen[n:], "tail_leg_rate": lrate[n:], "tail_leg_acceleration": lacc[n:]}
    return DriveResult(tr.time, u, prod[:n], pos[:n], vel[:n], acc[:n], tilt[0, :n], tilt[1, :n],
                       flags[:n], params, sim, tr.name,
                       tail_time=t_end + np.arange(1, nt + 1) / sim.rate_hz, tail_produced=prod[n:],
                       tail_position=pos[n:], tail_limiter_flags=flags[n:], **legs)


def _packed(sim: Simulator) -> npt.NDArray[np.void]:
    """``pack_config(sim)``, made once per simulator object and kept on it (a frozen dataclass: it does
    not change): packing costs ~30 us a call, 2-3 % of a 10k-step drive.  Only :func:`drive` uses
    it, and the kernel's ``run`` only reads its record."""
    c: npt.NDArray[np.void] | None = sim.__dict__.get("_drive_cfg")
    if c is None:
        c = pack_config(sim)
        object.__setattr__(sim, "_drive_cfg", c)
    return c


_NO_LEGS = np.empty((1, 6))
_NO_LEG_HISTORY = np.zeros((0, 6))
_LEG_FIELDS = ("leg_length", "leg_rate", "leg_acceleration", "tail_leg_length", "tail_leg_rate",
               "tail_leg_acceleration")
"""The leg histories' stand-in for a simulator without legs (the kernel never writes it)."""


@dataclass(frozen=True)
class BatchSums:
    """Per-parameter-set sums from :func:`drive_batch`, each (M, 6).

    sq_error : sum over the run's steps of (produced - desired)^2 per axis (SI units squared)
    max_position : max |position| per axis over the run (m, rad; rotations: total angle)
    position_limited_steps : steps of the run at which position limiting acted, per axis
    tail_max_position : max |position| over the settling tail
    final_position : |position| at the last sample
    tail_position_limited_steps : steps of the tail at which position limiting acted
    leg_stroke, tail_leg_stroke : hexapod: max stroke use per leg over the run / the tail (fraction of
        the stroke on that side of the neutral length); zero for other simulators
    leg_velocity, leg_acceleration : hexapod: max |leg rate| (m/s) and |leg acceleration| (m/s^2) over
        the run and the tail
    """

    sq_error: FloatArray
    max_position: FloatArray
    position_limited_steps: FloatArray
    tail_max_position: FloatArray
    final_position: FloatArray
    tail_position_limited_steps: FloatArray
    leg_stroke: FloatArray
    tail_leg_stroke: FloatArray
    leg_velocity: FloatArray
    leg_acceleration: FloatArray

    @classmethod
    def from_array(cls, out: FloatArray) -> BatchSums:
        """From the kernel's (M, N_SUMS) layout."""
        return cls(out[:, SUM_SQ:SUM_SQ + 6], out[:, SUM_MAX:SUM_MAX + 6], out[:, SUM_PLIM:SUM_PLIM + 6],
                   out[:, SUM_TAIL_MAX:SUM_TAIL_MAX + 6], out[:, SUM_FINAL:SUM_FINAL + 6],
                   out[:, SUM_TAIL_PLIM:SUM_TAIL_PLIM + 6], out[:, SUM_LEG_STROKE:SUM_LEG_STROKE + 6],
                   out[:, SUM_LEG_TAIL_STROKE:SUM_LEG_TAIL_STROKE + 6], out[:, SUM_LEG_VEL:SUM_LEG_VEL + 6],
                   out[:, SUM_LEG_ACC:SUM_LEG_ACC + 6])


def batch_configs(sim: Simulator, m: int) -> npt.NDArray[np.void]:
    """(m,) copies of ``sim``'s kernel record, for a batch whose members vary some fields."""
    return np.repeat(pack_config(sim), m)


def drive_batch(traj: Trajectory, vectors: FloatArray, sim: Simulator,
                configs: npt.NDArray[np.void] | None = None, out: FloatArray | None = None) -> BatchSums:
    """Drive M parameter vectors ``(G_surge..G_yaw, Omega_surge..Omega_yaw)`` (M, 12) in parallel.

    Only the sums the metric needs are kept (no time histories), so memory is O(M).
    ``configs`` (M,) records of ``CFG_DTYPE``, if given, replace the packed ``sim`` per set (the
    optimiser varies the residual-tilt settings and the initial position this way; the drive rate
    must stay ``sim``'s).  ``out`` (M, N_SUMS), if given, is filled instead of a new array.
    """
    tr = _prepare(traj, sim)
    return drive_batch_resampled(np.ascontiguousarray(tr.accel), vectors, sim, configs, out)


def drive_batch_resampled(u: FloatArray, vectors: FloatArray, sim: Simulator,
                          configs: npt.NDArray[np.void] | None = None, out: FloatArray | None = None) -> BatchSums:
    """:func:`drive_batch` on an input already at the drive rate, (N, 6) C-contiguous (no copies)."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(vectors, dtype=np.float64)))
    if p.shape[1] != 12:
        raise ValueError(f"vectors must be (M, 12), got {p.shape}")
    if configs is None:
        cfgs = batch_configs(sim, p.shape[0])
    else:
        cfgs = configs
        if cfgs.dtype != CFG_DTYPE or cfgs.shape != (p.shape[0],):
            raise ValueError(f"configs must be ({p.shape[0]},) records of CFG_DTYPE, got {cfgs.shape} {cfgs.dtype}")
    if out is None or out.shape != (p.shape[0], N_SUMS):
        out = np.empty((p.shape[0], N_SUMS))
    _kernel.run_batch(u, p, cfgs, out)
    return BatchSums.from_array(out)


def drive_batch_cut(u: FloatArray, vectors: FloatArray, configs: npt.NDArray[np.void], cuts: FloatArray,
                    out: FloatArray | None = None) -> tuple[BatchSums, npt.NDArray[np.int64]]:
    """:func:`drive_batch_resampled` with a cut-off per set (``cuts`` (M, ``_kernel.CUT_SIZE``), see
    :func:`motioncore.drive._kernel.run_cut`): a run stops as soon as it is sure to exceed its E_MC
    bound, its travel caps or its squared-error caps.  Returns the sums (partial where stopped) and
    (M,) the steps run before each stop (0: ran to the end)."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(vectors, dtype=np.float64)))
    c = np.ascontiguousarray(np.asarray(cuts, dtype=np.float64))
    if p.shape[1] != 12:
        raise ValueError(f"vectors must be (M, 12), got {p.shape}")
    if c.shape != (p.shape[0], _kernel.CUT_SIZE):
        raise ValueError(f"cuts must be ({p.shape[0]}, {_kernel.CUT_SIZE}), got {c.shape}")
    if configs.dtype != CFG_DTYPE or configs.shape != (p.shape[0],):
        raise ValueError(f"configs must be ({p.shape[0]},) records of CFG_DTYPE, got {configs.shape} {configs.dtype}")
    if out is None or out.shape != (p.shape[0], N_SUMS):
        out = np.empty((p.shape[0], N_SUMS))
    stopped = np.zeros(p.shape[0], dtype=np.int64)
    _kernel.run_batch_cut(u, p, configs, c, out, stopped)
    return BatchSums.from_array(out), stopped


SumsTask = tuple[FloatArray, FloatArray, npt.NDArray[np.void]]
"""One batch kernel call: ``(u, vectors, configs)`` = the input at the drive rate (N, 6) float64
C-contiguous, the parameter vectors (M, 12) float64 and their kernel records (M,) of ``CFG_DTYPE``."""


def run_sums(u: FloatArray, vectors: FloatArray, configs: npt.NDArray[np.void]) -> FloatArray:
    """The batch kernel on one task: a new (M, N_SUMS) float64 array of sums (layout: ``drive.config``).

    A pure function of its inputs (no simulator object, nothing global), so that an executor can run
    it anywhere, e.g. in another process; :class:`LocalExecutor` and the Dask executor both call it.
    """
    uu = np.ascontiguousarray(u, dtype=np.float64)
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(vectors, dtype=np.float64)))
    if uu.ndim != 2 or uu.shape[1] != 6:
        raise ValueError(f"u must be (N, 6), got {uu.shape}")
    if p.shape[1] != 12:
        raise ValueError(f"vectors must be (M, 12), got {p.shape}")
    if configs.dtype != CFG_DTYPE or configs.shape != (p.shape[0],):
        raise ValueError(f"configs must be ({p.shape[0]},) records of CFG_DTYPE, got {configs.shape} {configs.dtype}")
    out = np.empty((p.shape[0], N_SUMS))
    _kernel.run_batch(uu, p, np.ascontiguousarray(configs), out)
    return out


class SumsExecutor(Protocol):
    """Runs batch-kernel tasks: ``map_sums(tasks)[k]`` is ``run_sums(*tasks[k])`` (same numbers), in order.

    The robust optimiser sends one task per family member per batch (docs/robust.md); an executor
    may run them in any place and order as long as the results come back in the tasks' order.
    """

    def map_sums(self, tasks: Sequence[SumsTask]) -> list[FloatArray]:
        ...


class LocalExecutor:
    """The in-process executor: the tasks one after the other, each population in one parallel
    numba call (the kernel's ``prange`` over parameter sets)."""

    def map_sums(self, tasks: Sequence[SumsTask]) -> list[FloatArray]:
        return [run_sums(u, v, c) for u, v, c in tasks]


from .stream import DriveStream  # noqa: E402  (after DriveResult: the stream module imports the kernel only)
