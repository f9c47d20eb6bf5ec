"""The per-axis washout filter as one transfer-function object (domain reference 1.1, docs/drive.md).

Continuous form, on acceleration (heave on the increment f_z + g)::

    H(s) = G s^2 / (s^2 + 2 zeta Omega s + Omega^2)

Discrete form, as the drive's kernel runs it (semi-implicit Euler, docs/drive.md steps 7 and 9): with
``c = 2 zeta Omega`` and ``k = Omega^2``::

    a_n = G u_n - c v_n - k x_n,   v_{n+1} = v_n + a_n dt,   x_{n+1} = x_n + v_{n+1} dt

so that, from u to a, ``H_d(z) = G (z - 1)^2 / ((z - 1)^2 + c dt (z - 1) + k dt^2 z)``, i.e. in powers of
``z^-1``: ``b = G (1, -2, 1)``, ``a = (1, c dt + k dt^2 - 2, 1 - c dt)`` (:meth:`Washout.ba`, for
``scipy.signal.lfilter``).

Everything that needs H uses this object: the fidelity rule (K = |H(j1)|, P = arg H(j1) in degrees,
:mod:`motioncore.fidelity` and the optimiser's fidelity constraint), the OMCT's analytic references
(:mod:`motioncore.omct`), the drive's twin (:mod:`motioncore.drive.reference`: ``c`` and ``k``); the
compiled kernel keeps its own loop (numba), and tests/test_washout.py checks it against :meth:`ba`.

The fields may be floats or numpy arrays of one shape (one filter per element, broadcast).

>>> w = Washout(1.0, 0.5)
>>> round(w.gain_phase()[0], 5), round(w.gain_phase()[1], 3)
(0.97474, 43.025)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["DEFAULT_DAMPING", "Washout", "decay_rate"]

FloatArray = npt.NDArray[np.float64]
Num = Any  # float or an array of floats (numpy broadcasting)

DEFAULT_DAMPING = 0.7
"""zeta, the same on all six axes [P]."""


def decay_rate(omega: float, zeta: float) -> float:
    """Decay rate (1/s) of the slowest pole of s^2 + 2 zeta Omega s + Omega^2 (infinite for Omega = 0: a
    double integrator with no washout has nothing to settle)."""
    if omega <= 0.0:
        return math.inf
    if zeta < 1.0:
        return zeta * omega
    return omega * (zeta - math.sqrt(zeta * zeta - 1.0))


@dataclass(frozen=True)
class Washout:
    """H(s) = G s^2 / (s^2 + 2 zeta Omega s + Omega^2) of one axis (or of an array of axes).

    gain : G (dimensionless); omega : Omega, the washout frequency (rad/s); zeta : damping (0.7).
    """

    gain: Num
    omega: Num
    zeta: Num = DEFAULT_DAMPING

    # ------------------------------------------------------------------ coefficients
    @property
    def damping_coefficient(self) -> Num:
        """c = 2 zeta Omega (1/s): the velocity feedback of the kernel's step (docs/drive.md step 7)."""
        return 2.0 * self.zeta * self.omega

    @property
    def stiffness(self) -> Num:
        """k = Omega^2 (1/s^2): the position feedback of the kernel's step."""
        return self.omega * self.omega

    # ------------------------------------------------------------------ continuous
    def response(self, w: Num) -> Any:
        """H(jw), complex, at the angular frequency ``w`` (rad/s; float or array)."""
        s = 1j * np.asarray(w, dtype=np.float64)
        return self.gain * s * s / (s * s + self.damping_coefficient * s + self.stiffness)

    def denominator_modulus(self, w: Num = 1.0) -> Any:
        """|(jw)^2 + 2 zeta Omega jw + Omega^2| / w^2 = |H(jw)| / G; at w = 1: hypot(Omega^2 - 1, 2 zeta Omega)."""
        w2 = np.asarray(w, dtype=np.float64) ** 2
        return np.hypot(self.stiffness / w2 - 1.0, self.damping_coefficient / np.sqrt(w2))

    def gain_phase(self, w: Num = 1.0) -> tuple[Any, Any]:
        """(|H(jw)|, phase lead of H(jw) in degrees); at w = 1 the paper's K and P (Eqs. 2-3)::

            K = G / sqrt((Omega^2 - 1)^2 + (2 zeta Omega)^2),   P = atan2(2 zeta Omega, 1 - Omega^2)
        """
        ww = np.asarray(w, dtype=np.float64)
        k = self.gain / self.denominator_modulus(ww)
        p = np.degrees(np.arctan2(self.damping_coefficient * ww, ww * ww - self.stiffness))
        return _scalar(k), _scalar(p)

    # ------------------------------------------------------------------ discrete (the kernel's)
    def ba(self, dt: float) -> tuple[FloatArray, FloatArray]:
        """(b, a) of the kernel's discrete filter from u to a in powers of z^-1 (``scipy.signal.lfilter``,
        zero initial state = the kernel starting at rest).  Scalar fields only."""
        g, c, k = float(self.gain), float(self.damping_coefficient), float(self.stiffness)
        return (np.array([g, -2.0 * g, g]), np.array([1.0, c * dt + k * dt * dt - 2.0, 1.0 - c * dt]))

    def discrete_response(self, w: Num, dt: float, output: str = "acceleration") -> Any:
        """The kernel's discrete filter at z = e^{jw dt}: ``H_d = G (z-1)^2 / ((z-1)^2 + c dt (z-1) + k dt^2 z)``.

        ``output="angle"``: the cab angle per aircraft angle, when the input is the exact second
        derivative of a sampled sinusoid: ``X/theta = H_d (w dt / 2)^2 / sin^2(w dt / 2)``.
        """
        wv = np.asarray(w, dtype=np.float64)
        z = np.exp(1j * wv * dt)
        h = self.gain * (z - 1.0) ** 2 / ((z - 1.0) ** 2 + self.damping_coefficient * dt * (z - 1.0)
                                          + self.stiffness * dt * dt * z)
        if output == "angle":
            x = wv * dt / 2.0
            return h * (x / np.sin(x)) ** 2
        if output != "acceleration":
            raise ValueError(f"output must be 'acceleration' or 'angle', got {output!r}")
        return h

    def step_states(self, u: FloatArray, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The kernel's discrete filter in plain Python from rest: (a, v, x) at each sample of ``u`` (v, x
        before the step's integration, as the drive reports them).  Scalar fields only; slow (a check)."""
        g, c, k = float(self.gain), float(self.damping_coefficient), float(self.stiffness)
        n = len(u)
        a, v, x = np.zeros(n), np.zeros(n), np.zeros(n)
        vv = xx = 0.0
        for i in range(n):
            aa = g * float(u[i]) - c * vv - k * xx
            a[i], v[i], x[i] = aa, vv, xx
            vv += aa * dt
            xx += vv * dt
        return a, v, x

    def decay_rate(self) -> float:
        """Decay rate (1/s) of the slowest pole (scalar fields)."""
        return decay_rate(float(self.omega), float(self.zeta))


def _scalar(x: Any) -> Any:
    """A 0-d array as a Python float (so that scalar fields give floats), arrays unchanged."""
    a = np.asarray(x)
    return float(a) if a.ndim == 0 else a
