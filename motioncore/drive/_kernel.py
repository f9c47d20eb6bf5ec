"""The compiled motion-drive loop (numba).  Scalar code, one time step per iteration.

The algorithm is documented in docs/drive.md (the step numbers below are that page's) and in
:mod:`motioncore.drive.reference`, its plain-Python twin, against which this kernel is tested to
1e-9.  Everything is SI.  The configuration is one record (:data:`~motioncore.drive.config.CFG_DTYPE`).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from numba import njit, prange

from ..units import G0
from .config import (
    FLAG_ACCEL,
    FLAG_JERK,
    FLAG_POSITION,
    FLAG_VELOCITY,
    MODE_OPERATIONAL,
    MODE_OPTIMIZER,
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


@njit(cache=True, error_model="numpy")
def _euler_kinematics(e0: float, e1: float, e2: float, ed0: float, ed1: float, ed2: float, edd0: float,
                      edd1: float, edd2: float) -> tuple[float, float, float, float, float, float, float, float,
                                                         float, float, float, float, float, float, float]:
    """R_NB (9, row-major), body rates and body angular accelerations from Euler angles (docs/drive.md 4)."""
    sph, cph = _sincos(e0)
    sth, cth = _sincos(e1)
    sps, cps = _sincos(e2)
    wx = ed0 - sth * ed2
    wy = cph * ed1 + sph * cth * ed2
    wz = -sph * ed1 + cph * cth * ed2
    ax_ = edd0 - sth * edd2 - cth * ed1 * ed2
    ay_ = cph * edd1 + sph * cth * edd2 - sph * ed0 * ed1 + (cph * cth * ed0 - sph * sth * ed1) * ed2
    az_ = -sph * edd1 + cph * cth * edd2 - cph * ed0 * ed1 + (-sph * cth * ed0 - cph * sth * ed1) * ed2
    return (cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps,
            cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps,
            -sth, sph * cth, cph * cth, wx, wy, wz, ax_, ay_, az_)


_CHUNK = 64
"""Steps per leg chunk: the legs are computed over a chunk of buffered steps, a loop over time that
LLVM vectorises (a loop over the six legs within one step does not vectorise)."""


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def _legs_chunk(buf: Any, cnt: int, lconst: Any, m_st: Any, m_vel: Any, m_acc: Any, tmp: Any, store: bool,
                llen: Any, lrate: Any, lacc: Any, k0: int) -> None:
    """Leg length, rate, acceleration (domain reference 9.2) for the ``cnt`` buffered steps, each leg in
    turn: d = p + R q - a, l = |d|, n = d / l, v = x' + w x r, l' = n . v,
    l'' = n . (x'' + alpha x r + w x (w x r)) + (|v|^2 - l'^2) / l; maxima into the accumulators."""
    for i in range(6):
        ax, ay, az = lconst[i, 0], lconst[i, 1], lconst[i, 2]
        bx, by, bz = lconst[i, 3], lconst[i, 4], lconst[i, 5]
        l0, up, dn = lconst[i, 6], lconst[i, 7], lconst[i, 8]
        su = m_st[i]
        sv = m_vel[i]
        sa = m_acc[i]
        for j in range(cnt):
            rx_ = buf[0, j] * bx + buf[1, j] * by + buf[2, j] * bz
            ry_ = buf[3, j] * bx + buf[4, j] * by + buf[5, j] * bz
            rz_ = buf[6, j] * bx + buf[7, j] * by + buf[8, j] * bz
            nwx, nwy, nwz = buf[9, j], buf[10, j], buf[11, j]
            nax, nay, naz = buf[12, j], buf[13, j], buf[14, j]
            dx = buf[15, j] + rx_ - ax
            dy = buf[16, j] + ry_ - ay
            dz = buf[17, j] + rz_ - az
            ln = math.sqrt(dx * dx + dy * dy + dz * dz)
            il = 1.0 / ln
            nx, ny, nz = dx * il, dy * il, dz * il
            wrx = nwy * rz_ - nwz * ry_
            wry = nwz * rx_ - nwx * rz_
            wrz = nwx * ry_ - nwy * rx_
            vx, vy, vz = buf[18, j] + wrx, buf[19, j] + wry, buf[20, j] + wrz
            ld = nx * vx + ny * vy + nz * vz
            jx = buf[21, j] + (nay * rz_ - naz * ry_) + (nwy * wrz - nwz * wry)
            jy = buf[22, j] + (naz * rx_ - nax * rz_) + (nwz * wrx - nwx * wrz)
            jz = buf[23, j] + (nax * ry_ - nay * rx_) + (nwx * wry - nwy * wrx)
            ldd = nx * jx + ny * jy + nz * jz + (vx * vx + vy * vy + vz * vz - ld * ld) * il
            tmp[0, j] = ln
            tmp[1, j] = ld
            tmp[2, j] = ldd
        # the maxima in a second loop: a max reduction would keep the loop above from vectorising
        for j in range(cnt):
            e = tmp[0, j] - l0
            use = max(e * up, -e * dn)   # up, dn > 0: the side of neutral picks itself
            su = max(su, use)
            sv = max(sv, abs(tmp[1, j]))
            sa = max(sa, abs(tmp[2, j]))
        m_st[i] = su
        m_vel[i] = sv
        m_acc[i] = sa
        if store:
            for j in range(cnt):
                llen[k0 + j, i] = tmp[0, j]
                lrate[k0 + j, i] = tmp[1, j]
                lacc[k0 + j, i] = tmp[2, j]


Coef = namedtuple("Coef", (
    "dt", "coord", "comp", "limiting", "pos_on", "brake", "fullkin", "rx", "ry", "rz",
    "tx_on", "ty_on", "tx_r", "tx_a", "ty_r", "ty_a", "tx_k", "ty_k", "tx_ww", "tx_zw", "ty_ww", "ty_zw",
    "smx", "smy", "gx", "gy", "gz", "gp", "gq", "gr", "c0", "c1", "c2", "c3", "c4", "c5",
    "k0", "k1", "k2", "k3", "k4", "k5", "pl0", "pl1", "pl2", "pl3", "pl4", "pl5",
    "vl0", "vl1", "vl2", "vl3", "vl4", "vl5", "al0", "al1", "al2", "al3", "al4", "al5",
    "jl0", "jl1", "jl2", "jl3", "jl4", "jl5"))
"""The per-step coefficients of one parameter set on one simulator, derived once (scalars: registers)."""

State = namedtuple("State", (
    "x0", "x1", "x2", "v0", "v1", "v2",            # rail position, velocity (m, m/s)
    "b0", "b1", "b2", "bd0", "bd1", "bd2",         # rotational washout angles and rates (rad, rad/s)
    "ap0", "ap1", "ap2", "ap3", "ap4", "ap5",      # previous commanded accelerations (the jerk stage)
    "lx", "lxd", "ly", "lyd",                      # tilt low-pass states (surge, sway channel)
    "th_t", "q_th", "ph_t", "q_ph"))               # tilt angles and rates (pitch, roll)
"""The drive's filter and limiter state between two steps (:data:`~motioncore.drive.config.STATE_DTYPE`
holds the same fields, with the same names, between calls of the stream)."""

Out = namedtuple("Out", (
    "fx", "fy", "fz", "ax_", "ay_", "az_",        # produced at the pilot: specific force, body angular acc.
    "x0", "x1", "x2", "e0", "e1", "e2",           # pose: rail position, Euler angles
    "v0", "v1", "v2", "ed0", "ed1", "ed2",        # its rates
    "a0", "a1", "a2", "edd0", "edd1", "edd2",     # its accelerations
    "th_t", "ph_t", "f0", "f1", "f2", "f3", "f4", "f5",
    "q00", "q01", "q02", "q10", "q11", "q12", "q20", "q21", "q22",   # R_NB of the true rotation
    "nwx", "nwy", "nwz", "nax", "nay", "naz"))    # body rate and angular acceleration in the base frame
"""What one step produced (before its integration)."""


@njit(cache=True, inline="always")
def _coef(c: Any, gains: Any, washouts: Any) -> Any:
    """The :data:`Coef` of the record ``c`` (one element of a ``CFG_DTYPE`` array) and (G, Omega)."""
    zeta = c.zeta
    w0, w1, w2, w3, w4, w5 = washouts[0], washouts[1], washouts[2], washouts[3], washouts[4], washouts[5]
    tx_w, tx_z = c.tilt_omega[0], c.tilt_zeta[0]
    ty_w, ty_z = c.tilt_omega[1], c.tilt_zeta[1]
    return Coef(
        c.dt, c.coordinated == 1, c.compensate == 1, c.mode >= MODE_OPTIMIZER, c.mode == MODE_OPERATIONAL, c.brake,
        c.full_kinematics == 1, c.pilot_offset[0], c.pilot_offset[1], c.pilot_offset[2],
        c.tilt_on[0] == 1, c.tilt_on[1] == 1, c.tilt_rate[0], c.tilt_accel[0], c.tilt_rate[1], c.tilt_accel[1],
        c.tilt_knee[0], c.tilt_knee[1], tx_w * tx_w, 2.0 * tx_z * tx_w, ty_w * ty_w, 2.0 * ty_z * ty_w,
        math.sin(c.tilt_max[0]), math.sin(c.tilt_max[1]),
        gains[0], gains[1], gains[2], gains[3], gains[4], gains[5],
        2.0 * zeta * w0, 2.0 * zeta * w1, 2.0 * zeta * w2, 2.0 * zeta * w3, 2.0 * zeta * w4, 2.0 * zeta * w5,
        w0 * w0, w1 * w1, w2 * w2, w3 * w3, w4 * w4, w5 * w5,
        c.lim_pos[0], c.lim_pos[1], c.lim_pos[2], c.lim_pos[3], c.lim_pos[4], c.lim_pos[5],
        c.lim_vel[0], c.lim_vel[1], c.lim_vel[2], c.lim_vel[3], c.lim_vel[4], c.lim_vel[5],
        c.lim_acc[0], c.lim_acc[1], c.lim_acc[2], c.lim_acc[3], c.lim_acc[4], c.lim_acc[5],
        c.lim_jerk[0], c.lim_jerk[1], c.lim_jerk[2], c.lim_jerk[3], c.lim_jerk[4], c.lim_jerk[5])


@njit(cache=True, inline="always")
def _initial_state(p: Any, x_init: Any, u0: float, u1: float) -> Any:
    """At rest at ``x_init``; low-pass at the first (saturated) scaled cue ``(u0, u1)``, tilt at its target."""
    lx = ly = th_t = ph_t = 0.0
    if p.tx_on:
        lx = soft_saturate(p.gx * u0, G0 * p.smx, p.tx_k)
        th_t = math.asin(_clip(lx / G0, -p.smx, p.smx))
    if p.ty_on:
        ly = soft_saturate(p.gy * u1, G0 * math.cos(th_t) * p.smy, p.ty_k)
        ph_t = -math.asin(_clip(ly / (G0 * math.cos(th_t)), -p.smy, p.smy))
    return State(x_init[0], x_init[1], x_init[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, lx, 0.0, ly, 0.0, th_t, 0.0, ph_t, 0.0)


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _rigid(e0: float, e1: float, e2: float, ed0: float, ed1: float, ed2: float, edd0: float, edd1: float,
           edd2: float, fullkin: bool) -> Any:
    """Body rates, body angular accelerations and R_NB (row-major) from the Euler angles, their rates
    and accelerations (docs/drive.md 4); small-angle: the Euler quantities themselves and R = I."""
    if fullkin:
        sph, cph = _sincos(e0)
        sth, cth = _sincos(e1)
        sps, cps = _sincos(e2)
        wx = ed0 - sth * ed2
        wy = cph * ed1 + sph * cth * ed2
        wz = -sph * ed1 + cph * cth * ed2
        ax_ = edd0 - sth * edd2 - cth * ed1 * ed2
        ay_ = cph * edd1 + sph * cth * edd2 - sph * ed0 * ed1 + (cph * cth * ed0 - sph * sth * ed1) * ed2
        az_ = -sph * edd1 + cph * cth * edd2 - cph * ed0 * ed1 + (-sph * cth * ed0 - cph * sth * ed1) * ed2
        # rotation body -> rail (3-2-1)
        r00, r01, r02 = cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps
        r10, r11, r12 = cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps
        r20, r21, r22 = -sth, sph * cth, cph * cth
    else:
        wx, wy, wz = ed0, ed1, ed2
        ax_, ay_, az_ = edd0, edd1, edd2
        r00, r01, r02 = 1.0, 0.0, 0.0
        r10, r11, r12 = 0.0, 1.0, 0.0
        r20, r21, r22 = 0.0, 0.0, 1.0
    return wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21, r22


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _pilot(wx: float, wy: float, wz: float, ax_: float, ay_: float, az_: float, r00: float, r01: float, r02: float,
           r10: float, r11: float, r12: float, r20: float, r21: float, r22: float, rx: float, ry: float,
           rz: float) -> tuple[float, float, float]:
    """The pilot-offset acceleration alpha x r + omega x (omega x r) (body axes), in rail axes."""
    cx = wy * rz - wz * ry
    cy = wz * rx - wx * rz
    cz = wx * ry - wy * rx
    ox = ay_ * rz - az_ * ry + (wy * cz - wz * cy)
    oy = az_ * rx - ax_ * rz + (wz * cx - wx * cz)
    oz = ax_ * ry - ay_ * rx + (wx * cy - wy * cx)
    return (r00 * ox + r01 * oy + r02 * oz, r10 * ox + r11 * oy + r12 * oz, r20 * ox + r21 * oy + r22 * oz)


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _leg_frame(legs_on: bool, fullkin: bool, e0: float, e1: float, e2: float, ed0: float, ed1: float, ed2: float,
               edd0: float, edd1: float, edd2: float, wx: float, wy: float, wz: float, ax_: float, ay_: float,
               az_: float, r00: float, r01: float, r02: float, r10: float, r11: float, r12: float, r20: float,
               r21: float, r22: float) -> Any:
    """R_NB of the true rotation and the angular rate and acceleration in the base frame (the legs')."""
    q00, q01, q02, q10, q11, q12, q20, q21, q22 = r00, r01, r02, r10, r11, r12, r20, r21, r22
    nwx = nwy = nwz = nax = nay = naz = 0.0
    if legs_on:
        bwx, bwy, bwz, bax, bay, baz = wx, wy, wz, ax_, ay_, az_
        if not fullkin:  # small-angle drive: the legs still see the true rotation
            (q00, q01, q02, q10, q11, q12, q20, q21, q22, bwx, bwy, bwz, bax, bay,
             baz) = _euler_kinematics(e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2)
        nwx = q00 * bwx + q01 * bwy + q02 * bwz
        nwy = q10 * bwx + q11 * bwy + q12 * bwz
        nwz = q20 * bwx + q21 * bwy + q22 * bwz
        nax = q00 * bax + q01 * bay + q02 * baz
        nay = q10 * bax + q11 * bay + q12 * baz
        naz = q20 * bax + q21 * bay + q22 * baz
    return q00, q01, q02, q10, q11, q12, q20, q21, q22, nwx, nwy, nwz, nax, nay, naz


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _base_step(o: Any, c: Any, p: Any, legs_on: bool, bw: Any, k: int) -> Any:
    """The base model after the drive's step (docs/drive.md, 'Base model'): the commanded pose of
    ``o`` into the delay line, the pose ``base_delay`` steps old out through the actuators; returns
    the :data:`Out` of the base's actual motion (its cues and leg frame), with ``o``'s tilt and flags.

    ``bw`` (``config.base_work`` floats): (y, y') per axis, the 18 actual values of this step, then the
    delay line; its first step (``k == 0``) fills the line and the actuators with ``o``'s pose at rest."""
    n_line = c.base_delay + 1
    line = bw[30:30 + 18 * n_line].reshape((n_line, 18))
    act = bw[0:12].reshape((6, 2))
    cur = bw[12:30]
    cmd = (o.x0, o.x1, o.x2, o.e0, o.e1, o.e2, o.v0, o.v1, o.v2, o.ed0, o.ed1, o.ed2,
           o.a0, o.a1, o.a2, o.edd0, o.edd1, o.edd2)
    if k == 0:
        for j in range(n_line):
            for i in range(6):
                line[j, i] = cmd[i]
                line[j, 6 + i] = 0.0
                line[j, 12 + i] = 0.0
        for i in range(6):
            act[i, 0] = cmd[i]
            act[i, 1] = 0.0
    slot = k % n_line
    for i in range(18):
        line[slot, i] = cmd[i]
    old = (k + 1) % n_line    # the pose base_delay steps ago
    for i in range(6):
        u_in = line[old, i]
        if c.act_on[i] == 1:
            y, yd = act[i, 0], act[i, 1]
            wn = c.act_wn[i]
            cur[i] = y
            cur[6 + i] = yd
            cur[12 + i] = wn * wn * (u_in - y) - 2.0 * c.act_zeta[i] * wn * yd
            act[i, 0] = c.act_phi[i, 0, 0] * y + c.act_phi[i, 0, 1] * yd + c.act_gam[i, 0] * u_in
            act[i, 1] = c.act_phi[i, 1, 0] * y + c.act_phi[i, 1, 1] * yd + c.act_gam[i, 1] * u_in
        else:
            cur[i] = u_in
            cur[6 + i] = line[old, 6 + i]
            cur[12 + i] = line[old, 12 + i]
    x0, x1, x2, e0, e1, e2 = cur[0], cur[1], cur[2], cur[3], cur[4], cur[5]
    v0, v1, v2, ed0, ed1, ed2 = cur[6], cur[7], cur[8], cur[9], cur[10], cur[11]
    a0, a1, a2, edd0, edd1, edd2 = cur[12], cur[13], cur[14], cur[15], cur[16], cur[17]
    (wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21,
     r22) = _rigid(e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, p.fullkin)
    onx, ony, onz = _pilot(wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21, r22, p.rx, p.ry, p.rz)
    apx = a0 + onx
    apy = a1 + ony
    apz = a2 + onz - G0
    fx = r00 * apx + r10 * apy + r20 * apz
    fy = r01 * apx + r11 * apy + r21 * apz
    fz = r02 * apx + r12 * apy + r22 * apz
    (q00, q01, q02, q10, q11, q12, q20, q21, q22, nwx, nwy, nwz, nax, nay,
     naz) = _leg_frame(legs_on, p.fullkin, e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, wx, wy, wz, ax_, ay_, az_,
                       r00, r01, r02, r10, r11, r12, r20, r21, r22)
    return Out(fx, fy, fz, ax_, ay_, az_, x0, x1, x2, e0, e1, e2, v0, v1, v2, ed0, ed1, ed2,
               a0, a1, a2, edd0, edd1, edd2, o.th_t, o.ph_t, o.f0, o.f1, o.f2, o.f3, o.f4, o.f5,
               q00, q01, q02, q10, q11, q12, q20, q21, q22, nwx, nwy, nwz, nax, nay, naz)


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _step(st: Any, p: Any, legs_on: bool, u0: float, u1: float, u2: float, u3: float, u4: float,
          u5: float) -> Any:
    """One drive step (docs/drive.md steps 1-9) from the state ``st`` on the desired sample ``u``:
    returns (the new state, :data:`Out`).  Both :func:`run` and the stream call it."""
    dt = p.dt
    x0, x1, x2, v0, v1, v2 = st.x0, st.x1, st.x2, st.v0, st.v1, st.v2
    b0, b1, b2, bd0, bd1, bd2 = st.b0, st.b1, st.b2, st.bd0, st.bd1, st.bd2
    ap0, ap1, ap2, ap3, ap4, ap5 = st.ap0, st.ap1, st.ap2, st.ap3, st.ap4, st.ap5
    lx, lxd, ly, lyd = st.lx, st.lxd, st.ly, st.lyd
    th_t, q_th, ph_t, q_ph = st.th_t, st.q_th, st.ph_t, st.q_ph
    rx, ry, rz = p.rx, p.ry, p.rz
    # 1 scaled cue (increments only for heave)
    s0 = p.gx * u0
    s1 = p.gy * u1
    s2 = p.gz * (u2 + G0) - G0

    # 2 residual tilt: smooth saturation of the demand, low-pass, target angle, rate- and
    # acceleration-limited tracking
    thdd = 0.0
    phdd = 0.0
    q_th_new = 0.0
    q_ph_new = 0.0
    lxdd = 0.0
    lydd = 0.0
    if p.tx_on:
        lxdd = p.tx_ww * (soft_saturate(s0, G0 * p.smx, p.tx_k) - lx) - p.tx_zw * lxd
        target = math.asin(_clip(lx / G0, -p.smx, p.smx))
        q_th_new = _tilt_step(target, th_t, q_th, p.tx_r, p.tx_a, dt)
        thdd = (q_th_new - q_th) / dt
    if p.ty_on:
        cth_t = _sincos(th_t)[1]
        lydd = p.ty_ww * (soft_saturate(s1, G0 * cth_t * p.smy, p.ty_k) - ly) - p.ty_zw * lyd
        target = -math.asin(_clip(ly / (G0 * cth_t), -p.smy, p.smy))
        q_ph_new = _tilt_step(target, ph_t, q_ph, p.ty_r, p.ty_a, dt)
        phdd = (q_ph_new - q_ph) / dt

    # 3 rotational washout on the total angle (washout + tilt), then the limiter;
    # a limiter correction is charged to the washout state, not to the tilt
    e0 = b0 + ph_t
    e1 = b1 + th_t
    e2 = b2
    ed0 = bd0 + q_ph
    ed1 = bd1 + q_th
    ed2 = bd2
    edd0 = p.gp * u3 - p.c3 * bd0 - p.k3 * b0 + phdd
    edd1 = p.gq * u4 - p.c4 * bd1 - p.k4 * b1 + thdd
    edd2 = p.gr * u5 - p.c5 * bd2 - p.k5 * b2
    f3 = f4 = f5 = 0
    brake = p.brake
    pos_on = p.pos_on
    if p.limiting:
        edd0, vj, f3 = limit_axis(e0, ed0, edd0, ap3, p.pl3, p.vl3, p.al3, p.jl3, brake, dt, pos_on)
        bd0 += vj - ed0
        ed0 = vj
        edd1, vj, f4 = limit_axis(e1, ed1, edd1, ap4, p.pl4, p.vl4, p.al4, p.jl4, brake, dt, pos_on)
        bd1 += vj - ed1
        ed1 = vj
        edd2, vj, f5 = limit_axis(e2, ed2, edd2, ap5, p.pl5, p.vl5, p.al5, p.jl5, brake, dt, pos_on)
        bd2 += vj - ed2
        ed2 = vj
    bdd0, bdd1, bdd2 = edd0 - phdd, edd1 - thdd, edd2

    # 4 kinematics: body rates and accelerations from the Euler angles; the pilot-offset acceleration
    (wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21,
     r22) = _rigid(e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, p.fullkin)
    onx, ony, onz = _pilot(wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21, r22, rx, ry, rz)

    # 5 translational demand in rail axes (coordinated: the gravity carried by tilt is removed)
    if p.coord:
        ad0 = r00 * s0 + r01 * s1 + r02 * s2
        ad1 = r10 * s0 + r11 * s1 + r12 * s2
        ad2 = r20 * s0 + r21 * s1 + r22 * s2 + G0
    else:
        ad0, ad1, ad2 = s0, s1, s2 + G0
    # 6 optional pilot-offset compensation
    if p.comp:
        ad0 -= onx
        ad1 -= ony
        ad2 -= onz

    # 7 translational washout and limiter
    a0 = ad0 - p.c0 * v0 - p.k0 * x0
    a1 = ad1 - p.c1 * v1 - p.k1 * x1
    a2 = ad2 - p.c2 * v2 - p.k2 * x2
    f0 = f1 = f2 = 0
    if p.limiting:
        a0, v0, f0 = limit_axis(x0, v0, a0, ap0, p.pl0, p.vl0, p.al0, p.jl0, brake, dt, pos_on)
        a1, v1, f1 = limit_axis(x1, v1, a1, ap1, p.pl1, p.vl1, p.al1, p.jl1, brake, dt, pos_on)
        a2, v2, f2 = limit_axis(x2, v2, a2, ap2, p.pl2, p.vl2, p.al2, p.jl2, brake, dt, pos_on)

    # 8 delivered at the pilot: a_P = a_C + R (alpha x r + w x (w x r)); f = R^T (a_P - g_N)
    apx = a0 + onx
    apy = a1 + ony
    apz = a2 + onz - G0
    fx = r00 * apx + r10 * apy + r20 * apz
    fy = r01 * apx + r11 * apy + r21 * apz
    fz = r02 * apx + r12 * apy + r22 * apz

    # the true rotation, its rate and angular acceleration in the base frame (for hexapod legs)
    (q00, q01, q02, q10, q11, q12, q20, q21, q22, nwx, nwy, nwz, nax, nay,
     naz) = _leg_frame(legs_on, p.fullkin, e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, wx, wy, wz, ax_, ay_, az_,
                       r00, r01, r02, r10, r11, r12, r20, r21, r22)

    out = Out(fx, fy, fz, ax_, ay_, az_, x0, x1, x2, e0, e1, e2, v0, v1, v2, ed0, ed1, ed2,
              a0, a1, a2, edd0, edd1, edd2, th_t, ph_t, f0, f1, f2, f3, f4, f5,
              q00, q01, q02, q10, q11, q12, q20, q21, q22, nwx, nwy, nwz, nax, nay, naz)

    # 9 integrate (semi-implicit Euler); in operational mode hard-clip positions as a last resort
    v0 += a0 * dt
    v1 += a1 * dt
    v2 += a2 * dt
    x0 += v0 * dt
    x1 += v1 * dt
    x2 += v2 * dt
    bd0 += bdd0 * dt
    bd1 += bdd1 * dt
    bd2 += bdd2 * dt
    b0 += bd0 * dt
    b1 += bd1 * dt
    b2 += bd2 * dt
    if p.tx_on:
        lxd += lxdd * dt
        lx += lxd * dt
        q_th = q_th_new
        th_t += q_th * dt
    if p.ty_on:
        lyd += lydd * dt
        ly += lyd * dt
        q_ph = q_ph_new
        ph_t += q_ph * dt
    if pos_on:
        x0 = _clip(x0, -p.pl0, p.pl0)
        x1 = _clip(x1, -p.pl1, p.pl1)
        x2 = _clip(x2, -p.pl2, p.pl2)
        tot = b0 + ph_t
        if abs(tot) > p.pl3:
            b0 += _sign(tot) * p.pl3 - tot
        tot = b1 + th_t
        if abs(tot) > p.pl4:
            b1 += _sign(tot) * p.pl4 - tot
        b2 = _clip(b2, -p.pl5, p.pl5)
    new = State(x0, x1, x2, v0, v1, v2, b0, b1, b2, bd0, bd1, bd2, a0, a1, a2, edd0, edd1, edd2,
                lx, lxd, ly, lyd, th_t, q_th, ph_t, q_ph)
    return new, out


@njit(cache=True, inline="always")
def _buffer_legs(buf: Any, j: int, o: Any, p0x: float, p0y: float, p0z: float) -> None:
    """Column ``j`` of the leg chunk buffer from one step's :data:`Out`."""
    buf[0, j], buf[1, j], buf[2, j] = o.q00, o.q01, o.q02
    buf[3, j], buf[4, j], buf[5, j] = o.q10, o.q11, o.q12
    buf[6, j], buf[7, j], buf[8, j] = o.q20, o.q21, o.q22
    buf[9, j], buf[10, j], buf[11, j] = o.nwx, o.nwy, o.nwz
    buf[12, j], buf[13, j], buf[14, j] = o.nax, o.nay, o.naz
    buf[15, j], buf[16, j], buf[17, j] = p0x + o.x0, p0y + o.x1, p0z + o.x2
    buf[18, j], buf[19, j], buf[20, j] = o.v0, o.v1, o.v2
    buf[21, j], buf[22, j], buf[23, j] = o.a0, o.a1, o.a2


@njit(cache=True, inline="always")
def _leg_constants(c: Any) -> Any:
    """(6, 9): per leg the base joint, the platform joint about the CoR, l0, 1/(lmax-l0), 1/(l0-lmin)."""
    lconst = np.empty((6, 9))
    for i in range(6):
        for j in range(3):
            lconst[i, j] = c.leg_a[i, j]
            lconst[i, 3 + j] = c.leg_q[i, j]
        lconst[i, 6], lconst[i, 7], lconst[i, 8] = c.leg_l0[i], c.leg_up[i], c.leg_dn[i]
    return lconst


CUT_SIZE = 19
"""Length of a cut-off record (:func:`run_cut`): [E_MC bound, 6 E_MC coefficients, 6 travel caps,
6 squared-error caps]."""
_CUT_EVERY = 64
"""The cut-off is tested every this many steps (and at the first)."""


@njit(cache=True)
def run(u: Any, gains: Any, washouts: Any, cfg: Any, store: bool,
        prod: Any, pos: Any, vel: Any, acc: Any, tilt: Any, flags: Any, sums: Any,
        llen: Any, lrate: Any, lacc: Any) -> None:
    """:func:`run_cut` without a cut-off: the whole run and tail, always."""
    run_cut(u, gains, washouts, cfg, store, prod, pos, vel, acc, tilt, flags, sums, llen, lrate, lacc,
            np.empty(CUT_SIZE), False)


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def run_cut(u: Any, gains: Any, washouts: Any, cfg: Any, store: bool,
            prod: Any, pos: Any, vel: Any, acc: Any, tilt: Any, flags: Any, sums: Any,
            llen: Any, lrate: Any, lacc: Any, cut: Any, cut_on: bool) -> int:
    """Drive the trajectory ``u`` (N, 6), then ``cfg.n_tail`` rest steps, with one parameter set.

    ``cfg`` is a (1,) record array of :data:`~motioncore.drive.config.CFG_DTYPE`.  When ``store``
    is true the (N + n_tail, 6)/(N + n_tail, 2) histories are filled; ``sums`` (N_SUMS,) is always
    filled (layout: the ``SUM_*`` offsets of :mod:`~motioncore.drive.config`).  During the tail the
    desired accelerations are rest: 0, heave -g, no rotation.

    For a hexapod (``cfg.hexapod``) every step also computes the six legs' length, rate and
    acceleration from the pose, its rates and accelerations (domain reference 9.2) into the leg sums,
    and, when ``store``, into ``llen``, ``lrate``, ``lacc`` (N + n_tail, 6).

    Each step is :func:`_step` (the stream's too); its state is a named tuple of scalars, which
    live in registers.

    The cut-off (``cut_on``; the optimiser's, docs/optimizer.md 'Cut-off'): ``cut`` (CUT_SIZE,) =
    [b, c_0..c_5, xcap_0..xcap_5, qcap_0..qcap_5].  At the first step and every ``_CUT_EVERY`` steps
    the run stops early, returning the number of steps run, as soon as sum_i c_i sq_i > b (the E_MC
    so far above the bound; the squared errors only grow), or the max |position| of an axis so far
    (run or tail) exceeds xcap_i, or an axis' squared error so far exceeds qcap_i.  Every such test
    only grows, so a stopped run's final values would pass it too.  The sums are then partial.
    Returns 0 when the run went to the end.
    """
    n = u.shape[0]
    c = cfg[0]
    n_tail = c.n_tail
    p = _coef(c, gains, washouts)

    for j in range(N_SUMS):
        sums[j] = 0.0
    legs_on = c.hexapod == 1
    lconst = _leg_constants(c)
    m_run, m_tail, m_vel, m_acc = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)
    nb = _CHUNK if legs_on else 1
    buf = np.empty((24, nb))
    tmp = np.empty((3, nb))
    cnt = 0
    p0x, p0y, p0z = c.leg_p0[0], c.leg_p0[1], c.leg_p0[2]

    st = _initial_state(p, c.x_init, u[0, 0] if n > 0 else 0.0, u[0, 1] if n > 0 else 0.0)
    base_on = c.base_on == 1
    bw = np.empty(30 + 18 * (c.base_delay + 1) if base_on else 1)

    last = n + n_tail - 1
    for k in range(n + n_tail):
        if k < n:
            u0, u1, u2, u3, u4, u5 = u[k, 0], u[k, 1], u[k, 2], u[k, 3], u[k, 4], u[k, 5]
        else:  # settling tail: the desired accelerations step to rest
            u0, u1, u2, u3, u4, u5 = 0.0, 0.0, -G0, 0.0, 0.0, 0.0
        st, o = _step(st, p, legs_on, u0, u1, u2, u3, u4, u5)
        if base_on:
            o = _base_step(o, c, p, legs_on, bw, k)
        x0, x1, x2, e0, e1, e2 = o.x0, o.x1, o.x2, o.e0, o.e1, o.e2
        f0, f1, f2, f3, f4, f5 = o.f0, o.f1, o.f2, o.f3, o.f4, o.f5

        # hexapod legs: buffered, computed per chunk of steps, vectorised over time
        if legs_on:
            _buffer_legs(buf, cnt, o, p0x, p0y, p0z)
            cnt += 1
            if cnt == _CHUNK or k == n - 1 or k == last:
                _legs_chunk(buf, cnt, lconst, m_run if k < n else m_tail, m_vel, m_acc, tmp, store,
                            llen, lrate, lacc, k + 1 - cnt)
                cnt = 0

        if store:
            prod[k, 0] = o.fx
            prod[k, 1] = o.fy
            prod[k, 2] = o.fz
            prod[k, 3] = o.ax_
            prod[k, 4] = o.ay_
            prod[k, 5] = o.az_
            pos[k, 0] = x0
            pos[k, 1] = x1
            pos[k, 2] = x2
            pos[k, 3] = e0
            pos[k, 4] = e1
            pos[k, 5] = e2
            vel[k, 0] = o.v0
            vel[k, 1] = o.v1
            vel[k, 2] = o.v2
            vel[k, 3] = o.ed0
            vel[k, 4] = o.ed1
            vel[k, 5] = o.ed2
            acc[k, 0] = o.a0
            acc[k, 1] = o.a1
            acc[k, 2] = o.a2
            acc[k, 3] = o.edd0
            acc[k, 4] = o.edd1
            acc[k, 5] = o.edd2
            tilt[k, 0] = o.th_t
            tilt[k, 1] = o.ph_t
            flags[k, 0] = f0
            flags[k, 1] = f1
            flags[k, 2] = f2
            flags[k, 3] = f3
            flags[k, 4] = f4
            flags[k, 5] = f5
        if k < n:
            d = o.fx - u0
            sums[SUM_SQ] += d * d
            d = o.fy - u1
            sums[SUM_SQ + 1] += d * d
            d = o.fz - u2
            sums[SUM_SQ + 2] += d * d
            d = o.ax_ - u3
            sums[SUM_SQ + 3] += d * d
            d = o.ay_ - u4
            sums[SUM_SQ + 4] += d * d
            d = o.az_ - u5
            sums[SUM_SQ + 5] += d * d
            m = SUM_MAX
            pp = SUM_PLIM
        else:
            m = SUM_TAIL_MAX
            pp = SUM_TAIL_PLIM
        sums[m] = max(sums[m], abs(x0))
        sums[m + 1] = max(sums[m + 1], abs(x1))
        sums[m + 2] = max(sums[m + 2], abs(x2))
        sums[m + 3] = max(sums[m + 3], abs(e0))
        sums[m + 4] = max(sums[m + 4], abs(e1))
        sums[m + 5] = max(sums[m + 5], abs(e2))
        if k == last:  # the pose at the last sample (end of the tail, or of the run without one)
            sums[SUM_FINAL] = abs(x0)
            sums[SUM_FINAL + 1] = abs(x1)
            sums[SUM_FINAL + 2] = abs(x2)
            sums[SUM_FINAL + 3] = abs(e0)
            sums[SUM_FINAL + 4] = abs(e1)
            sums[SUM_FINAL + 5] = abs(e2)
        if (f0 | f1 | f2 | f3 | f4 | f5) & FLAG_POSITION:
            sums[pp] += 1.0 if f0 & FLAG_POSITION else 0.0
            sums[pp + 1] += 1.0 if f1 & FLAG_POSITION else 0.0
            sums[pp + 2] += 1.0 if f2 & FLAG_POSITION else 0.0
            sums[pp + 3] += 1.0 if f3 & FLAG_POSITION else 0.0
            sums[pp + 4] += 1.0 if f4 & FLAG_POSITION else 0.0
            sums[pp + 5] += 1.0 if f5 & FLAG_POSITION else 0.0
        if cut_on and k % _CUT_EVERY == 0 and k < last:
            fp = 0.0
            stop = False
            for i in range(6):
                fp += cut[1 + i] * sums[SUM_SQ + i]
                if (sums[SUM_MAX + i] > cut[7 + i] or sums[SUM_TAIL_MAX + i] > cut[7 + i]
                        or sums[SUM_SQ + i] > cut[13 + i]):
                    stop = True
            if stop or fp > cut[0]:
                return k + 1

    if legs_on:
        for i in range(6):
            sums[SUM_LEG_STROKE + i] = m_run[i]
            sums[SUM_LEG_TAIL_STROKE + i] = m_tail[i]
            sums[SUM_LEG_VEL + i] = m_vel[i]
            sums[SUM_LEG_ACC + i] = m_acc[i]
    return 0


@njit(cache=True, parallel=True)
def run_batch(u: Any, params: Any, cfgs: Any, out: Any) -> None:
    """Sums for M parameter sets at once: params (M, 12), cfgs (M,) records, out (M, N_SUMS).

    No histories are stored (the 1-row dummies stand in for them and are never written); ``out``
    is the caller's buffer.  See :func:`run` for the meaning of the sums.
    """
    m = params.shape[0]
    dummy6 = np.empty((1, 6))
    dummy2 = np.empty((1, 2))
    dflags = np.empty((1, 6), dtype=np.uint8)
    for p in prange(m):
        run(u, params[p, :6], params[p, 6:], cfgs[p:p + 1], False, dummy6, dummy6, dummy6, dummy6, dummy2, dflags,
            out[p], dummy6, dummy6, dummy6)


@njit(cache=True, parallel=True)
def run_batch_cut(u: Any, params: Any, cfgs: Any, cuts: Any, out: Any, stopped: Any) -> None:
    """:func:`run_batch` with a cut-off record per parameter set (``cuts`` (M, CUT_SIZE), see
    :func:`run_cut`; a row whose bound is +inf and caps +inf never stops): ``stopped`` (M,) int64
    receives each run's return (0 = ran to the end, else the steps run before it stopped)."""
    m = params.shape[0]
    dummy6 = np.empty((1, 6))
    dummy2 = np.empty((1, 2))
    dflags = np.empty((1, 6), dtype=np.uint8)
    for p in prange(m):
        stopped[p] = run_cut(u, params[p, :6], params[p, 6:], cfgs[p:p + 1], False, dummy6, dummy6, dummy6,
                             dummy6, dummy2, dflags, out[p], dummy6, dummy6, dummy6, cuts[p], True)


# ------------------------------------------------------------------ the stream: one step per call
@njit(cache=True, inline="always")
def _load_state(r: Any) -> Any:
    """The :data:`State` held in the record ``r`` (``STATE_DTYPE``)."""
    return State(r.x[0], r.x[1], r.x[2], r.v[0], r.v[1], r.v[2], r.beta[0], r.beta[1], r.beta[2],
                 r.beta_rate[0], r.beta_rate[1], r.beta_rate[2], r.a_prev[0], r.a_prev[1], r.a_prev[2],
                 r.a_prev[3], r.a_prev[4], r.a_prev[5], r.tilt_lp[0], r.tilt_lp_rate[0], r.tilt_lp[1],
                 r.tilt_lp_rate[1], r.tilt[0], r.tilt_rate[0], r.tilt[1], r.tilt_rate[1])


@njit(cache=True, inline="always")
def _store_state(r: Any, st: Any) -> None:
    r.x[0], r.x[1], r.x[2] = st.x0, st.x1, st.x2
    r.v[0], r.v[1], r.v[2] = st.v0, st.v1, st.v2
    r.beta[0], r.beta[1], r.beta[2] = st.b0, st.b1, st.b2
    r.beta_rate[0], r.beta_rate[1], r.beta_rate[2] = st.bd0, st.bd1, st.bd2
    r.a_prev[0], r.a_prev[1], r.a_prev[2] = st.ap0, st.ap1, st.ap2
    r.a_prev[3], r.a_prev[4], r.a_prev[5] = st.ap3, st.ap4, st.ap5
    r.tilt_lp[0], r.tilt_lp_rate[0], r.tilt_lp[1], r.tilt_lp_rate[1] = st.lx, st.lxd, st.ly, st.lyd
    r.tilt[0], r.tilt_rate[0], r.tilt[1], r.tilt_rate[1] = st.th_t, st.q_th, st.ph_t, st.q_ph


@njit(cache=True, inline="always")
def _all_finite(x: Any) -> bool:
    """True if the six float64 values are finite.  On their bits (exponent all ones = inf or NaN):
    a float test would be folded away under the kernel's fastmath ``nnan``/``ninf``."""
    b = x.view(np.int64)
    for i in range(6):
        if (b[i] >> 52) & 0x7FF == 0x7FF:
            return False
    return True


@njit(cache=True, inline="always")
def _blend(a: Any, b: Any, w: float, out: Any) -> None:
    for i in range(a.shape[0]):
        out[i] = (1.0 - w) * a[i] + w * b[i]


@njit(cache=True, error_model="numpy", fastmath=_FAST)
def stream_step(cfg: Any, vec: Any, state: Any, sample: Any, out: Any, work: Any) -> int:
    """One step of the stream: ``state`` (1,) ``STATE_DTYPE`` advanced in place on ``sample`` (6,), the
    step's outputs into ``out`` (1,) ``OUT_DTYPE``.  ``work`` (WORK_SIZE,) is scratch for the legs.

    ``cfg`` (3,) ``CFG_DTYPE`` and ``vec`` (3, 12) parameter vectors (G, Omega) are, in this order, the
    ones in effect, the ones a parameter switch started from, and its target.  While a switch is in
    progress (``state.blend_left`` > 0 of ``state.blend_steps``) the parameter vector and the tilt
    channels' settings in effect move linearly from the start to the target, one step at a time.

    The step is :func:`_step`, as in :func:`run`; the first step (``state.k == 0``) starts from
    :func:`_initial_state` on its own sample, as :func:`run` does on the trajectory's first sample.
    Returns 0, or 1 without touching anything if the sample is not finite.
    """
    if not _all_finite(sample):
        return 1
    r = state[0]
    o = out[0]
    if r.blend_left > 0:
        r.blend_left -= 1
        w = 1.0 - r.blend_left / r.blend_steps
        _blend(vec[1], vec[2], w, vec[0])
        ce, ca, cb = cfg[0], cfg[1], cfg[2]
        _blend(ca.tilt_omega, cb.tilt_omega, w, ce.tilt_omega)
        _blend(ca.tilt_zeta, cb.tilt_zeta, w, ce.tilt_zeta)
        _blend(ca.tilt_rate, cb.tilt_rate, w, ce.tilt_rate)
        _blend(ca.tilt_accel, cb.tilt_accel, w, ce.tilt_accel)
        _blend(ca.tilt_max, cb.tilt_max, w, ce.tilt_max)
        _blend(ca.tilt_knee, cb.tilt_knee, w, ce.tilt_knee)
    c = cfg[0]
    p = _coef(c, vec[0, :6], vec[0, 6:])
    u0, u1, u2, u3, u4, u5 = sample[0], sample[1], sample[2], sample[3], sample[4], sample[5]
    k = r.k
    if k == 0:
        st = _initial_state(p, c.x_init, u0, u1)
    else:
        st = _load_state(r)
    legs_on = c.hexapod == 1
    st, s = _step(st, p, legs_on, u0, u1, u2, u3, u4, u5)
    if c.base_on == 1:
        s = _base_step(s, c, p, legs_on, work[63:], k)
    _store_state(r, st)
    r.k = k + 1
    o.k = k
    o.time = k * c.dt
    o.position[0], o.position[1], o.position[2] = s.x0, s.x1, s.x2
    o.position[3], o.position[4], o.position[5] = s.e0, s.e1, s.e2
    o.velocity[0], o.velocity[1], o.velocity[2] = s.v0, s.v1, s.v2
    o.velocity[3], o.velocity[4], o.velocity[5] = s.ed0, s.ed1, s.ed2
    o.acceleration[0], o.acceleration[1], o.acceleration[2] = s.a0, s.a1, s.a2
    o.acceleration[3], o.acceleration[4], o.acceleration[5] = s.edd0, s.edd1, s.edd2
    o.produced[0], o.produced[1], o.produced[2] = s.fx, s.fy, s.fz
    o.produced[3], o.produced[4], o.produced[5] = s.ax_, s.ay_, s.az_
    for i in range(6):
        o.desired[i] = sample[i]
    o.tilt[0], o.tilt[1] = s.th_t, s.ph_t
    o.flags[0], o.flags[1], o.flags[2] = s.f0, s.f1, s.f2
    o.flags[3], o.flags[4], o.flags[5] = s.f3, s.f4, s.f5
    if legs_on:
        buf = work[0:24].reshape((24, 1))
        tmp = work[24:27].reshape((3, 1))
        m = work[27:45].reshape((3, 6))
        lg = work[45:63].reshape((3, 1, 6))
        for i in range(18):
            work[27 + i] = 0.0
        _buffer_legs(buf, 0, s, c.leg_p0[0], c.leg_p0[1], c.leg_p0[2])
        _legs_chunk(buf, 1, _leg_constants(c), m[0], m[1], m[2], tmp, True, lg[0], lg[1], lg[2], 0)
        for i in range(6):
            o.legs[i] = lg[0, 0, i]
            o.leg_rate[i] = lg[1, 0, i]
            o.leg_acceleration[i] = lg[2, 0, i]
    return 0
