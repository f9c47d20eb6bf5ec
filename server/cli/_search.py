"""The optimiser's options on the command line (optimize, tradeoff, optimize-batch): the cue rule and
convergence flags, --min-fidelity, OptimizeOptions from the arguments, --workers / --scheduler, and the
JSON that optimize prints."""

from __future__ import annotations

import argparse
from typing import Any

from ._common import FIDELITY_LEVELS, UsageError, finite, metrics_out


def parse_min_fidelity(text: str | None) -> dict[str, str] | None:
    """``surge=medium,pitch=high`` -> {"surge": "medium", "pitch": "high"}."""
    from motioncore.units import AXES

    if text is None or not text.strip():
        return None
    out: dict[str, str] = {}
    for part in text.split(","):
        if not part.strip():
            continue
        axis, sep, level = part.partition("=")
        axis, level = axis.strip().lower(), level.strip().lower()
        if not sep or not axis or not level:
            raise UsageError(f"--min-fidelity: {part.strip()!r} is not AXIS=LEVEL (e.g. surge=medium,pitch=high)")
        if axis not in AXES:
            raise UsageError(f"--min-fidelity: unknown axis {axis!r}; axes are {', '.join(AXES)}")
        if level not in FIDELITY_LEVELS:
            raise UsageError(f"--min-fidelity: {axis}={level!r}: the level must be one of {', '.join(FIDELITY_LEVELS)}")
        if axis in out:
            raise UsageError(f"--min-fidelity: axis {axis!r} given twice")
        out[axis] = level
    return out or None


_OPTION_FLAGS = {"margin": "--margin", "seed": "--seed", "population": "--population",
                 "generations": "--generations", "no_worse_tolerance": "--per-axis-tolerance",
                 "min_fidelity": "--min-fidelity", "cue_floor": "--cue-floor", "cvar_level": "--cvar-level",
                 "tol": "--tol", "stall_generations": "--stall-generations", "no_worse": "--no-per-axis",
                 "perception": "--otolith"}


def options_from_args(args: argparse.Namespace, **fields: Any) -> Any:
    """The :class:`motioncore.options.OptimizeOptions` of a command's arguments (only those it has),
    with ``fields`` over them; a refused value is a UsageError naming the flag."""
    from motioncore.options import OptimizeOptions

    kw: dict[str, Any] = {}
    for name in ("margin", "seed", "method", "population", "generations", "tol", "stall_generations",
                 "tune_tilt", "tune_initial_position", "objective", "keep_cues", "cue_floor", "cvar_level"):
        if getattr(args, name, None) is not None:
            kw[name] = getattr(args, name)
    if getattr(args, "per_axis", None) is False:
        kw["no_worse"] = False
    if getattr(args, "per_axis_tolerance", None) is not None:
        kw["no_worse_tolerance"] = args.per_axis_tolerance
    if getattr(args, "robust", None) is not None:
        kw["robust"] = args.robust
    if getattr(args, "otolith", None) is not None:
        kw["perception"] = args.otolith
    kw.update(fields)
    try:
        return OptimizeOptions(**kw)
    except ValueError as e:
        msg = str(e)
        field = msg.split(" ", 1)[0].split(":", 1)[0].split(".", 1)[0]
        flag = _OPTION_FLAGS.get(field)
        raise UsageError(f"{flag}: {msg}" if flag else msg) from None


def add_tuning_inputs(p: argparse.ArgumentParser) -> None:
    """--start, --weights and --margin, as optimize and optimize-batch take them."""
    p.add_argument("--start", default=None,
                   help="starting parameter set JSON (default: the paper's illustrative G 0.75, Omega 0.3 rad/s)")
    p.add_argument("--weights", default=None,
                   help="E_MC weights, e.g. surge=10,sway=1 (default the paper's: 10,1,10,1,5,1)")
    p.add_argument("--margin", type=finite, default=None,
                   help="fraction of each travel limit allowed, run and settling tail (default 1.0; 0.85 in practice)")


def add_search_options(p: argparse.ArgumentParser, generations: bool = True) -> None:
    """The optimiser's cue rule and convergence options, the same on optimize, tradeoff and optimize-batch
    (defaults: motioncore.options.OptimizeOptions)."""
    from motioncore.options import OptimizeOptions

    d = OptimizeOptions()
    p.add_argument("--cue-floor", type=finite, default=None, metavar="F",
                   help=f"keep every cue: per axis the result's Sinacori gain K = |H(j1)| >= F x the start set's "
                        f"(default {d.cue_floor:g}; in (0, 1])")
    p.add_argument("--otolith", choices=("young_meiry", "telban_cardullo"), default=None,
                   help="otolith model of --objective perceived (docs/perception.md; default young_meiry)")
    p.add_argument("--no-keep-cues", dest="keep_cues", action="store_false",
                   help="let an axis' cue fall below --cue-floor x its start K (the result still lists such axes "
                        "in cues_lost)")
    p.add_argument("--population", type=int, default=None,
                   help=f"differential-evolution population (default {d.population})")
    if generations:
        p.add_argument("--generations", type=int, default=None,
                       help=f"differential-evolution generation cap (default {d.generations}; the search stops "
                            f"by its convergence criterion first)")
    p.add_argument("--tol", type=finite, default=None,
                   help=f"convergence: stop when the best E_MC improved by <= TOL (relative) over "
                        f"--stall-generations generations (default {d.tol:g})")
    p.add_argument("--stall-generations", type=int, default=None, metavar="K",
                   help=f"convergence: K of --tol (default {d.stall_generations})")


def add_dask_options(p: argparse.ArgumentParser, what: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"start a local Dask cluster of N worker processes (127.0.0.1, no dashboard) {what}")
    g.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="use an existing Dask cluster, e.g. tcp://HOST:8786 (workers with the same environment)")
    p.add_argument("--connect-timeout", type=finite, default=10.0, metavar="S",
                   help="seconds to reach --scheduler and find a worker there (default 10)")


def dask_client(args: argparse.Namespace, warm: bool = True) -> Any:
    """The Dask client of --workers / --scheduler (None without them), closed when the command ends;
    ``warm``: warm the workers' numba kernels (False when a DaskExecutor, which warms them itself, follows)."""
    workers, scheduler = getattr(args, "workers", None), getattr(args, "scheduler", None)
    if workers is None and scheduler is None:
        return None
    if workers is not None and workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    if args.connect_timeout <= 0:
        raise UsageError(f"--connect-timeout must be > 0, got {args.connect_timeout}")
    if scheduler is not None and "://" not in scheduler:
        raise UsageError(f"--scheduler: {scheduler!r} is not an address like tcp://HOST:8786")
    try:
        from motioncore.distributed import cluster

        return args.cleanup.enter_context(cluster(workers, scheduler, timeout=args.connect_timeout, warm=warm))
    except ImportError as e:
        raise UsageError(f"--workers/--scheduler: {e}") from None
    except ConnectionError as e:
        raise UsageError(f"--scheduler: {e}") from None
    except (OSError, TimeoutError) as e:
        raise UsageError(f"--scheduler {scheduler}: no workers answered within {args.connect_timeout:g} s "
                         f"({type(e).__name__}: {e})" if scheduler else f"--workers: {e}") from None


def optimize_dask_kwargs(args: argparse.Namespace, n_members: int) -> dict[str, Any]:
    """``optimize``'s executor keyword for --workers / --scheduler ({} without them)."""
    if getattr(args, "workers", None) is None and getattr(args, "scheduler", None) is None:
        return {}
    if n_members < 2:
        raise UsageError("--workers/--scheduler on optimize spread a family's members x population over a "
                         "cluster: give several trajectories (one trajectory runs in process; many separate "
                         "ones: optimize-batch)")
    from motioncore.distributed import DaskExecutor

    return {"executor": DaskExecutor(dask_client(args, warm=False))}


def optimize_json(d: dict[str, Any], units: str) -> dict[str, Any]:
    """What ``optimize`` prints, from ``OptimizationResult.to_dict()``: the metric fields of ``drive`` at
    the top, then params, evaluations, iterations, wall_s, seed, start; then the rest as it is."""
    metrics = metrics_out(d["metrics"], units)
    start_m = metrics_out(d["start_metrics"], units)
    out: dict[str, Any] = {k: v for k, v in metrics.items() if k != "units"}
    out.update({k: v for k, v in d.items() if k not in ("units",)})
    out["metrics"] = metrics
    out["start_metrics"] = start_m
    out["start"] = start_m
    out["members"] = [{**m, "rms": metrics_out({"rms": m["rms"]}, units)["rms"]} for m in d.get("members", [])]
    out["units"] = {**metrics["units"], **{k: v for k, v in d.get("units", {}).items() if k != "metrics"},
                    "metrics": "see metrics.units"}
    return out
