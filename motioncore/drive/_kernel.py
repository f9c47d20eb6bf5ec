"""The compiled motion-drive loop (numba).  Scalar code, one time step per iteration.

The algorithm is documented in docs/drive.md and in :mod:`motioncore.drive.reference`, its
plain-Python twin, against which this kernel is tested to 1e-9.  Everything is SI.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, prange

from .config import (
    BRAKE,
    COMP,
    COORD,
    DT,
    FLAG_ACCEL,
    FLAG_JERK,
    FLAG_POSITION,
    FLAG_VELOCITY,
    FULLKIN,
    LIM,
    MODE,
    RP,
    TILT_X,
    TILT_Y,
    ZETA,
)

G = 9.80665
_EPS_FRAC = 1e-6
# fastmath flags: inputs are validated finite (nnan/ninf), signed zeros do not matter (nsz), and
# reciprocal approximations (arcp) keep the kernel within 1e-9 of the reference; reassociation and
# FMA contraction are left off because they move results by ~1e-8 after the limiter's branches.


@njit(cache=True, inline="always")
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


@njit(cache=True, inline="always")
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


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
    lo = a_prev - jmax * dt
    hi = a_prev + jmax * dt
    if a < lo or a > hi:
        a = _clip(a, lo, hi)
        flags |= FLAG_JERK
    vn = v + a * dt
    if abs(vn) > vmax:
        a = (_sign(vn) * vmax - v) / dt
        flags |= FLAG_VELOCITY
    return a, v, flags


@njit(cache=True, inline="always")
def _tilt_step(target: float, ang: float, rate: float, rmax: float, amax: float, dt: float) -> float:
    """New tilt rate: tracks ``target`` with |rate| <= rmax and |d rate/dt| <= amax (braking-aware)."""
    e = target - ang
    ae = abs(e)
    q_cmd = _sign(e) * min(ae / dt, math.sqrt(2.0 * amax * ae), rmax)
    return _clip(q_cmd, rate - amax * dt, rate + amax * dt)


@njit(cache=True, inline="always", error_model="numpy")
def _limited(x: float, v: float, a_cmd: float, a_prev: float, cfg: Any, axis: int, limiting: bool,
             brake: float, dt: float, pos_on: bool) -> tuple[float, float, int]:
    """The limiter for ``axis`` (0..5) with its limits read from the packed config, or a pass-through."""
    if not limiting:
        return a_cmd, v, 0
    li = LIM + 4 * axis
    return limit_axis(x, v, a_cmd, a_prev, cfg[li], cfg[li + 1], cfg[li + 2], cfg[li + 3], brake, dt, pos_on)


@njit(cache=True, error_model="numpy", fastmath={"nnan", "ninf", "nsz", "arcp"})
def run(u: Any, gains: Any, washouts: Any, cfg: Any, store: bool,
        prod: Any, pos: Any, vel: Any, acc: Any, tilt: Any, flags: Any, sums: Any) -> None:
    """Drive the whole trajectory ``u`` (N, 6) with one parameter set.

    When ``store`` is true the (N, 6)/(N, 2) outputs are filled; otherwise they are ignored and
    only ``sums`` (19,) is filled: 0..5 sum of squared error per axis, 6..11 max |position| per
    axis, 12..17 count of steps with position limiting per axis, 18 unused.

    The states are scalars (not small arrays) so that they live in registers.
    """
    n = u.shape[0]
    dt = cfg[DT]
    zeta = cfg[ZETA]
    coord = cfg[COORD] > 0.5
    comp = cfg[COMP] > 0.5
    mode = cfg[MODE]
    limiting = mode > 0.5
    pos_on = mode > 1.5
    brake = cfg[BRAKE]
    fullkin = cfg[FULLKIN] > 0.5
    rx, ry, rz = cfg[RP], cfg[RP + 1], cfg[RP + 2]
    tx_on = cfg[TILT_X] > 0.5
    ty_on = cfg[TILT_Y] > 0.5
    tx_w, tx_z, tx_r, tx_a, tx_m = cfg[TILT_X + 1], cfg[TILT_X + 2], cfg[TILT_X + 3], cfg[TILT_X + 4], cfg[TILT_X + 5]
    ty_w, ty_z, ty_r, ty_a, ty_m = cfg[TILT_Y + 1], cfg[TILT_Y + 2], cfg[TILT_Y + 3], cfg[TILT_Y + 4], cfg[TILT_Y + 5]
    smx = math.sin(tx_m)
    smy = math.sin(ty_m)
    gx, gy, gz, gp, gq, gr = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5]
    w0, w1, w2, w3, w4, w5 = washouts[0], washouts[1], washouts[2], washouts[3], washouts[4], washouts[5]
    c0, c1, c2, c3, c4, c5 = (2.0 * zeta * w0, 2.0 * zeta * w1, 2.0 * zeta * w2, 2.0 * zeta * w3,
                              2.0 * zeta * w4, 2.0 * zeta * w5)
    k0, k1, k2, k3, k4, k5 = w0 * w0, w1 * w1, w2 * w2, w3 * w3, w4 * w4, w5 * w5
    pos_lim = np.empty(6)
    for j in range(6):
        pos_lim[j] = cfg[LIM + 4 * j]

    for j in range(19):
        sums[j] = 0.0

    # states: rail position/velocity, washout angles and rates, previous commanded accelerations
    x0 = x1 = x2 = 0.0
    v0 = v1 = v2 = 0.0
    b0 = b1 = b2 = 0.0
    bd0 = bd1 = bd2 = 0.0
    ap0 = ap1 = ap2 = ap3 = ap4 = ap5 = 0.0

    # initial steady state of the first sample: LP at the first scaled cue, tilt at its target
    lx, lxd = gx * u[0, 0], 0.0
    ly, lyd = gy * u[0, 1], 0.0
    th_t, q_th = 0.0, 0.0
    ph_t, q_ph = 0.0, 0.0
    if tx_on:
        th_t = math.asin(_clip(lx / G, -smx, smx))
    if ty_on:
        ph_t = -math.asin(_clip(ly / (G * math.cos(th_t)), -smy, smy))

    for k in range(n):
        # 1 scaled cue (increments only for heave)
        s0 = gx * u[k, 0]
        s1 = gy * u[k, 1]
        s2 = gz * (u[k, 2] + G) - G

        # 3 residual tilt: low-pass, target angle, rate- and acceleration-limited tracking
        thdd = 0.0
        phdd = 0.0
        q_th_new = 0.0
        q_ph_new = 0.0
        lxdd = 0.0
        lydd = 0.0
        if tx_on:
            lxdd = tx_w * tx_w * (s0 - lx) - 2.0 * tx_z * tx_w * lxd
            target = math.asin(_clip(lx / G, -smx, smx))
            q_th_new = _tilt_step(target, th_t, q_th, tx_r, tx_a, dt)
            thdd = (q_th_new - q_th) / dt
        if ty_on:
            lydd = ty_w * ty_w * (s1 - ly) - 2.0 * ty_z * ty_w * lyd
            target = -math.asin(_clip(ly / (G * math.cos(th_t)), -smy, smy))
            q_ph_new = _tilt_step(target, ph_t, q_ph, ty_r, ty_a, dt)
            phdd = (q_ph_new - q_ph) / dt

        # 2 + 8 rotational washout on the total angle (washout + tilt), then the limiter;
        # a limiter correction is charged to the washout state, not to the tilt
        e0 = b0 + ph_t
        e1 = b1 + th_t
        e2 = b2
        ed0 = bd0 + q_ph
        ed1 = bd1 + q_th
        ed2 = bd2
        edd0, vj, f3 = _limited(e0, ed0, gp * u[k, 3] - c3 * bd0 - k3 * b0 + phdd, ap3, cfg, 3, limiting, brake, dt,
                                pos_on)
        bd0 += vj - ed0
        ed0 = vj
        edd1, vj, f4 = _limited(e1, ed1, gq * u[k, 4] - c4 * bd1 - k4 * b1 + thdd, ap4, cfg, 4, limiting, brake, dt,
                                pos_on)
        bd1 += vj - ed1
        ed1 = vj
        edd2, vj, f5 = _limited(e2, ed2, gr * u[k, 5] - c5 * bd2 - k5 * b2, ap5, cfg, 5, limiting, brake, dt, pos_on)
        bd2 += vj - ed2
        ed2 = vj
        ap3, ap4, ap5 = edd0, edd1, edd2
        bdd0, bdd1, bdd2 = edd0 - phdd, edd1 - thdd, edd2

        # 10 kinematics: body rates and accelerations from the Euler angles
        if fullkin:
            cph, sph = math.cos(e0), math.sin(e0)
            cth, sth = math.cos(e1), math.sin(e1)
            cps, sps = math.cos(e2), math.sin(e2)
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

        # pilot-offset acceleration, body axes: alpha x r + omega x (omega x r); then in rail axes
        cx = wy * rz - wz * ry
        cy = wz * rx - wx * rz
        cz = wx * ry - wy * rx
        ox = ay_ * rz - az_ * ry + (wy * cz - wz * cy)
        oy = az_ * rx - ax_ * rz + (wz * cx - wx * cz)
        oz = ax_ * ry - ay_ * rx + (wx * cy - wy * cx)
        onx = r00 * ox + r01 * oy + r02 * oz
        ony = r10 * ox + r11 * oy + r12 * oz
        onz = r20 * ox + r21 * oy + r22 * oz

        # 5 translational demand in rail axes (coordinated: the gravity carried by tilt is removed)
        if coord:
            ad0 = r00 * s0 + r01 * s1 + r02 * s2
            ad1 = r10 * s0 + r11 * s1 + r12 * s2
            ad2 = r20 * s0 + r21 * s1 + r22 * s2 + G
        else:
            ad0, ad1, ad2 = s0, s1, s2 + G
        # 6 optional pilot-offset compensation
        if comp:
            ad0 -= onx
            ad1 -= ony
            ad2 -= onz

        # 7 + 8 translational washout and limiter
        a0, v0, f0 = _limited(x0, v0, ad0 - c0 * v0 - k0 * x0, ap0, cfg, 0, limiting, brake, dt, pos_on)
        a1, v1, f1 = _limited(x1, v1, ad1 - c1 * v1 - k1 * x1, ap1, cfg, 1, limiting, brake, dt, pos_on)
        a2, v2, f2 = _limited(x2, v2, ad2 - c2 * v2 - k2 * x2, ap2, cfg, 2, limiting, brake, dt, pos_on)
        ap0, ap1, ap2 = a0, a1, a2

        # 11 delivered at the pilot: a_P = a_C + R (alpha x r + w x (w x r)); f = R^T (a_P - g_N)
        apx = a0 + onx
        apy = a1 + ony
        apz = a2 + onz - G
        fx = r00 * apx + r10 * apy + r20 * apz
        fy = r01 * apx + r11 * apy + r21 * apz
        fz = r02 * apx + r12 * apy + r22 * apz

        if store:
            prod[k, 0] = fx
            prod[k, 1] = fy
            prod[k, 2] = fz
            prod[k, 3] = ax_
            prod[k, 4] = ay_
            prod[k, 5] = az_
            pos[k, 0] = x0
            pos[k, 1] = x1
            pos[k, 2] = x2
            pos[k, 3] = e0
            pos[k, 4] = e1
            pos[k, 5] = e2
            vel[k, 0] = v0
            vel[k, 1] = v1
            vel[k, 2] = v2
            vel[k, 3] = ed0
            vel[k, 4] = ed1
            vel[k, 5] = ed2
            acc[k, 0] = a0
            acc[k, 1] = a1
            acc[k, 2] = a2
            acc[k, 3] = edd0
            acc[k, 4] = edd1
            acc[k, 5] = edd2
            tilt[k, 0] = th_t
            tilt[k, 1] = ph_t
            flags[k, 0] = f0
            flags[k, 1] = f1
            flags[k, 2] = f2
            flags[k, 3] = f3
            flags[k, 4] = f4
            flags[k, 5] = f5
        else:
            d = fx - u[k, 0]
            sums[0] += d * d
            d = fy - u[k, 1]
            sums[1] += d * d
            d = fz - u[k, 2]
            sums[2] += d * d
            d = ax_ - u[k, 3]
            sums[3] += d * d
            d = ay_ - u[k, 4]
            sums[4] += d * d
            d = az_ - u[k, 5]
            sums[5] += d * d
            sums[6] = max(sums[6], abs(x0))
            sums[7] = max(sums[7], abs(x1))
            sums[8] = max(sums[8], abs(x2))
            sums[9] = max(sums[9], abs(e0))
            sums[10] = max(sums[10], abs(e1))
            sums[11] = max(sums[11], abs(e2))
            if f0 & FLAG_POSITION:
                sums[12] += 1.0
            if f1 & FLAG_POSITION:
                sums[13] += 1.0
            if f2 & FLAG_POSITION:
                sums[14] += 1.0
            if f3 & FLAG_POSITION:
                sums[15] += 1.0
            if f4 & FLAG_POSITION:
                sums[16] += 1.0
            if f5 & FLAG_POSITION:
                sums[17] += 1.0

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
        if tx_on:
            lxd += lxdd * dt
            lx += lxd * dt
            q_th = q_th_new
            th_t += q_th * dt
        if ty_on:
            lyd += lydd * dt
            ly += lyd * dt
            q_ph = q_ph_new
            ph_t += q_ph * dt
        if pos_on:
            x0 = _clip(x0, -pos_lim[0], pos_lim[0])
            x1 = _clip(x1, -pos_lim[1], pos_lim[1])
            x2 = _clip(x2, -pos_lim[2], pos_lim[2])
            tot = b0 + ph_t
            if abs(tot) > pos_lim[3]:
                b0 += _sign(tot) * pos_lim[3] - tot
            tot = b1 + th_t
            if abs(tot) > pos_lim[4]:
                b1 += _sign(tot) * pos_lim[4] - tot
            b2 = _clip(b2, -pos_lim[5], pos_lim[5])


@njit(cache=True, parallel=True)
def run_batch(u: Any, params: Any, cfgs: Any) -> Any:
    """Metrics sums for M parameter sets at once: params (M, 12), cfgs (M, CFG_SIZE) -> (M, 19).

    See :func:`run` for the meaning of the 19 sums.
    """
    m = params.shape[0]
    out = np.zeros((m, 19))
    for p in prange(m):
        dummy6 = np.zeros((1, 6))
        dummy2 = np.zeros((1, 2))
        dflags = np.zeros((1, 6), dtype=np.uint8)
        sums = np.zeros(19)
        run(u, params[p, :6], params[p, 6:], cfgs[p], False, dummy6, dummy6, dummy6, dummy6, dummy2, dflags, sums)
        out[p, :] = sums
    return out
