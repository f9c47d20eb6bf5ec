"""Scalar building blocks of the compiled drive (numba, inlined): clip, sign, sin/cos, the tilt's smooth
saturation and tracking law, and the ALARMS-like limiter of one axis (docs/drive.md, 'Limiter').

Part of the kernel (:mod:`motioncore.drive._kernel`); its plain-Python twin is
:mod:`motioncore.drive.reference`.
"""

from __future__ import annotations

import math

from numba import njit

from .config import (
    FLAG_ACCEL,
    FLAG_JERK,
    FLAG_POSITION,
    FLAG_VELOCITY,
)

_EPS_FRAC = 1e-6
_NO_JERK = 1e299
"""A jerk limit at or above this is none (``pack_config`` writes 1e300 for an unset limit)."""
# fastmath flags: inputs are validated finite (nnan/ninf), signed zeros do not matter (nsz), and
# reciprocal approximations (arcp) keep the kernel within 1e-9 of the reference; reassociation and
# FMA contraction are left off because they move results by ~1e-8 after the limiter's branches.
_FAST = {"nnan", "ninf", "nsz", "arcp"}


@njit(cache=True, inline="always")
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


@njit(cache=True, inline="always")
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


@njit(cache=True, inline="always")
def _sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x).  For |x| <= 0.5 rad (cab angles nearly always are) a Taylor polynomial in x^2
    whose truncation error is below 3e-17 — several times cheaper than two libm calls; else libm."""
    if abs(x) > 0.5:
        return math.sin(x), math.cos(x)
    x2 = x * x
    sn = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (
        1.0 / 362880.0 + x2 * (-1.0 / 39916800.0 + x2 * (1.0 / 6227020800.0)))))))
    cs = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0 + x2 * (
        -1.0 / 3628800.0 + x2 * (1.0 / 479001600.0 + x2 * (-1.0 / 87178291200.0)))))))
    return sn, cs


@njit(cache=True, inline="always")
def soft_saturate(x: float, lim: float, knee: float) -> float:
    """Linear up to ``knee * lim``, then a tanh knee approaching ``lim``: C1 and strictly monotone."""
    a = abs(x)
    k = knee * lim
    if a <= k:
        return x
    w = lim - k
    r = (a - k) / w
    return _sign(x) * (k + w * r / math.sqrt(1.0 + r * r))


@njit(cache=True, inline="always", error_model="numpy")
def limit_axis(x: float, v: float, a_cmd: float, a_prev: float, xmax: float, vmax: float, amax: float,
               jmax: float, brake_frac: float, dt: float, pos_on: bool) -> tuple[float, float, int]:
    """ALARMS-like limiter of one axis: returns (a, v, flags).  See docs/drive.md, 'Limiter'."""
    flags = 0
    a = _clip(a_cmd, -amax, amax)
    if a != a_cmd:
        flags |= FLAG_ACCEL
    if pos_on:
        if v != 0.0:
            sg = _sign(v)
            d_rem = xmax - sg * x
            ab = brake_frac * amax
            if d_rem <= 0.0:
                a_b = -sg * amax
                if sg * a > sg * a_b:
                    a = a_b
                    flags |= FLAG_POSITION
            elif v * v / (2.0 * ab) >= d_rem:
                a_b = -sg * min(amax, v * v / (2.0 * d_rem))
                if sg * a > sg * a_b:
                    a = a_b
                    flags |= FLAG_POSITION
        if abs(x) >= xmax * (1.0 - _EPS_FRAC) and _sign(x) * a > 0.0:
            a = 0.0
            if _sign(x) * v > 0.0:
                v = 0.0
            flags |= FLAG_POSITION
    if jmax < _NO_JERK:
        return _jerk_stages(a, v, a_prev, vmax, jmax, dt, flags)
    vn = v + a * dt
    if abs(vn) > vmax:
        a = (_sign(vn) * vmax - v) / dt
        flags |= FLAG_VELOCITY
    return a, v, flags


@njit(cache=True, inline="always", error_model="numpy")
def _jerk_stages(a: float, v: float, a_prev: float, vmax: float, jmax: float, dt: float,
                 flags: int) -> tuple[float, float, int]:
    """The velocity and jerk stages with a jerk limit (docs/drive.md, 'Jerk limits'): the velocity
    limit is anticipated (the acceleration must be able to ramp back to zero at ``jmax`` before the
    velocity reaches ``vmax``), then the jerk clip, then the velocity clip within the jerk bounds: the
    jerk limit is never exceeded."""
    h = 1.5 * dt
    a_hi = jmax * (math.sqrt(h * h + 2.0 * max(vmax - v, 0.0) / jmax) - h)
    a_lo = -jmax * (math.sqrt(h * h + 2.0 * max(vmax + v, 0.0) / jmax) - h)
    if a > a_hi:
        a = a_hi
        flags |= FLAG_VELOCITY
    elif a < a_lo:
        a = a_lo
        flags |= FLAG_VELOCITY
    lo = a_prev - jmax * dt
    hi = a_prev + jmax * dt
    if a < lo or a > hi:
        a = _clip(a, lo, hi)
        flags |= FLAG_JERK
    vn = v + a * dt
    if abs(vn) > vmax:
        a = _clip((_sign(vn) * vmax - v) / dt, lo, hi)
        flags |= FLAG_VELOCITY
    return a, v, flags


@njit(cache=True, inline="always")
def _tilt_step(target: float, ang: float, rate: float, rmax: float, amax: float, dt: float) -> float:
    """New tilt rate: tracks ``target`` with |rate| <= rmax and |d rate/dt| <= amax (braking-aware).

    The commanded rate is sign(e) min(|e|/dt, sqrt(2 A |e|), R); the square root is taken only
    when it can be the smallest of the three (a comparison of squares decides).
    """
    e = target - ang
    ae = abs(e)
    q = min(ae / dt, rmax)
    b = 2.0 * amax * ae
    if b < q * q:
        q = math.sqrt(b)
    return _clip(_sign(e) * q, rate - amax * dt, rate + amax * dt)

