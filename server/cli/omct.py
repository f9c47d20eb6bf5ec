"""``motiontune omct``: the Objective Motion Cueing Test of a parameter set."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ._common import UsageError, json_line, load_params, load_simulator, shipped_simulators


def register(sub: Any) -> None:
    from motioncore.units import UNIT_SYSTEMS

    o = sub.add_parser("omct", help="Objective Motion Cueing Test: the ten frequency responses of a parameter set")
    o.add_argument("--params", required=True, help="parameter set JSON (docs/formats.md)")
    o.add_argument("--simulator", default="vms", help=f"shipped name ({shipped_simulators()}) or a simulator JSON (default vms)")
    o.add_argument("--criteria", default=None,
                   help="criterion bands: a JSON file (docs/omct.md) or a shipped name (example-illustrative, an "
                        "invented illustration, not ICAO); default none (in_band null)")
    o.add_argument("--amplitudes", default=None, metavar="FILE",
                   help="input amplitude table, JSON {\"<test 1..10>\": [12 values, one per frequency]} as the API's "
                        "\"amplitudes\", always SI whatever --units (rad for tests 1-3, 7-8; m/s^2 of specific force "
                        "for 4-6, 9-10; docs/omct.md); tests left out keep the defaults (default: min(1 deg, "
                        "(10 deg/s^2)/w^2) rotational, 0.05 g * min(1, (w/2)^2) translational)")
    o.add_argument("--out", default=None, help="also write one CSV row per test and frequency to this file")
    o.add_argument("--pure-filter", action="store_true",
                   help="tilt, coordination, limiter and pilot offset off: tests 1-6 are then the paper's filter H(jw)")
    o.add_argument("--rotational-input", choices=("trim", "gravity"), default="trim",
                   help="rotational tests: trim keeps the specific force at (0, 0, -g) (default, ICAO's reading); "
                        "gravity feeds the gravity component the aircraft's attitude implies")
    o.add_argument("--units", choices=UNIT_SYSTEMS, default="paper",
                   help="units of the printed input amplitudes: paper (deg, ft/s^2; default) or si (rad, m/s^2); "
                        "gains are ratios (tests 7-8 g/rad, 9-10 rad/g) and phases degrees either way")
    o.set_defaults(func=cmd_omct)


def _omct_out(d: dict[str, Any], units: str) -> dict[str, Any]:
    """The OMCT JSON with the input amplitudes in the unit system asked for (gains are ratios: tests
    1-6 dimensionless, 7-8 g/rad, 9-10 rad/g, whatever the units; phases in degrees)."""
    from motioncore.units import from_si, system_unit

    if units == "si":
        return d
    out = dict(d)
    tests = []
    for t in d["tests"]:
        t = dict(t)
        kind = "angle" if t["amplitude_unit"] == "rad" else "accel"
        t["amplitude"] = [from_si(a, kind, units) for a in t["amplitude"]]
        t["amplitude_unit"] = system_unit(units, kind)
        tests.append(t)
    out["tests"] = tests
    return out


def _write_omct_csv(d: dict[str, Any], path: str) -> None:
    """One row per test and frequency, every header with its unit."""
    head = ["test", "name", "frequency [rad/s]", "gain", "gain_unit", "phase [deg]", "amplitude", "amplitude_unit",
            "nonlinear [0/1]", "in_band [1/0/empty]", "distortion [-]", "nonlinear_reasons"]
    rows = [",".join(head)]
    for t in d["tests"]:
        inb = t["in_band"] or [None] * len(t["gain"])
        for k, w in enumerate(t["frequencies_rad_s"]):
            ib = "" if inb[k] is None else str(int(inb[k]))
            rows.append(",".join([str(t["number"]), t["name"], f"{w:.6g}", f"{t['gain'][k]:.9g}", t["gain_unit"],
                                  f"{t['phase_deg'][k]:.9g}", f"{t['amplitude'][k]:.9g}", t["amplitude_unit"],
                                  str(int(t["nonlinear"][k])), ib, f"{t['distortion'][k]:.6g}",
                                  '"' + "; ".join(t["nonlinear_reasons"][k]) + '"']))
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write("\n".join(rows) + "\n")
    except OSError as e:
        raise UsageError(f"cannot write {path}: {e.strerror}") from None


def cmd_omct(args: argparse.Namespace) -> int:
    from motioncore.omct import OmctSettings, amplitudes_from_json, load_criteria, omct


    sim = load_simulator(args.simulator)
    params = load_params(args.params, "params")
    criteria = None
    if args.criteria:
        try:
            criteria = load_criteria(args.criteria)
        except (ValueError, OSError) as e:
            raise UsageError(f"criteria: {e}") from None
    amplitudes: dict[int, tuple[float, ...]] = {}
    if args.amplitudes:
        try:
            with open(args.amplitudes, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise UsageError(f"amplitudes {args.amplitudes}: {e.strerror}") from None
        try:
            amplitudes = amplitudes_from_json(json.loads(text))
        except json.JSONDecodeError as e:
            raise UsageError(f"amplitudes {args.amplitudes}: invalid JSON ({e.msg} at line {e.lineno} "
                             f"column {e.colno})") from None
        except ValueError as e:
            raise UsageError(f"{args.amplitudes}: {e}") from None
    if args.pure_filter:
        sim = sim.pure_filter()
    try:
        settings = OmctSettings(rotational_input=args.rotational_input, amplitudes=amplitudes)
        res = omct(params, sim, settings=settings, criteria=criteria)
    except ValueError as e:  # e.g. the set's tilt does not fit this simulator
        raise UsageError(f"params: {e}") from None
    d = _omct_out(res.to_dict(), args.units)
    if args.out:
        _write_omct_csv(d, args.out)
    print(json_line(d))
    return 0
