"""Synthesise the Space Shuttle approach-and-landing trajectory of Bilimoria & Reardon (2015), Fig. 6.

Run from the repository root::

    python sample_trajectories/generate/shuttle.py            # writes sample_trajectories/shuttle_approach_landing.csv

Why synthesised: JSBSim's shipped ``Shuttle`` model cannot fly the outer glide slope as shipped
(no equilibrium at 300 KEAS on -20 deg: its X-15-style pitch SAS cannot hold the elevator that
needs; no speed brake, so it accelerates) and has no landing autopilot.  ``shuttle_jsbsim.py`` flies
this profile's first 55 s (glide and preflare) in it with two edits to the model; the whole
approach, flare, touchdowns and rollout are synthesised here, following the recipe of domain.md
section 6.4 (point-mass kinematics from prescribed gamma(t), V(t), alpha(t) from lift), 6.6
(pilot-station specific force f_P = f_cg + alpha_B x r + omega x (omega x r)) and 6.7
(Dryden-like turbulence, fixed seed).

Timeline (paper): 10,000 ft at 0 s, 329 kt groundspeed; preflare at 1,900 ft at 42 s; inner
glide slope 1.5 deg; main-gear touchdown 75 s; nose-gear touchdown 90 s; end 95 s.

What had to give: the outer glide slope is flown at constant equivalent airspeed (as the real
approach is, ~300 KEAS), so the true airspeed and the groundspeed fall as the air gets denser
(329 kt at 10,000 ft, 293 kt at 1,900 ft).  At that speed the -20 deg slope reaches 1,900 ft at
45.4 s, not 42 s (42 s would need an average of 334 kt, i.e. a faster glide, a steeper one, or
a preflare at 2,470 ft).  This script keeps 10,000 ft / 329 kt at 0 s, the -20 deg slope, the
1,900 ft preflare altitude and the 75 / 90 / 95 s events, and lets the preflare start 3.4 s
late, at 45.4 s.  The ground track is an output: 34,760 ft from the start to main-gear
touchdown, so with touchdown 2,600 ft past the threshold the start is 5.3 nmi out (the paper
says 5.8 nmi).

Modelling choices (all here, none hidden):

- ISA density; a headwind of 20 kt at 10,000 ft with a 1/7 power-law profile towards the ground
  (15.8 kt at 1,900 ft, 7.5 kt at 10 ft); airspeed = groundspeed + headwind.  W = 200,000 lb,
  S = 2,690 ft^2, C_L = 0.062/deg (alpha + 0.7 deg), which gives alpha = 3.0 deg on the outer
  glide slope and 7.9 deg at touchdown.
- gamma is the flight-path angle over the ground (inertial); the outer glide slope is exactly
  -20 deg from 0 s until the preflare.
- V(t) on the outer glide slope: constant EAS, the one that gives 329 kt groundspeed at
  10,000 ft (299.9 KEAS): TAS = EAS sqrt(rho_SL / rho(h)), groundspeed = TAS - headwind(h), with
  V(h) and h(t) solved together; the groundspeed deceleration this makes is -1.7 ft/s^2 at
  10,000 ft easing to -1.0 ft/s^2 at 1,900 ft.
- The preflare starts where that glide crosses 1,900 ft (45.36 s).  From there the groundspeed
  deceleration is held at its value at the preflare, then builds over 8 s from 4 s after the
  preflare to a constant level solved so that V = 195 kt at 75 s (7.3 ft/s^2, 0.23 g); rollout
  -5 ft/s^2 (-0.155 g) on the main gear and -9.6 ft/s^2 (-0.3 g) braking after nose-gear
  touchdown (150 kt at 90 s).
- gamma(t) after the preflare: a 13 s pull-up whose flight-path rate is 60 % a quick 1.5 s
  onset at the preflare (the preflare pitch spike) and 40 % a tightening over the next 6 s, then
  fades over its last 3 s; it ends at an angle solved so that h(75 s) = 0 (-8.2 deg); then a
  blend to the -1.5 deg inner glide slope over 8 s (58.4-66.4 s); a final flare from 69.5 s to a
  2.5 ft/s sink at 75 s; the gear arrests the sink over 0.5 s.
- alpha follows the lift requirement through a short-period lag (2 rad/s, zeta 0.7); theta =
  gamma + alpha in the air, with gamma over the ground (the headwind makes the air-relative path
  1.1 deg shallower on the glide; that is not included); on the ground theta holds, then derotates at 1 deg/s from 82.5 s
  to 0 deg at nose-gear touchdown (90 s).
- Turbulence (seed 20150946): white noise through Dryden shaping filters (H_p for roll
  acceleration, H_w for heave, H_v for sway, all at V = 500 ft/s, b = 78 ft, L_w = 875 ft,
  L_v = 1,750 ft), scaled to light-turbulence RMS values: roll acceleration 0.7 deg/s^2,
  pitch 0.25 deg/s^2, yaw 0.03 deg/s^2, heave 0.03 g, sway 0.002 g; reduced to 30 % once the
  main gear is on the ground.  Roll and pitch disturbances act on a wing-leveller / attitude
  hold (so the attitude does not drift); the yaw rate of the coordinated bank is included.
- Gear contact: short damped transients (main gear at 75 s: heave 0.08 g, sway 0.045 g, roll
  3 deg/s^2, pitch -1.5 deg/s^2, yaw 0.15 deg/s^2; nose gear at 90 s: heave 0.10 g, sway 0.03 g,
  roll 1 deg/s^2), added to the rigid-body accelerations.
- Pilot station r_p = (+47, -1.5, -7) ft from the c.g. (forward, left seat, above), as domain
  6.5 recommends; JSBSim's Shuttle EYEPOINT/CG give (+48.5, -1.8, -8.0) ft, a cross-check.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, signal

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from motioncore.trajectory import Trajectory, write_trajectory  # noqa: E402
from motioncore.units import DEG, FT, G0  # noqa: E402

G_FT = G0 / FT  # ft/s^2
KT = 1.6878098571  # ft/s per knot
DT = 0.01
T_END = 95.0
T_MGTD, T_NGTD = 75.0, 90.0
H0, H_PREFLARE, V0_KT = 10_000.0, 1_900.0, 329.0
GAMMA_OGS_DEG = -20.0
RHO_SL = 0.0023769  # slug/ft^3
W_LB, S_FT2, CLA_PER_DEG, ALPHA0_DEG = 200_000.0, 2_690.0, 0.062, -0.7
HEADWIND_KT = 20.0
PULL_S, PULL_QUICK, PULL_TIGHTEN_S = 13.0, 0.6, 6.0
R_PILOT_FT = np.array([47.0, -1.5, -7.0])
SEED = 20150946


@dataclass(frozen=True)
class Pilot:
    """How one approach is flown: the pilot's (or autoland's) inputs and the air.  The defaults are the
    committed sample (``shuttle_approach_landing.csv``); ``families.py`` varies them.

    preflare_alt_ft : altitude at which the pull-up starts (fixes the preflare time on the glide)
    pull_s, pull_quick, pull_tighten_s : the pull-up's length, the share of its quick 1.5 s onset and
        the length of the tightening that follows (a larger quick share = a sharper preflare pitch spike)
    flare_start_s, td_sink_ft_s : when the final flare starts and the sink rate at main-gear touchdown;
        the gear transients (heave, sway, roll, pitch) scale with the sink rate over the nominal 2.5 ft/s
    derotation_deg_s : the derotation rate to nose-gear touchdown
    seed, turbulence : the turbulence noise seed and a factor on the light-turbulence RMS levels
    """

    preflare_alt_ft: float = H_PREFLARE
    pull_s: float = PULL_S
    pull_quick: float = PULL_QUICK
    pull_tighten_s: float = PULL_TIGHTEN_S
    flare_start_s: float = 69.5
    td_sink_ft_s: float = 2.5
    derotation_deg_s: float = 1.0
    seed: int = SEED
    turbulence: float = 1.0


NOMINAL = Pilot()


def smoothstep(x: np.ndarray) -> np.ndarray:
    """C2 quintic step, 0 for x <= 0 and 1 for x >= 1."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def ramp(t: np.ndarray, t0: float, width: float) -> np.ndarray:
    return smoothstep((t - t0) / width)


def rho_slug_ft3(h_ft: np.ndarray) -> np.ndarray:
    """ISA troposphere density, slug/ft^3."""
    return RHO_SL * (1.0 - 6.8756e-6 * np.maximum(h_ft, 0.0)) ** 4.2561


def groundspeed_at_eas(h_ft: np.ndarray, eas_ft_s: float) -> np.ndarray:
    """Groundspeed, ft/s, of flight at equivalent airspeed ``eas_ft_s`` at altitude ``h_ft``:
    TAS = EAS sqrt(rho_SL / rho(h)), groundspeed = TAS - headwind(h)."""
    return np.asarray(eas_ft_s * np.sqrt(RHO_SL / rho_slug_ft3(h_ft)) - headwind_ft_s(h_ft))


def equivalent_airspeed_kt(v_ft_s: np.ndarray, h_ft: np.ndarray) -> np.ndarray:
    """EAS, kt, of groundspeed ``v_ft_s`` at altitude ``h_ft`` (the inverse of :func:`groundspeed_at_eas`)."""
    return np.asarray((v_ft_s + headwind_ft_s(h_ft)) * np.sqrt(rho_slug_ft3(h_ft) / RHO_SL) / KT)


def outer_glide(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Constant-EAS descent on the fixed outer glide slope, continued over the whole time grid.

    Returns (groundspeed ft/s, altitude ft, EAS ft/s).  The EAS is the one that gives 329 kt
    groundspeed at 10,000 ft; V(h) and h(t) are solved together by fixed-point iteration on the
    same trapezoidal integration that :func:`altitude` uses (it contracts by ~0.1 per pass)."""
    eas = float(optimize.brentq(lambda e: float(groundspeed_at_eas(np.array(H0), e)) - V0_KT * KT,
                                200.0 * KT, 400.0 * KT, xtol=1e-12))
    gamma = np.full(t.shape, GAMMA_OGS_DEG * DEG)
    h = np.full(t.shape, H0)
    for _ in range(60):
        v = groundspeed_at_eas(h, eas)
        h_new = altitude(t, v, gamma)
        done = float(np.max(np.abs(h_new - h))) < 1e-9
        h = h_new
        if done:
            break
    return groundspeed_at_eas(h, eas), h, eas


def speed_profile(t: np.ndarray, v_ogs: np.ndarray, t_pf: float, k_decel: float) -> np.ndarray:
    """Groundspeed V(t), ft/s: the constant-EAS ``v_ogs`` up to the preflare sample; from there the
    integral of a deceleration schedule that starts at the glide's own deceleration at the preflare
    (held), builds to ``-k_decel`` from 4 s after the preflare over 8 s, then the rollout."""
    i_pf = int(round(t_pf / DT))
    vdot_pf = float(v_ogs[i_pf] - v_ogs[i_pf - 1]) / DT
    vdot = (vdot_pf
            + (-k_decel - vdot_pf) * ramp(t, t_pf + 4.0, 8.0)  # drag builds through the preflare
            + (k_decel - 5.0) * ramp(t, T_MGTD - 0.3, 0.6)     # rollout on the main gear, -0.155 g
            + (-9.6 + 5.0) * ramp(t, T_NGTD + 0.2, 1.0))       # braking after nose-gear touchdown, -0.3 g
    v = v_ogs.copy()
    tail = vdot[i_pf:]
    v[i_pf:] = v_ogs[i_pf] + np.concatenate([[0.0], np.cumsum(0.5 * (tail[1:] + tail[:-1])) * DT])
    return np.asarray(v)


def headwind_ft_s(h_ft: np.ndarray) -> np.ndarray:
    """20 kt at 10,000 ft with a 1/7 power-law profile towards the ground (7.5 kt at 10 ft)."""
    return np.asarray(HEADWIND_KT * KT * (np.maximum(h_ft, 10.0) / H0) ** (1.0 / 7.0))


def flight_path(t: np.ndarray, v: np.ndarray, t_pf: float, gamma_mid: float, pilot: Pilot = NOMINAL) -> np.ndarray:
    """gamma(t), rad: the outer glide slope; from ``t_pf`` a pull-up of PULL_S seconds to ``gamma_mid``;
    blend to the -1.5 deg inner glide slope over 8 s; final flare to a 2.5 ft/s sink; the gear
    arrests the sink at 75 s.

    The pull-up's flight-path rate has two parts: a quick onset (share PULL_QUICK of the rate, a
    1.5 s ramp at ``t_pf``, which makes the preflare pitch spike) and a tightening (the rest, a
    PULL_TIGHTEN_S ramp starting 1.5 s later); it fades over the last 3 s."""
    g_ogs, g_igs = GAMMA_OGS_DEG * DEG, -1.5 * DEG
    t_end = t_pf + pilot.pull_s
    s = (pilot.pull_quick * ramp(t, t_pf, 1.5)
         + (1.0 - pilot.pull_quick) * ramp(t, t_pf + 1.5, pilot.pull_tighten_s)
         - ramp(t, t_end - 3.0, 3.0))
    shape = np.concatenate([[0.0], np.cumsum(s[1:] + s[:-1]) * 0.5 * DT])
    gamma = g_ogs + (gamma_mid - g_ogs) * shape / shape[-1]
    gamma = gamma + (g_igs - gamma_mid) * ramp(t, t_end, 8.0)
    v_td = float(np.interp(T_MGTD, t, v))
    g_td = -np.arcsin(pilot.td_sink_ft_s / v_td)
    gamma = gamma + (g_td - g_igs) * ramp(t, pilot.flare_start_s, T_MGTD - pilot.flare_start_s)
    gamma = gamma * (1.0 - ramp(t, T_MGTD, 0.5))
    return np.asarray(gamma)


def altitude(t: np.ndarray, v: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    hdot = v * np.sin(gamma)
    return np.asarray(H0 + np.concatenate([[0.0], np.cumsum(0.5 * (hdot[1:] + hdot[:-1])) * DT]))


def solve_profile(t: np.ndarray, pilot: Pilot = NOMINAL) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, float]]:
    """V (groundspeed, ft/s), gamma (rad), h (ft) on the grid ``t``.

    Constant EAS on the -20 deg outer glide slope until it reaches 1,900 ft (which fixes the
    preflare time); then 195 kt and h = 0 at 75 s, solved by the deceleration level and the
    flight-path angle at the end of the pull-up.  The ground distance is an output."""
    v_ogs, h_ogs, eas = outer_glide(t)
    t_pf = float(np.interp(-pilot.preflare_alt_ft, -h_ogs, t))
    k = optimize.brentq(lambda k: float(np.interp(T_MGTD, t, speed_profile(t, v_ogs, t_pf, k))) - 195.0 * KT,
                        0.0, 30.0)
    v = speed_profile(t, v_ogs, t_pf, k)

    def h_at_td(g_mid: float) -> float:
        return float(np.interp(T_MGTD, t, altitude(t, v, flight_path(t, v, t_pf, g_mid, pilot))))

    g_mid = optimize.brentq(h_at_td, -19.9 * DEG, -1.5 * DEG)
    gamma = flight_path(t, v, t_pf, g_mid, pilot)
    h = altitude(t, v, gamma)
    x = np.concatenate([[0.0], np.cumsum(v[1:] * np.cos(gamma[1:])) * DT])
    ogs = t <= 40.0
    eas_kt = equivalent_airspeed_kt(v, h)
    info = {"eas_ogs_kt": eas / KT, "eas_min_0_40s_kt": float(eas_kt[ogs].min()),
            "eas_max_0_40s_kt": float(eas_kt[ogs].max()), "t_preflare_s": t_pf,
            "h_at_42s_ft": float(np.interp(42.0, t, h)), "v_at_preflare_kt": float(np.interp(t_pf, t, v)) / KT,
            "decel_ft_s2": k, "gamma_ogs_deg": GAMMA_OGS_DEG, "gamma_end_pullup_deg": g_mid / DEG,
            "ground_distance_to_touchdown_ft": float(np.interp(T_MGTD, t, x))}
    return v, gamma, h, info


def lag2(t: np.ndarray, u: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unity-gain 2nd-order lag, started at rest at u[0]."""
    sys_ = signal.lti([wn * wn], [1.0, 2 * zeta * wn, wn * wn])
    _, y, _ = signal.lsim(sys_, u - u[0], t)
    return np.asarray(y + u[0])


def dryden_noise(rng: np.random.Generator, t: np.ndarray, num: list[float], den: list[float]) -> np.ndarray:
    """White noise (unit intensity) through the shaping filter num/den, normalised to unit RMS."""
    w = rng.standard_normal(t.size) / np.sqrt(DT)
    _, y, _ = signal.lsim(signal.lti(num, den), w, t)
    y = np.asarray(y)
    return y / float(np.sqrt(np.mean(y * y)))


def regulated(t: np.ndarray, dist: np.ndarray, wn: float = 0.8, zeta: float = 0.8) -> tuple[np.ndarray, ...]:
    """Attitude perturbation driven by an angular-acceleration disturbance under a hold loop.

    Returns (angle, rate, acceleration) with acceleration = dist - wn^2 angle - 2 zeta wn rate.
    """
    ang = np.zeros_like(t)
    rate = np.zeros_like(t)
    acc = np.zeros_like(t)
    for i in range(t.size):
        acc[i] = dist[i] - wn * wn * ang[i] - 2 * zeta * wn * rate[i]
        if i + 1 < t.size:
            rate[i + 1] = rate[i] + acc[i] * DT
            ang[i + 1] = ang[i] + rate[i + 1] * DT
    return ang, rate, acc


def damped(t: np.ndarray, t0: float, amp: float, f_hz: float, zeta: float, rise: float = 0.05) -> np.ndarray:
    """A gear-contact transient: a damped sinusoid starting at t0 with a short smooth onset."""
    tau = np.maximum(t - t0, 0.0)
    wn = 2 * np.pi * f_hz
    return np.asarray(amp * ramp(t, t0, rise) * np.exp(-zeta * wn * tau) * np.sin(wn * np.sqrt(1 - zeta**2) * tau))


def synthesise(turbulence: bool = True, pilot: Pilot = NOMINAL,
               name: str = "shuttle_approach_landing") -> tuple[Trajectory, dict[str, float]]:
    """The trajectory and its solved numbers; ``turbulence=False`` zeroes the turbulence (same seed,
    same smooth profile), for comparisons such as ``generate/shuttle_compare.py``; ``pilot`` how it
    is flown (default: the committed sample)."""
    t = np.round(np.arange(0.0, T_END + DT / 2, DT), 10)
    v, gamma, h, info = solve_profile(t, pilot)
    vdot = np.gradient(v, DT)
    gdot = np.gradient(gamma, DT)

    # lift requirement -> alpha (air only), short-period lag; runway attitude afterwards
    f_along = vdot + G_FT * np.sin(gamma)              # along the path, ft/s^2
    f_up = v * gdot + G_FT * np.cos(gamma)             # normal to the path, up
    q_bar = 0.5 * rho_slug_ft3(h) * (v + headwind_ft_s(h)) ** 2
    n_lift = f_up / G_FT
    alpha_req = (n_lift * W_LB / (q_bar * S_FT2)) / CLA_PER_DEG + ALPHA0_DEG
    alpha_air = lag2(t, alpha_req, 2.0, 0.7) * DEG
    theta_air = gamma + alpha_air
    i_td = int(round(T_MGTD / DT))
    theta_td = float(theta_air[i_td])
    # on the ground: hold, derotate at about 1 deg/s, nose gear down at 90 s
    rate = pilot.derotation_deg_s * DEG
    ramp_in, ramp_out = 0.6, 0.3
    t_derot = T_NGTD - theta_td / rate - 0.5 * (ramp_in + ramp_out) + ramp_out
    profile = ramp(t, t_derot, ramp_in) - ramp(t, T_NGTD - ramp_out, ramp_out)
    area = float(np.sum(profile)) * DT
    theta_dot_ground = -theta_td * profile / area
    theta_ground = theta_td + np.concatenate([[0.0], np.cumsum(theta_dot_ground[1:]) * DT])
    blend = ramp(t, T_MGTD - 0.2, 0.6)
    theta_smooth = (1 - blend) * theta_air + blend * theta_ground

    # turbulence (Dryden shaping at a representative V), fixed seed
    rng = np.random.default_rng(pilot.seed)
    vt, b, lw, lv = 500.0, 78.0, 875.0, 1750.0
    taper = 1.0 - 0.7 * ramp(t, T_MGTD, 1.0)
    p_dist = dryden_noise(rng, t, [1.0], [4 * b / (np.pi * vt), 1.0])
    q_dist = dryden_noise(rng, t, [1.0], [4 * b / (np.pi * vt), 1.0])
    r_dist = dryden_noise(rng, t, [1.0], [3 * b / (np.pi * vt), 1.0])
    w_turb = dryden_noise(rng, t, [np.sqrt(3) * lw / vt, 1.0], [(lw / vt) ** 2, 2 * lw / vt, 1.0])
    v_turb = dryden_noise(rng, t, [np.sqrt(3) * lv / vt, 1.0], [(lv / vt) ** 2, 2 * lv / vt, 1.0])
    phi, p, pdot = regulated(t, p_dist * taper)
    dtheta, _, qdot_turb = regulated(t, q_dist * taper)
    scale_p = pilot.turbulence * 0.7 * DEG / float(np.sqrt(np.mean(pdot[: i_td] ** 2)))
    scale_q = pilot.turbulence * 0.25 * DEG / float(np.sqrt(np.mean(qdot_turb[: i_td] ** 2)))
    if not turbulence:
        scale_p = scale_q = 0.0
        r_dist, w_turb, v_turb = 0.0 * r_dist, 0.0 * w_turb, 0.0 * v_turb
    phi, p, pdot = phi * scale_p, p * scale_p, pdot * scale_p
    dtheta, qdot_turb = dtheta * scale_q, qdot_turb * scale_q

    theta = theta_smooth + dtheta
    alpha_eff = theta - gamma
    # c.g. specific force, body axes (x fwd, z down), ft/s^2
    fx = f_along * np.cos(alpha_eff) + f_up * np.sin(alpha_eff)
    fz = -f_up * np.cos(alpha_eff) + f_along * np.sin(alpha_eff)
    fz = fz + pilot.turbulence * 0.03 * G_FT * w_turb * taper
    fy = pilot.turbulence * 0.002 * G_FT * v_turb * taper

    # body rates: coordinated yaw from the small bank, theta-dot, roll from the wing leveller
    psidot = G_FT * np.tan(phi) / v
    thetadot = np.gradient(theta_smooth, DT) + np.gradient(dtheta, DT)
    pb = p - psidot * np.sin(theta)
    qb = thetadot * np.cos(phi) + psidot * np.cos(theta) * np.sin(phi)
    rb = -thetadot * np.sin(phi) + psidot * np.cos(theta) * np.cos(phi)
    ydot_dist = pilot.turbulence * 0.03 * DEG * r_dist * taper
    acc_rot = np.column_stack([np.gradient(pb, DT) + (pdot - np.gradient(p, DT)),
                               np.gradient(np.gradient(theta_smooth, DT), DT) + qdot_turb,
                               np.gradient(rb, DT) + ydot_dist])
    # gear-contact transients (rad/s^2 and ft/s^2); the main gear's scale with the sink rate
    k = pilot.td_sink_ft_s / 2.5
    acc_rot[:, 0] += damped(t, T_MGTD, k * 3.0 * DEG, 1.2, 0.35) + damped(t, T_NGTD, 1.0 * DEG, 1.5, 0.4)
    acc_rot[:, 1] += damped(t, T_MGTD, k * -1.5 * DEG, 1.0, 0.4)
    acc_rot[:, 2] += damped(t, T_MGTD, k * 0.15 * DEG, 1.0, 0.4)
    fz = fz - damped(t, T_MGTD, k * 0.08 * G_FT, 3.0, 0.3) - damped(t, T_NGTD, 0.10 * G_FT, 3.5, 0.3)
    fy = fy + damped(t, T_MGTD, k * 0.045 * G_FT, 2.0, 0.3) + damped(t, T_NGTD, 0.03 * G_FT, 2.5, 0.3)

    # pilot station: f_P = f_cg + alpha x r + omega x (omega x r)
    omega = np.column_stack([pb, qb, rb])
    r = np.broadcast_to(R_PILOT_FT, omega.shape)
    f_cg = np.column_stack([fx, fy, fz])
    f_p = f_cg + np.cross(acc_rot, r) + np.cross(omega, np.cross(omega, r))

    accel = np.column_stack([f_p * FT, acc_rot])
    info.update({"theta_td_deg": theta_td / DEG, "derotation_start_s": t_derot,
                 "v_at_90s_kt": float(v[int(round(90 / DT))] / KT)})
    return Trajectory(t, accel, name), info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "sample_trajectories" / "shuttle_approach_landing.csv"))
    args = ap.parse_args()
    traj, info = synthesise()
    write_trajectory(traj, args.out)
    print(f"wrote {args.out}: {traj.n} samples, {traj.duration_s:g} s at {traj.rate_hz:g} Hz")
    for k, v in info.items():
        print(f"  {k} = {v:.4g}")


if __name__ == "__main__":
    main()
