"""The issue-21 'Done when' matrix: the default optimisation (keep_cues on, the convergence criterion,
the multi-start polish) of the Shuttle at margins 0.85 and 1.0, of every shipped sample, and of a
manoeuvre with a manual start (G 0.5, Omega 1 rad/s everywhere), each with seeds 0, 1 and 2.

Per case it records, per seed, E_MC, status, how the DE stopped, cues_lost and the least K / K_start,
the parameters at a search bound, the largest travel use over the run and the tail, the end-of-tail
offset, whether keep_cues was relaxed (a start that overruns travel so far that no set keeps every
cue), evaluations and the cut-off's saved share; then the seed spread (max - min) / min of E_MC.
Checks (issue 21): every seed converged, keeps every cue (K >= 1/2 K_start) unless the rule had to be
relaxed (then said), spread <= 0.5 %.  Saves bench/results/seed_matrix.json and seed_matrix.md.

Run: .venv/bin/python bench/bench_seed_matrix.py [--seeds 0 1 2] [--only shuttle]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
SAMPLES = ROOT / "sample_trajectories"
SPREAD_TARGET = 0.005


def manoeuvre() -> Any:
    """A 60 s manoeuvre on every axis (SI): a surge acceleration and deceleration, a roll doublet into
    a turn and out (sway from it), a pitch pull-up with its heave, a yaw kick; smooth shapes."""
    import motioncore as mc

    t = np.arange(0.0, 60.0 + 1e-9, 0.01)
    a = np.zeros((t.size, 6))

    def bump(t0: float, w: float) -> np.ndarray:
        return np.exp(-0.5 * ((t - t0) / w) ** 2)

    def doublet(t0: float, w: float) -> np.ndarray:
        return -(t - t0) / w * np.exp(0.5 - 0.5 * ((t - t0) / w) ** 2)

    a[:, 0] = 2.0 * (0.5 * (np.tanh((t - 5.0) / 1.5) - np.tanh((t - 22.0) / 1.5)))  # +0.2 g, 5-22 s
    a[:, 3] = 0.35 * doublet(12.0, 0.8) - 0.35 * doublet(30.0, 0.8)                    # roll in, roll out
    a[:, 1] = 1.2 * (0.5 * (np.tanh((t - 12.0) / 1.0) - np.tanh((t - 30.0) / 1.0)))  # sway in the turn
    a[:, 4] = 0.25 * doublet(40.0, 1.0)                                                # pitch pull-up
    a[:, 2] = -mc.G0 - 3.0 * bump(41.0, 1.5)                                           # its heave (0.3 g)
    a[:, 5] = 0.2 * doublet(50.0, 0.7)                                                 # yaw kick
    return mc.Trajectory(t, a, "manoeuvre_60s")


def cases() -> list[dict[str, Any]]:
    import motioncore as mc

    std = mc.load_parameter_set(str(SAMPLES / "shuttle_standard.json"))
    shuttle = mc.read_trajectory(str(SAMPLES / "shuttle_approach_landing.csv"))
    out: list[dict[str, Any]] = [
        {"name": "shuttle m0.85 (standard start)", "traj": shuttle, "start": std, "margin": 0.85},
        {"name": "shuttle m1.0 (standard start)", "traj": shuttle, "start": std, "margin": 1.0},
    ]
    for p in sorted(SAMPLES.glob("*.csv")):
        if p.name == "shuttle_approach_landing.csv":
            continue
        out.append({"name": f"{p.stem} m1.0 (default start)", "traj": mc.read_trajectory(str(p)), "start": None,
                    "margin": 1.0})
    out.append({"name": "manoeuvre_60s m1.0 (manual start G 0.5, Omega 1)", "traj": manoeuvre(),
                "start": mc.ParameterSet.uniform(0.5, 1.0, name="manual"), "margin": 1.0})
    return out


def run_one(case: dict[str, Any], seed: int) -> dict[str, Any]:
    import motioncore as mc

    sim = mc.load_simulator("vms")
    t0 = time.perf_counter()
    r = mc.optimize(case["traj"], sim, start=case["start"], margin=case["margin"], seed=seed)
    wall = time.perf_counter() - t0
    kc = r.rules["keep_cues"]
    m = r.metrics
    return {"seed": seed, "emc": m.emc, "start_emc": r.start_metrics.emc, "feasible": r.feasible,
            "start_feasible": r.start_metrics.feasible, "status": r.status,
            "global_stop": r.convergence.get("global_stop"), "generations": r.convergence.get("generations"),
            "cues_lost": list(r.cues_lost), "relaxed": bool(kc.get("relaxed", False)),
            "k_ratio_min": min(c["k_ratio"] for c in r.cues.values()),
            "k_ratio": {a: c["k_ratio"] for a, c in r.cues.items()},
            "sinacori": {a: {"k": c["k"], "p_deg": c["p_deg"], "class": c["class"]} for a, c in r.cues.items()},
            "at_bounds": list(r.at_bounds), "travel_max": max(m.travel.values()),
            "travel_tail_max": max(m.travel_tail.values()),
            "final_offset_max": max(m.final_offset.values()),
            "evaluations": r.evaluations, "cut_saved": r.convergence.get("cut_off", {}).get("saved"),
            "wall_s": wall, "message": r.message, "params": r.params.to_dict(),
            "history": [[h["iteration"], h["evaluations"], h["best_emc"]] for h in r.history]}


def main() -> None:
    from runinfo import loadavg, run_info

    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--only", default=None, help="only the cases whose name contains this")
    ap.add_argument("--skip", default=None, help="leave out the cases whose name contains this")
    ap.add_argument("--merge", default=None, help="a JSON of an earlier run whose rows go first (e.g. with --only)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "seed_matrix.json"))
    a = ap.parse_args()
    load0 = loadavg()
    import motioncore as mc

    mc.optimize(manoeuvre(), mc.load_simulator("vms"), seed=99, generations=1)  # warm-up (numba cache)
    rows = []
    for case in cases():
        if (a.only and a.only not in case["name"]) or (a.skip and a.skip in case["name"]):
            continue
        runs = [run_one(case, s) for s in a.seeds]
        emcs = [r["emc"] for r in runs if r["feasible"]]
        spread = (max(emcs) - min(emcs)) / min(emcs) if len(emcs) == len(runs) else None
        keeps = all(r["relaxed"] or not r["cues_lost"] for r in runs)
        row = {"case": case["name"], "margin": case["margin"], "runs": runs, "spread": spread,
               "all_converged": all(r["status"] == "converged" for r in runs), "cues_kept": keeps,
               "any_relaxed": any(r["relaxed"] for r in runs),
               "ok": bool(spread is not None and spread <= SPREAD_TARGET and keeps
                          and all(r["status"] == "converged" for r in runs))}
        rows.append(row)
        emc_txt = " ".join(f"{r['emc']:.4f}" for r in runs)
        spread_txt = "-" if spread is None else f"{100 * spread:.3f} %"
        print(f"{row['case']:<55} E_MC {emc_txt}  spread {spread_txt}  "
              f"{'/'.join(r['status'] for r in runs)}  cues_lost {[r['cues_lost'] for r in runs]}  "
              f"relaxed {row['any_relaxed']}  {'OK' if row['ok'] else 'NOT OK'}", flush=True)
    if a.merge:
        rows = json.loads(Path(a.merge).read_text(encoding="utf-8"))["rows"] + rows
    res = {"seeds": a.seeds, "spread_target": SPREAD_TARGET, "rows": rows, "run": run_info(ROOT, load0)}
    out = Path(a.out)
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    lines = ["| case | E_MC per seed | spread | status | least K/K_start | cues lost | relaxed | at bounds (seed 0) "
             "| travel max | ok |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        runs = r["runs"]
        emc_txt = ", ".join(f"{x['emc']:.4f}" for x in runs)
        spread_txt = "-" if r["spread"] is None else f"{100 * r['spread']:.3f} %"
        status_txt = ", ".join(sorted({x["status"] for x in runs}))
        stop_txt = ", ".join(sorted({str(x["global_stop"]) for x in runs}))
        lost_txt = ", ".join(sorted({a for x in runs for a in x["cues_lost"]})) or "-"
        lines.append(
            f"| {r['case']} | {emc_txt} | {spread_txt} | {status_txt} ({stop_txt}) | "
            f"{min(x['k_ratio_min'] for x in runs):.3f} | {lost_txt} | {'yes' if r['any_relaxed'] else 'no'} | "
            f"{', '.join(runs[0]['at_bounds']) or '-'} | {max(x['travel_max'] for x in runs):.3f} | "
            f"{'yes' if r['ok'] else 'NO'} |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
