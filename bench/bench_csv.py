"""CSV parsing: time and peak memory of the trajectory reader, before (git ``OLD_REV``) and now.

Files (generated in a temporary directory, removed afterwards):

``bad_49mb``     the issue-14 upload: 3.7 M rows of ``0,0,0,0,0,0,0`` under a canonical header,
                 49.4 MiB: refused (over the 2 M-row upload limit).
``valid_2m``     a valid 2 M-row upload under 50 MiB: 200 Hz for 10,000 s, short cells (g, deg/s^2).
``three_hours``  3 h at 100 Hz (1,080,001 rows) as ``trajectory_to_csv`` writes it, ~90 MB: over
                 the upload limit, so read from disk with ``read_trajectory`` (no limit).

Each measurement runs in a fresh process: the input is loaded first (bytes, an open file or a
path), then the peak-RSS counter is reset (``/proc/self/clear_refs``) and the call timed; "peak
RSS" is the rise of VmHWM over the RSS before the call.  A second process measures the
tracemalloc peak of the same call.  The old reader is ``motioncore/{units,trajectory,importers}.py``
of ``OLD_REV`` loaded as a package of its own.  The server's call is ``parse_trajectory(data,
max_bytes=MAX_BYTES, max_rows=MAX_ROWS)``.

Usage: ``.venv/bin/python bench/bench_csv.py [--old-rev REV] [--repeat N]``; prints a table and
writes ``bench/results/csv.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OLD_REV = "878767d"
"""The commit before the shared CSV layer (the reader of issues 10/14 as they were filed)."""
HEADER = "time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]"
MIB = 2**20


# --------------------------------------------------------------------------------------------
# inputs


def make_files(d: Path) -> dict[str, Path]:
    files = {}
    p = d / "bad_49mb.csv"
    with open(p, "wb") as f:
        f.write(HEADER.encode() + b"\n")
        block = b"0,0,0,0,0,0,0\n" * 100_000
        for _ in range(37):
            f.write(block)
    files["bad_49mb"] = p

    p = d / "valid_2m.csv"
    n = 2_000_000
    t = np.arange(n) / 200.0
    rng = np.random.default_rng(0)
    surge = np.round(0.3 * np.sin(t / 7.0), 1)
    pitch = np.round(rng.normal(0, 2.0, n))
    with open(p, "w") as f:
        f.write("time [s],surge [g],sway [g],heave [g],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]\n")
        np.savetxt(f, np.column_stack([t, surge, pitch]), fmt="%.3f,%.1f,0,-1,0,%d,0")
    assert p.stat().st_size < 50 * MIB, p.stat().st_size
    files["valid_2m"] = p

    sys.path.insert(0, str(ROOT))
    import motioncore as mc
    from motioncore.trajectory import write_trajectory

    n = 3 * 3600 * 100 + 1
    t = np.arange(n) / 100.0
    a = np.column_stack([0.3 * np.sin(t / 7), 0.1 * np.sin(t / 3), -mc.G0 + 0.5 * np.sin(t / 5),
                         0.01 * np.sin(t), 0.02 * np.cos(t / 2), 0.005 * np.sin(t / 11)])
    p = d / "three_hours.csv"
    write_trajectory(mc.Trajectory(t, a, "three_hours"), p)
    files["three_hours"] = p
    return files


def old_package(d: Path, rev: str) -> Path:
    pkg = d / "old" / "motioncore_old"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    for mod in ("units", "trajectory", "importers"):
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:motioncore/{mod}.py"], check=True,
                             capture_output=True, text=True).stdout
        (pkg / f"{mod}.py").write_text(src)
    return pkg.parent


# --------------------------------------------------------------------------------------------
# one measurement (in a child process)


def _status() -> dict[str, int]:
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(("VmRSS:", "VmHWM:")):
                k, v = line.split(":")
                out[k] = int(v.split()[0]) * 1024
    return out


def child(spec: dict[str, Any]) -> dict[str, Any]:
    import gc
    import tracemalloc

    if spec["impl"] == "old":
        sys.path.insert(0, spec["old_path"])
        from motioncore_old import trajectory as mod  # type: ignore[import-not-found]
    else:
        sys.path.insert(0, str(ROOT))
        from motioncore import trajectory as mod
    path = Path(spec["file"])
    kwargs = {}
    if spec.get("limits"):
        kwargs = {"max_bytes": mod.MAX_BYTES, "max_rows": mod.MAX_ROWS}
    if spec.get("reader"):
        kwargs["reader"] = spec["reader"]
    how = spec["input"]
    if how == "bytes":
        data: Any = path.read_bytes()
    elif how == "file":
        data = open(path, "rb")  # noqa: SIM115 - the call reads it
    else:
        data = path

    def call() -> Any:
        if how == "path":
            return mod.read_trajectory(data, **kwargs)
        return mod.parse_trajectory(data, name="bench", **kwargs)

    gc.collect()
    if spec["measure"] == "tracemalloc":
        tracemalloc.start()
    rss0 = _status()["VmRSS"]
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        traj = call()
        outcome = f"ok: {traj.n} samples"
    except ValueError as e:
        outcome = f"refused: {str(e)[:110]}"
        traj = None
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    out: dict[str, Any] = {"seconds": wall, "cpu_seconds": cpu, "outcome": outcome}
    if spec["measure"] == "tracemalloc":
        out["tracemalloc_peak_mb"] = tracemalloc.get_traced_memory()[1] / MIB
        tracemalloc.stop()
    else:
        out["peak_rss_increase_mb"] = (_status()["VmHWM"] - rss0) / MIB
    del traj
    return out


def measure(spec: dict[str, Any], repeat: int) -> dict[str, Any]:
    res: dict[str, Any] = {}
    runs = []
    for _ in range(repeat):
        r = subprocess.run([sys.executable, __file__, "--child", json.dumps({**spec, "measure": "rss"})],
                           capture_output=True, text=True, check=True)
        runs.append(json.loads(r.stdout))
    best = min(runs, key=lambda r: r["seconds"])
    res["seconds"] = round(best["seconds"], 3)
    res["cpu_seconds"] = round(min(r["cpu_seconds"] for r in runs), 3)
    res["peak_rss_increase_mb"] = round(max(r["peak_rss_increase_mb"] for r in runs), 1)
    res["outcome"] = best["outcome"]
    r = subprocess.run([sys.executable, __file__, "--child", json.dumps({**spec, "measure": "tracemalloc"})],
                       capture_output=True, text=True, check=True)
    res["tracemalloc_peak_mb"] = round(json.loads(r.stdout)["tracemalloc_peak_mb"], 1)
    return res


def samples_identical(old_path: str) -> dict[str, bool]:
    """Every committed sample and test log: the same time, accel and warnings from both readers."""
    sys.path.insert(0, old_path)
    sys.path.insert(0, str(ROOT))
    from motioncore_old import trajectory as old  # type: ignore[import-not-found]

    from motioncore import trajectory as new

    out = {}
    logs = {"jsbsim_log.csv": "jsbsim", "flightgear_log.csv": "flightgear"}
    for p in sorted((ROOT / "sample_trajectories").glob("*.csv")) + [ROOT / "tests" / "data" / n for n in logs]:
        a, b = old.read_trajectory(p, mapping=logs.get(p.name)), new.read_trajectory(p, mapping=logs.get(p.name))
        out[str(p.relative_to(ROOT))] = bool(np.array_equal(a.time, b.time) and np.array_equal(a.accel, b.accel)
                                             and a.warnings == b.warnings)
    return out


# --------------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old-rev", default=OLD_REV)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--child")
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(json.loads(a.child))))
        return
    tmp = Path(tempfile.mkdtemp(prefix="bench_csv_"))
    try:
        files = make_files(tmp)
        old = str(old_package(tmp, a.old_rev))
        info = {name: {"bytes": p.stat().st_size, "mib": round(p.stat().st_size / MIB, 1),
                       "lines": sum(1 for _ in open(p, "rb"))} for name, p in files.items()}
        cases = [
            ("bad_49mb", "old", "bytes", {}),
            ("bad_49mb", "new", "bytes", {"limits": True}),
            ("bad_49mb", "new", "file", {"limits": True}),
            ("bad_49mb", "new", "bytes", {}),
            ("valid_2m", "old", "bytes", {}),
            ("valid_2m", "new", "bytes", {"limits": True}),
            ("valid_2m", "new", "file", {"limits": True}),
            ("valid_2m", "new", "bytes", {"limits": True, "reader": "reference"}),
            ("three_hours", "old", "path", {}),
            ("three_hours", "new", "path", {}),
        ]
        results = []
        print(f"{'file':12s} {'reader':6s} {'input':6s} {'call':50s} {'wall s':>7s} {'cpu s':>6s} {'RSS+ MB':>8s} "
              f"{'tracemalloc MB':>14s}  outcome")
        for fname, impl, how, extra in cases:
            spec = {"file": str(files[fname]), "impl": impl, "input": how, "old_path": old, **extra}
            r = measure(spec, a.repeat)
            call = ("read_trajectory(path)" if how == "path" else "parse_trajectory(" + how
                    + (", server limits" if extra.get("limits") else "")
                    + (f", reader={extra['reader']!r}" if extra.get("reader") else "") + ")")
            row = {"file": fname, "reader": impl, "input": how, "call": call, **r}
            results.append(row)
            print(f"{fname:12s} {impl:6s} {how:6s} {call:50s} {r['seconds']:7.2f} {r['cpu_seconds']:6.2f} "
                  f"{r['peak_rss_increase_mb']:8.1f} {r['tracemalloc_peak_mb']:14.1f}  {r['outcome'][:60]}")
        same = samples_identical(old)
        print(f"samples and test logs parsed to identical arrays and warnings by the old and new reader: "
              f"{sum(same.values())}/{len(same)}")
        out = {
            "what": "trajectory CSV parsing: time and peak memory, old reader (git) vs the shared CSV layer",
            "old_rev": a.old_rev,
            "machine": {"python": platform.python_version(), "numpy": np.__version__, "cpus": os.cpu_count(),
                        "platform": platform.platform()},
            "files": info,
            "results": results,
            "samples_identical_to_old": same,
            "notes": "peak_rss_increase_mb: rise of VmHWM over the RSS just before the call (input already loaded); "
                     "seconds (wall) and cpu_seconds: best of the runs, the machine being shared; old rev has a built-in 50 MB / 2 M-row limit, the new library none "
                     "unless given (the server's limits: max_bytes=MAX_BYTES, max_rows=MAX_ROWS).",
        }
        dest = ROOT / "bench" / "results" / "csv.json"
        dest.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {dest.relative_to(ROOT)}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
