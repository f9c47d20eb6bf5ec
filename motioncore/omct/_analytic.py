"""Analytic references of the OMCT (H(jw) and its discrete form, from :class:`motioncore.washout.Washout`),
phase unwrapping, the input history and the first-harmonic fit."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..units import G0
from ..washout import Washout
from ._tests import _INPUT_COLUMN

FloatArray = npt.NDArray[np.float64]


# ----------------------------------------------------------------------------- analytic references
def washout_response(gain: float, omega: float, zeta: float, w: float | FloatArray) -> Any:
    """H(jw) = G s^2 / (s^2 + 2 zeta Omega s + Omega^2) at s = jw (domain section 1.1):
    :meth:`motioncore.washout.Washout.response`."""
    return Washout(gain, omega, zeta).response(w)


def washout_response_discrete(gain: float, omega: float, zeta: float, w: float | FloatArray, dt: float,
                              output: str = "acceleration") -> Any:
    """The drive's own discrete washout (semi-implicit Euler, docs/drive.md step 9) at z = e^{jw dt}:
    :meth:`motioncore.washout.Washout.discrete_response` (``output`` "acceleration" or "angle")."""
    return Washout(gain, omega, zeta).discrete_response(w, dt, output)


def unwrap_deg(phase_deg: Sequence[float] | FloatArray) -> FloatArray:
    """Phase in degrees unwrapped along the frequency axis; the first value is kept in (-180, 180]."""
    p = np.asarray(phase_deg, dtype=np.float64)
    if p.size == 0:
        return p.copy()
    first = -((-p[0] + 180.0) % 360.0 - 180.0)  # (-180, 180]
    out = np.degrees(np.unwrap(np.radians(p)))
    return np.asarray(out + (first - out[0]), dtype=np.float64)


def _smoothstep(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quintic 10 t^3 - 15 t^4 + 6 t^5 on [0, 1] (1 beyond) and its first two derivatives in tau."""
    t = np.clip(tau, 0.0, 1.0)
    inside = (tau < 1.0).astype(np.float64)
    w = t ** 3 * (10.0 - 15.0 * t + 6.0 * t * t)
    w1 = 30.0 * t * t * (1.0 - t) ** 2 * inside
    w2 = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t) * inside
    return w, w1, w2


@dataclass(frozen=True)
class _Run:
    kind: str
    k: int           # frequency index
    amplitude: float
    n: int           # samples
    w0: int          # analysis window [w0, w1)
    w1: int


def input_history(run: _Run, omega: float, dt: float, fade_s: float, rot_mode: str) -> FloatArray:
    """The (n, 6) drive input of one OMCT run (numpy; the compiled path builds the same in
    ``motioncore.drive._many.fill_sine``): desired specific force (heave -g at trim) and body angular
    acceleration, for ``mc.drive`` on a trajectory of your own."""
    t = np.arange(run.n, dtype=np.float64) * dt
    w, w1, w2 = _smoothstep(np.asarray(t / fade_s, dtype=np.float64))
    w1 = w1 / fade_s
    w2 = w2 / (fade_s * fade_s)
    sn = np.sin(omega * t)
    cs = np.cos(omega * t)
    a = run.amplitude
    u = np.zeros((run.n, 6))
    u[:, 2] = -G0
    col = _INPUT_COLUMN[run.kind]
    if run.kind in ("roll", "pitch", "yaw"):
        ang = a * w * sn
        # exact second derivative of the attitude: the body angular acceleration of a single-axis
        # rotation from level (p = phi', q = theta', r = psi' there)
        u[:, col] = a * (w2 * sn + 2.0 * w1 * omega * cs - w * omega * omega * sn)
        if rot_mode == "gravity":
            if run.kind == "pitch":
                u[:, 0] = G0 * np.sin(ang)
                u[:, 2] = -G0 * np.cos(ang)
            elif run.kind == "roll":
                u[:, 1] = -G0 * np.sin(ang)
                u[:, 2] = -G0 * np.cos(ang)
    else:
        u[:, col] += a * w * sn
    return u


def _fit(sums: FloatArray, gram: FloatArray) -> tuple[complex, float]:
    """First harmonic a + jb of ``y ~ m + a sin + b cos`` from its sums (sum y, sum y^2, sum y s,
    sum y c) and the basis Gram matrix; and the residual RMS over the window."""
    rhs = np.array([sums[0], sums[2], sums[3]])
    coef = np.linalg.solve(gram, rhs)
    n = gram[0, 0]
    resid = max(0.0, float(sums[1] - coef @ rhs)) / n
    return complex(coef[1], coef[2]), math.sqrt(resid)
