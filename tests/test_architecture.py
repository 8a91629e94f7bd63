"""The package's shape: stages in pipeline order, imports running one way, no cycle, no print.

The stages, lowest first: the shared base (``errors``, ``resources``, ``figures``), ``model``,
``measure`` (the instrument, which a run's reader uses too), ``sim``, ``calibrate``,
``diagnose``, ``paper``, and the CLI on top. A module may import its own stage and the stages
below it, never one above; and no two modules may import each other, directly or round a loop
(``if TYPE_CHECKING:`` imports count too: they are a loop a reader has to follow).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "ricecal"

#: Pipeline order of the subpackages; a module may import only its own rank or lower.
RANKS = {"base": 0, "model": 1, "measure": 2, "sim": 3, "calibrate": 4, "diagnose": 5, "paper": 6, "cli": 7}
BASE = {"ricecal", "ricecal.errors", "ricecal.resources", "ricecal.figures", "ricecal.fileio"}


def _modules() -> dict[str, Path]:
    mods = {}
    for p in PKG.rglob("*.py"):
        parts = p.relative_to(PKG.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = p
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """Every ricecal module ``name`` imports, at module level or inside functions."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for cand in (mod, *(f"{mod}.{a.name}" for a in node.names)):
                if cand in mods and cand != name:
                    out.add(cand)
            if mod in mods and mod != name:
                out.add(mod)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in mods and a.name != name)
    # importing a subpackage's module also runs the subpackage's __init__; that is not a dependency edge
    return {m for m in out if not (m == "ricecal" or name.startswith(m + "."))}


def _stage(name: str) -> str:
    if name in BASE:
        return "base"
    if name in ("ricecal.cli", "ricecal.__main__", "ricecal.reference"):
        return "cli"
    return name.split(".")[1]


MODS = _modules()
GRAPH = {name: _imports(name, path, MODS) for name, path in MODS.items()}


def test_every_module_belongs_to_a_stage():
    unknown = sorted(n for n in MODS if _stage(n) not in RANKS)
    assert not unknown, f"modules outside the stages {list(RANKS)}: {unknown}"


@pytest.mark.parametrize("name", sorted(MODS))
def test_imports_run_one_way(name):
    up = sorted(m for m in GRAPH[name] if RANKS[_stage(m)] > RANKS[_stage(name)])
    assert not up, f"{name} ({_stage(name)}) imports a later stage: {up}"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle():
    assert _cycles(GRAPH) == []


def test_cycle_detector_finds_a_loop():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_only_the_cli_prints():
    offenders = []
    for name, path in MODS.items():
        if name == "ricecal.cli":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                offenders.append(f"{name}:{node.lineno}")
    assert not offenders, f"library code prints (log it, or return it to the CLI): {offenders}"
