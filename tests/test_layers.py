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
