"""``motiontune tradeoff``: the fidelity-margin curve."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from ._common import UsageError, add_bound_options, json_line, load_inputs, load_params, shipped_simulators
from ._search import add_search_options, options_from_args


def register(sub: Any) -> None:
    t = sub.add_parser("tradeoff", help="the fidelity-margin curve: the optimum at a sweep of travel margins")
    t.add_argument("trajectory", help="trajectory CSV (docs/formats.md), or a foreign log with --mapping")
    t.add_argument("--start", required=True, help="the user's parameter set JSON (start and per-axis reference)")
    t.add_argument("--simulator", default="vms", help=f"shipped name ({shipped_simulators()}) or a simulator JSON "
                                                     "(default vms)")
    t.add_argument("--mapping", default=None,
                   help="column mapping of a foreign log: jsbsim | flightgear | MAP.json (default: the canonical CSV)")
    t.add_argument("--margins", default="0.6:1.0:0.05",
                   help="start:stop:step (stop included) or a comma list of fractions of the travel limits "
                        "(default 0.6:1.0:0.05)")
    t.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    t.add_argument("--weights", default=None, help="E_MC weights, e.g. surge=10,sway=1 (default the paper's)")
    t.add_argument("--objective", choices=("emc", "perceived"), default="emc",
                   help="what each optimum minimises (default emc); both are reported")
    t.add_argument("--per-axis", dest="per_axis_mode", choices=("optimizer", "off"), default="optimizer",
                   help="optimizer: the per-axis rule where the start set fits the margin, as `optimize` (default); "
                        "off: the pure cost of the margin")
    t.add_argument("--out", default=None, metavar="DIR",
                   help="also write DIR/tradeoff.csv (one row per margin) and DIR/params_<margin>.json")
    add_search_options(t)
    add_bound_options(t, "a trajectory")
    t.set_defaults(func=cmd_tradeoff)


def cmd_tradeoff(args: argparse.Namespace) -> int:
    from pathlib import Path

    import motioncore as mc
    from motioncore.tradeoff import parse_margins, tradeoff


    opts = options_from_args(args)
    try:
        margins = parse_margins(args.margins)
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None
    traj, sim = load_inputs(args)
    start = load_params(args.start, "start")
    last = [0.0]

    def progress(p: dict[str, Any]) -> None:
        now = time.monotonic()
        if now - last[0] < 0.2 and not p.get("final"):
            return
        last[0] = now
        frac = float(p.get("fraction", 0.0))
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        m = p.get("margin")
        sys.stderr.write(f"\r[{bar}] point {min(int(p.get('point', 0)) + 1, len(margins))}/{len(margins)}"
                         + (f"  margin {m:g}" if m is not None else "") + f"  evals {int(p.get('evaluations', 0)):6d}")
        sys.stderr.flush()

    try:
        res = tradeoff(traj, sim, start, margins, weights=weights, options=opts, progress=progress,
                       per_axis=args.per_axis_mode, command=args.command_line)
    except ValueError as e:
        sys.stderr.write("\n")
        raise UsageError(f"tradeoff: {e}") from None
    sys.stderr.write("\n")
    if res.rule_switch is not None:
        sys.stderr.write(f"note: the per-axis rule turns on at margin {res.rule_switch:g}, where the start set first "
                         f"fits; E_MC may step up there (--per-axis off gives the pure margin cost)\n")
    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / "tradeoff.csv").write_text(res.csv(), encoding="utf-8")
            for p in res.points:
                (out / f"params_{p.margin:g}.json").write_text(json.dumps(p.params.to_dict(), indent=2) + "\n",
                                                              encoding="utf-8")
        except OSError as e:
            raise UsageError(f"cannot write to {out}: {e.strerror}") from None
    print(json_line(res.to_dict()))
    return 0 if all(p.feasible for p in res.points) else 1
