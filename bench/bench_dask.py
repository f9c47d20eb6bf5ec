"""Dask scale-out benchmark (issue 12).  Prints and saves bench/results/dask.json.

* Batch tuning of the sample trajectories (every ``sample_trajectories/*.csv``, each tuned on its
  own with ``mc.optimize`` defaults, seed 0, margin 1): in this process (the yardstick: one
  optimisation at a time, its population in one parallel numba call over both cores) vs a
  LocalCluster of 1 and of 2 worker processes (one task per trajectory).  Throughput
  (trajectories/s) and the overhead per task = (batch wall - the tasks' own wall) / tasks on one
  worker.  The cluster start and warm-up are timed separately and not in the batch wall.
* The task payload: bytes pickled per task (``optimize_many``: trajectory, simulator, start,
  options; ``map_sums``: one chunk's vectors and configs; the member input ``u`` is scattered once).
* Robust tuning of the committed family (8 tuning members, ``mc.optimize`` defaults, seed 0) in
  process vs through ``DaskExecutor`` on the 2-worker cluster (members x population per batch).
* ``DaskExecutor.map_sums`` overhead per task: many one-set tasks on a 1 s input (the kernel's
  work is negligible), and a robust-tuning-sized call (8 members x 40 sets on the Shuttle
  trajectory) against the in-process kernel over the same members, serially.
Repeats: ``REPEATS`` for the batch, 15 for map_sums; min and median (a shared 2-core VM: absolute
times wander 2x, compare the columns of one run).

Run: .venv/bin/python bench/bench_dask.py
"""

from __future__ import annotations

import json
import os
import pickle
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REPEATS = int(os.environ.get("BENCH_REPEATS", "3"))


def _stats(xs: list[float]) -> dict[str, Any]:
    return {"min": min(xs), "median": statistics.median(xs), "all": xs}


def main() -> int:
    import motioncore as mc
    from motioncore import distributed as md
    from motioncore.drive import batch_configs

    sim = mc.load_simulator("vms")
    files = sorted((ROOT / "sample_trajectories").glob("*.csv"))
    trajs = [mc.read_trajectory(f) for f in files]
    out: dict[str, Any] = {"trajectories": [t.name for t in trajs], "samples": [int(t.time.size) for t in trajs],
                           "cpu_count": os.cpu_count(), "repeats": REPEATS}
    opts: dict[str, Any] = {"seed": 0, "margin": 1.0}

    # the yardstick: in process ---------------------------------------------------------------------
    md.optimize_many(trajs[:1], sim, **opts)  # warm: numba cache loaded, threads started
    walls, ref = [], None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        ref = md.optimize_many(trajs, sim, **opts)
        walls.append(time.perf_counter() - t0)
    assert ref is not None
    batch: dict[str, Any] = {"in_process": {"wall_s": _stats(walls),
                                            "throughput_per_s": len(trajs) / min(walls),
                                            "task_wall_s": [round(it.wall_s, 3) for it in ref]}}
    ref_d = [it.result.to_dict() for it in ref]
    for d in ref_d:
        d.pop("wall_s")

    # 1 and 2 workers ---------------------------------------------------------------------------------
    for n in (1, 2):
        t0 = time.perf_counter()
        with md.cluster(workers=n) as client:
            start_s = time.perf_counter() - t0
            md.optimize_many(trajs[:1], sim, client=client, **opts)  # the optimiser's imports on the workers
            walls, task_sums, same = [], [], True
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                items = md.optimize_many(trajs, sim, client=client, **opts)
                walls.append(time.perf_counter() - t0)
                task_sums.append(sum(it.wall_s for it in items))
                for it, r in zip(items, ref_d, strict=True):
                    d = it.result.to_dict()
                    d.pop("wall_s")
                    same = same and d == r
            entry = {"cluster_start_and_warm_s": start_s, "wall_s": _stats(walls),
                     "throughput_per_s": len(trajs) / min(walls),
                     "speedup_vs_in_process": min(batch["in_process"]["wall_s"]["all"]) / min(walls),
                     "tasks_wall_sum_s": _stats(task_sums), "identical_to_in_process": same}
            if n == 1:  # one worker runs the tasks back to back: the rest of the wall is Dask's
                entry["overhead_per_task_s"] = _stats([(w - s) / len(trajs)
                                                       for w, s in zip(walls, task_sums, strict=True)])
            batch[f"workers_{n}"] = entry
            if n == 2:
                out["map_sums"] = _bench_map_sums(client, trajs, sim, batch_configs, md)
                out["robust_family"] = _bench_family(client, sim, md, mc)
    out["batch"] = batch

    # payload ---------------------------------------------------------------------------------------
    start = mc.ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")
    per_traj = {t.name: len(pickle.dumps((t, sim, start, opts), protocol=5)) for t in trajs}
    u = np.ascontiguousarray(trajs[0].resampled(sim.rate_hz).accel)
    vec = np.zeros((20, 12))
    out["payload_bytes"] = {
        "optimize_many_task": per_traj,
        "optimize_many_task_per_sample": {t.name: per_traj[t.name] / t.time.size for t in trajs},
        "map_sums_chunk_20_sets": len(pickle.dumps((vec, batch_configs(sim, 20)), protocol=5)),
        "map_sums_config_record": int(batch_configs(sim, 1).nbytes),
        "map_sums_u_scattered_once": {"name": trajs[0].name, "bytes": int(u.nbytes)},
    }
    text = json.dumps(out, indent=2)
    print(text)
    (ROOT / "bench" / "results").mkdir(exist_ok=True)
    (ROOT / "bench" / "results" / "dask.json").write_text(text + "\n")
    return 0


def _bench_family(client: Any, sim: Any, md: Any, mc: Any) -> dict[str, Any]:
    """Robust tuning of the committed family's tuning members: in process vs DaskExecutor on 2 workers."""
    fam_dir = ROOT / "sample_trajectories" / "families" / "shuttle_approach"
    manifest = json.loads((fam_dir / "family.json").read_text())
    members = [mc.read_trajectory(fam_dir / m["file"]) for m in manifest["members"] if not m["held_out"]]
    ex = md.DaskExecutor(client)
    mc.optimize(members, sim, seed=1, generations=1)  # warm
    mc.optimize(members, sim, seed=1, generations=1, executor=ex)
    local_t, dask_t, same = [], [], True
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        a = mc.optimize(members, sim, seed=0)
        local_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b = mc.optimize(members, sim, seed=0, executor=ex)
        dask_t.append(time.perf_counter() - t0)
        da, db = a.to_dict(), b.to_dict()
        da.pop("wall_s")
        db.pop("wall_s")
        same = same and da == db
    return {"members": len(members), "in_process_s": _stats(local_t), "dask_2_workers_s": _stats(dask_t),
            "speedup": min(local_t) / min(dask_t), "evaluations": a.evaluations, "tasks_run": ex.tasks_run,
            "identical": same, "feasible": b.feasible}


def _bench_map_sums(client: Any, trajs: list[Any], sim: Any, batch_configs: Any, md: Any) -> dict[str, Any]:
    from motioncore.drive import run_sums

    rng = np.random.default_rng(0)
    ex = md.DaskExecutor(client)
    # many tiny tasks: the per-task cost of the executor itself
    tiny_u = np.ascontiguousarray(np.tile(np.array([0, 0, -9.80665, 0, 0, 0.0]), (100, 1)))
    sim_short = sim  # the settling tail rides along in every task (configs' n_tail)
    tiny = [(tiny_u, np.tile([0.75] * 6 + [0.3] * 6, (1, 1)), batch_configs(sim_short, 1)) for _ in range(64)]
    ex.map_sums(tiny)
    t_tiny = []
    for _ in range(15):
        t0 = time.perf_counter()
        ex.map_sums(tiny)
        t_tiny.append((time.perf_counter() - t0) / len(tiny))
    local_tiny = []
    for _ in range(15):
        t0 = time.perf_counter()
        for u, v, c in tiny:
            run_sums(u, v, c)
        local_tiny.append((time.perf_counter() - t0) / len(tiny))
    # robust-tuning sized: 8 members x 40 sets on the Shuttle approach and landing
    shuttle = next(t for t in trajs if t.name.startswith("shuttle_approach"))
    u = np.ascontiguousarray(shuttle.resampled(sim.rate_hz).accel)
    members = []
    for k in range(8):
        uk = np.ascontiguousarray(u * (1.0 + 0.02 * k))  # eight different inputs, each scattered once
        uk[:, 2] = u[:, 2]
        v = np.column_stack([rng.uniform(0.3, 1.0, (40, 6)), rng.uniform(0.1, 2.0, (40, 6))])
        members.append((uk, v, batch_configs(sim, 40)))
    ex.map_sums(members)
    dask_t, local_t = [], []
    for _ in range(15):
        t0 = time.perf_counter()
        got = ex.map_sums(members)
        dask_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = [run_sums(u_, v_, c_) for u_, v_, c_ in members]
        local_t.append(time.perf_counter() - t0)
    same = all(a.tobytes() == b.tobytes() for a, b in zip(got, ref, strict=True))
    steps = u.shape[0] + int(members[0][2]["n_tail"][0])
    return {"tiny_tasks": {"tasks": len(tiny), "per_task_s": _stats(t_tiny),
                           "in_process_per_call_s": _stats(local_tiny)},
            "members_8_x_40": {"dask_2_workers_s": _stats(dask_t), "in_process_s": _stats(local_t),
                               "speedup": min(local_t) / min(dask_t),
                               "chunks_per_member": ex.chunks(40, steps), "cost_s_per_set_step": ex.cost,
                               "identical": same}}


if __name__ == "__main__":
    sys.exit(main())
