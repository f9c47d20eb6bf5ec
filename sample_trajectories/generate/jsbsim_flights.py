"""Fly sample manoeuvres in JSBSim and record the pilot-station accelerations.

Needs the optional extra ``jsbsim`` (``pip install -e .[jsbsim]``; checked with JSBSim 1.3.3 and
the aircraft it ships).  Run from the repository root::

    python sample_trajectories/generate/jsbsim_flights.py           # all flights + tests/data/jsbsim_log.csv
    python sample_trajectories/generate/jsbsim_flights.py f16_roll  # one flight

Each flight: load the aircraft, set initial conditions, trim (in the air) or settle (on the
ground), then apply scripted control inputs, stepping JSBSim at 100 Hz.  Every step records
``accelerations/a-pilot-{x,y,z}-ft_sec2`` (specific force at the eye point, body axes; JSBSim 1.3.3
reads (0, 0, -32.17) ft/s^2 at rest, so no gravity correction is needed) and
``accelerations/{p,q,r}dot-rad_sec2``, and writes the canonical CSV in paper units.

The raw log ``tests/data/jsbsim_log.csv`` is written by JSBSim's own ``<output type="CSV">``
directive (4 s of the Cessna aileron roll), to test the ``jsbsim`` import preset.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from motioncore.trajectory import Trajectory, write_trajectory  # noqa: E402
from motioncore.units import FT  # noqa: E402

try:
    import jsbsim
except ImportError:  # pragma: no cover - optional dependency
    jsbsim = None

DT = 0.01
PROPS = ("accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2", "accelerations/a-pilot-z-ft_sec2",
         "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2")

Controls = Callable[[float, "jsbsim.FGFDMExec"], None]


def pulse(t: float, t0: float, width: float, ramp: float = 0.3) -> float:
    """1 inside [t0, t0 + width] with linear ramps of ``ramp`` s, else 0."""
    if t < t0 or t > t0 + width + ramp:
        return 0.0
    return min(1.0, (t - t0) / ramp, (t0 + width + ramp - t) / ramp)


def make_fdm(model: str) -> jsbsim.FGFDMExec:
    if jsbsim is None:
        raise SystemExit("jsbsim is not installed: pip install -e .[jsbsim]")
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.load_model(model)
    fdm.disable_output()  # some shipped models carry their own <output> (c172x writes JSBout172B.csv)
    fdm.set_dt(DT)
    return fdm


def fly(fdm: jsbsim.FGFDMExec, duration: float, controls: Controls, name: str) -> Trajectory:
    n = int(round(duration / DT)) + 1
    rows = np.empty((n, 6))
    for i in range(n):
        controls(i * DT, fdm)
        if i:
            fdm.run()
        rows[i] = [fdm[p] for p in PROPS]
        if fdm["position/h-agl-ft"] < 0.5 and fdm["velocities/vc-kts"] > 200 or not np.all(np.isfinite(rows[i])):
            raise RuntimeError(f"{name}: the flight went wrong at t = {i * DT:.2f} s")
    t = np.round(np.arange(n) * DT, 10)
    accel = np.column_stack([rows[:, :3] * FT, rows[:, 3:]])
    return Trajectory(t, accel, name)


# --------------------------------------------------------------------------------------------
# flights


def c172_roll_rudder() -> Trajectory:
    """Cessna 172 (c172x) at 4,000 ft, 95 KCAS: aileron doublet, rudder kick, elevator pulse."""
    fdm = make_fdm("c172x")
    fdm["ic/h-sl-ft"] = 4000.0
    fdm["ic/vc-kts"] = 95.0
    fdm["ic/psi-true-deg"] = 90.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["simulation/do_simple_trim"] = 1
    trim = {k: fdm[k] for k in ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")}

    def controls(t: float, f: jsbsim.FGFDMExec) -> None:
        f["fcs/aileron-cmd-norm"] = trim["fcs/aileron-cmd-norm"] + 0.25 * (pulse(t, 3.0, 1.5) - pulse(t, 5.0, 1.5))
        f["fcs/rudder-cmd-norm"] = trim["fcs/rudder-cmd-norm"] + 0.4 * pulse(t, 14.0, 1.0)
        f["fcs/elevator-cmd-norm"] = trim["fcs/elevator-cmd-norm"] - 0.15 * pulse(t, 26.0, 1.0)

    return fly(fdm, 40.0, controls, "c172_roll_rudder")


def b737_takeoff() -> Trajectory:
    """Boeing 737 take-off in a 15 kt crosswind from the right: brakes released at take-off thrust at 1 s,
    rotation at 140 KCAS to about 12 deg, climb-out; rudder and aileron hold the centreline and the wings level."""
    fdm = make_fdm("737")
    fdm["ic/h-agl-ft"] = 0.0
    fdm["ic/vc-kts"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/flap-cmd-norm"] = 0.375
    fdm["atmosphere/wind-east-fps"] = -15.0 * 1.6878  # blowing towards the west: from the right
    for thr_name in ("fcs/throttle-cmd-norm[0]", "fcs/throttle-cmd-norm[1]"):
        fdm[thr_name] = 0.0
    fdm["fcs/left-brake-cmd-norm"] = 1.0
    fdm["fcs/right-brake-cmd-norm"] = 1.0
    for i in range(int(12.0 / DT)):  # settle on the gear, brakes on, spool up to take-off thrust
        thr = min(1.0, max(0.0, (i * DT - 4.0) / 6.0))
        fdm["fcs/throttle-cmd-norm[0]"] = thr
        fdm["fcs/throttle-cmd-norm[1]"] = thr
        fdm.run()
    state: dict[str, float] = {}

    def controls(t: float, f: jsbsim.FGFDMExec) -> None:
        f["fcs/throttle-cmd-norm[0]"] = 1.0
        f["fcs/throttle-cmd-norm[1]"] = 1.0
        brake = 1.0 if t < 1.0 else 0.0
        f["fcs/left-brake-cmd-norm"] = brake
        f["fcs/right-brake-cmd-norm"] = brake
        if "rotate" not in state and f["velocities/vc-kts"] >= 140.0:
            state["rotate"] = t
        if "rotate" in state:
            target = min(12.0, 2.5 * (t - state["rotate"]))
            err = target - f["attitude/theta-deg"]
            f["fcs/elevator-cmd-norm"] = float(np.clip(-0.1 * err + 0.5 * f["velocities/q-rad_sec"], -1.0, 1.0))
        psi = f["attitude/psi-deg"]
        psi = psi - 360.0 if psi > 180.0 else psi
        f["fcs/aileron-cmd-norm"] = float(np.clip(-0.05 * f["attitude/phi-deg"] - 0.5 * f["velocities/p-rad_sec"], -1, 1))
        f["fcs/rudder-cmd-norm"] = float(np.clip(0.1 * psi + 1.0 * f["velocities/r-rad_sec"], -1, 1))

    return fly(fdm, 50.0, controls, "b737_crosswind_takeoff")


def f16_roll() -> Trajectory:
    """F-16 at 10,000 ft, 400 KCAS: rapid roll into a bank and back, a 4 s pull, then a rudder kick."""
    fdm = make_fdm("f16")
    fdm["ic/h-sl-ft"] = 10000.0
    fdm["ic/vc-kts"] = 400.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["simulation/do_simple_trim"] = 1
    trim = {k: fdm[k] for k in ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm",
                                "fcs/throttle-cmd-norm")}

    def controls(t: float, f: jsbsim.FGFDMExec) -> None:
        f["fcs/throttle-cmd-norm"] = trim["fcs/throttle-cmd-norm"]
        f["fcs/aileron-cmd-norm"] = trim["fcs/aileron-cmd-norm"] + 0.4 * (pulse(t, 2.0, 0.5, 0.2) - pulse(t, 5.0, 0.5, 0.2))
        f["fcs/elevator-cmd-norm"] = trim["fcs/elevator-cmd-norm"] - 0.3 * pulse(t, 9.0, 4.0, 0.5)
        f["fcs/rudder-cmd-norm"] = trim["fcs/rudder-cmd-norm"] + 0.5 * pulse(t, 18.0, 1.0, 0.2)

    return fly(fdm, 30.0, controls, "f16_roll_pull")


FLIGHTS: dict[str, Callable[[], Trajectory]] = {
    "c172_roll_rudder": c172_roll_rudder,
    "b737_crosswind_takeoff": b737_takeoff,
    "f16_roll_pull": f16_roll,
}


def raw_log(path: Path, seconds: float = 4.0) -> None:
    """A raw JSBSim CSV log written by JSBSim's own output directive (c172x, aileron roll)."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)  # the model's own output file, if any, lands here and is thrown away
        directive = Path(tmp) / "output.xml"
        log = Path(tmp) / "log.csv"
        props = "\n".join(f"  <property> {p} </property>" for p in
                          (*PROPS, "velocities/p-rad_sec", "attitude/phi-deg"))
        directive.write_text(f'<?xml version="1.0"?>\n<output name="{log}" type="CSV" rate="100">\n{props}\n</output>\n')
        fdm = make_fdm("c172x")
        fdm["ic/h-sl-ft"] = 4000.0
        fdm["ic/vc-kts"] = 95.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["simulation/do_simple_trim"] = 1
        fdm.set_output_directive(str(directive))
        fdm.enable_output()
        fdm.run_ic()  # (re)opens the output file
        fdm["simulation/do_simple_trim"] = 1
        ail = fdm["fcs/aileron-cmd-norm"]
        for i in range(int(round(seconds / DT))):
            fdm["fcs/aileron-cmd-norm"] = ail + 0.4 * pulse(i * DT, 0.5, 1.0)
            fdm.run()
        del fdm
        os.chdir(here)
        path.write_bytes(log.read_bytes())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("flights", nargs="*", choices=[*FLIGHTS, []], default=[])
    ap.add_argument("--out-dir", type=Path, default=ROOT / "sample_trajectories")
    ap.add_argument("--no-raw-log", action="store_true", help="do not rewrite tests/data/jsbsim_log.csv")
    args = ap.parse_args()
    args.out_dir = args.out_dir.resolve()
    scratch = tempfile.TemporaryDirectory()
    os.chdir(scratch.name)  # shipped models' own <output> files land here, not in the repo
    for name in args.flights or list(FLIGHTS):
        traj = FLIGHTS[name]()
        out = args.out_dir / f"{name}.csv"
        write_trajectory(traj, out)
        print(f"wrote {out}: {traj.duration_s:g} s at {traj.rate_hz:g} Hz")
    if not args.no_raw_log and not args.flights:
        out = ROOT / "tests" / "data" / "jsbsim_log.csv"
        out.parent.mkdir(parents=True, exist_ok=True)
        raw_log(out)
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
