"""One step of the compiled drive (numba, inlined into every loop): the named tuples of coefficients,
state and outputs, the step itself (docs/drive.md steps 1-9), the cues a pose gives at the pilot, and
the base model after the step.  Part of the kernel (:mod:`motioncore.drive._kernel`); the plain-Python
twin of all this is :mod:`motioncore.drive.reference`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

from numba import njit

from ..units import G0
from ._legs import _leg_frame
from ._prims import _FAST, _clip, _sign, _sincos, _tilt_step, limit_axis, soft_saturate
from .config import (
    MODE_OPERATIONAL,
    MODE_OPTIMIZER,
)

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
def _kin(e0: float, e1: float, e2: float, ed0: float, ed1: float, ed2: float, edd0: float, edd1: float,
         edd2: float, p: Any) -> Any:
    """The kinematics of a cab pose (docs/drive.md 4): body rates and angular accelerations, R_NB
    (row-major) and the pilot-offset acceleration in rail axes, as one 18-tuple for :func:`_pose_out`."""
    (wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21,
     r22) = _rigid(e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, p.fullkin)
    onx, ony, onz = _pilot(wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21, r22, p.rx, p.ry, p.rz)
    return (wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21, r22, onx, ony, onz)


@njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _pose_out(kin: Any, p: Any, legs_on: bool, x0: float, x1: float, x2: float, e0: float, e1: float, e2: float,
              v0: float, v1: float, v2: float, ed0: float, ed1: float, ed2: float, a0: float, a1: float, a2: float,
              edd0: float, edd1: float, edd2: float, th_t: float, ph_t: float, f0: int, f1: int, f2: int, f3: int,
              f4: int, f5: int) -> Any:
    """The :data:`Out` of a pose, its rates and accelerations with their :func:`_kin`: the specific force
    delivered at the pilot (docs/drive.md 8: a_P = a_C + R (alpha x r + w x (w x r)), f = R^T (a_P - g_N))
    and the leg frame.  The drive's step and the base model's both end here."""
    (wx, wy, wz, ax_, ay_, az_, r00, r01, r02, r10, r11, r12, r20, r21, r22, onx, ony, onz) = kin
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
    return Out(fx, fy, fz, ax_, ay_, az_, x0, x1, x2, e0, e1, e2, v0, v1, v2, ed0, ed1, ed2,
               a0, a1, a2, edd0, edd1, edd2, th_t, ph_t, f0, f1, f2, f3, f4, f5,
               q00, q01, q02, q10, q11, q12, q20, q21, q22, nwx, nwy, nwz, nax, nay, naz)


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
    return _pose_out(_kin(e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, p), p, legs_on, x0, x1, x2, e0, e1, e2,
                     v0, v1, v2, ed0, ed1, ed2, a0, a1, a2, edd0, edd1, edd2, o.th_t, o.ph_t,
                     o.f0, o.f1, o.f2, o.f3, o.f4, o.f5)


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
    kin = _kin(e0, e1, e2, ed0, ed1, ed2, edd0, edd1, edd2, p)
    (_, _, _, _, _, _, r00, r01, r02, r10, r11, r12, r20, r21, r22, onx, ony, onz) = kin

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

    # 8 delivered at the pilot, and the leg frame (the same as the base model's, from the pose)
    out = _pose_out(kin, p, legs_on, x0, x1, x2, e0, e1, e2, v0, v1, v2, ed0, ed1, ed2, a0, a1, a2, edd0, edd1, edd2,
                    th_t, ph_t, f0, f1, f2, f3, f4, f5)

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

