"""The streaming drive: the compiled drive one sample at a time, for live use (docs/drive.md, 'Streaming').

>>> import numpy as np, motioncore as mc
>>> s = mc.DriveStream(mc.ParameterSet.uniform(0.7, 0.4), mc.load_simulator("vms"))  # doctest: +SKIP
>>> out = s.step(np.array([0.5, 0.0, -mc.G0, 0.0, 0.0, 0.0]))  # doctest: +SKIP
>>> out.position, out.flags  # doctest: +SKIP

Each :meth:`DriveStream.step` is the kernel's per-sample ``_step``, the same function that the loop
of :func:`~motioncore.drive.drive` runs, so streaming a trajectory sample by sample equals
``drive()`` on it.  Nothing is allocated per step: the state (:data:`~motioncore.drive.config.STATE_DTYPE`)
and the output record (:data:`~motioncore.drive.config.OUT_DTYPE`) are preallocated and reused.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from ..params import ParameterSet, Simulator
from . import _kernel
from .config import CFG_DTYPE, OUT_DTYPE, STATE_DTYPE, WORK_SIZE, base_work, pack_config

__all__ = ["DriveStream"]

FloatArray = npt.NDArray[np.float64]
_BLENDED = ("tilt_omega", "tilt_zeta", "tilt_rate", "tilt_accel", "tilt_max", "tilt_knee")
"""The ``CFG_DTYPE`` fields a parameter switch moves gradually (with the parameter vector)."""


class DriveStream:
    """The motion drive as a stateful step: ``out = s.step(sample)`` per sample at ``s.dt``.

    ``sample`` is one row (6,) float64 of the SI input that :func:`~motioncore.drive.drive` feeds its
    kernel (the trajectory's ``accel`` at the simulator's rate: pilot-station specific force, heave
    -g at rest, and body angular accelerations).  The parameter set's tilt settings and initial
    position are applied over ``simulator`` as ``drive()`` does.  The first step starts from the
    steady state of its own sample (tilt low-pass at the scaled cue, tilt at its target), as
    ``drive()`` does on the trajectory's first sample.

    ``step`` returns ``s.out``, one record of ``OUT_DTYPE`` reused every step (read its fields before
    the next step, or copy them; ``out.position`` and ``out["position"]`` are both (6,)): ``position``, ``velocity``, ``acceleration`` (the cab pose
    relative to neutral, as ``DriveResult.position`` ...), ``produced``, ``desired``, ``tilt`` (pitch,
    roll), ``flags`` (limiter), ``legs``, ``leg_rate``, ``leg_acceleration`` (hexapod), ``k`` and
    ``time`` (s, k dt).  ``s.position`` is a (6,) view of ``out.position`` made once (reading a record
    field makes a new array each time; the live loop reads this one).
    """

    def __init__(self, params: ParameterSet, simulator: Simulator) -> None:
        self.simulator = simulator
        self._state = np.zeros(1, dtype=STATE_DTYPE)
        self.state: np.record = self._state.view(np.recarray)[0]   # the named state (a view): state.x, state.tilt ...
        self._out = np.zeros(1, dtype=OUT_DTYPE)
        self.out: np.record = self._out.view(np.recarray)[0]   # a view of ``_out``: fields by name or attribute
        self.position: FloatArray = self._out["position"][0]    # (6,) a view of out.position, made once
        self._sample = np.zeros(6)
        # rows: in effect, the start of a parameter switch, its target (see _kernel.stream_step)
        self.cfg = np.zeros(3, dtype=CFG_DTYPE)
        self._vec = np.zeros((3, 12))
        self.params, self.applied = params, params.apply(simulator)
        cfg, vec = self._packed(params)
        self.cfg[:] = cfg[0]
        self._vec[:] = vec
        self._work = np.zeros(WORK_SIZE + base_work(cfg))   # the legs' scratch, the base model's state
        self._call = _entry_point(self.cfg, self._vec, self._state, self._sample, self._out, self._work)

    def _packed(self, params: ParameterSet) -> tuple[npt.NDArray[np.void], FloatArray]:
        sim = params.apply(self.simulator)
        return pack_config(sim), np.concatenate([np.asarray(params.gains, dtype=np.float64),
                                                 np.asarray(params.washouts, dtype=np.float64)])

    @property
    def dt(self) -> float:
        """The fixed step, s: ``1 / simulator.rate_hz``, the rate ``drive()`` runs at."""
        return 1.0 / self.simulator.rate_hz

    @property
    def neutral(self) -> FloatArray:
        """(6,) the pose the stream starts from at rest: the (parameter set's) initial rail position
        and level angles, in the frame of ``out["position"]``.  The washout returns the cab from there
        towards the zero pose."""
        return np.array([*self.cfg[0]["x_init"], 0.0, 0.0, 0.0])

    @property
    def k(self) -> int:
        """Steps taken since the start (or :meth:`reset`)."""
        return int(self.state.k)

    def step(self, sample: FloatArray) -> np.record:
        """Advance one step on ``sample`` (6 finite numbers); returns :attr:`out` (reused).

        A sample that is not finite raises ValueError and changes nothing (the state stays as it was)."""
        self._sample[:] = sample
        if self._call(self.cfg, self._vec, self._state, self._sample, self._out, self._work):
            raise ValueError(f"sample: all six values must be finite, got {self._sample.tolist()}")
        return self.out

    def set_params(self, params: ParameterSet, transition_s: float = 1.0) -> None:
        """Switch to ``params``, bumpless: every filter and limiter state carries over (cab position and
        velocity, washout angles and rates, tilt angles, rates and low-pass states, the previous
        accelerations of the jerk stage), and the parameter vector (G, Omega) and the tilt channels'
        settings move linearly from those in effect to the new ones over ``transition_s`` (rounded to
        whole steps; 0: at once), so that a changed washout or gain does not step the commanded
        acceleration.  A switch during a switch starts from the settings in effect.

        Before the first step (or after :meth:`reset`) the switch is immediate and the set's initial
        position applies; after, the initial position is ignored.  A set that turns a residual-tilt
        channel on or off raises ValueError (a channel switched off mid-run would hold its angle):
        :meth:`reset` first.
        """
        if not (transition_s >= 0.0 and np.isfinite(transition_s)):
            raise ValueError(f"transition_s: must be finite and >= 0, got {transition_s}")
        cfg, vec = self._packed(params)
        new = cfg[0]
        old = self.cfg[0]
        if self.k == 0:
            self.cfg[:] = new
            self._vec[:] = vec
            self._state[0]["blend_left"] = 0
        else:
            if tuple(new["tilt_on"]) != tuple(old["tilt_on"]):
                raise ValueError("params: a parameter switch cannot turn a residual-tilt channel on or off while "
                                 "running; reset() first, or keep the channel on with a small max_tilt_rad")
            steps = int(round(transition_s / self.dt))
            self.cfg[1] = old
            self._vec[1] = self._vec[0]
            self.cfg[2] = new
            self._vec[2] = vec
            # the fields a switch does not blend take the new values now (the same for any parameter
            # set on one simulator, except the initial position, which is used only at the first step)
            eff = new.copy()
            for f in _BLENDED:
                eff[f] = old[f]
            eff["x_init"] = old["x_init"]
            self.cfg[0] = eff
            if steps == 0:
                self.cfg[0] = new
                self.cfg[0]["x_init"] = old["x_init"]
                self._vec[0] = vec
            self._state[0]["blend_left"] = steps
            self._state[0]["blend_steps"] = max(steps, 1)
        self.params, self.applied = params, params.apply(self.simulator)

    @property
    def switching(self) -> bool:
        """True while a parameter switch is in progress."""
        return bool(self.state.blend_left > 0)

    def reset(self) -> None:
        """Back to the start: at rest at :attr:`neutral`, with the current parameter set in full effect
        (a switch in progress is completed); the next step starts as a first step."""
        self._state[0] = np.zeros(1, dtype=STATE_DTYPE)[0]
        cfg, vec = self._packed(self.params)
        self.cfg[:] = cfg[0]
        self._vec[:] = vec


def _entry_point(*args: Any) -> Callable[..., int]:
    """The compiled ``stream_step`` for exactly these argument types, called without numba's type
    dispatch (which costs more than the step itself).  The stream's arrays never change type, and
    ``step`` copies the caller's sample into its own float64 array, so the types always match."""
    f = _kernel.stream_step
    sig = tuple(numba.typeof(a) for a in args)  # type: ignore[no-untyped-call]
    if sig not in f.overloads:
        f.compile(sig)
    ep: Callable[..., int] = f.overloads[sig].entry_point  # type: ignore[attr-defined]
    return ep
