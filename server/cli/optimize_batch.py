"""``motiontune optimize-batch``: every trajectory of a directory (or every member of a group) tuned on its
own; one result JSON each and a summary table."""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from typing import Any

from ._common import (
    UsageError,
    add_bound_options,
    json_line,
    load_params,
    load_simulator,
    open_store,
    shipped_simulators,
    trajectory_bounds,
)
from ._search import (
    add_dask_options,
    add_search_options,
    add_tuning_inputs,
    dask_client,
    optimize_json,
    options_from_args,
)


def register(sub: Any) -> None:
    from motioncore.units import UNIT_SYSTEMS

    b = sub.add_parser("optimize-batch", help="tune every trajectory of a directory on its own; a summary table")
    b.add_argument("source", metavar="DIR_OR_GROUP",
                   help="a directory of trajectory CSVs (docs/formats.md), or a group's name or id in --data-dir "
                        "(every member, tuning and held out, tuned on its own)")
    b.add_argument("--out", required=True, metavar="DIR",
                   help="write one result JSON per trajectory (what optimize prints) and summary.csv / .json here")
    b.add_argument("--simulator", default="vms",
                   help=f"shipped name ({shipped_simulators()}) or a simulator JSON (default vms)")
    add_tuning_inputs(b)
    b.add_argument("--seed", type=int, default=None, help="random seed for every trajectory (default 0)")
    add_search_options(b)
    b.add_argument("--units", choices=UNIT_SYSTEMS, default="paper", help="units of the RMS figures in the JSONs (default paper)")
    b.add_argument("--data-dir", default=None,
                   help="the store that holds trajectory groups (for a group name; default none: DIR_OR_GROUP is a directory)")
    add_dask_options(b, "(one task per trajectory)")
    add_bound_options(b, "a trajectory")
    b.set_defaults(func=cmd_optimize_batch)


def _batch_inputs(source: str) -> list[str]:
    """The trajectory CSVs of optimize-batch's DIR_OR_GROUP, sorted by name."""
    if not os.path.isdir(source):
        what = "does not exist" if not os.path.exists(source) else "is not a directory"
        raise UsageError(f"optimize-batch: {source} {what} (give a directory of trajectory CSVs, or a group's "
                         "name with --data-dir DIR)")
    files = sorted(os.path.join(source, f) for f in os.listdir(source)
                   if f.lower().endswith(".csv") and os.path.isfile(os.path.join(source, f)))
    if not files:
        raise UsageError(f"optimize-batch: no trajectory CSVs (*.csv) in {source}")
    return files


def _batch_group(ref: str, data_dir: str) -> tuple[dict[str, Any], list[dict[str, Any]], list[Any]]:
    """optimize-batch's DIR_OR_GROUP as a group (name or id) of the store in ``data_dir``: ({id, name},
    every member -- tuning and held out, in the group's order --, their trajectories from the store)."""
    from ..store import NotFound

    store = open_store(data_dir)
    try:
        try:
            g = store.find_group(ref)
        except NotFound:
            names = ", ".join(repr(x["name"]) for x in store.list_groups()) or "none"
            raise UsageError(f"optimize-batch: {ref} is not a directory, nor a group in --data-dir {data_dir} "
                             f"(its groups: {names})") from None
        members = list(g["members"])
        if not members:
            raise UsageError(f"optimize-batch: group {g['name']!r} has no members")
        trajs = [store.load_trajectory(m["trajectory"]) for m in members]
    finally:
        store.close()
    return {"id": g["id"], "name": g["name"]}, members, trajs


def _batch_stems(names: list[str]) -> list[str]:
    """File stems for a group's members: the member names made file-safe, made unique (``_2``, ``_3`` ...)."""
    out: list[str] = []
    for n in names:
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", n).strip("._") or "member"
        base, k = stem, 2
        while stem in out or stem == "summary":
            stem, k = f"{base}_{k}", k + 1
        out.append(stem)
    return out


BATCH_COLUMNS = ("name", "file", "result", "status", "feasible", "emc_start", "emc_best", "emc_change",
                 "travel_max_start", "travel_max", "evaluations", "wall_s", "error")


def _travel_max(md: dict[str, Any]) -> float:
    vals = [float(v) for key in ("travel", "travel_tail") for v in (md.get(key) or {}).values()]
    return max(vals) if vals else float("nan")


def cmd_optimize_batch(args: argparse.Namespace) -> int:
    import csv

    import motioncore as mc
    from motioncore.distributed import optimize_many


    opts = options_from_args(args)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    group: dict[str, Any] | None = None
    members: list[dict[str, Any]] = []
    if args.data_dir is not None and not os.path.isdir(args.source):
        group, members, trajs = _batch_group(args.source, args.data_dir)
        files = [str(m["trajectory"]) for m in members]  # the "file" column: the store's trajectory id
        stems = _batch_stems([str(m["name"]) for m in members])
    else:
        files = _batch_inputs(args.source)
        trajs = []
        for path in files:  # read every input first: a bad file stops the batch before any work is done
            try:
                trajs.append(mc.read_trajectory(path, **trajectory_bounds(args)))
            except (ValueError, OSError) as e:
                raise UsageError(f"trajectory {path}: {e}") from None
        stems = [os.path.splitext(os.path.basename(f))[0] for f in files]
    sim = load_simulator(args.simulator)
    start = None
    if args.start:
        start = load_params(args.start, "start")
    try:
        weights = mc.parse_weights(args.weights)
    except ValueError as e:
        raise UsageError(str(e)) from None
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {args.out}: {e.strerror}") from None

    t0 = time.perf_counter()
    client = dask_client(args)
    where = ("in process" if client is None else
             f"on {len(client.scheduler_info().get('workers', {}))} Dask worker(s) at {client.scheduler.address}")
    sys.stderr.write(f"optimize-batch: {len(trajs)} trajectories {where}\n")
    done = [0]

    def on_done(i: int, item: Any) -> None:
        done[0] += 1
        if item.error is not None:
            line = f"error: {item.error}"
        else:
            r = item.result
            line = (f"E_MC {r.start_metrics.emc:.5g} -> {r.metrics.emc:.5g}, "
                    f"{'feasible' if r.feasible else 'NOT feasible'}, {r.status}")
        sys.stderr.write(f"[{done[0]}/{len(trajs)}] {stems[i]}: {line} ({item.wall_s:.1f} s)\n")
        sys.stderr.flush()

    items = optimize_many(trajs, sim, start, client=client, on_done=on_done, weights=weights, options=opts,
                          command=args.command_line)
    rows: list[dict[str, Any]] = []
    for path, stem, item in zip(files, stems, items, strict=True):
        row: dict[str, Any] = {"name": item.name, "file": path, "result": None, "status": "error",
                               "feasible": False, "emc_start": None, "emc_best": None, "emc_change": None,
                               "travel_max_start": None, "travel_max": None, "evaluations": None,
                               "wall_s": round(item.wall_s, 3), "error": item.error}
        if item.result is not None:
            d = item.result.to_dict()
            out = optimize_json(d, args.units)
            target = os.path.join(args.out, stem + ".json")
            try:
                with open(target, "w", encoding="utf-8") as f:
                    f.write(json_line(out) + "\n")
            except OSError as e:
                raise UsageError(f"cannot write {target}: {e.strerror}") from None
            emc0, emc1 = float(d["start_metrics"]["emc"]), float(d["metrics"]["emc"])
            row.update({"result": stem + ".json", "status": d["status"], "feasible": bool(d["feasible"]),
                        "emc_start": emc0, "emc_best": emc1,
                        "emc_change": (emc1 - emc0) / emc0 if emc0 else None,
                        "travel_max_start": _travel_max(d["start_metrics"]), "travel_max": _travel_max(d["metrics"]),
                        "evaluations": d["evaluations"]})
        if group is not None:  # a group's member: its store id and whether the group holds it out
            m = members[len(rows)]
            row.update({"trajectory": m["trajectory"], "held_out": bool(m["held_out"])})
        rows.append(row)
    wall = time.perf_counter() - t0
    summary = {"trajectories": rows, "count": len(rows), "feasible": sum(1 for r in rows if r["feasible"]),
               "errors": sum(1 for r in rows if r["error"]), "simulator": sim.name, "margin": opts.margin,
               "seed": opts.seed, "population": opts.population, "generations": opts.generations,
               "options": opts.to_dict(),
               "executor": ("in-process" if client is None else
                            {"workers": args.workers, "scheduler": args.scheduler}),
               "wall_s": round(wall, 3), "command": args.command_line,
               **({"group": group} if group is not None else {}),
               "units": {"emc_start": "E_MC (dimensionless)", "emc_best": "E_MC (dimensionless)",
                         "emc_change": "fraction of emc_start",
                         "travel_max": "largest travel (run or settling tail) over the axes, fraction of the limit",
                         "travel_max_start": "the same for the start set", "wall_s": "s"}}
    try:
        with open(os.path.join(args.out, "summary.json"), "w", encoding="utf-8") as f:
            f.write(json_line(summary) + "\n")
        with open(os.path.join(args.out, "summary.csv"), "w", encoding="utf-8", newline="") as f:
            w = csv.DictWriter(f, fieldnames=BATCH_COLUMNS)
            w.writeheader()
            for r in rows:
                w.writerow({k: ("" if r[k] is None else r[k]) for k in BATCH_COLUMNS})
    except OSError as e:
        raise UsageError(f"cannot write the summary in {args.out}: {e.strerror}") from None
    print(json_line(summary))  # what summary.json holds, as every command prints one JSON object
    sys.stderr.write(f"optimize-batch: {summary['feasible']}/{len(rows)} feasible, {summary['errors']} errors, "
                     f"{wall:.1f} s; results in {args.out}\n")
    return 0 if summary["feasible"] == len(rows) else 1
