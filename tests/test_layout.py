"""The shape of the tree: the dependency rules of DESIGN.md, no import circles, no giant.

Read from the sources (no import): every ``import`` counts, also one inside a function or
under ``TYPE_CHECKING``, since each is a dependency a reader has to follow.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("cosim", "components", "fmus_src", "scenarios")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((REPO / pkg).rglob("*.py")):
            parts = list(p.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(name: str) -> set[str]:
    """The modules of the tree that module ``name`` imports (by their full names)."""
    path = MODULES[name]
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join([*base, *([node.module] if node.module else [])])
            targets = [f"{mod}.{a.name}" for a in node.names] + [mod]
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name and not name.startswith(t + "."):  # a package's own __init__ is no edge
                found.add(t)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def _cycles() -> list[list[str]]:
    """Tarjan's strongly connected components of the import graph with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for m in MODULES:
        if m not in index:
            visit(m)
    return out


def test_no_module_imports_itself_through_others():
    assert _cycles() == []


def test_the_layers_depend_downwards_only():
    bad = []
    for m, deps in GRAPH.items():
        for d in deps:
            top, dtop = m.split(".")[0], d.split(".")[0]
            if top == "components" and dtop in ("cosim", "fmus_src", "scenarios"):
                bad.append((m, d))  # physics knows no FMI and no engine
            if top == "cosim" and dtop in ("components", "fmus_src", "scenarios"):
                bad.append((m, d))  # the engine knows no mission
    assert bad == []


def test_the_fmus_run_without_cosim():
    # what an FMU bundles (its adapter and the runtime) never imports the engine: it must run
    # in any master; only the build helpers use cosim (its units)
    build_only = {"fmus_src.common.python_fmu", "fmus_src.common.c_fmu", "fmus_src.common.casadi_fmu"}
    bad = [
        (m, d)
        for m, deps in GRAPH.items()
        if m.startswith("fmus_src.") and m not in build_only and not m.endswith(".build")
        and not m.startswith("fmus_src.common.cfmu")
        for d in deps
        if d.startswith("cosim")
    ]  # fmt: skip
    assert bad == []


def test_observers_see_the_execution_through_its_interface_only():
    internals = {"cosim.algorithm", "cosim.native", "cosim.fmi.slave", "cosim.fmi.remote"}
    observers = {m: deps for m, deps in GRAPH.items() if m.startswith("cosim.observers")}
    bad = [(m, d) for m, deps in observers.items() for d in deps if d in internals]
    assert bad == []


@pytest.mark.parametrize("limit", [800])
def test_no_module_is_a_giant(limit):
    sizes = {m: p.read_text().count("\n") for m, p in MODULES.items()}
    assert {m: n for m, n in sizes.items() if n > limit} == {}
