"""Global stage: the hand-written JADE-style DE against scipy's differential_evolution (issue: the optimiser).

Prints a table and saves bench/results/de_compare.json.

For each trajectory and seed, at margin 1.0 on the ``vms`` simulator with tilt tuning on (d = 16):

* ``hand``   — ``motioncore.optimize.optimize(..., polish=False, no_worse=False)``: the global stage
  alone (40 members, up to 60 generations, early stop when the population collapses);
* ``scipy``  — ``scipy.optimize.differential_evolution`` on the same :class:`Problem`, ``vectorized=True``,
  ``updating="deferred"``, ``polish=False``, defaults otherwise (best1bin, mutation (0.5, 1), recombination
  0.7); 40 members (an ``init`` array of a 40-point Latin hypercube, since scipy's ``popsize`` is an integer
  multiple of d = 16), ``x0`` = the start set, ``maxiter`` = 60 (40 + 60 x 40 = 2440 drives, the
  hand-written run's budget), ``tol = 0`` so it spends the whole budget; the constraints as one
  vectorised ``NonlinearConstraint(fun, -inf, 0)``.  Each population is driven in ONE ``prob.evaluate``
  call: the constraint (called first, on every trial) and the objective (called on the feasible trials
  only) share a cache of evaluated rows, so nothing is driven twice (checked: evaluations == unique rows);
* ``scipy_seeded`` — the same, but the first three members of ``init`` are the hand-written run's three
  seeds (start set, paper set G 0.75 / Omega 0.3, conservative G 0.3 / Omega 1.5, with the start's tilt),
  to separate the algorithm from the seeding.

Every result is re-driven at full resolution and evaluated (as ``optimize`` does); ``emc`` is that run's
E_MC and ``feasible`` its answer (scipy: and max constraint of the batch re-evaluation <= 0).  Wall time
includes building the Problem and the final re-drive, not numba compilation (warm-up first).  ``drive_s``
is the time spent inside ``Problem.evaluate``; ``overhead_s`` = wall - drive (the optimiser's own cost).

Run: .venv/bin/python bench/bench_de_compare.py   (about 1 minute on 2 cores; ``--seeds 10 --out F`` for more)
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import scipy  # noqa: E402
from scipy.optimize import NonlinearConstraint, differential_evolution  # noqa: E402
from scipy.stats import qmc  # noqa: E402

import motioncore as mc  # noqa: E402
from motioncore.optimize import Bounds, Problem, optimize  # noqa: E402

TRAJECTORIES: list[tuple[str, str | None]] = [
    ("shuttle_approach_landing", "shuttle_standard.json"),
    ("double_pulse_surge", None),
    ("c172_roll_rudder", None),
    ("b737_crosswind_takeoff", None),
]
SEEDS: tuple[int, ...] = (0, 1, 2)
POPULATION = 40
GENERATIONS = 60
MARGIN = 1.0
BUDGET = POPULATION * (GENERATIONS + 1)
METHODS = ("hand", "scipy", "scipy_seeded")
FRACTIONS = (0.25, 0.5, 1.0)

# --- time spent inside Problem.evaluate (wrapped at runtime, nothing edited) ------------------------
_EVAL = {"s": 0.0, "calls": 0}
_orig_evaluate = Problem.evaluate


def _timed_evaluate(self: Problem, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t0 = time.perf_counter()
    try:
        return _orig_evaluate(self, z)
    finally:
        _EVAL["s"] += time.perf_counter() - t0
        _EVAL["calls"] += 1


Problem.evaluate = _timed_evaluate  # type: ignore[method-assign]


def _reset_eval() -> None:
    _EVAL["s"], _EVAL["calls"] = 0.0, 0


def load(name: str, start_file: str | None) -> tuple[mc.Trajectory, mc.ParameterSet]:
    traj = mc.read_trajectory(ROOT / "sample_trajectories" / f"{name}.csv")
    if start_file is None:
        start = mc.ParameterSet.uniform(0.75, 0.3, name="paper-illustrative")
    else:
        start = mc.load_parameter_set(ROOT / "sample_trajectories" / start_file)
    return traj, start


# --- (a) the hand-written global stage --------------------------------------------------------------
def run_hand(traj: mc.Trajectory, sim: mc.Simulator, start: mc.ParameterSet, seed: int,
             generations: int = GENERATIONS) -> dict[str, Any]:
    _reset_eval()
    t0 = time.perf_counter()
    r = optimize(traj, sim, start=start, margin=MARGIN, seed=seed, population=POPULATION,
                 generations=generations, polish=False, no_worse=False)
    wall = time.perf_counter() - t0
    trace = []
    for h in r.history:
        ok = math.isfinite(h["worst_constraint"]) and h["worst_constraint"] <= 0
        trace.append([int(h["evaluations"]), float(h["best_emc"]) if ok else None])
    return {"emc": float(r.metrics.emc) if r.feasible else None, "emc_unconfirmed": float(r.metrics.emc),
            "emc_batch": trace[-1][1] if trace else None, "feasible": bool(r.feasible),
            "evaluations": int(r.evaluations), "evaluate_calls": _EVAL["calls"], "iterations": int(r.iterations),
            "wall_s": wall, "drive_s": _EVAL["s"], "overhead_s": wall - _EVAL["s"], "status": r.status,
            "trace": trace}


# --- (b) scipy's differential_evolution on the same Problem ----------------------------------------
class BatchCache:
    """Objective and constraint of scipy's DE from one prob.evaluate call per population.

    scipy passes the members as columns, (P, S) (S may be 0), or a single (P,) vector (shape probe,
    final check).  Rows not seen yet are driven together in one call; every evaluated row is kept, so the
    objective of the feasible trials (asked after their constraints) never drives again.
    """

    def __init__(self, prob: Problem):
        self.prob = prob
        self.rows: dict[bytes, tuple[float, np.ndarray]] = {}
        self.calls = 0
        self.best = math.inf
        self.trace: list[list[Any]] = []

    def _lookup(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.ascontiguousarray(np.atleast_2d(x.T) if x.ndim == 2 else x[None, :], dtype=np.float64)  # (S, P)
        keys = [r.tobytes() for r in z]
        missing = [i for i, k in enumerate(keys) if k not in self.rows]
        if missing:
            # unique missing rows, one batch
            seen: dict[bytes, int] = {}
            for i in missing:
                seen.setdefault(keys[i], i)
            idx = list(seen.values())
            f, c = self.prob.evaluate(z[idx])
            self.calls += 1
            for j, i in enumerate(idx):
                self.rows[keys[i]] = (float(f[j]), c[j].copy())
            ok = np.max(c, axis=1) <= 0
            if np.any(ok):
                self.best = min(self.best, float(np.min(f[ok])))
            self.trace.append([self.prob.evaluations, self.best if math.isfinite(self.best) else None])
        k = len(self.prob.constraint_names)
        fs = np.array([self.rows[kk][0] for kk in keys], dtype=np.float64)
        cs = np.array([self.rows[kk][1] for kk in keys], dtype=np.float64).reshape(len(keys), k)
        return fs, cs

    def objective(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 2 and x.shape[1] == 0:
            return np.empty(0)
        f, _ = self._lookup(x)
        return f if x.ndim == 2 else f[:1]

    def constraint(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 2 and x.shape[1] == 0:
            return np.empty((len(self.prob.constraint_names), 0))
        _, c = self._lookup(x)
        return c.T if x.ndim == 2 else c[0]    # (M, S) or (M,)


def hand_seeds(prob: Problem, start: mc.ParameterSet) -> np.ndarray:
    """The hand-written run's three seeded members (as in optimize._global)."""
    z_start = prob.to_normalised(prob.physical_of(start))[0]
    seeds = [z_start]
    for gw in ((0.75, 0.3), (0.3, 1.5)):
        z = z_start.copy()
        z[:12] = prob.to_normalised(prob.physical_of(mc.ParameterSet.uniform(*gw)))[0][:12]
        seeds.append(z)
    return np.array(seeds)


def run_scipy(traj: mc.Trajectory, sim: mc.Simulator, start: mc.ParameterSet, seed: int, seeded: bool,
              maxiter: int = GENERATIONS) -> dict[str, Any]:
    _reset_eval()
    t0 = time.perf_counter()
    w = mc.parse_weights(None)
    prob = Problem(traj, sim, w, MARGIN, Bounds(), True, False, None)
    d = prob.dim
    x0 = prob.to_normalised(prob.physical_of(start))[0]
    init = qmc.LatinHypercube(d=d, rng=np.random.default_rng([seed, 7])).random(POPULATION)
    if seeded:
        init[:3] = hand_seeds(prob, start)
    cache = BatchCache(prob)
    nlc = NonlinearConstraint(cache.constraint, -np.inf, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = differential_evolution(cache.objective, [(0.0, 1.0)] * d, maxiter=maxiter, init=init, x0=x0,
                                     tol=0.0, atol=0.0, polish=False, updating="deferred", vectorized=True,
                                     constraints=nlc, rng=seed)
    search_evals = prob.evaluations
    unique_rows = len(cache.rows)
    # confirm: re-evaluate res.x in the batch path, then the full drive as optimize() does
    zx = np.clip(np.asarray(res.x, dtype=np.float64), 0.0, 1.0)
    f_b, c_b = _orig_evaluate(prob, zx[None, :])
    max_c = float(np.max(c_b[0]))
    params = prob.params_of(zx, name="scipy-de", notes=f"scipy differential_evolution seed {seed}")
    final = mc.evaluate(mc.drive(traj, params, sim), w, MARGIN)
    wall = time.perf_counter() - t0
    feasible = bool(max_c <= 0 and final.feasible)
    return {"emc": float(final.emc) if feasible else None, "emc_unconfirmed": float(final.emc),
            "emc_batch": float(f_b[0]), "max_constraint": max_c, "feasible": feasible,
            "evaluations": search_evals, "unique_rows": unique_rows, "evaluate_calls": cache.calls,
            "iterations": int(res.nit), "nfev_batches": int(res.nfev), "wall_s": wall, "drive_s": _EVAL["s"],
            "overhead_s": wall - _EVAL["s"], "status": str(res.message), "trace": cache.trace}


# --- summaries ----------------------------------------------------------------------------------------
def best_at(trace: list[list[Any]], evals: float) -> float | None:
    """Best feasible E_MC reached by ``evals`` drives (None if none feasible yet)."""
    v = None
    for e, b in trace:
        if e <= evals + 1e-9:
            v = b if b is not None else v
    return v


def _med(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return statistics.median(xs) if xs else None


def _wilcoxon(ratios: list[float]) -> float | None:
    """Two-sided Wilcoxon signed-rank p-value of log(scipy / hand) against 0 (paired by seed)."""
    if len(ratios) < 6:
        return None
    from scipy.stats import wilcoxon

    return float(wilcoxon(np.log(ratios)).pvalue)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"per_trajectory": {}, "overall": {}}
    all_ratio: dict[str, list[float]] = {m: [] for m in METHODS[1:]}
    all_wall: dict[str, list[float]] = {m: [] for m in METHODS[1:]}
    all_frac: dict[str, dict[str, list[float]]] = {m: {str(f): [] for f in FRACTIONS} for m in METHODS[1:]}
    for name, _ in TRAJECTORIES:
        by = {(r["method"], r["seed"]): r for r in rows if r["trajectory"] == name}
        t: dict[str, Any] = {}
        for m in METHODS:
            rs = [by[(m, s)] for s in SEEDS if (m, s) in by]
            t[m] = {"median_emc": _med([r["emc"] for r in rs]), "median_wall_s": _med([r["wall_s"] for r in rs]),
                    "median_overhead_s": _med([r["overhead_s"] for r in rs]),
                    "median_evaluations": _med([r["evaluations"] for r in rs]),
                    "feasible": f"{sum(r['feasible'] for r in rs)}/{len(rs)}"}
        for m in METHODS[1:]:
            ratios, walls = [], []
            fr: dict[str, list[float]] = {str(f): [] for f in FRACTIONS}
            for s in SEEDS:
                h, o = by.get(("hand", s)), by.get((m, s))
                if h is None or o is None:
                    continue
                if h["emc"] is not None and o["emc"] is not None:
                    ratios.append(o["emc"] / h["emc"])
                walls.append(o["wall_s"] / h["wall_s"])
                for f in FRACTIONS:
                    bh, bo = best_at(h["trace"], f * BUDGET), best_at(o["trace"], f * BUDGET)
                    if bh is not None and bo is not None:
                        fr[str(f)].append(bo / bh)
            t[f"{m}_over_hand"] = {"median_emc_ratio": _med(ratios), "emc_ratios": ratios,
                                   "median_wall_ratio": _med(walls),
                                   "median_batch_emc_ratio_at_budget_fraction": {k: _med(v) for k, v in fr.items()}}
            all_ratio[m] += ratios
            all_wall[m] += walls
            for k, v in fr.items():
                all_frac[m][k] += v
        out["per_trajectory"][name] = t
    for m in METHODS[1:]:
        rr = all_ratio[m]
        out["overall"][f"{m}_over_hand"] = {
            "median_emc_ratio": _med(rr), "geomean_emc_ratio": math.exp(statistics.fmean(map(math.log, rr))) if rr else None,
            "worst_emc_ratio": max(rr) if rr else None, "best_emc_ratio": min(rr) if rr else None,
            "runs_scipy_better": sum(r < 1 for r in rr), "runs": len(rr),
            "wilcoxon_p_two_sided": _wilcoxon(rr),
            "median_wall_ratio": _med(all_wall[m]),
            "median_batch_emc_ratio_at_budget_fraction": {k: _med(v) for k, v in all_frac[m].items()}}
    return out


def tree_digest() -> str:
    """sha256 over motioncore/**/*.py and the sample trajectories: detects the tree changing mid-run."""
    import hashlib

    h = hashlib.sha256()
    files = sorted((ROOT / "motioncore").rglob("*.py")) + sorted((ROOT / "sample_trajectories").glob("*.*"))
    for f in files:
        h.update(str(f.relative_to(ROOT)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def main() -> None:
    global SEEDS
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=len(SEEDS), help="seeds 0..N-1 (default 3)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "de_compare.json")
    args = ap.parse_args()
    SEEDS = tuple(range(args.seeds))
    digest_start = tree_digest()
    sim = mc.load_simulator("vms")
    data = {name: load(name, sf) for name, sf in TRAJECTORIES}
    # warm-up: numba kernels (cache load / compile), thread pool, scipy imports, on every trajectory
    t0 = time.perf_counter()
    for traj, start in data.values():
        run_hand(traj, sim, start, seed=99, generations=1)
        run_scipy(traj, sim, start, seed=99, seeded=False, maxiter=1)
    warmup_s = time.perf_counter() - t0

    rows: list[dict[str, Any]] = []
    hdr = f"{'trajectory':26s} {'seed':>4s} {'method':13s} {'E_MC':>9s} {'feas':>5s} {'evals':>6s} {'calls':>5s} " \
          f"{'wall s':>7s} {'drive s':>7s} {'ovh s':>6s}"
    print(hdr)
    print("-" * len(hdr))
    for name, (traj, start) in data.items():
        for s in SEEDS:
            for m in METHODS:   # interleaved, so machine-load drift hits every method alike
                r = run_hand(traj, sim, start, s) if m == "hand" else run_scipy(traj, sim, start, s, m == "scipy_seeded")
                r = {"trajectory": name, "seed": s, "method": m, **r}
                rows.append(r)
                e = f"{r['emc']:9.4f}" if r["emc"] is not None else f"{'-':>9s}"
                print(f"{name:26s} {s:4d} {m:13s} {e} {str(r['feasible']):>5s} {r['evaluations']:6d} "
                      f"{r['evaluate_calls']:5d} {r['wall_s']:7.2f} {r['drive_s']:7.2f} {r['overhead_s']:6.2f}",
                      flush=True)

    digest_end = tree_digest()
    if digest_end != digest_start:
        print("WARNING: motioncore/ or sample_trajectories/ changed during the run; results are mixed", flush=True)
    summ = summarise(rows)
    print()
    print(f"{'trajectory':26s} {'hand E_MC':>9s} {'scipy':>9s} {'ratio':>6s} {'seeded':>9s} {'ratio':>6s} "
          f"{'wall hand':>9s} {'scipy':>6s} {'seeded':>6s}  (medians over seeds; ratio = scipy / hand, paired)")
    for name, _ in TRAJECTORIES:
        t = summ["per_trajectory"][name]

        def f(x: float | None, w: int = 9, p: int = 4) -> str:
            return f"{x:{w}.{p}f}" if x is not None else f"{'-':>{w}s}"
        print(f"{name:26s} {f(t['hand']['median_emc'])} {f(t['scipy']['median_emc'])} "
              f"{f(t['scipy_over_hand']['median_emc_ratio'], 6, 3)} {f(t['scipy_seeded']['median_emc'])} "
              f"{f(t['scipy_seeded_over_hand']['median_emc_ratio'], 6, 3)} {f(t['hand']['median_wall_s'], 9, 2)} "
              f"{f(t['scipy']['median_wall_s'], 6, 2)} {f(t['scipy_seeded']['median_wall_s'], 6, 2)}")
    print(json.dumps(summ["overall"], indent=2))

    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=False).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "motioncore"], cwd=ROOT, capture_output=True,
                                    text=True, check=False).stdout.strip())
    except OSError:
        head, dirty = "unknown", True
    out = {
        "config": {"trajectories": [{"name": n, "start": sf or "ParameterSet.uniform(0.75, 0.3)"} for n, sf in TRAJECTORIES],
                   "simulator": "vms", "margin": MARGIN, "tune_tilt": True, "dim": 16, "seeds": list(SEEDS),
                   "population": POPULATION, "generations_or_maxiter": GENERATIONS, "budget_drives": BUDGET,
                   "hand": "optimize(polish=False, no_worse=False)",
                   "scipy": "differential_evolution(vectorized=True, updating='deferred', polish=False, tol=0, "
                            "init=40-point LHS, x0=start, maxiter=60, strategy best1bin, mutation (0.5,1), "
                            "recombination 0.7, constraints=NonlinearConstraint(fun, -inf, 0), rng=seed)",
                   "scipy_seeded": "as scipy, init[:3] = the hand-written run's three seeded members"},
        "environment": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                        "numba": __import__("numba").__version__, "cpu_count": os.cpu_count(),
                        "git_head": head, "motioncore_dirty": dirty,
                        "tree_digest_start": digest_start, "tree_digest_end": digest_end,
                        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "warmup_s": warmup_s},
        "summary": summ,
        "rows": rows,
    }
    path = args.out.resolve()
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"saved {path}")


if __name__ == "__main__":
    main()
