"""Compile every numba kernel once and leave it in numba's on-disk cache: ``python -m motioncore.warm``.

``scripts/setup.sh`` (which ``scripts/run.sh`` and ``scripts/test.sh`` call) runs this, so the first
``motiontune drive``, ``optimize`` or ``omct``, the server's first ``/api/drive``, a job worker's first
optimisation and a Dask worker's first task load compiled code instead of compiling it (~1 min of
compile on a fresh clone, done here once).

Where the cache is: numba's default, ``__pycache__`` next to the kernels' sources (``motioncore/drive/``,
``motioncore/perception.py``), or ``NUMBA_CACHE_DIR`` when that is set.  Every process that imports
``motioncore`` from the same sources with the same environment uses the same cache: numba keys an entry
on the source file's path and modification time and the CPU, so one compile serves the CLI, the server,
its job workers and local Dask workers alike (``NUMBA_DEBUG_CACHE=1`` shows each load).  Editing a
kernel's source invalidates its entries; the next run of this module (or the next first call) compiles
again.

Each kernel is called here with the argument types the product's own calls give it (the same public
paths: ``drive``, ``optimize``'s batch evaluation, ``omct``, ``DriveStream``, ``perception.sense``), since
numba compiles one version per type signature.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

__all__ = ["warm"]


def _steps() -> list[tuple[str, Callable[[], object]]]:
    import motioncore as mc
    from motioncore import perception
    from motioncore.drive import DriveStream
    from motioncore.omct import omct

    sim = mc.load_simulator("vms")
    hexapod = mc.load_simulator("hexapod")   # the legs' path of the kernel (same functions, other config)
    t = np.arange(0.0, 1.0, 0.01)
    a = np.zeros((t.size, 6))
    a[:, 2] = -mc.G0
    a[20:40, 0] = 1.0
    traj = mc.Trajectory(t, a, "warm-up")
    start = mc.ParameterSet.uniform(0.75, 0.3)

    def drive() -> None:
        for s in (sim, hexapod):
            mc.evaluate(mc.drive(traj, start, s))

    def optimize() -> None:   # the batch kernel (run_batch) through the optimiser, global + polish and local
        mc.optimize(traj, sim, population=8, generations=2, polish=True, seed=0)
        mc.optimize(traj, sim, start, method="local")

    def run_omct() -> None:   # run_sines
        omct(start, sim)

    def stream() -> None:     # stream_step
        s = DriveStream(start, sim)
        for k in range(3):
            s.step(a[k])

    def sense() -> None:      # the perception filters
        perception.sense(a, 0.01)

    def many() -> None:       # run_many: OMCT runs from ready-made inputs (the twin path of run_sines)
        from motioncore.drive import _many
        from motioncore.drive.config import N_SUMS, pack_config

        n = 200
        u = np.zeros((n, 6))
        u[:, 2] = -mc.G0
        i64 = np.int64
        _many.run_many(u, np.array([0, n], dtype=i64), np.array([100], dtype=i64), np.array([n], dtype=i64),
                       np.array([1.0]), np.asarray(start.gains, dtype=np.float64),
                       np.asarray(start.washouts, dtype=np.float64), pack_config(sim), np.zeros((1, 12, 4)),
                       np.zeros((1, 6), dtype=i64), np.zeros((1, 4)), np.zeros((1, N_SUMS)), np.zeros((1, 5)))

    return [("drive", drive), ("optimize", optimize), ("omct", run_omct), ("stream", stream),
            ("perception", sense), ("run_many", many)]


def warm(verbose: bool = False) -> dict[str, float]:
    """Call every kernel once (compiling it into the cache, or loading it from there); seconds per step."""
    out: dict[str, float] = {}
    t0 = time.perf_counter()
    steps = _steps()
    out["import"] = time.perf_counter() - t0
    for name, fn in steps:
        t1 = time.perf_counter()
        fn()
        out[name] = time.perf_counter() - t1
        if verbose:
            print(f"  {name}: {out[name]:.1f} s", file=sys.stderr)
    out["total"] = time.perf_counter() - t0
    return out


def main() -> int:
    print("numba kernels: compiling into the cache (the first time after a change takes about a minute)...",
          file=sys.stderr)
    r = warm(verbose="-v" in sys.argv)
    print(f"numba kernels ready in {r['total']:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
