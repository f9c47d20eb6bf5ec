"""Refresh the install locks from pyproject.toml (exact versions with hashes, for this platform).

    .venv/bin/python scripts/lock.py

resolves with ``pip lock`` (pip >= 26.3) and writes ``requirements.lock.txt`` (the runtime
dependencies) and ``requirements-test.lock.txt`` (plus the ``test``, ``jsbsim`` and ``dask`` extras) as
``name==version --hash=sha256:...`` lines (no download addresses: pip finds the files in the
configured index and checks every hash).  ``scripts/setup.sh`` installs from them with
``--require-hashes``, then the project itself with ``--no-deps``.  Commit both files after a refresh.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def to_requirements(pylock: dict[str, object]) -> str:
    lines = ["# exact versions with hashes; regenerate with: .venv/bin/python scripts/lock.py"]
    for pkg in sorted(pylock["packages"], key=lambda p: p["name"]):  # type: ignore[index, union-attr]
        hashes = [w["hashes"]["sha256"] for w in pkg.get("wheels", [])]
        if "sdist" in pkg:
            hashes.append(pkg["sdist"]["hashes"]["sha256"])
        lines.append(f"{pkg['name']}=={pkg['version']} " + " ".join(f"--hash=sha256:{h}" for h in hashes))
    return "\n".join(lines) + "\n"


def main() -> int:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    runtime = list(project["dependencies"])
    extras = project.get("optional-dependencies", {})
    sets = {"requirements.lock.txt": runtime,
            "requirements-test.lock.txt": runtime + extras.get("test", []) + extras.get("jsbsim", [])
            + extras.get("dask", [])}
    with tempfile.TemporaryDirectory() as tmp:
        for out, reqs in sets.items():
            req = Path(tmp) / "in.txt"
            req.write_text("\n".join(reqs) + "\n")
            lock = Path(tmp) / "pylock.toml"
            cmd = [sys.executable, "-m", "pip", "lock", "-q", "-r", str(req), "-o", str(lock)]
            print(" ".join(cmd), flush=True)
            subprocess.run(cmd, check=True)
            (ROOT / out).write_text(to_requirements(tomllib.loads(lock.read_text())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
