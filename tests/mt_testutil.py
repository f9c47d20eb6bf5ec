"""Small signal builders shared by the tests (SI)."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys

import numpy as np

import motioncore as mc


def rest(t: np.ndarray) -> np.ndarray:
    """(N, 6) desired accelerations of a cab at rest: heave -g, everything else 0."""
    a = np.zeros((t.size, 6))
    a[:, 2] = -mc.G0
    return a


def smooth_noise(rng: np.random.Generator, n: int, scale: np.ndarray, width: int = 25) -> np.ndarray:
    k = np.ones(width) / width
    x = rng.normal(size=(n + width, 6))
    y = np.column_stack([np.convolve(x[:, j], k, "same") for j in range(6)])[:n]
    return np.asarray(y * scale * np.sqrt(width))


def timeout_factor() -> float:
    """How much longer than on a quiet machine a wait may take: ``MOTIONTUNE_TEST_TIMEOUT_FACTOR`` if
    set, else the 1-minute load average per core (at least 1, at most 10), read when asked.

    Every wait in the tests waits for a condition; its timeout is only the ceiling after which the
    test gives up, written for a quiet machine and scaled here (one place; the per-test pytest-timeout
    ceilings too, tests/conftest.py).  On this project's 2-core machine at load 20 the page's first
    screen took 31 s with warm numba caches (most of it Chromium parsing plotly.js) and 5 min with
    cold ones (the first /api/drive waiting for the drive kernel's compile)."""
    import os

    env = os.environ.get("MOTIONTUNE_TEST_TIMEOUT_FACTOR")
    if env:
        return max(1.0, float(env))
    return min(10.0, max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1)))


def run_cli(*args: str, cwd: str | None = None, process: bool = False) -> subprocess.CompletedProcess[str]:
    """``motiontune ARGS``: its exit code, stdout and stderr, as ``subprocess.run`` gives them.

    In this process by default (``server.cli.main(args)`` with stdout and stderr captured, an
    argparse ``SystemExit`` taken as the exit code): the same parser, commands and output, without
    the ~2 s (on a loaded machine 10-20 s) of interpreter, numpy, scipy and numba start-up a
    subprocess pays per call.  ``process=True`` (or a ``cwd``) runs ``python -m server.cli`` in a
    subprocess, exactly as a user does: each command's main test keeps doing that.
    """
    if process or cwd is not None:
        # a generous ceiling only (a loaded shared machine), not a speed budget
        return subprocess.run([sys.executable, "-m", "server.cli", *args], capture_output=True, text=True,
                              timeout=900 * timeout_factor(), cwd=cwd)
    from server.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(args))
        except SystemExit as e:   # argparse: --help (0) and usage errors (2)
            if isinstance(e.code, str):
                err.write(e.code + "\n")
            rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    return subprocess.CompletedProcess(["motiontune", *args], rc, out.getvalue(), err.getvalue())


HYPOTHESIS_PROFILE_ENV = "MOTIONTUNE_HYPOTHESIS"
"""``full`` (default: ``scripts/test.sh``, what .ci/run runs) or ``fast`` (``scripts/test.sh --fast``)."""


def examples(n: int) -> int:
    """A property test's ``max_examples``: ``n`` in the ``full`` Hypothesis profile; a quarter of it (at
    least 50) in the ``fast`` one, the fast tier's quick check.  The full suite keeps every count."""
    import os

    if os.environ.get(HYPOTHESIS_PROFILE_ENV, "full") == "fast":
        return max(50, n // 4)
    return n
