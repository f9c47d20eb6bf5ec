"""``motiontune drive``: one trajectory driven with one parameter set, its metrics printed."""

from __future__ import annotations

import argparse
from typing import Any

from ._common import UsageError, add_input_options, json_line, load_inputs, load_params, metrics_out


def register(sub: Any) -> None:
    d = sub.add_parser("drive", help="drive a trajectory with a parameter set and print its metrics")
    d.add_argument("trajectory", help="trajectory CSV (docs/formats.md), or a foreign log with --mapping")
    add_input_options(d)
    d.add_argument("--params", required=True, help="parameter set JSON (docs/formats.md)")
    d.add_argument("--pure-filter", action="store_true",
                   help="tilt, coordination, limiter and pilot offset off: each axis is exactly the paper's filter")
    d.add_argument("--out", default=None, help="write the time histories (run, then settling tail) to this CSV")
    d.add_argument("--otolith", choices=("young_meiry", "telban_cardullo"), default="young_meiry",
                   help="otolith model of the perceived error (docs/perception.md; default young_meiry)")
    d.set_defaults(func=cmd_drive)


def _write_drive_csv(res: Any, path: str, units: str) -> None:
    """Time, desired and produced pilot-station accelerations and cab position for the six axes, every
    header labelled with its unit (``units``: paper = ft/s^2, deg/s^2, ft, deg; si = m/s^2, rad/s^2, m,
    rad); the rows of the settling tail follow the run's, marked ``in_tail = 1`` (desired = rest).

    For a hexapod simulator the cab columns are the platform centroid's displacement from neutral and its
    3-2-1 angles (converted from the drive's centre of rotation); then at each step the smallest distance
    of any leg to a length limit (``min leg margin [m]``, as % of the full stroke ``min leg margin [%]``,
    negative beyond a limit) and that leg's number (``min margin leg [1-6]``); last ``leg1 [m]`` ..
    ``leg6 [m]``, the actuator lengths.  Metres in both unit systems (strokes are specified in metres)."""
    import numpy as np

    from motioncore.hexapod import centroid_displacement
    from motioncore.units import AXES, G0, ROTATIONAL, axis_unit, unit_factor

    nt = res.tail_time.size
    rest = np.zeros((nt, 6))
    rest[:, 2] = -G0
    time = np.r_[res.time, res.tail_time]
    desired = np.vstack([res.desired, rest])
    produced = np.vstack([res.produced, res.tail_produced])
    position = np.vstack([res.position, res.tail_position])
    geo = res.simulator.hexapod
    if geo is not None:
        position = centroid_displacement(geo, position)
    head = ["time [s]", "in_tail [0/1]"]
    cols = [time, np.r_[np.zeros(res.time.size), np.ones(nt)]]
    for kind, arr in (("desired", desired), ("produced", produced)):
        for i, a in enumerate(AXES):
            unit = axis_unit(units, a)
            scale = 1.0 / unit_factor(unit, "angacc" if a in ROTATIONAL else "accel")
            if a == "heave":
                head.append(f"{kind}_heave_plus_g [{unit}]")
                cols.append((arr[:, i] + G0) * scale)
            else:
                head.append(f"{kind}_{a} [{unit}]")
                cols.append(arr[:, i] * scale)
    for i, a in enumerate(AXES):
        kind = "angle" if a in ROTATIONAL else "length"
        unit = axis_unit(units, a, translational="length", rotational="angle")
        head.append(f"cab_{a} [{unit}]")
        cols.append(position[:, i] * (1.0 / unit_factor(unit, kind)))
    if geo is not None:
        run, rest_m = res.leg_margin(), res.leg_margin(tail=True)
        head += ["min leg margin [m]", "min leg margin [%]", "min margin leg [1-6]"]
        cols += [np.r_[run.margin_m, rest_m.margin_m], np.r_[run.margin_pct, rest_m.margin_pct],
                 np.r_[run.leg, rest_m.leg]]
        legs = np.vstack([res.leg_length, res.tail_leg_length])
        for i in range(6):
            head.append(f"leg{i + 1} [m]")
            cols.append(legs[:, i])
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(",".join(head) + "\n")
            np.savetxt(f, np.column_stack(cols), delimiter=",", fmt="%.9g")
    except OSError as e:
        raise UsageError(f"cannot write {path}: {e.strerror}") from None


def cmd_drive(args: argparse.Namespace) -> int:
    import motioncore as mc


    traj, sim = load_inputs(args)
    params = load_params(args.params, "params")
    if args.pure_filter:
        sim = sim.pure_filter()
    try:
        res = mc.drive(traj, params, sim)
    except ValueError as e:  # e.g. the set's tilt / initial position do not fit this simulator
        raise UsageError(f"params: {e}") from None
    from motioncore.perception import PerceptionConfig

    m = mc.evaluate(res, perception=PerceptionConfig().with_otolith(args.otolith))
    if args.out:
        _write_drive_csv(res, args.out, args.units)
    print(json_line(metrics_out(m.to_dict(), args.units)))
    return 0
