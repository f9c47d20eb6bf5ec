"""The README's examples are code that runs: its Python block and its command lines."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

from mt_testutil import timeout_factor

README = Path("README.md").read_text(encoding="utf-8")


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_opens_with_the_two_commands() -> None:
    first = _blocks("bash")[0].splitlines()
    assert first[0].startswith("scripts/run.sh") and first[1].startswith("scripts/test.sh")
    assert "scripts/test.sh" in Path(".ci/run").read_text()


def test_readme_python_example_runs() -> None:
    (code,) = _blocks("python")
    ns: dict[str, object] = {}
    exec(compile(code, "README.md", "exec"), ns)  # noqa: S102 - the README is ours
    assert ns["best"].metrics.feasible  # type: ignore[attr-defined]
    assert ns["m"].emc > ns["best"].metrics.emc  # type: ignore[attr-defined]


def test_readme_command_lines_run(tmp_path: Path) -> None:
    text = _blocks("bash")[1].replace("\\\n", " ")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith(".venv/bin/motiontune")]
    assert len(lines) >= 5
    for ln in lines:
        args = shlex.split(ln)[1:]
        args = [a.replace("/tmp/", f"{tmp_path}/") for a in args]
        p = subprocess.run([sys.executable, "-m", "server.cli", *args], capture_output=True, text=True, timeout=300 * timeout_factor())
        assert p.returncode == 0, (ln, p.stderr)
        json.loads(p.stdout)
