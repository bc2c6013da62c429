"""Every import in the project's source, deferred ones included, keeps to the layers (docs/design.md, "Layers").

``tests/test_layers.py`` imports a package in a fresh interpreter and sees what its import loads; it
cannot see an import inside a function, which runs only when that function does. This test reads
every module's source (``ast``) and takes every ``import`` and ``from ... import`` in it, at module
level or inside a function, as an edge of the project's module graph. Then:

- each module belongs to a package with a rule, and imports only the packages its rule allows;
- no module imports another package's private module (a name starting with ``_``): a module other
  packages use is public;
- the graph has no cycle, deferred imports included.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("auditor", "cueing", "perception", "reports")

CORE = ("auditor.core",)
MODEL = (*CORE, "auditor.platform")
#: what the upper floors (batch, serve, the commands) share: the audit, its one entry and errors, the reports
UPPER = (
    "auditor",
    "auditor.audit",
    "auditor.failures",
    "auditor.run",
    "auditor.version",
    "cueing",
    "perception",
    "reports",
)
#: package -> the other packages it may import (bottom to top, as docs/design.md draws them)
RULES = {
    "auditor": ("auditor.run", "auditor.version"),  # the package: `check`, a thin wrapper of run_check
    "auditor.version": (),
    "auditor.startup": (),
    "auditor.core": (),
    "auditor.status": (),
    "cueing": CORE,
    "perception": CORE,
    "auditor.platform": CORE,
    "auditor.logs": CORE,
    "auditor.outputs": CORE,
    "auditor.failures": (*CORE, "auditor.status"),
    "auditor.audit": (*MODEL, "cueing", "perception", "auditor.version"),
    "auditor.tuning": (*MODEL, "auditor.audit", "cueing", "perception"),
    "reports": (*CORE, "auditor.audit", "auditor.outputs", "auditor.version"),
    "auditor.run": (*MODEL, "auditor.audit", "auditor.logs", "cueing", "perception"),
    "auditor.replay": (*MODEL, "auditor.audit"),
    "auditor.batch": (*MODEL, *UPPER, "auditor.outputs", "auditor.status"),
    "auditor.serve": (*MODEL, *UPPER, "auditor.batch", "auditor.logs"),
    "auditor.commands": (
        *MODEL,
        *UPPER,
        "auditor.batch",
        "auditor.logs",
        "auditor.outputs",
        "auditor.replay",
        "auditor.serve",
        "auditor.startup",
        "auditor.status",
        "auditor.tuning",
    ),  # fmt: skip
    "auditor.cli": (
        "auditor",
        "auditor.commands",
        "auditor.failures",
        "auditor.outputs",
        "auditor.startup",
        "auditor.status",
        "auditor.version",
    ),  # fmt: skip
    "auditor.__main__": ("auditor.cli",),
}


def _modules() -> dict[str, Path]:
    out = {}
    for top in PROJECT:
        for f in sorted((ROOT / top).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


MODULES = _modules()


def _imported(module: str, node: ast.AST) -> list[str]:
    """The project modules an import statement names (a name imported from a package, when it is a
    module of it; else the package)."""
    names = []
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    elif isinstance(node, ast.ImportFrom):
        if node.level:
            here = module.split(".") if MODULES[module].name == "__init__.py" else module.split(".")[:-1]
            base = ".".join(here[: len(here) - node.level + 1] + ([node.module] if node.module else []))
        else:
            base = node.module or ""
        names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
    out = []
    for name in names:
        while name not in MODULES and "." in name:
            name = name.rsplit(".", 1)[0]
        if name in MODULES and name != module:
            out.append(name)
    return out


def _graph() -> dict[str, set[str]]:
    edges = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        edges[module] = {d for node in ast.walk(tree) for d in _imported(module, node)}
    return edges


GRAPH = _graph()


def package(module: str) -> str:
    """The package a module's rule is under: the longest key of RULES it is, or is inside."""
    keys = [k for k in RULES if module == k or module.startswith(k + ".")]
    if not keys:
        raise KeyError(module)
    return max(keys, key=len)


def test_every_module_has_a_rule():
    missing = [m for m in MODULES if not any(m == k or m.startswith(k + ".") for k in RULES)]
    assert not missing, f"modules under no layer rule: {missing}"


def test_every_import_keeps_to_the_layers():
    bad = []
    for m, deps in GRAPH.items():
        for d in deps:
            pm, pd = package(m), package(d)
            if pm != pd and pd not in RULES[pm]:
                bad.append(f"{m} -> {d}")
    assert not bad, "imports across the layers:\n" + "\n".join(sorted(bad))


def test_no_private_module_of_another_package_is_imported():
    bad = [
        f"{m} -> {d}"
        for m, deps in GRAPH.items()
        for d in deps
        if package(d) != package(m) and any(p.startswith("_") and not p.startswith("__") for p in d.split("."))
    ]
    assert not bad, "private modules imported by another package:\n" + "\n".join(sorted(bad))


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of more than one module."""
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


def test_no_module_cycles_deferred_imports_included():
    assert _cycles(GRAPH) == []


@pytest.mark.parametrize(
    ("graph", "cycles"),
    [({"a": {"b"}, "b": {"a"}, "c": {"a"}}, [["a", "b"]]), ({"a": {"b"}, "b": {"c"}, "c": set()}, [])],
)
def test_the_cycle_check_finds_a_cycle(graph, cycles):
    """The check can fail: a two-module cycle is found, a chain is not."""
    assert _cycles(graph) == cycles


def test_a_deferred_import_is_an_edge():
    """The check sees imports inside functions: ``auditor.check`` imports the run module only when
    called, and the graph has that edge; relative imports resolve too."""
    assert "auditor.run" in GRAPH["auditor"]
    assert all(d in MODULES for deps in GRAPH.values() for d in deps)
