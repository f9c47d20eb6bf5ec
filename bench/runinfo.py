"""What a benchmark's JSON records about the run itself: the commit measured and how busy the machine was.

The machine is shared: the load average at the start and the end of a run says whether a figure was
taken on a quiet machine; the commit (and whether the tree had uncommitted changes) says what was measured.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any


def git_commit(tree: Path) -> dict[str, Any]:
    """``{"git_commit": short hash or None, "git_dirty": bool or None}`` of the tree."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=tree, capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=tree,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return {"git_commit": None, "git_dirty": None}
    if head.returncode != 0:
        return {"git_commit": None, "git_dirty": None}
    return {"git_commit": head.stdout.strip(), "git_dirty": bool(dirty.stdout.strip()) if dirty.returncode == 0 else None}


def loadavg() -> list[float]:
    """The 1, 5 and 15 minute load averages, rounded."""
    return [round(x, 2) for x in os.getloadavg()]


def run_info(tree: Path, load_at_start: list[float]) -> dict[str, Any]:
    """The commit of ``tree``, the load averages at the start (taken by the caller) and now, the CPU count."""
    return {**git_commit(tree), "loadavg_start": load_at_start, "loadavg_end": loadavg(), "cpus": os.cpu_count()}
