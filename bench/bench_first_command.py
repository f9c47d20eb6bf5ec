"""First command after set-up on a fresh clone (issue 22, item 5).  Prints and saves
bench/results/first_command.json.

What it does, in a scratch directory:

1. ``git clone`` of this repository's committed HEAD (or ``--repo``): an empty numba cache (numba's
   default, ``__pycache__`` beside the kernels; ``NUMBA_CACHE_DIR`` is removed from the environment so
   nothing from another checkout is reused).  The clone's ``.venv`` is a link to this checkout's venv
   (the same locked packages; installing them again would only measure pip), and every command runs
   with the clone on ``PYTHONPATH``, so the code, and the cache, are the clone's.
2. ``scripts/setup.sh --test`` in the clone, timed: the install is already stamped, so this is the warm-up
   (``python -m motioncore.warm``) compiling every kernel into the clone's cache.
3. The README's commands, each once in a fresh process, timed end to end (the target: <= 3 s each on
   a quiet machine), with ``NUMBA_DEBUG_CACHE=1``: ``compiled`` counts numba's "data saved" lines (a
   kernel compiled because the cache had no entry for it; 0 means no compile), ``loaded`` the entries
   read from the cache.  Then the same command a second time (a yardstick in the same conditions: the
   same work with nothing left to load for the first time) and ``python -c "import motioncore"``.
4. A local Dask worker (``motioncore.distributed.cluster(workers=1)``) started from the clone: its
   warm-up's ``first_s`` (the kernels loaded in a new worker process).

Run: .venv/bin/python bench/bench_first_command.py [--repo PATH] [--keep]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from runinfo import loadavg, run_info  # noqa: E402

REPO = HERE.parent

COMMANDS = {
    "drive": ["drive", "sample_trajectories/shuttle_approach_landing.csv", "--params",
              "sample_trajectories/shuttle_standard.json", "--out", "{tmp}/drive.csv"],
    "optimize": ["optimize", "sample_trajectories/double_pulse_surge.csv", "--start",
                 "sample_trajectories/shuttle_standard.json", "--method", "local", "--no-per-axis",
                 "--out", "{tmp}/local.json"],
    "omct": ["omct", "--params", "sample_trajectories/shuttle_standard.json", "--simulator", "vms",
             "--out", "{tmp}/omct.csv"],
}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 1800) -> dict[str, Any]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    both = r.stdout + r.stderr   # numba's cache debug lines go to stdout
    return {"wall_s": round(wall, 3), "returncode": r.returncode,
            "compiled": len(re.findall(r"data saved to", both)), "loaded": len(re.findall(r"data loaded from", both)),
            "stderr_tail": "" if r.returncode in (0, 1) else r.stderr[-800:]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repo", default=str(REPO), help="the repository to clone (its committed HEAD)")
    ap.add_argument("--keep", action="store_true", help="keep the scratch clone")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "first_command.json"))
    args = ap.parse_args()
    load0 = loadavg()
    scratch = Path(tempfile.mkdtemp(prefix="mt-first-"))
    clone = scratch / "clone"
    out: dict[str, Any] = {"cpu_model": _cpu_model()}
    try:
        subprocess.run(["git", "clone", "--quiet", args.repo, str(clone)], check=True, timeout=300)
        out["clone_commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=clone, capture_output=True,
                                             text=True, check=True).stdout.strip()
        (clone / ".venv").symlink_to(REPO / ".venv")
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["PYTHONPATH"] = str(clone)
        pycaches = sorted(str(p.relative_to(clone)) for p in clone.rglob("__pycache__"))
        out["cache_before_setup"] = pycaches  # a fresh clone: none
        py = str(clone / ".venv" / "bin" / "python")

        # setup.sh --test (what scripts/test.sh runs; run.sh's plain setup.sh does the same warm-up): this
        # venv must already carry the clone's install stamp, or setup.sh would pip-install into it
        stamp = subprocess.run(["bash", "-c", "cat pyproject.toml requirements-test.lock.txt | sha1sum | cut -c1-12"],
                               cwd=clone, capture_output=True, text=True, check=True).stdout.strip()
        if not (REPO / ".venv" / f".motiontune-installed-{stamp}-1").exists():
            raise SystemExit(f"{REPO / '.venv'} is not installed from this commit's locks (no stamp {stamp}): "
                             "run scripts/setup.sh --test here first")
        t0 = time.perf_counter()
        c0 = os.times()
        r = subprocess.run(["scripts/setup.sh", "--test"], cwd=clone, env=env, capture_output=True, text=True, timeout=3600)
        out["setup_s"] = round(time.perf_counter() - t0, 2)
        c1 = os.times()
        out["setup_cpu_s"] = round((c1.children_user - c0.children_user) + (c1.children_system - c0.children_system), 2)
        out["setup_returncode"] = r.returncode
        if r.returncode != 0:
            out["setup_stderr"] = r.stderr[-2000:]
        nbi = list(clone.rglob("*.nbi"))
        out["cache_index_files"] = len(nbi)
        out["cache_dirs"] = sorted({str(p.parent.relative_to(clone)) for p in nbi})

        dbg = {**env, "NUMBA_DEBUG_CACHE": "1"}
        cmds: dict[str, Any] = {}
        for name, argv in COMMANDS.items():
            full = [py, "-m", "server.cli", *[a.replace("{tmp}", str(scratch)) for a in argv]]
            first = _run(full, clone, dbg)
            second = _run(full, clone, env)
            cmds[name] = {"first": first, "second": second,
                          "first_over_second": round(first["wall_s"] / second["wall_s"], 2)}
            print(f"{name:9s} first {first['wall_s']:6.2f} s (compiled {first['compiled']}, loaded "
                  f"{first['loaded']}, rc {first['returncode']}); second {second['wall_s']:6.2f} s")
        out["commands"] = cmds
        out["import_motioncore_s"] = _run([py, "-c", "import motioncore"], clone, env)["wall_s"]

        dask_code = ("import json, motioncore.distributed as md\n"
                     "with md.cluster(workers=1, warm=False) as c:\n"
                     "    print(json.dumps(md.warm_up(c)))\n")
        r = subprocess.run([py, "-c", dask_code], cwd=clone, env=env, capture_output=True, text=True, timeout=900)
        if r.returncode == 0:
            info = list(json.loads(r.stdout.strip().splitlines()[-1]).values())[0]
            out["dask_worker_first_s"] = round(info["first_s"], 3)
        else:
            out["dask_worker_error"] = r.stderr[-800:]
    finally:
        if args.keep:
            out["clone"] = str(clone)
        else:
            shutil.rmtree(scratch, ignore_errors=True)
    out.update(run_info(REPO, load0))
    out["target"] = "first drive / optimize / omct <= 3 s each after set-up on a fresh clone (quiet machine)"
    print(json.dumps({k: v for k, v in out.items() if k != "commands"}, indent=1))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
