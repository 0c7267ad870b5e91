"""The house's layers, kept: no import cycle and no upward import, counting imports inside functions.

Every module of ``src/rotflow`` is parsed (not imported) and each ``import``/``from ... import`` of
rotflow, at any depth of the file, is an edge. A layer may import its own layer and the layers below:

====  ===========================================================================================
rank  modules
====  ===========================================================================================
0     the foundation: ``tolerances``, ``limits``, ``notes``, ``errors``, ``_optional``, ``_process``
1     ``_kernels``: the compiled code and its numpy references
2     the method at the root: ``so2``, ``so3``, ``se``, frames, fit, flows, metrics, shapes ...
3     the libraries: ``medial``, ``collisions``, ``stats``, ``warp``; and ``rotflow/__init__``
4     ``io``: files
5     ``plot``: pictures
6     ``cli``: the application, which nothing else imports
====  ===========================================================================================

A package's ``__init__`` counts as a module of its package: a submodule importing its own package's
``__init__`` while that ``__init__`` imports it back is a cycle like any other.
"""

from __future__ import annotations

import ast
from pathlib import Path


SRC = Path(__file__).resolve().parents[1] / "src"

FOUNDATION = {"rotflow.tolerances", "rotflow.limits", "rotflow.notes", "rotflow.errors", "rotflow._optional", "rotflow._process"}
LIBRARIES = ("medial", "collisions", "stats", "warp")


def rank(module: str) -> int:
    """The layer of a module (see the table above)."""
    parts = module.split(".")
    if module in FOUNDATION:
        return 0
    if len(parts) == 1:  # rotflow/__init__: the public face (it re-exports stats.frechet_mean)
        return 3
    head = parts[1]
    if head == "_kernels":
        return 1
    if head in LIBRARIES:
        return 3
    if head == "io":
        return 4
    if head == "plot":
        return 5
    if head in ("cli", "__main__"):
        return 6
    return 2


def modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in SRC.joinpath("rotflow").rglob("*.py"):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        package = parts[-1] == "__init__"
        if package:
            parts = parts[:-1]
        out[".".join(parts)] = (path, package)
    return out


def edges() -> dict[str, set[str]]:
    """Module -> the rotflow modules it imports (a name imported from a package that is a submodule
    counts as that submodule)."""
    mods = modules()

    def known(name):
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    graph: dict[str, set[str]] = {m: set() for m in mods}
    for module, (path, package) in mods.items():
        here = module.split(".") if package else module.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[: len(here) - (node.level - 1)]
                    name = ".".join(base + ([node.module] if node.module else []))
                else:
                    name = node.module or ""
                targets = [f"{name}.{a.name}" if f"{name}.{a.name}" in mods else name for a in node.names]
            for t in targets:
                if t.split(".")[0] == "rotflow":
                    t = known(t)
                    if t and t != module:
                        graph[module].add(t)
    return graph


def cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    assert cycles(edges()) == []


def test_no_upward_import():
    upward = sorted(f"{m} -> {t}" for m, ts in edges().items() for t in ts if rank(t) > rank(m))
    assert upward == []


def test_the_graph_sees_imports_inside_functions(tmp_path, monkeypatch):
    """The parser counts an import inside a function, and the checks fail on a planted cycle and on a
    planted upward import (so the two tests above can fail)."""
    pkg = tmp_path / "rotflow"
    (pkg / "cli").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "so2.py").write_text("def f():\n    from .cli import main\n")
    (pkg / "cli" / "__init__.py").write_text("")
    (pkg / "cli" / "main.py").write_text("from .. import so2\n")
    monkeypatch.setattr(__import__(__name__), "SRC", tmp_path)
    graph = edges()
    assert "rotflow.cli.main" in graph["rotflow.so2"]
    assert cycles(graph) == [["rotflow.cli.main", "rotflow.so2"]]
    assert rank("rotflow.cli.main") > rank("rotflow.so2")
