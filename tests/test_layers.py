"""One-way layers: importing motioncore pulls in no web, 3D or plotting package."""

from __future__ import annotations

import subprocess
import sys


def test_motioncore_imports_no_server_packages() -> None:
    code = ("import sys, motioncore, motioncore.importers, motioncore.optimize; "
            "bad = [m for m in ('fastapi', 'viser', 'plotly', 'server', 'uvicorn', 'starlette') if m in sys.modules]; "
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_job_worker_imports_no_web_packages() -> None:
    """A spawned job worker imports ``server.jobs.worker`` (the pool's initializer and job function are
    pickled by that name; the multiprocessing manager's process too): it must find it, and pull in no web,
    3D or server-framework package, nor numpy and the rest of the server before a job needs them."""
    code = ("import sys, pickle, server.jobs.worker as w; "
            "assert pickle.loads(pickle.dumps(w.watch_parent)) is w.watch_parent; "
            "assert w.watch_parent.__module__ == 'server.jobs.worker' == w.run_job.__module__; "
            "bad = [m for m in ('fastapi', 'viser', 'plotly', 'uvicorn', 'starlette', 'pydantic', 'sse_starlette', "
            "'numpy', 'motioncore', 'server.store', 'server.jobs.manager') if m in sys.modules]; "
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_architecture_doc_lists_every_server_file_where_it_is() -> None:
    """docs/architecture.md's file list names each server/**/*.py by its path under server/ (one entry per
    line, at the start), and names no file that is not there."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    doc = (root / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = doc[doc.index("\nserver/\n") + 1:]
    section = section[: section.index("\nweb/")]
    listed = set(re.findall(r"^  ([\w/]+\.py)\s", section, flags=re.MULTILINE))
    present = {p.relative_to(root / "server").as_posix() for p in (root / "server").rglob("*.py")}
    assert present - listed == set(), f"server files missing from docs/architecture.md: {sorted(present - listed)}"
    assert listed - present == set(), f"docs/architecture.md lists files that do not exist: {sorted(listed - present)}"
