"""03 — Robust tuning on the committed family: one flight's optimum versus one set for all flights.

The family ``sample_trajectories/families/shuttle_approach/`` is the Shuttle approach and landing flown
by ten pilots (8 tuning members, 2 held out; ``generate/families.py``).  On the shipped VMS config this
script tunes

* **single** — the optimum of the nominal member alone (``m01_nominal``, margin 1.0), what
  ``motiontune optimize`` does for one flight;
* **single at 85 %** — the paper's rule of thumb: the nominal flight optimised at margin 0.85, so
  that other flights of the task have 15 % of the travel in reserve;
* **robust mean / worst / cvar** — one set tuned on the eight tuning members at margin 1.0
  (``optimize([...], robust=...)``: mean, worst and CVaR at 0.8 of the members' E_MC, travel and
  the settling tail feasible on every member);

then drives every set on all ten members (tuning and held out) with the simulator's 30 s settling
tail on rest input appended, and judges each run against the real limits (margin 1.0): travel use
over the run and the tail, the end offset, feasible or not, E_MC.  It writes docs/robust.md and the
figures to bench/results/robust_example.json.  The numbers are what they are; the text around them
is generated from them.

Run: .venv/bin/python examples/03_robust.py [--out docs/robust.md] [--seed 0] [--quick] [--from-json FILE]
(``--quick``: a tiny search, no polish — for the test of this script, not for reading.)
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

import motioncore as mc
from motioncore.units import AXES

FAMILY = Path("sample_trajectories/families/shuttle_approach")
JUDGE_MARGIN = 1.0   # every run is judged against the real limits


def load_family(root: Path = FAMILY) -> tuple[dict[str, Any], list[mc.Trajectory], list[bool]]:
    man = json.loads((root / "family.json").read_text(encoding="utf-8"))
    trajs = [mc.read_trajectory(root / m["file"]) for m in man["members"]]
    return man, trajs, [bool(m["held_out"]) for m in man["members"]]


def judge(ps: mc.ParameterSet, trajs: list[mc.Trajectory], sim: mc.Simulator) -> list[dict[str, Any]]:
    """Every member driven with ``ps`` (run + settling tail), judged at margin 1.0."""
    rows = []
    for tr in trajs:
        m = mc.evaluate(mc.drive(tr, ps, sim), None, JUDGE_MARGIN)
        run_ax = max(AXES, key=lambda a: m.travel[a])
        tail_ax = max(AXES, key=lambda a: m.travel_tail[a])
        off_ax = max(AXES, key=lambda a: m.final_offset[a])
        rows.append({"member": tr.name, "emc": m.emc, "feasible": m.feasible,
                     "travel": m.travel[run_ax], "travel_axis": run_ax,
                     "travel_tail": m.travel_tail[tail_ax], "travel_tail_axis": tail_ax,
                     "final_offset": m.final_offset[off_ax], "final_offset_axis": off_ax,
                     "violations": list(m.violations)})
    return rows


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/robust.md")
    ap.add_argument("--json", default="bench/results/robust_example.json")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="a tiny search (population 8, 2 generations, no polish)")
    ap.add_argument("--from-json", default=None, metavar="JSON",
                    help="only re-render the page from figures this script saved before (no optimisation)")
    a = ap.parse_args(argv)
    if a.from_json:
        saved: dict[str, Any] = json.loads(Path(a.from_json).read_text(encoding="utf-8"))
        Path(a.out).write_text(render(saved), encoding="utf-8")
        return saved
    search: dict[str, Any] = {"population": 8, "generations": 2, "polish": False} if a.quick else {}
    sim = mc.load_simulator("vms")
    man, trajs, held = load_family()
    tune = [t for t, h in zip(trajs, held, strict=True) if not h]
    nominal = trajs[0]
    assert nominal.name == "m01_nominal"
    cases: list[tuple[str, str, Any, dict[str, Any]]] = [
        ("single", "m01_nominal, margin 1.0", nominal, {"margin": 1.0}),
        ("single at 85 %", "m01_nominal, margin 0.85", nominal, {"margin": 0.85}),
        ("robust mean", "8 tuning members, margin 1.0", tune, {"margin": 1.0, "robust": "mean"}),
        ("robust worst", "8 tuning members, margin 1.0", tune, {"margin": 1.0, "robust": "worst"}),
        ("robust cvar 0.8", "8 tuning members, margin 1.0", tune, {"margin": 1.0, "robust": "cvar", "cvar_level": 0.8}),
    ]
    results: list[dict[str, Any]] = []
    for label, tuned_on, target, kw in cases:
        t0 = time.perf_counter()
        r = mc.optimize(target, sim, seed=a.seed, command="examples/03_robust.py", **kw, **search)
        wall = time.perf_counter() - t0
        rows = judge(r.params, trajs, sim)
        for row, h in zip(rows, held, strict=True):
            row["held_out"] = h
        results.append({"set": label, "tuned_on": tuned_on, "status": r.status, "feasible_as_tuned": r.feasible,
                        "objective": r.metrics.emc, "evaluations": r.evaluations, "wall_s": wall,
                        "params": r.params.to_dict(), "members": rows})
        print(f"{label}: {r.status}, objective {r.metrics.emc:.4f}, {r.evaluations} evaluations, {wall:.1f} s",
              flush=True)
    data = {"family": man["name"], "simulator": sim.name, "seed": a.seed, "quick": a.quick,
            "settling_tail_s": sim.settling_tail_s, "judge_margin": JUDGE_MARGIN, "results": results,
            "machine": f"{platform.machine()}, python {platform.python_version()}"}
    Path(a.out).write_text(render(data), encoding="utf-8")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return data


def _summary(res: dict[str, Any]) -> dict[str, Any]:
    rows = res["members"]
    tune = [r for r in rows if not r["held_out"]]
    held = [r for r in rows if r["held_out"]]
    return {"nominal": rows[0]["emc"], "tune_mean": float(np.mean([r["emc"] for r in tune])),
            "tune_worst": max(r["emc"] for r in tune), "held_mean": float(np.mean([r["emc"] for r in held])),
            "feas_tune": sum(r["feasible"] for r in tune), "n_tune": len(tune),
            "feas_held": sum(r["feasible"] for r in held), "n_held": len(held),
            "travel": max(max(r["travel"], r["travel_tail"]) for r in rows)}


def _breaks(rows: list[dict[str, Any]]) -> str:
    """'end offset pitch x9, travel heave x2' from the members' violation lines."""
    count: dict[str, int] = {}
    for r in rows:
        for v in r["violations"]:
            axis = v.split(":")[0]
            what = ("settling-tail travel" if "settling-tail" in v else "end offset" if "from neutral" in v
                    else "travel" if "travel" in v else v.split(":")[1].strip())
            key = f"{what} {axis}"
            count[key] = count.get(key, 0) + 1
    if not count:
        return "nothing: feasible on every member"
    return ", ".join(f"{k} ×{n}" for k, n in sorted(count.items(), key=lambda t: (-t[1], t[0])))


def _held_out_note(res: dict[str, Any]) -> list[str]:
    """Where the held-out members sit in the family's spread, and what they need, from the figures."""
    man = json.loads((FAMILY / "family.json").read_text(encoding="utf-8"))
    g = {m["name"]: m["solved"]["gamma_end_pullup_deg"] for m in man["members"]}
    tune_g = [g[m["name"]] for m in man["members"] if not m["held_out"]]
    held = [m["name"] for m in man["members"] if m["held_out"]]
    out = ["## The held-out members", "",
           "The pull-up's end angle (solved per member so that the main gear touches at 75 s; it sets the "
           f"transition to the inner glide slope) spans {min(tune_g):.2f} to {max(tune_g):.2f} deg over the tuning "
           "members; the held-out members' are " + " and ".join(f"{g[n]:.2f} deg ({n})" for n in held)
           + ". Largest travel use (run and tail, any axis):", ""]
    for k, v in res.items():
        tune = max(max(r["travel"], r["travel_tail"]) for r in v["members"] if not r["held_out"])
        hold = max(max(r["travel"], r["travel_tail"]) for r in v["members"] if r["held_out"])
        out.append(f"- {k}: tuning members {tune:.3f}, held-out members {hold:.3f}")
    return out + [""]


def _cost_note() -> list[str]:
    """The measured cost, from bench/bench_robust.py's saved figures (when they exist)."""
    p = Path("bench/results/robust.json")
    if not p.exists():
        return []
    b = json.loads(p.read_text(encoding="utf-8"))
    r, y = b["robust_run"], b["single_run_yardstick"]
    return ["## What it costs in time", "",
            f"`bench/bench_robust.py` (saved in bench/results/robust.json): robust `{b['robust']}` over the "
            f"{b['members']} tuning members takes {r['wall_s_min']:.1f} s (min; median {r['wall_s_median']:.1f} s, "
            f"{b['repeats']} repeats) against {y['wall_s_min']:.1f} s (median {y['wall_s_median']:.1f} s) for the "
            f"nominal flight alone in the same process: {b['ratio_wall_median']:.2f} x, for "
            f"{b['ratio_evaluations']:.2f} x the drive runs ({r['evaluations']} vs {y['evaluations']}). The batch "
            f"kernel is {100 * b['kernel_share']:.1f} % of the time, at the same throughput per simulated step "
            f"({r['kernel_steps_per_s_median'] / 1e6:.2f} vs {y['kernel_steps_per_s_median'] / 1e6:.2f} million steps/s "
            f"on {b['machine'].split('numba threads ')[-1]} threads): the family costs members x the work, nothing "
            f"more. The issue's target of {b['target_s']:g} s is missed by {b['over_target_factor']:.1f} x on this "
            "machine (2 shared cores, both already busy in the kernel); with more cores, spreading the members over "
            "workers (`executor=`, e.g. a Dask executor) can divide the time without changing the search — not "
            "measured here.", ""]


def render(data: dict[str, Any]) -> str:
    res = {r["set"]: r for r in data["results"]}
    s = {k: _summary(v) for k, v in res.items()}
    L = ["# Robust tuning over a family of flights", "",
         "Generated by `.venv/bin/python examples/03_robust.py" + (" --quick" if data["quick"] else "")
         + f" --seed {data['seed']}` — do not edit by hand. Figures also in `bench/results/robust_example.json`.", ""]
    if data["quick"]:
        L += ["**Quick mode** (a tiny search, for the test of the script): the numbers below are not optimised.", ""]
    L += ["## What robust tuning is", "",
          "`motioncore.optimize(trajs, sim, robust=..., cvar_level=..., member_weights=...)` with a *sequence* of",
          "trajectories (a family: the same task flown differently) tunes **one** parameter set for all of them:",
          "",
          "- objective: `mean` — the weighted mean of the members' E_MC (weights default equal); `worst` — the",
          "  largest; `cvar` — the conditional value at risk at level α (default 0.8): the weighted mean of the",
          "  worst 1 − α share of the members' weight, the boundary member counted with the part of its weight",
          "  inside the share (with 8 equal members and α = 0.8: (worst + 0.6 × second worst) / 1.6).",
          "  mean ≤ cvar ≤ worst always;",
          "- constraints: travel over the run and the settling tail and the end offset (or, for a hexapod, the",
          "  leg stroke, rate and acceleration) on **every** member, whatever its weight — the constraint vector is",
          "  the elementwise max over the members, with the same names as for one trajectory;",
          "- the per-axis rule \"no axis worse than the start set\" compares the members' weighted **mean RMS per",
          "  axis** with the start set's (on by default when the start set is feasible on every member);",
          "- the result carries `members` (per member: name, E_MC, RMS, travel, settling-tail travel, end offset,",
          "  feasible, violations, weight) and `robust` (mode, level, combined objective); `metrics` is the members'",
          "  envelope (E_MC = the combined objective, RMS the weighted mean, travel the max over the members);",
          "- every batch of candidates is one kernel task per member through an executor",
          "  (`motioncore.drive.SumsExecutor`: `map_sums(tasks)`); the default runs them in this process, member",
          "  after member, each population in one parallel numba call; a Dask executor spreads them over workers;",
          "- one trajectory gives exactly the result it gave before (bit for bit; `tests/test_robust.py`).",
          "- the `perceived` objective on a family loops over the members in this process (K × the cost of one",
          "  flight, about 3 × per candidate already); it does not go through the executor.", "",
          "CLI: `motiontune optimize A.csv B.csv ... [--robust mean|worst|cvar] [--cvar-level 0.8] --out best.json`",
          "prints the usual JSON plus `members` (RMS in the CLI's `--units`).", "",
          "## The experiment", "",
          f"Family `{data['family']}` (sample_trajectories/README.md): 8 tuning members, 2 held out. Simulator "
          f"`{data['simulator']}`. Every set below is driven on all ten members with the simulator's "
          f"{data['settling_tail_s']:g} s settling tail on rest input appended to each run, and judged against the "
          "real limits (margin 1.0): travel = max |position| / limit over the run, tail = the same over the rest "
          "tail, end = |position| / limit at the end of the tail (tolerance 5 %).", "",
          "| set | tuned on | E_MC nominal | mean E_MC, 8 tuning | worst E_MC, 8 tuning | mean E_MC, 2 held out "
          "| feasible (tuning) | feasible (held out) | max travel use | evaluations | wall s |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, v in res.items():
        q = s[k]
        L.append(f"| {k} | {v['tuned_on']} | {q['nominal']:.3f} | {q['tune_mean']:.3f} | {q['tune_worst']:.3f} | "
                 f"{q['held_mean']:.3f} | {q['feas_tune']}/{q['n_tune']} | {q['feas_held']}/{q['n_held']} | "
                 f"{q['travel']:.3f} | {v['evaluations']} | {v['wall_s']:.1f} |")
    single, rmean = s["single"], s["robust mean"]
    cost_nom = 100 * (rmean["nominal"] / single["nominal"] - 1)
    L += ["", "## What robustness costs", "",
          f"On the nominal flight the robust-mean set's E_MC is {rmean['nominal']:.3f} against the single-flight "
          f"optimum's {single['nominal']:.3f}: {cost_nom:+.1f} %. Over the eight tuning members the mean E_MC is "
          f"{rmean['tune_mean']:.3f} (robust mean) against {single['tune_mean']:.3f} (single) — but the single "
          f"optimum is feasible on {single['feas_tune']} of 8 tuning members and {single['feas_held']} of 2 held out, "
          f"the robust-mean set on {rmean['feas_tune']} of 8 and {rmean['feas_held']} of 2.", ""]
    for k in ("robust worst", "robust cvar 0.8"):
        q = s[k]
        L.append(f"- {k}: nominal E_MC {q['nominal']:.3f} ({100 * (q['nominal'] / single['nominal'] - 1):+.1f} % vs "
                 f"single), worst tuning member {q['tune_worst']:.3f} (robust mean: {rmean['tune_worst']:.3f}), "
                 f"feasible {q['feas_tune']}/8 and {q['feas_held']}/2.")
    p85 = s["single at 85 %"]
    L += ["", "## The paper's 85 % rule", "",
          "Bilimoria & Reardon tune one flight at 85 % of the travel so that other flights keep a reserve. Here the "
          f"nominal flight optimised at margin 0.85 has E_MC {p85['nominal']:.3f} on it "
          f"({100 * (p85['nominal'] / single['nominal'] - 1):+.1f} % vs the margin-1.0 optimum) and, judged at the "
          f"real limits, is feasible on {p85['feas_tune']} of 8 tuning members and {p85['feas_held']} of 2 held-out "
          f"members (max travel use {p85['travel']:.3f}). The robust-mean set, tuned at margin 1.0 on the tuning "
          f"members, has nominal E_MC {rmean['nominal']:.3f} and is feasible on {rmean['feas_held']} of 2 held out.",
          ""]
    L += ["## Per member", "",
          "travel / tail / end: the largest axis, as a fraction of its limit. ✗ = infeasible at margin 1.0 "
          "(first violation shown).", ""]
    for k, v in res.items():
        L += [f"### {k} ({v['tuned_on']}; {v['status']})", "",
              "| member | held out | E_MC | travel | tail | end | feasible |", "|---|---|---|---|---|---|---|"]
        for r in v["members"]:
            ok = "yes" if r["feasible"] else "✗ " + (r["violations"][0] if r["violations"] else "")
            L.append(f"| {r['member']} | {'yes' if r['held_out'] else ''} | {r['emc']:.3f} | "
                     f"{r['travel']:.3f} {r['travel_axis']} | {r['travel_tail']:.3f} {r['travel_tail_axis']} | "
                     f"{r['final_offset']:.3f} {r['final_offset_axis']} | {ok} |")
        L.append("")
    L += _held_out_note(res)
    L += _cost_note()
    L += ["## What breaks", "",
          "Per set, the violated constraints over all ten members (a member can break several):", ""]
    for k, v in res.items():
        L.append(f"- {k}: {_breaks(v['members'])}")
    L += ["", "The members differ in inputs a motion engineer does not control (when and how hard the pilot pulls "
          "up, flares, touches down; the air). Two held-out members are a small sample: they say whether a set "
          "carries to flights it was not tuned on in these two cases, not in general.", "",
          f"Machine: {data['machine']}; times are wall seconds on a shared 2-core machine (see bench/bench_robust.py "
          "for the measured cost).", ""]
    return "\n".join(L)


if __name__ == "__main__":
    main()
