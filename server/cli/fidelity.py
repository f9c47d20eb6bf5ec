"""``motiontune fidelity boundary|classify``: modified-Sinacori boundaries and classes."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ._common import Parser, UsageError, finite


def register(sub: Any) -> None:
    f = sub.add_parser("fidelity", help="modified-Sinacori boundaries and classes in (G, Omega) space")
    fs = f.add_subparsers(dest="fid_cmd", required=True, parser_class=Parser)
    b = fs.add_parser("boundary", help="the gain on a boundary at a washout frequency (null beyond its end)")
    b.add_argument("--axis", choices=("translation", "rotation"), required=True, help="kind of axis")
    b.add_argument("--level", choices=("high", "medium"), required=True,
                   help="high = the high/medium boundary, medium = the medium/low one")
    b.add_argument("--omega", type=finite, required=True, help="washout frequency Omega, rad/s")
    c = fs.add_parser("classify", help="the fidelity class of a (G, Omega) point")
    c.add_argument("--axis", choices=("translation", "rotation"), required=True, help="kind of axis")
    c.add_argument("--gain", type=finite, required=True, help="attenuation gain G (dimensionless)")
    c.add_argument("--omega", type=finite, required=True, help="washout frequency Omega, rad/s")
    f.set_defaults(func=cmd_fidelity)


def cmd_fidelity(args: argparse.Namespace) -> int:
    from motioncore import fidelity

    try:
        if args.fid_cmd == "boundary":
            print(json.dumps(fidelity.boundary_gain(args.omega, axis=args.axis, level=args.level)))
        else:
            print(json.dumps(fidelity.classify(args.gain, args.omega, axis=args.axis)))
    except ValueError as e:
        raise UsageError(str(e)) from None
    return 0
