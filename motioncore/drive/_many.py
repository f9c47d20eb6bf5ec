"""Many inputs, one parameter set: the compiled drive run over R input histories in parallel.

The optimiser's batch path (:func:`motioncore.drive._kernel.run_batch`) drives *one* input with
many parameter sets; the OMCT (:mod:`motioncore.omct`) needs the opposite: one parameter set and
120 sinusoidal inputs of different lengths.  :func:`run_many` calls the very same compiled step
(:func:`motioncore.drive._kernel.run`, unchanged) once per input, in a ``prange``, and keeps only what
a first-harmonic fit needs (no histories leave the kernel, so memory is one run's scratch per thread):

- ``fit_out`` (R, 12, 4): per output channel, over the run's analysis window ``[w0, w1)``:
  ``sum y``, ``sum y^2``, ``sum y sin(w t)``, ``sum y cos(w t)`` with ``t = k dt`` from the run's start;
  channels 0..5 are the produced specific force / angular acceleration (heave as ``f_z + g``),
  6..11 the cab position (x, y, z, roll, pitch, yaw; rotations are total angles, washout + tilt);
- ``flag_out`` (R, 6): OR of the limiter flags over the whole run, per axis;
- ``tilt_out`` (R, 4): max |tilt rate| (pitch tilt, roll tilt), rad/s, then max |tilt angular
  acceleration| (same order), rad/s^2, over the whole run, from the stored tilt angles;
- ``sums_out`` (R, N_SUMS): the kernel's own per-run sums (max |position| per axis etc.).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, prange

from ..units import G0
from ._kernel import run
from .config import N_SUMS


@njit(cache=True, parallel=True)
def run_many(u: Any, starts: Any, w0: Any, w1: Any, omegas: Any, gains: Any, washouts: Any, cfg: Any,
             fit_out: Any, flag_out: Any, tilt_out: Any, sums_out: Any) -> None:
    """Drive the inputs ``u[starts[i]:starts[i+1]]`` (i < R) with one parameter set and config."""
    r = starts.shape[0] - 1
    dt = cfg[0].dt
    for i in prange(r):
        a = starts[i]
        n = starts[i + 1] - a
        m = n + cfg[0].n_tail
        prod = np.empty((m, 6))
        pos = np.empty((m, 6))
        vel = np.empty((m, 6))
        acc = np.empty((m, 6))
        tilt = np.empty((m, 2))
        flags = np.zeros((m, 6), dtype=np.uint8)
        sums = np.zeros(N_SUMS)
        ui = np.ascontiguousarray(u[a:a + n])
        run(ui, gains, washouts, cfg, True, prod, pos, vel, acc, tilt, flags, sums)
        for j in range(N_SUMS):
            sums_out[i, j] = sums[j]
        om = omegas[i]
        for c in range(12):
            for q in range(4):
                fit_out[i, c, q] = 0.0
        for k in range(w0[i], w1[i]):
            s = math.sin(om * k * dt)
            co = math.cos(om * k * dt)
            for c in range(12):
                if c < 6:
                    y = prod[k, c] + (G0 if c == 2 else 0.0)
                else:
                    y = pos[k, c - 6]
                fit_out[i, c, 0] += y
                fit_out[i, c, 1] += y * y
                fit_out[i, c, 2] += y * s
                fit_out[i, c, 3] += y * co
        for j in range(6):
            f = 0
            for k in range(n):
                f |= flags[k, j]
            flag_out[i, j] = f
        for j in range(2):
            rmax = 0.0
            amax = 0.0
            q_prev = 0.0
            for k in range(n - 1):
                q = (tilt[k + 1, j] - tilt[k, j]) / dt
                rmax = max(rmax, abs(q))
                if k > 0:
                    amax = max(amax, abs(q - q_prev) / dt)
                q_prev = q
            tilt_out[i, j] = rmax
            tilt_out[i, 2 + j] = amax
