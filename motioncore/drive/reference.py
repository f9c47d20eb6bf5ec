"""Plain-Python reference implementation of the motion drive — the test oracle.

Written for reading, not speed: numpy 3-vectors and 3x3 matrices, one small function per
concept.  The compiled kernel (:mod:`motioncore.drive._kernel`) must agree with it to 1e-9 on
every output.  Per step (docs/drive.md, domain reference section 2.4):

1. scaled cue s = (Gx f*x, Gy f*y, Gz (f*z + g) - g); rotational cue G_j alpha*_j
2. residual tilt: smooth saturation of s_x, s_y (linear to the knee, then an algebraic sigmoid
   approaching g sin(max tilt)), 2nd-order low-pass -> target tilt asin(lp/g), followed with
   bounded tilt rate and tilt angular acceleration
3. rotational washout beta'' = G alpha* - 2 zeta Omega beta' - Omega^2 beta, on the total angle
   beta + tilt, then the limiter
4. Euler kinematics -> body rates and accelerations; pilot-offset term alpha x r + w x (w x r)
5. translational demand in rail axes R_NB s + g_N (coordinated) or (s_x, s_y, s_z + g)
   (uncoordinated), minus the offset term if compensation is on
6. translational washout x'' = a_dem - 2 zeta Omega x' - Omega^2 x, then the limiter
7. produced f_P = R_BN (a_cab + R_NB offset - g_N)
8. semi-implicit Euler integration

After the trajectory the same loop runs for the simulator's settling tail on rest input
(desired accelerations 0, heave -g).  The cab starts at the simulator's initial position.

For a hexapod simulator every step also computes the six legs (domain reference 9.2) from the
pose, its rates and accelerations, with 3-vectors: d = p + R q - a, l = |d|, l' = n . v,
l'' = n . (a + alpha x r + w x (w x r)) + (|v|^2 - l'^2) / l.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.signal import cont2discrete

from ..params import AxisLimits, BaseModel, ParameterSet, Simulator, TiltChannel
from ..trajectory import Trajectory
from ..washout import Washout
from . import DriveResult
from .config import FLAG_ACCEL, FLAG_JERK, FLAG_OVERRUN, FLAG_POSITION, FLAG_VELOCITY

__all__ = ["reference_drive", "reference_limit"]

G = 9.80665
FloatArray = npt.NDArray[np.float64]


def rot_body_to_rail(phi: float, theta: float, psi: float) -> FloatArray:
    """R_NB for 3-2-1 Euler angles: R_z(psi) R_y(theta) R_x(phi)."""
    cx, sx = math.cos(phi), math.sin(phi)
    cy, sy = math.cos(theta), math.sin(theta)
    cz, sz = math.cos(psi), math.sin(psi)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return np.asarray(rz @ ry @ rx, dtype=np.float64)


def euler_rate_matrix(phi: float, theta: float) -> FloatArray:
    """E with omega_B = E (phi', theta', psi')."""
    return np.array([[1.0, 0.0, -math.sin(theta)],
                     [0.0, math.cos(phi), math.sin(phi) * math.cos(theta)],
                     [0.0, -math.sin(phi), math.cos(phi) * math.cos(theta)]])


def euler_rate_matrix_dot(phi: float, theta: float, phid: float, thetad: float) -> FloatArray:
    """dE/dt."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([[0.0, 0.0, -ct * thetad],
                     [0.0, -sp * phid, cp * ct * phid - sp * st * thetad],
                     [0.0, -cp * phid, -sp * ct * phid - cp * st * thetad]])


def reference_legs(sim: Simulator, x: FloatArray, v: FloatArray, a: FloatArray, eta: FloatArray,
                   eta_d: FloatArray, eta_dd: FloatArray) -> FloatArray:
    """(3, 6) leg lengths, rates and accelerations at one step (true rotation, whatever ``kinematics``)."""
    geo = sim.hexapod
    assert geo is not None
    r_nb = rot_body_to_rail(*eta)
    e = euler_rate_matrix(eta[0], eta[1])
    omega = r_nb @ (e @ eta_d)
    alpha = r_nb @ (euler_rate_matrix_dot(eta[0], eta[1], eta_d[0], eta_d[1]) @ eta_d + e @ eta_dd)
    p = geo.neutral_position_m + geo.centre_of_rotation_m + x
    out = np.zeros((3, 6))
    for i in range(6):
        r = r_nb @ (geo.platform_joints_m[i] - geo.centre_of_rotation_m)
        d = p + r - geo.base_joints_m[i]
        length = float(np.linalg.norm(d))
        unit = d / length
        vel = v + np.cross(omega, r)
        rate = float(unit @ vel)
        acc = a + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
        out[:, i] = (length, rate, float(unit @ acc) + (float(vel @ vel) - rate * rate) / length)
    return out


def _kinematics(sim: Simulator, eta: FloatArray, eta_d: FloatArray,
                eta_dd: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(omega_B, alpha_B, R_NB, pilot-offset acceleration in rail axes) of a cab attitude and its rates
    (docs/drive.md 4): the twin of the kernel's ``_kin``, shared by the drive's step and the base model."""
    r_p = np.array(sim.pilot_offset_m, dtype=np.float64)
    if sim.kinematics == "full":
        e = euler_rate_matrix(eta[0], eta[1])
        omega = e @ eta_d
        alpha = euler_rate_matrix_dot(eta[0], eta[1], eta_d[0], eta_d[1]) @ eta_d + e @ eta_dd
        r_nb = rot_body_to_rail(*eta)
    else:
        omega, alpha, r_nb = eta_d.copy(), eta_dd.copy(), np.eye(3)
    offset_rail = r_nb @ (np.cross(alpha, r_p) + np.cross(omega, np.cross(omega, r_p)))
    return omega, alpha, r_nb, offset_rail


def _pilot_cues(r_nb: FloatArray, alpha: FloatArray, a: FloatArray, offset_rail: FloatArray) -> FloatArray:
    """(6,) specific force at the pilot f = R^T (a + offset - g_N) and alpha_B (the kernel's ``_pose_out``)."""
    return np.concatenate([r_nb.T @ (a + offset_rail - np.array([0.0, 0.0, G])), alpha])


def reference_cues(sim: Simulator, x: FloatArray, v: FloatArray, a: FloatArray, eta: FloatArray,
                   eta_d: FloatArray, eta_dd: FloatArray) -> FloatArray:
    """(6,) specific force at the pilot and body angular acceleration of a cab pose and its derivatives."""
    _, alpha, r_nb, offset_rail = _kinematics(sim, eta, eta_d, eta_dd)
    return _pilot_cues(r_nb, alpha, a, offset_rail)


class _Base:
    """The base model: a delay line of whole steps, then per axis y'' = wn^2 (u - y) - 2 zeta wn y',
    stepped exactly for a held input (scipy's zero-order-hold discretisation of the state space)."""

    def __init__(self, bm: BaseModel, dt: float) -> None:
        self.delay = int(round(bm.delay_s / dt))
        self.line: list[tuple[FloatArray, FloatArray, FloatArray]] = []
        self.acts: list[tuple[float, float, FloatArray, FloatArray] | None] = []
        for ax in bm.actuator:
            if ax is None:
                self.acts.append(None)
                continue
            wn, z = ax.natural_frequency_rad_s, ax.damping
            a = np.array([[0.0, 1.0], [-wn * wn, -2 * z * wn]])
            b = np.array([[0.0], [wn * wn]])
            ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
            self.acts.append((wn, z, np.asarray(ad), np.asarray(bd)[:, 0]))
        self.y = np.zeros((6, 2))

    def step(self, p: FloatArray, v: FloatArray, a: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        if not self.line:   # at rest at the first commanded pose, for as long as the delay
            self.line = [(p.copy(), np.zeros(6), np.zeros(6))] * self.delay
            self.y[:, 0] = p
        self.line.append((p.copy(), v.copy(), a.copy()))
        p_d, v_d, a_d = self.line.pop(0)
        out = np.array([p_d, v_d, a_d])
        for i, act in enumerate(self.acts):
            if act is None:
                continue
            wn, z, ad, bd = act
            y, yd = self.y[i]
            out[:, i] = (y, yd, wn * wn * (p_d[i] - y) - 2 * z * wn * yd)
            self.y[i] = ad @ self.y[i] + bd * p_d[i]
        return out[0], out[1], out[2]


def _stop_peak(x: float, v: float, a0: float, ab: float, jd: float, dt: float) -> float:
    """The highest position (towards +x) when this step's acceleration is ``a0`` and every later one brakes
    as hard as allowed (down by ``jd`` a step to ``-ab``), stepped as the drive steps (semi-implicit Euler)."""
    vk = v + a0 * dt
    xk = x + vk * dt
    peak = xk
    ak = a0
    while ak > -ab:
        if ak <= 0.0 and vk <= 0.0:
            return peak
        ak = max(ak - jd, -ab)
        vk += ak * dt
        xk += vk * dt
        peak = max(peak, xk)
    if vk <= 0.0:
        return peak
    q = ab * dt                     # a = -ab from here: n more steps with v > 0, summed in closed form
    n = math.floor(vk / q)
    if vk - n * q <= 0.0:
        n -= 1
    if n > 0:
        peak = max(peak, xk + dt * (n * vk - q * n * (n + 1.0) * 0.5))
    return peak


def _largest_stoppable(x: float, v: float, a: float, lo: float, xmax: float, ab: float, jd: float,
                       dt: float) -> float:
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


def _position_bound(x: float, v: float, a: float, a_prev: float, xmax: float, amax: float, jd: float,
                    brake_frac: float, dt: float) -> tuple[float, int]:
    """The position stage towards +xmax (docs/drive.md, 'Limiter')."""
    if v <= 0.0 and a <= 0.0 and x <= xmax:
        return a, 0
    xs = xmax * (1.0 - 1e-12)     # planned 1e-12 relative inside: the states carry rounding
    ab = brake_frac * amax
    if _stop_peak(x, v, a, ab, jd, dt) <= xs:
        return a, 0
    lo = max(a_prev - jd, -ab)
    if lo < a:
        if _stop_peak(x, v, lo, ab, jd, dt) <= xs:
            return _largest_stoppable(x, v, a, lo, xs, ab, jd, dt), FLAG_POSITION
        a = lo            # the reserve: at least the gentle stop's hardest braking (continuous in the state)
    if _stop_peak(x, v, a, amax, jd, dt) <= xs:
        return a, FLAG_POSITION
    lo = max(a_prev - jd, -amax)
    if lo < a and _stop_peak(x, v, lo, amax, jd, dt) <= xs:
        return _largest_stoppable(x, v, a, lo, xs, amax, jd, dt), FLAG_POSITION
    hardest = min(a, max(a_prev - jd, -amax))
    if _stop_peak(x, v, hardest, amax, jd, dt) <= xmax * (1.0 + 1e-12):
        return hardest, FLAG_POSITION
    return min(a, max(a_prev - jd, -amax)), FLAG_POSITION | FLAG_OVERRUN


def reference_limit(x: float, v: float, a_cmd: float, a_prev: float, lim: AxisLimits, brake_frac: float,
                    dt: float, position_limiting: bool) -> tuple[float, float, int]:
    """One axis of the ALARMS-like limiter (domain reference section 3): returns (a, v, flags), v unchanged."""
    flags = 0
    a = min(max(a_cmd, -lim.acceleration), lim.acceleration)
    if a != a_cmd:
        flags |= FLAG_ACCEL
    if not math.isfinite(lim.jerk):
        if abs(v + a * dt) > lim.velocity:
            a = (math.copysign(lim.velocity, v + a * dt) - v) / dt
            flags |= FLAG_VELOCITY
        jd = 1e299
    else:
        # with a jerk limit: the acceleration must be able to ramp back to 0 at the jerk limit before the
        # velocity limit (a ramp from a down by j dt per step adds about a^2/(2 j) + a dt/2 of velocity
        # after this step's a dt): a^2/(2j) + 1.5 dt a <= v_max - v, and the same towards -v_max
        j = lim.jerk
        a_hi = j * (math.sqrt((1.5 * dt) ** 2 + 2.0 * max(lim.velocity - v, 0.0) / j) - 1.5 * dt)
        a_lo = -j * (math.sqrt((1.5 * dt) ** 2 + 2.0 * max(lim.velocity + v, 0.0) / j) - 1.5 * dt)
        if not a_lo <= a <= a_hi:
            a = min(max(a, a_lo), a_hi)
            flags |= FLAG_VELOCITY
        lo, hi = a_prev - j * dt, a_prev + j * dt
        if not lo <= a <= hi:
            a = min(max(a, lo), hi)
            flags |= FLAG_JERK
        if abs(v + a * dt) > lim.velocity:   # last: within the jerk bounds, so the jerk limit always holds
            a = min(max((math.copysign(lim.velocity, v + a * dt) - v) / dt, lo), hi)
            flags |= FLAG_VELOCITY
        jd = j * dt
    if position_limiting:   # last: the stop is planned from the acceleration the other stages allow
        a, f = _position_bound(x, v, a, a_prev, lim.position, lim.acceleration, jd, brake_frac, dt)
        flags |= f
        a, f = _position_bound(-x, -v, -a, -a_prev, lim.position, lim.acceleration, jd, brake_frac, dt)
        a = -a
        flags |= f
    return a, v, flags


def soft_saturate(x: float, limit: float, knee: float) -> float:
    """x up to knee * limit; beyond, knee*limit + w r / sqrt(1 + r^2), r = (|x| - knee*limit) / w,
    w = (1 - knee) limit: continuous with a continuous slope, approaching ``limit``."""
    k = knee * limit
    if abs(x) <= k:
        return x
    w = limit - k
    r = (abs(x) - k) / w
    return math.copysign(k + w * r / math.sqrt(1.0 + r * r), x)


class _Tilt:
    """Residual-tilt channel: low-pass state, tilt angle and rate."""

    def __init__(self, tc: TiltChannel, cue0: float):
        self.tc = tc
        self.lp = cue0
        self.lp_rate = 0.0
        self.angle = 0.0
        self.rate = 0.0
        self.new_rate = 0.0
        self.lp_acc = 0.0

    def target(self, divisor: float) -> float:
        smax = math.sin(self.tc.max_tilt_rad)
        return math.asin(min(max(self.lp / divisor, -smax), smax))

    def step(self, cue: float, target: float, dt: float, divisor: float) -> float:
        """Advance the command for this step; returns the tilt angular acceleration.

        ``divisor`` is g (pitch tilt) or g cos(pitch tilt) (roll tilt): the cue is saturated at
        divisor * sin(max tilt) before the low-pass."""
        tc = self.tc
        if not tc.enabled:
            return 0.0
        cue = soft_saturate(cue, divisor * math.sin(tc.max_tilt_rad), tc.saturation_knee)
        self.lp_acc = tc.lowpass_omega_rad_s ** 2 * (cue - self.lp) - 2 * tc.lowpass_damping * tc.lowpass_omega_rad_s * self.lp_rate
        err = target - self.angle
        wanted = math.copysign(min(abs(err) / dt, math.sqrt(2 * tc.accel_limit_rad_s2 * abs(err)),
                                   tc.rate_limit_rad_s), err) if err != 0 else 0.0
        dq = tc.accel_limit_rad_s2 * dt
        self.new_rate = min(max(wanted, self.rate - dq), self.rate + dq)
        return (self.new_rate - self.rate) / dt

    def integrate(self, dt: float) -> None:
        if not self.tc.enabled:
            return
        self.lp_rate += self.lp_acc * dt
        self.lp += self.lp_rate * dt
        self.rate = self.new_rate
        self.angle += self.rate * dt


def reference_drive(traj: Trajectory, params: ParameterSet, sim: Simulator) -> DriveResult:
    """The drive, step by step in plain Python (slow; the test oracle)."""
    sim = params.apply(sim)
    tr = traj.resampled(sim.rate_hz)
    n = tr.accel.shape[0]
    n_tail = int(round(sim.settling_tail_s * sim.rate_hz))
    rest = np.zeros((n_tail, 6))
    rest[:, 2] = -G
    u = np.vstack([tr.accel, rest])
    dt = 1.0 / sim.rate_hz
    zeta = sim.damping
    gain = np.array(params.gains)
    om = np.array(params.washouts)
    wo = Washout(gain, om, zeta)     # the six washouts: c = 2 zeta Omega, k = Omega^2 (docs/drive.md 7)
    wo_c, wo_k = wo.damping_coefficient, wo.stiffness
    limiting = sim.limiter_mode != "off"
    pos_on = sim.limiter_mode == "operational"
    g_n = np.array([0.0, 0.0, G])

    x = np.array(sim.initial_position_m, dtype=np.float64)
    v = np.zeros(3)
    beta = np.zeros(3)
    beta_d = np.zeros(3)
    a_prev = np.zeros(6)
    ts, tw = sim.tilt_surge, sim.tilt_sway
    pitch_tilt = _Tilt(ts, soft_saturate(gain[0] * u[0, 0], G * math.sin(ts.max_tilt_rad), ts.saturation_knee))
    if ts.enabled:
        pitch_tilt.angle = pitch_tilt.target(G)
    roll_tilt = _Tilt(tw, soft_saturate(gain[1] * u[0, 1], G * math.cos(pitch_tilt.angle) * math.sin(tw.max_tilt_rad),
                                        tw.saturation_knee))
    if tw.enabled:
        roll_tilt.angle = -roll_tilt.target(G * math.cos(pitch_tilt.angle))
    n_all = n + n_tail
    base = None if sim.base_model is None else _Base(sim.base_model, dt)

    prod = np.zeros((n_all, 6))
    pos = np.zeros((n_all, 6))
    vel = np.zeros((n_all, 6))
    acc = np.zeros((n_all, 6))
    tilt = np.zeros((n_all, 2))
    flags = np.zeros((n_all, 6), dtype=np.uint8)
    legs = np.zeros((3, n_all, 6))

    for k in range(n_all):
        s = np.array([gain[0] * u[k, 0], gain[1] * u[k, 1], gain[2] * (u[k, 2] + G) - G])
        th_target = pitch_tilt.target(G) if sim.tilt_surge.enabled else 0.0
        ph_target = -roll_tilt.target(G * math.cos(pitch_tilt.angle)) if sim.tilt_sway.enabled else 0.0
        tilt_acc = np.array([roll_tilt.step(s[1], ph_target, dt, G * math.cos(pitch_tilt.angle)),
                             pitch_tilt.step(s[0], th_target, dt, G), 0.0])
        tilt_ang = np.array([roll_tilt.angle, pitch_tilt.angle, 0.0])
        tilt_rate = np.array([roll_tilt.rate, pitch_tilt.rate, 0.0])

        eta = beta + tilt_ang
        eta_d = beta_d + tilt_rate
        beta_dd = gain[3:] * u[k, 3:] - wo_c[3:] * beta_d - wo_k[3:] * beta
        eta_dd = beta_dd + tilt_acc
        for j in range(3):
            if limiting:
                a_lim, v_lim, fl = reference_limit(eta[j], eta_d[j], eta_dd[j], a_prev[3 + j], sim.limits[3 + j],
                                                   sim.braking_fraction, dt, pos_on)
                beta_d[j] += v_lim - eta_d[j]
                eta_d[j] = v_lim
                eta_dd[j] = a_lim
                flags[k, 3 + j] = fl
            a_prev[3 + j] = eta_dd[j]
        beta_dd = eta_dd - tilt_acc

        _, alpha, r_nb, offset_rail = _kinematics(sim, eta, eta_d, eta_dd)

        a_dem = r_nb @ s + g_n if sim.turn_coordination else s + g_n
        if sim.offset_compensation:
            a_dem = a_dem - offset_rail
        a_cab = a_dem - wo_c[:3] * v - wo_k[:3] * x
        for i in range(3):
            if limiting:
                a_cab[i], v[i], flags[k, i] = reference_limit(x[i], v[i], a_cab[i], a_prev[i], sim.limits[i],
                                                              sim.braking_fraction, dt, pos_on)
            a_prev[i] = a_cab[i]

        prod[k] = _pilot_cues(r_nb, alpha, a_cab, offset_rail)
        pos[k] = np.concatenate([x, eta])
        vel[k] = np.concatenate([v, eta_d])
        acc[k] = np.concatenate([a_cab, eta_dd])
        tilt[k] = (pitch_tilt.angle, roll_tilt.angle)
        if base is not None:   # the base's actual motion replaces the command in every output
            pos[k], vel[k], acc[k] = base.step(pos[k], vel[k], acc[k])
            p_a, v_a, a_a = pos[k], vel[k], acc[k]
            prod[k] = reference_cues(sim, p_a[:3], v_a[:3], a_a[:3], p_a[3:], v_a[3:], a_a[3:])
        if sim.hexapod is not None:
            legs[:, k, :] = reference_legs(sim, pos[k, :3], vel[k, :3], acc[k, :3], pos[k, 3:], vel[k, 3:],
                                           acc[k, 3:])

        v = v + a_cab * dt
        x = x + v * dt
        beta_d = beta_d + beta_dd * dt
        beta = beta + beta_d * dt
        if pos_on:
            xm = np.array([lim.position for lim in sim.limits[:3]])
            x = np.clip(x, -xm, xm)
        pitch_tilt.integrate(dt)
        roll_tilt.integrate(dt)
        if pos_on:
            for j in range(3):
                xm_j = sim.limits[3 + j].position
                tot = beta[j] + (roll_tilt.angle, pitch_tilt.angle, 0.0)[j]
                if abs(tot) > xm_j:
                    beta[j] += math.copysign(xm_j, tot) - tot

    t_end = float(tr.time[-1]) if n else 0.0
    return DriveResult(tr.time, u[:n].copy(), prod[:n], pos[:n], vel[:n], acc[:n], tilt[:n, 0].copy(),
                       tilt[:n, 1].copy(), flags[:n], params, sim, tr.name,
                       tail_time=t_end + np.arange(1, n_tail + 1) / sim.rate_hz, tail_produced=prod[n:],
                       tail_position=pos[n:], tail_limiter_flags=flags[n:],
                       **({} if sim.hexapod is None else
                          {"leg_length": legs[0, :n], "leg_rate": legs[1, :n], "leg_acceleration": legs[2, :n],
                           "tail_leg_length": legs[0, n:], "tail_leg_rate": legs[1, n:],
                           "tail_leg_acceleration": legs[2, n:]}))
