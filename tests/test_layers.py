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


# --- the house rules: no import circle, no oversized module, one settings path ----------------------------

import ast  # noqa: E402
import re  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("server", "motioncore")
MAX_PY_LINES = 600
MAX_JS_LINES = 500

def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules(root: Path = ROOT) -> dict[str, Path]:
    return {_module_name(p, root): p for pkg in PACKAGES for p in sorted((root / pkg).rglob("*.py"))
            if "__pycache__" not in p.parts}


def _type_checking_only(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    """Whether ``node`` sits under ``if TYPE_CHECKING:`` (an import for the type checker, never run)."""
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """module -> the modules of server/ and motioncore/ it imports, at module level or in a function
    (``import a.b``, ``from a import b`` -- the submodule b when there is one, else a --, relative
    imports resolved); imports under ``if TYPE_CHECKING:`` are left out."""
    mods = _modules(root)
    graph: dict[str, set[str]] = {m: set() for m in mods}

    def known(name: str) -> str | None:  # the module itself, else its nearest package of ours
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    for mod, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base_parts = package.split(".")
                    base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                    base = ".".join(base_parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            else:
                continue
            if _type_checking_only(node, parents):
                continue
            for t in targets:
                k = known(t)
                if k is not None and k != mod:
                    graph[mod].add(k)
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (a -> b -> ... -> a) per strongly connected part of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    parts: list[set[str]] = []

    def strong(v: str) -> None:  # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = set()
            while True:
                w = stack.pop()
                on.discard(w)
                part.add(w)
                if w == v:
                    break
            if len(part) > 1:
                parts.append(part)

    for v in sorted(graph):
        if v not in index:
            strong(v)
    cycles = []
    for part in parts:  # a shortest way back to the part's first module
        start = min(part)
        prev: dict[str, str] = {}
        queue, seen, end = [start], {start}, None
        while queue and end is None:
            v = queue.pop(0)
            for w in sorted(graph[v] & part):
                if w == start:
                    end = v
                    break
                if w not in seen:
                    seen.add(w)
                    prev[w] = v
                    queue.append(w)
        path = [start]
        v = end
        while v is not None and v != start:
            path.insert(1, v)
            v = prev.get(v)
        cycles.append([*path, start])
    return cycles


def test_no_import_cycle_among_server_and_motioncore_modules() -> None:
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_cycle_finder_names_a_cycle_and_passes_a_tree(tmp_path: Path) -> None:
    """The rule's own check: a circle made on purpose (module level one way, a function-level import
    back, a relative import) is found and named; the same modules without it are not."""
    pkg = tmp_path / "server"
    (pkg / "sub").mkdir(parents=True)
    (tmp_path / "motioncore").mkdir()
    (tmp_path / "motioncore" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .sub import b\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("import typing\nif typing.TYPE_CHECKING:\n    from server import a\n")
    assert find_cycles(import_graph(tmp_path)) == []
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..a import x\n    return x\n")
    assert find_cycles(import_graph(tmp_path)) == [["server.a", "server.sub.b", "server.a"]]


def _too_long(root: Path = ROOT) -> list[str]:
    found = []
    files = [(p, MAX_PY_LINES) for pkg in PACKAGES for p in (root / pkg).rglob("*.py") if "__pycache__" not in p.parts]
    files += [(p, MAX_JS_LINES) for p in (root / "web").rglob("*.js") if "vendor" not in p.relative_to(root).parts]
    for p, limit in sorted(files):
        rel = p.relative_to(root).as_posix()
        n = len(p.read_text(encoding="utf-8").splitlines())
        if n > limit:
            found.append(f"{rel}: {n} lines (limit {limit})")
    return found


def test_no_module_over_the_size_limit() -> None:
    """Python modules of server/ and motioncore/ at most 600 lines, the dashboard's JS at most 500
    (the vendored plotly aside): a longer one is split by concept."""
    assert _too_long() == []


def test_the_size_rule_sees_a_long_file(tmp_path: Path) -> None:
    for d in ("server", "motioncore", "web/vendor"):
        (tmp_path / d).mkdir(parents=True)
    (tmp_path / "server" / "ok.py").write_text("x = 1\n" * MAX_PY_LINES)
    (tmp_path / "web" / "vendor" / "big.js").write_text("x;\n" * 10_000)
    assert _too_long(tmp_path) == []
    (tmp_path / "motioncore" / "long.py").write_text("x = 1\n" * (MAX_PY_LINES + 1))
    (tmp_path / "web" / "long.js").write_text("x;\n" * (MAX_JS_LINES + 1))
    assert _too_long(tmp_path) == [f"motioncore/long.py: {MAX_PY_LINES + 1} lines (limit {MAX_PY_LINES})",
                                   f"web/long.js: {MAX_JS_LINES + 1} lines (limit {MAX_JS_LINES})"]


_ENV_NAME = re.compile(r"(MOTIONTUNE_[A-Z0-9_]+|DASK_SCHEDULER)")


def _env_readers(root: Path = ROOT) -> list[str]:
    """Modules other than server/settings.py that read the environment and name a MOTIONTUNE_* (or
    DASK_SCHEDULER) variable: ``os.environ`` / ``os.getenv`` used and such a name as a string."""
    out = []
    for mod, path in _modules(root).items():
        if mod == "server.settings":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        reads = any((isinstance(n, ast.Attribute) and n.attr in ("environ", "getenv", "environb"))
                    or (isinstance(n, ast.Name) and n.id in ("environ", "getenv"))
                    or (isinstance(n, ast.alias) and n.name in ("environ", "getenv")) for n in ast.walk(tree))
        names = sorted({n.value for n in ast.walk(tree)
                        if isinstance(n, ast.Constant) and isinstance(n.value, str) and _ENV_NAME.fullmatch(n.value)})
        if reads and names:
            out.append(f"{mod}: {', '.join(names)}")
    return out


def test_every_motiontune_variable_is_read_in_server_settings() -> None:
    """One settings path: server/settings.py reads every MOTIONTUNE_* variable (and the Dask scheduler's);
    the rest of server/ and motioncore/ take a Settings or its values."""
    assert _env_readers() == []


def test_the_settings_rule_sees_a_stray_reader(tmp_path: Path) -> None:
    (tmp_path / "server").mkdir()
    (tmp_path / "motioncore").mkdir()
    (tmp_path / "server" / "settings.py").write_text("import os\nX = os.environ.get('MOTIONTUNE_X')\n")
    (tmp_path / "server" / "cli.py").write_text("def f(b):\n    return b(None, 'MOTIONTUNE_X', 1.0)\n")
    assert _env_readers(tmp_path) == []
    (tmp_path / "server" / "stray.py").write_text("import os\nY = os.environ.get('MOTIONTUNE_Y', '')\n")
    assert _env_readers(tmp_path) == ["server.stray: MOTIONTUNE_Y"]


def test_settings_document_every_variable() -> None:
    """docs/settings.md has a row for each variable server/settings.py reads."""
    from server.settings import ENV_VARIABLES, HTTP_LIMIT_VARIABLES

    doc = (ROOT / "docs" / "settings.md").read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| `([A-Z0-9_]+)`", doc, flags=re.MULTILINE))
    assert set(ENV_VARIABLES.values()) | set(HTTP_LIMIT_VARIABLES.values()) <= rows


def _store_reaches_out(root: Path = ROOT) -> list[str]:
    """Imports from server/store/ of server modules outside it (the API's errors, the services)."""
    graph = import_graph(root)
    return sorted(f"{m} -> {t}" for m, ts in graph.items() if m == "server.store" or m.startswith("server.store.")
                  for t in ts if t.startswith("server") and not (t == "server.store" or t.startswith("server.store.")))


def test_the_store_raises_storage_errors_only() -> None:
    """The store imports no other server module (so no ApiInvalid / ApiConflict, no request checks): it
    raises its own NotFound / Conflict, which server/errors.py alone answers over HTTP."""
    assert _store_reaches_out() == []
    import server.store as st

    assert issubclass(st.NotFound, st.StoreError) and issubclass(st.Conflict, st.StoreError)
