"""Many inputs, one parameter set: the compiled drive run over R input histories in parallel.

Two entry points: :func:`run_many` takes the R input histories ready-made (one (N_total, 6) array);
:func:`run_sines` builds each OMCT sinusoid itself, per run, in its thread (no N_total x 6 array,
no Python-side synthesis: the OMCT's default path).  Both call the same per-run code.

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
- ``sums_out`` (R, N_SUMS): the kernel's own per-run sums (max |position| per axis etc.);
- ``gram_out`` (R, 5): the window's ``sum sin, sum cos, sum sin^2, sum sin cos, sum cos^2`` (the
  Gram matrix of the least-squares basis 1, sin, cos).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, prange

from ..units import G0
from ._kernel import run
from .config import N_SUMS

KIND_SURGE, KIND_SWAY, KIND_HEAVE, KIND_ROLL, KIND_PITCH, KIND_YAW = 0, 1, 2, 3, 4, 5
"""Input kinds of :func:`run_sines` (= the input column): specific force surge..heave, attitude roll..yaw."""


@njit(cache=True)
def fill_sine(u: Any, kind: int, amp: float, om: float, dt: float, fade_s: float, gravity: bool) -> None:
    """The OMCT input (docs/omct.md): ``amp w(t) sin(om t)`` with a quintic fade-in ``w`` over
    ``fade_s``; for an attitude kind the exact second derivative (the body angular acceleration of a
    single-axis rotation from level), with the specific force at trim (0, 0, -g) or, with
    ``gravity``, the gravity component the attitude implies.  The same as
    ``motioncore.omct.input_history`` (its numpy twin, which the tests compare)."""
    n = u.shape[0]
    for k in range(n):
        t = k * dt
        tau = t / fade_s
        if tau < 1.0:
            w = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
            w1 = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / fade_s
            w2 = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (fade_s * fade_s)
        else:
            w, w1, w2 = 1.0, 0.0, 0.0
        sn = math.sin(om * t)
        cs = math.cos(om * t)
        for j in range(6):
            u[k, j] = 0.0
        u[k, 2] = -G0
        if kind >= KIND_ROLL:
            u[k, kind] = amp * (w2 * sn + 2.0 * w1 * om * cs - w * om * om * sn)
            if gravity:
                ang = amp * w * sn
                if kind == KIND_PITCH:
                    u[k, 0] = G0 * math.sin(ang)
                    u[k, 2] = -G0 * math.cos(ang)
                elif kind == KIND_ROLL:
                    u[k, 1] = -G0 * math.sin(ang)
                    u[k, 2] = -G0 * math.cos(ang)
        else:
            u[k, kind] += amp * w * sn


@njit(cache=True)
def _one(ui: Any, w0: int, w1: int, om: float, gains: Any, washouts: Any, cfg: Any,
         fit: Any, flag: Any, tilt_out: Any, sums_out: Any, gram: Any) -> None:
    """Drive one input and reduce it (see the module docstring for the outputs of one run)."""
    n = ui.shape[0]
    dt = cfg[0].dt
    m = n + cfg[0].n_tail
    prod = np.empty((m, 6))
    pos = np.empty((m, 6))
    vel = np.empty((m, 6))
    acc = np.empty((m, 6))
    tilt = np.empty((2, m))
    flags = np.zeros((m, 6), dtype=np.uint8)
    sums = np.zeros(N_SUMS)
    ml = m if cfg[0].hexapod == 1 else 1  # leg histories only for a hexapod (the kernel writes them)
    llen = np.empty((ml, 6))
    lrate = np.empty((ml, 6))
    lacc = np.empty((ml, 6))
    run(ui, gains, washouts, cfg, True, prod, pos, vel, acc, tilt, flags, sums, llen, lrate, lacc)
    for j in range(N_SUMS):
        sums_out[j] = sums[j]
    for c in range(fit.shape[0]):
        for q in range(4):
            fit[c, q] = 0.0
    for q in range(5):
        gram[q] = 0.0
    for k in range(w0, w1):
        s = math.sin(om * k * dt)
        co = math.cos(om * k * dt)
        gram[0] += s
        gram[1] += co
        gram[2] += s * s
        gram[3] += s * co
        gram[4] += co * co
        for c in range(12):
            if c < 6:
                y = prod[k, c] + (G0 if c == 2 else 0.0)
            else:
                y = pos[k, c - 6]
            fit[c, 0] += y
            fit[c, 1] += y * y
            fit[c, 2] += y * s
            fit[c, 3] += y * co
    for j in range(6):
        f = 0
        for k in range(n):
            f |= flags[k, j]
        flag[j] = f
    for j in range(2):
        rmax = 0.0
        amax = 0.0
        q_prev = 0.0
        for k in range(n - 1):
            q = (tilt[j, k + 1] - tilt[j, k]) / dt
            rmax = max(rmax, abs(q))
            if k > 0:
                amax = max(amax, abs(q - q_prev) / dt)
            q_prev = q
        tilt_out[j] = rmax
        tilt_out[2 + j] = amax


@njit(cache=True, parallel=True)
def run_sines(kinds: Any, amps: Any, omegas: Any, ns: Any, w0: Any, w1: Any, fades: Any, gravity: bool,
              gains: Any, washouts: Any, cfg: Any, fit_out: Any, flag_out: Any, tilt_out: Any, sums_out: Any,
              umax_out: Any, gram_out: Any) -> None:
    """R OMCT runs, each input built in its thread by :func:`fill_sine` (kind, amplitude, frequency,
    length, fade-in per run).  Besides :func:`run_many`'s outputs: ``fit_out[i, 12]`` holds the same
    four sums for the *input* quantity (the aircraft attitude for an attitude kind, the specific-force
    increment otherwise) over the window, and ``umax_out`` (R, 6) max |u| per input column."""
    r = kinds.shape[0]
    dt = cfg[0].dt
    for i in prange(r):
        n = ns[i]
        ui = np.empty((n, 6))
        kind = kinds[i]
        om = omegas[i]
        fill_sine(ui, kind, amps[i], om, dt, fades[i], gravity)
        _one(ui, w0[i], w1[i], om, gains, washouts, cfg, fit_out[i], flag_out[i], tilt_out[i], sums_out[i],
             gram_out[i])
        for j in range(6):
            mx = 0.0
            for k in range(n):
                mx = max(mx, abs(ui[k, j]))
            umax_out[i, j] = mx
        for q in range(4):
            fit_out[i, 12, q] = 0.0
        for k in range(w0[i], w1[i]):
            s = math.sin(om * k * dt)
            co = math.cos(om * k * dt)
            if kind >= KIND_ROLL:
                y = amps[i] * s   # the aircraft attitude (the fade-in is over)
            else:
                y = ui[k, kind] + (G0 if kind == KIND_HEAVE else 0.0)
            fit_out[i, 12, 0] += y
            fit_out[i, 12, 1] += y * y
            fit_out[i, 12, 2] += y * s
            fit_out[i, 12, 3] += y * co


@njit(cache=True, parallel=True)
def run_many(u: Any, starts: Any, w0: Any, w1: Any, omegas: Any, gains: Any, washouts: Any, cfg: Any,
             fit_out: Any, flag_out: Any, tilt_out: Any, sums_out: Any, gram_out: Any) -> None:
    """Drive the inputs ``u[starts[i]:starts[i+1]]`` (i < R) with one parameter set and config."""
    r = starts.shape[0] - 1
    for i in prange(r):
        ui = np.ascontiguousarray(u[starts[i]:starts[i + 1]])
        _one(ui, w0[i], w1[i], omegas[i], gains, washouts, cfg, fit_out[i], flag_out[i], tilt_out[i], sums_out[i],
             gram_out[i])
