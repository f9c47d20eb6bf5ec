"""Modified-Sinacori fidelity regions and their mapping into (G, Omega) space.

Filter (:class:`motioncore.washout.Washout`, where H is written once) H(s) = G s^2 / (s^2 + 2 zeta Omega s + Omega^2) (zeta = 0.7 by default).  At 1 rad/s
its gain K and phase lead P (deg) are (Bilimoria & Reardon 2015, Eqs. 2-3)::

    K = G / sqrt((Omega^2 - 1)^2 + (2 zeta Omega)^2)
    P = atan2(2 zeta Omega, 1 - Omega^2)

The modified-Sinacori boundaries (Schroeder, NASA TP-1999-208766, Fig. 78) are quarter
ellipses ((K - 1)/a)^2 + (P/b)^2 = 1 from (P=0, K=1-a) to (P=b, K=1).  "high" is inside the
high/medium ellipse, "medium" inside the medium/low one, everything else "low".
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt

from .washout import Washout

__all__ = [
    "ELLIPSES",
    "gain_phase",
    "boundary_gain",
    "omega_max",
    "classify",
    "classify_kp",
    "boundary_curve",
    "regions",
]

FloatArray = npt.NDArray[np.float64]
Axis = Literal["translation", "rotation"]
Level = Literal["high", "medium"]

ELLIPSES: dict[tuple[str, str], tuple[float, float]] = {
    ("translation", "high"): (0.4, 35.0),
    ("translation", "medium"): (0.6, 60.0),
    ("rotation", "high"): (0.6, 35.0),
    ("rotation", "medium"): (0.8, 60.0),
}
"""(a, b in deg) per (axis kind, boundary); "high" is the high/medium boundary, "medium" the medium/low."""


def _ab(axis: str, level: str) -> tuple[float, float]:
    try:
        return ELLIPSES[(axis, level)]
    except KeyError:
        raise ValueError(f"axis must be 'translation' or 'rotation' and level 'high' or 'medium'; "
                         f"got axis={axis!r}, level={level!r}") from None


def _check(omega: float, zeta: float) -> None:
    if not (math.isfinite(omega) and omega >= 0):
        raise ValueError(f"omega must be finite and >= 0 rad/s, got {omega}")
    if not (math.isfinite(zeta) and zeta > 0):
        raise ValueError(f"zeta must be positive, got {zeta}")


def gain_phase(gain: float, omega: float, zeta: float = 0.7) -> tuple[float, float]:
    """(K, P): magnitude and phase lead in degrees of H(j1)."""
    _check(omega, zeta)
    k, p = Washout(gain, omega, zeta).gain_phase(1.0)
    return float(k), float(p)


def omega_max(axis: str = "translation", level: str = "high", zeta: float = 0.7) -> float:
    """End of a boundary: the Omega (rad/s) at which P = b.  Closed form of the paper's procedure."""
    _, b = _ab(axis, level)
    tb = math.tan(math.radians(b))
    return (-zeta + math.sqrt(zeta * zeta + tb * tb)) / tb


def boundary_gain(omega: float, axis: str = "translation", level: str = "high", zeta: float = 0.7) -> float | None:
    """G on a boundary at ``omega`` (rad/s), or None beyond the boundary's end (P > b).

    Parameters
    ----------
    omega : washout frequency, rad/s
    axis : "translation" or "rotation"
    level : "high" (high/medium boundary) or "medium" (medium/low boundary)
    """
    _check(omega, zeta)
    a, b = _ab(axis, level)
    _, p = gain_phase(1.0, omega, zeta)
    if p > b:
        return None
    kb = 1.0 - a * math.sqrt(max(0.0, 1.0 - (p / b) ** 2))
    return kb * float(Washout(1.0, omega, zeta).denominator_modulus(1.0))


def classify_kp(k: float, p: float, axis: str = "translation") -> str:
    """Region of a (K, P) point by the ellipse test in (K, P) space (P in degrees, lead)."""
    for level in ("high", "medium"):
        a, b = _ab(axis, level)
        # inside = on the far (high-K) side of the lower arc, within the phase range
        if 0.0 <= p <= b and k >= 1.0 - a * math.sqrt(max(0.0, 1.0 - (p / b) ** 2)):
            return level
    return "low"


def classify(gain: float, omega: float, axis: str = "translation", zeta: float = 0.7) -> str:
    """Region ("high", "medium", "low") of a (G, Omega) point, tested in (G, Omega) space.

    The point must be one a parameter set can hold (what ``drive`` accepts): ``0 < gain <= 2``
    (above 1 only with ``allow_gain_above_one``) and ``0 <= omega <= 20`` rad/s; else ``ValueError``."""
    if not (math.isfinite(gain) and 0.0 < gain <= 2.0):
        raise ValueError(f"gain = {gain:g} is outside (0, 2] (a parameter set's gain G; above 1 only with "
                         "allow_gain_above_one)")
    if not (math.isfinite(omega) and 0.0 <= omega <= 20.0):
        raise ValueError(f"omega = {omega:g} rad/s is outside [0, 20] (a parameter set's washout frequency)")
    for level in ("high", "medium"):
        gb = boundary_gain(omega, axis, level, zeta)
        if gb is not None and gain >= gb:
            return level
    return "low"


def boundary_curve(axis: str = "translation", level: str = "high", zeta: float = 0.7, n: int = 200,
                   clip_gain: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """(Omega, G) samples of a boundary for Omega in [0, Omega_max], clipped at G = ``clip_gain``."""
    wmax = omega_max(axis, level, zeta)
    om = np.linspace(0.0, wmax, n)
    g = np.array([boundary_gain(float(w), axis, level, zeta) or math.nan for w in om])
    g[-1] = boundary_gain(wmax * (1 - 1e-12), axis, level, zeta) or math.nan
    keep = g <= clip_gain
    if not np.all(keep):
        # add the exact crossing with G = clip_gain so the shaded region closes cleanly
        from scipy.optimize import brentq

        first = int(np.argmin(keep))
        wc = brentq(lambda w: (boundary_gain(w, axis, level, zeta) or math.inf) - clip_gain, om[first - 1], om[first])
        om = np.append(om[keep], wc)
        g = np.append(g[keep], clip_gain)
    return om, g


def regions(zeta: float = 0.7, n: int = 200) -> dict[str, dict[str, dict[str, list[float]]]]:
    """All four boundary curves for plotting: ``{axis: {level: {"omega": [...], "gain": [...]}}}``."""
    out: dict[str, dict[str, dict[str, list[float]]]] = {}
    for axis in ("translation", "rotation"):
        out[axis] = {}
        for level in ("high", "medium"):
            om, g = boundary_curve(axis, level, zeta, n)
            out[axis][level] = {"omega": om.tolist(), "gain": g.tolist(),
                                "omega_max": [omega_max(axis, level, zeta)]}
    return out
