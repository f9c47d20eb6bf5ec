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
