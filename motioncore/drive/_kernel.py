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


@njit(cache=True, error_model="numpy", fastmath={"nnan", "ninf", "nsz", "arcp"})
def run(u: Any, gains: Any, washouts: Any, cfg: Any, store: bool,
        prod: Any, pos: Any, vel: Any, acc: Any, tilt: Any, flags: Any, sums: Any) -> None:
    """Drive the whole trajectory ``u`` (N, 6) with one parameter set.

    When ``store`` is true the (N, 6)/(N, 2) outputs are filled; otherwise they are ignored and
    only ``sums`` (19,) is filled: 0..5 sum of squared error per axis, 6..11 max |position| per
    axis, 12..17 count of steps with position limiting per axis, 18 unused.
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

    for j in range(19):
        sums[j] = 0.0

    # states: rail x, v (3); washout angles beta, beta_dot (3); tilt LP l, l_dot (2); tilt angles + rates
    x = np.zeros(3)
    v = np.zeros(3)
    b = np.zeros(3)
    bd = np.zeros(3)
    a_prev = np.zeros(6)
    s = np.zeros(3)
    a_dem = np.zeros(3)
    eta = np.zeros(3)
    etad = np.zeros(3)
    etadd = np.zeros(3)
    bdd = np.zeros(3)
    acart = np.zeros(3)

    # initial steady state of the first sample: LP at the first scaled cue, tilt at its target
    s0x = gains[0] * u[0, 0]
    s0y = gains[1] * u[0, 1]
    lx, lxd = s0x, 0.0
    ly, lyd = s0y, 0.0
    th_t, q_th = 0.0, 0.0
    ph_t, q_ph = 0.0, 0.0
    if tx_on:
        th_t = math.asin(_clip(lx / G, -math.sin(tx_m), math.sin(tx_m)))
    if ty_on:
        ph_t = -math.asin(_clip(ly / (G * math.cos(th_t)), -math.sin(ty_m), math.sin(ty_m)))

    for k in range(n):
        # 1 scaled cue (increments only for heave)
        s[0] = gains[0] * u[k, 0]
        s[1] = gains[1] * u[k, 1]
        s[2] = gains[2] * (u[k, 2] + G) - G

        # 3 residual tilt: low-pass, target angle, rate- and acceleration-limited tracking
        thdd = 0.0
        phdd = 0.0
        q_th_new = 0.0
        q_ph_new = 0.0
        lxdd = 0.0
        lydd = 0.0
        if tx_on:
            lxdd = tx_w * tx_w * (s[0] - lx) - 2.0 * tx_z * tx_w * lxd
            target = math.asin(_clip(lx / G, -smx, smx))
            q_th_new = _tilt_step(target, th_t, q_th, tx_r, tx_a, dt)
            thdd = (q_th_new - q_th) / dt
        if ty_on:
            lydd = ty_w * ty_w * (s[1] - ly) - 2.0 * ty_z * ty_w * lyd
            target = -math.asin(_clip(ly / (G * math.cos(th_t)), -smy, smy))
            q_ph_new = _tilt_step(target, ph_t, q_ph, ty_r, ty_a, dt)
            phdd = (q_ph_new - q_ph) / dt

        # 2 + 8 rotational washout on the total angle (washout + tilt), then the limiter
        eta[0] = b[0] + ph_t
        eta[1] = b[1] + th_t
        eta[2] = b[2]
        etad[0] = bd[0] + q_ph
        etad[1] = bd[1] + q_th
        etad[2] = bd[2]
        tdd0 = phdd
        tdd1 = thdd
        for j in range(3):
            w = washouts[3 + j]
            bdd[j] = gains[3 + j] * u[k, 3 + j] - 2.0 * zeta * w * bd[j] - w * w * b[j]
        for j in range(3):
            tdd = tdd0 if j == 0 else tdd1 if j == 1 else 0.0
            cmd = bdd[j] + tdd
            fl = 0
            if limiting:
                li = LIM + 4 * (3 + j)
                cmd2, vj, fl = limit_axis(eta[j], etad[j], cmd, a_prev[3 + j], cfg[li], cfg[li + 1], cfg[li + 2],
                                          cfg[li + 3], brake, dt, pos_on)
                if vj != etad[j]:
                    bd[j] += vj - etad[j]
                    etad[j] = vj
                cmd = cmd2
            etadd[j] = cmd
            bdd[j] = cmd - tdd
            a_prev[3 + j] = cmd
            if store:
                flags[k, 3 + j] = fl
            elif fl & FLAG_POSITION:
                sums[15 + j] += 1.0

        # 10 kinematics: body rates and accelerations from the Euler angles
        cph, sph = math.cos(eta[0]), math.sin(eta[0])
        cth, sth = math.cos(eta[1]), math.sin(eta[1])
        cps, sps = math.cos(eta[2]), math.sin(eta[2])
        if fullkin:
            wx = etad[0] - sth * etad[2]
            wy = cph * etad[1] + sph * cth * etad[2]
            wz = -sph * etad[1] + cph * cth * etad[2]
            ax_ = etadd[0] - sth * etadd[2] - cth * etad[1] * etad[2]
            ay_ = (cph * etadd[1] + sph * cth * etadd[2] - sph * etad[0] * etad[1]
                   + (cph * cth * etad[0] - sph * sth * etad[1]) * etad[2])
            az_ = (-sph * etadd[1] + cph * cth * etadd[2] - cph * etad[0] * etad[1]
                   + (-sph * cth * etad[0] - cph * sth * etad[1]) * etad[2])
            # rotation body -> rail (3-2-1)
            r00, r01, r02 = cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps
            r10, r11, r12 = cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps
            r20, r21, r22 = -sth, sph * cth, cph * cth
        else:
            wx, wy, wz = etad[0], etad[1], etad[2]
            ax_, ay_, az_ = etadd[0], etadd[1], etadd[2]
            r00, r01, r02 = 1.0, 0.0, 0.0
            r10, r11, r12 = 0.0, 1.0, 0.0
            r20, r21, r22 = 0.0, 0.0, 1.0

        # pilot-offset acceleration in body axes: alpha x r + omega x (omega x r)
        cx = wy * rz - wz * ry
        cy = wz * rx - wx * rz
        cz = wx * ry - wy * rx
        ox = ay_ * rz - az_ * ry + (wy * cz - wz * cy)
        oy = az_ * rx - ax_ * rz + (wz * cx - wx * cz)
        oz = ax_ * ry - ay_ * rx + (wx * cy - wy * cx)
        onx = r00 * ox + r01 * oy + r02 * oz
        ony = r10 * ox + r11 * oy + r12 * oz
        onz = r20 * ox + r21 * oy + r22 * oz

        # 5 translational demand in rail axes
        if coord:
            a_dem[0] = r00 * s[0] + r01 * s[1] + r02 * s[2]
            a_dem[1] = r10 * s[0] + r11 * s[1] + r12 * s[2]
            a_dem[2] = r20 * s[0] + r21 * s[1] + r22 * s[2] + G
        else:
            a_dem[0] = s[0]
            a_dem[1] = s[1]
            a_dem[2] = s[2] + G
        # 6 optional pilot-offset compensation
        if comp:
            a_dem[0] -= onx
            a_dem[1] -= ony
            a_dem[2] -= onz

        # 7 + 8 translational washout and limiter
        for i in range(3):
            w = washouts[i]
            cmd = a_dem[i] - 2.0 * zeta * w * v[i] - w * w * x[i]
            fl = 0
            if limiting:
                li = LIM + 4 * i
                cmd, vi, fl = limit_axis(x[i], v[i], cmd, a_prev[i], cfg[li], cfg[li + 1], cfg[li + 2],
                                         cfg[li + 3], brake, dt, pos_on)
                v[i] = vi
            acart[i] = cmd
            a_prev[i] = cmd
            if store:
                flags[k, i] = fl
            elif fl & FLAG_POSITION:
                sums[12 + i] += 1.0

        # 11 delivered at the pilot: a_P = a_C + R (alpha x r + w x (w x r)); f = R^T (a_P - g_N)
        apx = acart[0] + onx
        apy = acart[1] + ony
        apz = acart[2] + onz - G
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
            for i in range(3):
                pos[k, i] = x[i]
                vel[k, i] = v[i]
                acc[k, i] = acart[i]
                pos[k, 3 + i] = eta[i]
                vel[k, 3 + i] = etad[i]
                acc[k, 3 + i] = etadd[i]
            tilt[k, 0] = th_t
            tilt[k, 1] = ph_t
        else:
            e0 = fx - u[k, 0]
            e1 = fy - u[k, 1]
            e2 = fz - u[k, 2]
            e3 = ax_ - u[k, 3]
            e4 = ay_ - u[k, 4]
            e5 = az_ - u[k, 5]
            sums[0] += e0 * e0
            sums[1] += e1 * e1
            sums[2] += e2 * e2
            sums[3] += e3 * e3
            sums[4] += e4 * e4
            sums[5] += e5 * e5
            for i in range(3):
                if abs(x[i]) > sums[6 + i]:
                    sums[6 + i] = abs(x[i])
                if abs(eta[i]) > sums[9 + i]:
                    sums[9 + i] = abs(eta[i])

        # 9 integrate (semi-implicit Euler)
        for i in range(3):
            v[i] += acart[i] * dt
            x[i] += v[i] * dt
            bd[i] += bdd[i] * dt
            b[i] += bd[i] * dt
        if pos_on:
            for i in range(3):
                xm = cfg[LIM + 4 * i]
                if abs(x[i]) > xm:
                    x[i] = _sign(x[i]) * xm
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
            for j in range(3):
                xm = cfg[LIM + 4 * (3 + j)]
                tot = b[j] + (ph_t if j == 0 else th_t if j == 1 else 0.0)
                if abs(tot) > xm:
                    b[j] += _sign(tot) * xm - tot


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
