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
    FLAG_OVERRUN,
    FLAG_POSITION,
    FLAG_VELOCITY,
)

_NO_JERK = 1e299
_PLAN_MARGIN = 1e-12
"""The position stage plans its stops this fraction inside the limit: the states it is fed carry the
rounding of the integration (the rotational angle is a sum of washout and tilt angles), ~1e-16."""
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
    """ALARMS-like limiter of one axis: returns (a, v, flags); ``v`` is returned unchanged.  See
    docs/drive.md, 'Limiter'."""
    flags = 0
    a = _clip(a_cmd, -amax, amax)
    if a != a_cmd:
        flags |= FLAG_ACCEL
    if jmax < _NO_JERK:
        a, v, flags = _jerk_stages(a, v, a_prev, vmax, jmax, dt, flags)
        jd = jmax * dt
    else:
        vn = v + a * dt
        if abs(vn) > vmax:
            a = (_sign(vn) * vmax - v) / dt
            flags |= FLAG_VELOCITY
        jd = _NO_JERK
    if pos_on:
        a, f = _position_bound(x, v, a, a_prev, xmax, amax, jd, brake_frac, dt)
        flags |= f
        a, f = _position_bound(-x, -v, -a, -a_prev, xmax, amax, jd, brake_frac, dt)
        a = -a
        flags |= f
    return a, v, flags


@njit(cache=True, error_model="numpy")  # called, not inlined: inlined at 12 sites it took minutes to compile
def _stop_peak(x: float, v: float, a0: float, ab: float, jd: float, dt: float) -> float:
    """The highest position reached (towards +x) when this step's acceleration is ``a0`` and every later
    one brakes as hard as allowed: down by ``jd`` (j_max dt) a step to ``-ab``, held while v > 0.  The
    drive's own semi-implicit Euler step: v' = v + a dt, x' = x + v' dt (docs/drive.md, 'Limiter')."""
    vk = v + a0 * dt
    xk = x + vk * dt
    peak = xk
    ak = a0
    while ak > -ab:                       # the jerk ramp: at most 2 ab / jd + 1 steps
        if ak <= 0.0 and vk <= 0.0:
            return peak
        ak = ak - jd
        if ak < -ab:
            ak = -ab
        vk += ak * dt
        xk += vk * dt
        if xk > peak:
            peak = xk
    if vk <= 0.0:
        return peak
    # a = -ab from here: v_m = vk - m ab dt for m = 1..n stay positive, x gains dt (n vk - ab dt n(n+1)/2)
    q = ab * dt
    n = float(math.floor(vk / q))
    if vk - n * q <= 0.0:
        n -= 1.0
    if n > 0.0:
        peak = max(peak, xk + dt * (n * vk - q * n * (n + 1.0) * 0.5))
    return peak


@njit(cache=True, error_model="numpy")  # called, not inlined: inlined at 12 sites it took minutes to compile
def _bisect_stop(x: float, v: float, a: float, lo: float, xmax: float, ab: float, jd: float,
                 dt: float) -> float:
    """The largest acceleration in [lo, a] whose stop (``_stop_peak``) stays within ``xmax``, given that
    ``lo``'s does and ``a``'s does not: 60 halvings, to a few ulps of the root."""
    hi = a
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _stop_peak(x, v, mid, ab, jd, dt) <= xmax:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy")  # called, not inlined: inlined at 12 sites it took minutes to compile
def _position_bound(x: float, v: float, a: float, a_prev: float, xmax: float, amax: float, jd: float,
                    brake_frac: float, dt: float) -> tuple[float, int]:
    """The position stage towards +xmax: ``a``, or the largest acceleration below it from which the cab can
    still stop within +xmax braking at ``brake_frac * amax`` (then, in reserve, at ``amax``) within the jerk
    limit; flags 2 when it acted, 2 | 16 when no acceleration allowed this step can stop in time."""
    if v <= 0.0 and a <= 0.0 and x <= xmax:
        return a, 0                        # moving away or at rest, not pushed outward: nothing to plan
    xs = xmax * (1.0 - _PLAN_MARGIN)       # planned inside by 1e-12 relative: the drive's own rounding
    ab = brake_frac * amax
    if _stop_peak(x, v, a, ab, jd, dt) <= xs:
        return a, 0
    lo = max(a_prev - jd, -ab)
    if lo < a:
        if _stop_peak(x, v, lo, ab, jd, dt) <= xs:
            return _bisect_stop(x, v, a, lo, xs, ab, jd, dt), FLAG_POSITION
        a = lo                             # the reserve: at least the gentle stop's hardest (continuous)
    if _stop_peak(x, v, a, amax, jd, dt) <= xs:
        return a, FLAG_POSITION
    lo = max(a_prev - jd, -amax)
    if lo < a and _stop_peak(x, v, lo, amax, jd, dt) <= xs:
        return _bisect_stop(x, v, a, lo, xs, amax, jd, dt), FLAG_POSITION
    if _stop_peak(x, v, min(a, lo), amax, jd, dt) <= xmax * (1.0 + _PLAN_MARGIN):
        return min(a, lo), FLAG_POSITION               # within rounding of the margin: no overrun
    return min(a, lo), FLAG_POSITION | FLAG_OVERRUN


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

