"""Fly the Shuttle's outer glide slope and preflare (0-55 s) in JSBSim's own ``Shuttle`` aircraft.

Needs the optional extra ``jsbsim`` (``pip install -e .[jsbsim]``; checked with JSBSim 1.3.3 and the
``aircraft/Shuttle`` it ships).  Run from the repository root::

    python sample_trajectories/generate/shuttle_jsbsim.py                     # writes sample_trajectories/shuttle_outer_glide_jsbsim.csv
    python sample_trajectories/generate/shuttle_jsbsim.py --variant shipped   # the glide (0-40 s) in the unmodified model; prints only
    python sample_trajectories/generate/shuttle_jsbsim.py --variant drag-only # ... with only the drag edit (or cg-only)
    python sample_trajectories/generate/shuttle_jsbsim.py --calibrate         # re-derive FLOWN["cd_min"]; prints only

What is flown
-------------
The flight-path-angle program of the synthesised profile (``generate/shuttle.py``, imported):
gamma = -20 deg over the ground from 10,000 ft, then its preflare pull-up from 45.36 s (where
that profile's constant-EAS glide crosses 1,900 ft) towards the -1.5 deg inner glide slope, to
55 s (gamma_ref -10.5 deg).  Same air: ISA, a headwind of 20 kt at 10,000 ft with the 1/7
power-law profile of ``shuttle.py``, set every step as ``atmosphere/wind-north-fps`` (the Shuttle
flies north).  No turbulence; the lateral axes get only a wings leveller.

Initial condition, not trim (``do_simple_trim`` fails here): the script puts the Shuttle on the
glide path itself, 10,000 ft, 300 KEAS air-relative, gamma = -20 deg over the ground in the
headwind (ground velocity = air velocity + wind; theta = air-path angle + alpha), and solves
alpha and the elevator command by Newton iteration on JSBSim's own outputs, evaluated with
integration suspended, so that the pitch acceleration and the path curvature are zero at t = 0.
Speed is not trimmed or controlled: the Shuttle has no thrust, so it goes where its drag takes it.

Flight-path-angle hold (elevator), evaluated every 0.01 s step before ``run()``::

    e = gamma - gamma_ref(t)                                    [deg]
    u = u0 + KP e + KI int(e) + KQ (q - gammadot_ref(t))        [u: fcs/elevator-cmd-norm; q, gammadot in deg/s]

a PI on the gamma error with pitch-rate damping (referenced to the program's flight-path rate, so
that the pull-up is not damped away), on top of the model's own pitch SAS; the integrator starts
at the solved u0, so there is no settling transient.  Wings leveller: aileron = -0.05 phi - 0.5 p.

The two changes to the model, and why
-------------------------------------
The shipped model cannot fly this glide as required, for two independent reasons (``--variant``
shows each):

1. Pitch: its flight control system (a copy of the X-15 SAS) passes the elevator command
   through a gain scheduled on the elevator's own position; the steady elevator it can hold ends
   at -0.17 rad (u = -0.18); beyond that it runs to the -0.26 rad stop.  At 300 KEAS with the
   shipped c.g. (x = 1,080 in, 18.7 % static margin) the glide needs about -0.20 rad, so there is
   no equilibrium (the earlier "pitches down" note) and a gamma hold can only limit-cycle the
   elevator between -0.27 and 0 rad (pitch acceleration RMS 12 deg/s^2).
2. Surge: with CD_min = 0.061 the drag at 300 KEAS is 0.28 W, less than the W sin 20 deg the
   glide needs, so the Shuttle accelerates (300 -> 347 KEAS by 40 s) and the pilot-station surge
   reads -0.24 g on average, not the -0.30 to -0.34 g of the constant-EAS glide.  The real
   approach holds ~300 KEAS with its speed brake, which the model does not have.

So the flight uses the shipped ``Shuttle.xml`` with two numbers changed (``FLOWN``): the c.g. moved
50 in aft to x = 1,130 in (static margin 8.2 % of the chord, still stable; the c.g. of a real
landing varies with payload), which brings the trim elevator to -0.09 rad, inside the SAS's
range with room for the pull-up; and ``aero/coefficient/CDmin`` 0.061 -> 0.0888, a speed brake at
one fixed setting (delta C_D = 0.028), the value at which the held glide has the same EAS at
40 s as at 0 s (``--calibrate`` bisects for it: 0.08880).  The file is not copied into this
repository: the script reads it from the installed ``jsbsim`` package, replaces the two values
(each pattern must match exactly once, or it stops) and writes the result to a temporary aircraft
directory for the run.

Recorded every step, as in ``jsbsim_flights.py``: ``accelerations/a-pilot-{x,y,z}-ft_sec2`` (specific
force at the eye point, which is 52.7 ft ahead of the moved c.g.; JSBSim 1.3.3) and
``accelerations/{p,q,r}dot-rad_sec2``, written with ``motioncore.trajectory.write_trajectory`` in
paper units at 100 Hz.  Deterministic.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

import shuttle as synth  # noqa: E402  (the synthesised profile: gamma program, headwind)

from motioncore.trajectory import Trajectory, write_trajectory  # noqa: E402
from motioncore.units import FT, G0  # noqa: E402

try:
    import jsbsim
except ImportError:  # pragma: no cover - optional dependency
    jsbsim = None

DT = 0.01
T_END = 55.0
T_PULL_UP = 45.36  # the synthesised profile's preflare (its constant-EAS glide crosses 1,900 ft)
H0_FT, EAS0_KT, GAMMA0_DEG = 10_000.0, 300.0, -20.0
Model = dict[str, float]
#: the edits to the shipped Shuttle.xml: key -> (regular expression with the shipped value between
#: groups 1 and 2, shipped value)
EDITS: dict[str, tuple[str, float]] = {
    "cd_min": (r'(<function name="aero/coefficient/CDmin">(?:(?!</function>).)*?<value>)\s*0\.061\s*(</value>)', 0.061),
    "cg_x_in": (r'(<location name="CG" unit="IN">\s*<x>)\s*1080\s*(</x>)', 1080.0),
}
SHIPPED: Model = {k: v for k, (_, v) in EDITS.items()}
FLOWN: Model = {"cd_min": 0.0888, "cg_x_in": 1130.0}
#: gamma hold gains (u per deg, per deg s, per deg/s)
KP, KI, KQ = 0.5, 0.2, 0.5
#: elevator command beyond which the shipped pitch SAS cannot hold a steady elevator (see the docstring)
U_EDGE = -0.1799
PROPS = ("accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2", "accelerations/a-pilot-z-ft_sec2",
         "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2")
LOG = ("flight-path/gamma-deg", "velocities/ve-kts", "aero/alpha-deg", "attitude/theta-deg", "position/h-sl-ft",
       "fcs/elevator-pos-rad", "velocities/q-rad_sec", "velocities/vg-fps")


def reference(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The synthesised profile's flight-path angle (deg) and its rate (deg/s) on the grid ``t``."""
    t_full = np.round(np.arange(0.0, synth.T_END + DT / 2, DT), 10)
    _, gamma, _, info = synth.solve_profile(t_full)
    if abs(info["t_preflare_s"] - T_PULL_UP) > 0.01:
        raise RuntimeError(f"shuttle.py now pulls up at {info['t_preflare_s']:.3f} s; update T_PULL_UP")
    g_deg = gamma / synth.DEG
    return np.interp(t, t_full, g_deg), np.interp(t, t_full, np.gradient(g_deg, DT))


def patched_aircraft(directory: Path, model: Model) -> Path:
    """Write the installed Shuttle.xml with the edits of ``model`` into ``directory``/Shuttle; return ``directory``.

    Each edit is a regular expression on the shipped file that must match exactly once."""
    shipped = Path(jsbsim.get_default_root_dir()) / "aircraft" / "Shuttle" / "Shuttle.xml"
    text = shipped.read_text()
    for key, (pattern, _) in EDITS.items():
        text, n = re.subn(pattern, lambda m, v=model[key]: f"{m.group(1)} {v!r} {m.group(2)}", text, flags=re.DOTALL)
        if n != 1:
            raise RuntimeError(f"{shipped}: the edit of {key} matched {n} times, expected once")
    (directory / "Shuttle").mkdir(parents=True, exist_ok=True)
    (directory / "Shuttle" / "Shuttle.xml").write_text(text)
    return directory


def make_fdm(model: Model | None, scratch: Path) -> jsbsim.FGFDMExec:
    """The shipped Shuttle (``model`` None) or a patched copy of it, in a scratch aircraft directory."""
    if jsbsim is None:
        raise SystemExit("jsbsim is not installed: pip install -e .[jsbsim]")
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    if model is not None:
        tag = "-".join(f"{v!r}" for v in model.values())
        fdm.set_aircraft_path(str(patched_aircraft(scratch / f"aircraft-{tag}", model)))
    if not fdm.load_model("Shuttle"):
        raise RuntimeError("could not load the Shuttle model")
    fdm.disable_output()
    fdm.set_dt(DT)
    return fdm


def headwind(h_ft: float) -> float:
    return float(synth.headwind_ft_s(np.array(h_ft)))


def place(fdm: jsbsim.FGFDMExec, alpha_deg: float, u: float) -> None:
    """Initial condition on the glide path (no wind in the IC; the wind is set after ``run_ic``).

    Air-relative speed 300 KEAS at 10,000 ft; ground velocity = air velocity + wind, along a
    -20 deg path over the ground; theta = air-path angle + alpha."""
    fdm["ic/h-sl-ft"] = H0_FT
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/ve-kts"] = EAS0_KT  # to read the TAS of 300 KEAS in JSBSim's own atmosphere
    fdm.run_ic()
    tas = fdm["velocities/vt-fps"]
    hw = headwind(H0_FT)
    c, s = math.cos(math.radians(GAMMA0_DEG)), math.sin(math.radians(-GAMMA0_DEG))
    vg = -c * hw + math.sqrt((c * hw) ** 2 - hw * hw + tas * tas)  # |(vg c + hw, vg s)| = tas
    gamma_air = -math.degrees(math.atan2(vg * s, vg * c + hw))
    fdm["ic/vn-fps"] = vg * c
    fdm["ic/ve-fps"] = 0.0
    fdm["ic/vd-fps"] = vg * s
    fdm["ic/theta-deg"] = gamma_air + alpha_deg
    fdm.run_ic()
    fdm["atmosphere/wind-north-fps"] = -hw
    fdm["fcs/elevator-cmd-norm"] = u
    fdm.suspend_integration()
    for _ in range(40):  # let the FCS (scheduled gain on its own output, lag filter) settle; state frozen
        fdm.run()
    fdm.resume_integration()


def residual(fdm: jsbsim.FGFDMExec, alpha_deg: float, u: float) -> np.ndarray:
    """(pitch acceleration rad/s^2, acceleration normal to the ground path ft/s^2) at t = 0."""
    place(fdm, alpha_deg, u)
    ug, wg = fdm["velocities/u-fps"], fdm["velocities/w-fps"]
    ag = math.atan2(wg, ug)
    fx, fz = fdm["accelerations/a-pilot-x-ft_sec2"], fdm["accelerations/a-pilot-z-ft_sec2"]  # = c.g. when q = qdot = 0
    a_perp = fx * math.sin(ag) - fz * math.cos(ag) - fdm["accelerations/gravity-ft_sec2"] * math.cos(
        math.radians(fdm["flight-path/gamma-deg"]))
    return np.array([fdm["accelerations/qdot-rad_sec2"], a_perp])


def solve_initial(fdm: jsbsim.FGFDMExec) -> tuple[float, float, bool]:
    """alpha (deg) and elevator command with zero pitch acceleration and a straight path at t = 0.

    Newton on (alpha, u).  Returns (alpha, u, True) when it converges with the elevator inside
    the range the model's pitch SAS can hold (u > U_EDGE); otherwise (alpha for a straight path
    at u = U_EDGE, U_EDGE, False): the model cannot be put in equilibrium there."""
    x = np.array([4.0, -0.15])
    for _ in range(8):
        r = residual(fdm, *x)
        if abs(r[0]) < 1e-6 and abs(r[1]) < 1e-4:
            if x[1] > U_EDGE:
                return float(x[0]), float(x[1]), True
            break
        jac = np.empty((2, 2))
        for j, h in enumerate((1e-3, 1e-4)):
            dx = x.copy()
            dx[j] += h
            jac[:, j] = (residual(fdm, *dx) - r) / h
        x = x - np.linalg.solve(jac, r)
        x[1] = max(x[1], U_EDGE)
    a = 4.0
    for _ in range(20):  # secant on alpha only: straight path, pitch acceleration left as it is
        r0 = residual(fdm, a, U_EDGE)[1]
        r1 = residual(fdm, a + 1e-3, U_EDGE)[1]
        a -= r0 * 1e-3 / (r1 - r0)
        if abs(r0) < 1e-4:
            break
    return a, U_EDGE, False


def fly(model: Model | None, duration: float = T_END) -> tuple[Trajectory, dict[str, np.ndarray]]:
    with tempfile.TemporaryDirectory() as tmp:
        fdm = make_fdm(model, Path(tmp))
        alpha0, u0, trimmed = solve_initial(fdm)
        place(fdm, alpha0, u0)
        qdot0 = fdm["accelerations/qdot-rad_sec2"]
        n = int(round(duration / DT)) + 1
        t = np.round(np.arange(n) * DT, 10)
        g_ref, gdot_ref = reference(t)
        rows = np.empty((n, 6))
        log = np.empty((n, len(LOG) + 1))
        integ = 0.0
        for i in range(n):
            fdm["atmosphere/wind-north-fps"] = -headwind(fdm["position/h-sl-ft"])
            e = fdm["flight-path/gamma-deg"] - g_ref[i]
            q = math.degrees(fdm["velocities/q-rad_sec"])
            integ += e * DT
            u = float(np.clip(u0 + KP * e + KI * integ + KQ * (q - gdot_ref[i]), -1.0, 1.0))
            fdm["fcs/elevator-cmd-norm"] = u
            fdm["fcs/aileron-cmd-norm"] = -0.05 * fdm["attitude/phi-deg"] - 0.5 * fdm["velocities/p-rad_sec"]
            if i:
                fdm.run()
            rows[i] = [fdm[p] for p in PROPS]
            log[i] = [*(fdm[p] for p in LOG), u]
            if not np.all(np.isfinite(rows[i])) or fdm["position/h-agl-ft"] < 10.0:
                raise RuntimeError(f"the flight went wrong at t = {t[i]:.2f} s")
        del fdm
    accel = np.column_stack([rows[:, :3] * FT, rows[:, 3:]])
    info = {name.split("/")[-1]: log[:, k] for k, name in enumerate(LOG)}
    info.update({"u": log[:, -1], "gamma_ref": g_ref, "alpha0": np.array(alpha0), "u0": np.array(u0),
                 "trimmed": np.array(trimmed), "qdot0": np.array(qdot0)})
    return Trajectory(t, accel, "shuttle_outer_glide_jsbsim"), info


def summary(traj: Trajectory, info: dict[str, np.ndarray]) -> dict[str, object]:
    """The numbers the README quotes: gamma hold error and surge on the held glide, EAS, elevator."""
    t = traj.time
    err = info["gamma-deg"] - info["gamma_ref"]
    surge = traj.accel[:, 0] / G0
    out: dict[str, object] = {"alpha0_deg": float(info["alpha0"]), "u0": float(info["u0"]),
                              "in_equilibrium_at_0s": bool(info["trimmed"]),
                              "qdot_at_0s_deg_s2": math.degrees(float(info["qdot0"]))}
    for t0, t1 in ((0.0, 40.0), (0.0, T_PULL_UP)):
        m = (t >= t0) & (t < t1)
        out[f"gamma_err_max_deg_{t0:g}-{t1:g}s"] = float(np.max(np.abs(err[m])))
        out[f"surge_mean_g_{t0:g}-{t1:g}s"] = float(np.mean(surge[m]))
        out[f"surge_range_g_{t0:g}-{t1:g}s"] = (float(np.min(surge[m])), float(np.max(surge[m])))
    glide = t <= 40.0
    out["eas_range_kt_0-40s"] = (float(np.min(info["ve-kts"][glide])), float(np.max(info["ve-kts"][glide])))
    out["elevator_range_rad"] = (float(np.min(info["elevator-pos-rad"])), float(np.max(info["elevator-pos-rad"])))
    out["pitch_accel_rms_deg_s2_0-40s"] = float(np.sqrt(np.mean(np.degrees(traj.accel[glide, 4]) ** 2)))
    if t[-1] >= T_PULL_UP:
        out["h_at_pull_up_ft"] = float(np.interp(T_PULL_UP, t, info["h-sl-ft"]))
        pull = t >= T_PULL_UP
        out["gamma_err_max_deg_pull_up"] = float(np.max(np.abs(err[pull])))
        out["gamma_at_end_deg"] = float(info["gamma-deg"][-1])
        out["eas_at_end_kt"] = float(info["ve-kts"][-1])
    return out


def calibrate(cg_x_in: float) -> float:
    """CD_min at which the held glide has the same EAS at 40 s as at 0 s (bisection)."""
    lo, hi = 0.07, 0.13
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        _, info = fly({"cd_min": mid, "cg_x_in": cg_x_in}, 40.0)
        if info["ve-kts"][-1] > info["ve-kts"][0]:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


VARIANTS: dict[str, Model | None] = {
    "flown": FLOWN, "shipped": None,
    "drag-only": {**SHIPPED, "cd_min": FLOWN["cd_min"]}, "cg-only": {**SHIPPED, "cg_x_in": FLOWN["cg_x_in"]},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "sample_trajectories" / "shuttle_outer_glide_jsbsim.csv"))
    ap.add_argument("--variant", choices=list(VARIANTS), default="flown",
                    help="fly the glide (0-40 s) with the shipped model or one edit only; print, write nothing")
    ap.add_argument("--calibrate", action="store_true", help="bisect for FLOWN['cd_min']; print, write nothing")
    args = ap.parse_args()
    out = Path(args.out).resolve()
    scratch = tempfile.TemporaryDirectory()
    os.chdir(scratch.name)  # nothing should be written by JSBSim, but if it is, not into the repository
    if args.calibrate:
        print(f"CD_min with zero EAS change over 0-40 s at c.g. x = {FLOWN['cg_x_in']:g} in: "
              f"{calibrate(FLOWN['cg_x_in']):.5f}")
        return
    flown = args.variant == "flown"
    traj, info = fly(VARIANTS[args.variant], T_END if flown else 40.0)
    print(f"{args.variant}: {VARIANTS[args.variant] or SHIPPED}")
    for k, v in summary(traj, info).items():
        print(f"  {k} = {v}")
    if flown:
        write_trajectory(traj, out)
        print(f"wrote {out}: {traj.duration_s:g} s at {traj.rate_hz:g} Hz")


if __name__ == "__main__":
    main()
