"""Hexapod legs in the compiled drive (numba): the base-frame rotation and rates a pose gives the legs,
and each leg's length, rate and acceleration over a chunk of buffered steps (domain reference 9.2,
docs/hexapod.md).  Part of the kernel (:mod:`motioncore.drive._kernel`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ._prims import _FAST, _sincos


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

