"""Every import in the project's source, deferred ones included, keeps to the layers (docs/design.md, "Layers").

``tests/test_layers.py`` imports a package in a fresh interpreter and sees what its import loads; it
cannot see an import inside a function, which runs only when that function does. This test reads
every module's source (``ast``) and takes every ``import`` and ``from ... import`` in it, at module
level or inside a function, as an edge of the project's module graph. Then:

- each module belongs to a package with a rule, and imports only the packages its rule allows;
- no module imports another package's private module (a name starting with ``_``): a module other
  packages use is public;
- the graph has no cycle, deferred imports included (an import under ``if TYPE_CHECKING:`` never runs, so
  it makes no cycle; it still keeps to the layers);
- the model and the stages under the audit hold data: they import no file format (csv, io, pandas,
  matplotlib, pyarrow), write no file and start no process; the reports start no process (the
  viewer is the ``view`` command's).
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
#: package -> the other packages it may import (bottom to top, as docs/design.md draws them); a module
#: named instead of a package allows that module only (and what is inside it)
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
    # the TRAJ and LEGS files of `cue` and `demand`: core's PlatformDemand in, the model's ActuatorLoads out
    "auditor.trajio": (*CORE, "auditor.platform.dynamics"),
    "auditor.failures": (*CORE, "auditor.status"),
    "auditor.audit": (*MODEL, "cueing", "perception", "auditor.version"),
    "auditor.tuning": (*MODEL, "auditor.audit", "cueing", "perception"),
    # the audit's result (and perception's Fidelity types, which it holds); the model's envelope and sine
    # results, whose files and plots the reports draw
    "reports": (
        *CORE,
        "auditor.audit",
        "auditor.outputs",
        "auditor.version",
        "auditor.platform.envelope",
        "auditor.platform.sine",
        "perception",
    ),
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
        "auditor.trajio",
        "auditor.tuning",
    ),  # fmt: skip
    # compiling kernels ahead, in a child: the model's and the reader's warm-ups, run by the command line
    "auditor.ahead": (*MODEL, "auditor.logs"),
    "auditor.cli": (
        "auditor",
        "auditor.ahead",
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


TREES = {module: ast.parse(path.read_text(encoding="utf-8")) for module, path in MODULES.items()}


def _type_checking_only(tree: ast.AST) -> set[int]:
    """The ids of the nodes inside ``if TYPE_CHECKING:`` blocks: imports for annotations, never run."""
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in {
            getattr(node.test, "id", None),
            getattr(node.test, "attr", None),
        }:
            guarded |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return guarded


def _graph(*, runtime: bool = False) -> dict[str, set[str]]:
    """Module -> the project modules it imports; ``runtime``: only the imports that run."""
    edges = {}
    for module, tree in TREES.items():
        skip = _type_checking_only(tree) if runtime else set()
        edges[module] = {d for node in ast.walk(tree) if id(node) not in skip for d in _imported(module, node)}
    return edges


GRAPH = _graph()
RUNTIME_GRAPH = _graph(runtime=True)


def package(module: str) -> str:
    """The package a module's rule is under: the longest key of RULES it is, or is inside."""
    keys = [k for k in RULES if module == k or module.startswith(k + ".")]
    if not keys:
        raise KeyError(module)
    return max(keys, key=len)


def test_every_module_has_a_rule():
    missing = [m for m in MODULES if not any(m == k or m.startswith(k + ".") for k in RULES)]
    assert not missing, f"modules under no layer rule: {missing}"


def _allowed(module: str, rule: tuple[str, ...]) -> bool:
    """Whether a rule allows importing ``module``: its package is in it, or the module (or one it is in)."""
    return package(module) in rule or any(module == a or module.startswith(a + ".") for a in rule)


def test_every_import_keeps_to_the_layers():
    bad = []
    for m, deps in GRAPH.items():
        for d in deps:
            pm, pd = package(m), package(d)
            if pm != pd and not _allowed(d, RULES[pm]):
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
    assert _cycles(RUNTIME_GRAPH) == []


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


# ---- I/O at the edges ---------------------------------------------------------------------

#: The model and the stages under the audit hold data (arrays, frozen dataclasses, plain dicts); the
#: formats a user reads and the files they land in are the edges' (reports, auditor.trajio, the commands).
PURE = ("auditor.core", "cueing", "perception", "auditor.platform", "auditor.audit", "auditor.tuning")
#: Libraries whose use is a file format or a file (a reader of a configuration file needs none of them).
FILE_LIBRARIES = ("csv", "io", "pandas", "matplotlib", "pyarrow", "tempfile", "shutil")
#: Calls that write a file, by the name of the function or method called.
WRITES = {"write_text", "write_bytes", "savefig", "to_csv", "to_parquet", "tofile", "savetxt", "save", "savez",
          "savez_compressed", "dump"}  # fmt: skip
#: Libraries that start processes; a thread pool (concurrent.futures.ThreadPoolExecutor) is no process.
PROCESS_LIBRARIES = ("subprocess", "multiprocessing", "pty", "webbrowser")
#: Functions of ``os`` that start (or become) another process.
OS_SPAWNS = ("system", "popen", "fork", "forkpty", "exec", "spawn", "posix_spawn", "startfile")
#: Calls that start a process whatever they are called on (``ViewerClient.spawn``, ``rerun.spawn``).
SPAWNS = {"Popen", "spawn", "ProcessPoolExecutor"}


def _imports(node: ast.AST) -> list[str]:
    """Every module an import statement names (any library, not only the project's)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if isinstance(node, ast.ImportFrom) and not node.level and node.module:
        return [node.module] + [f"{node.module}.{a.name}" for a in node.names]
    return []


def _uses(name: str, libraries: tuple[str, ...]) -> bool:
    return any(name == lib or name.startswith(lib + ".") for lib in libraries)


def _called(node: ast.Call) -> str:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def _opens_for_writing(node: ast.Call) -> bool:
    """``open(path, "w")``, ``path.open("a")``, ``gzip.open(path, "wt")``: a mode that writes."""
    if _called(node) != "open":
        return False
    modes = [a.value for a in node.args[:2] if isinstance(a, ast.Constant) and isinstance(a.value, str)]
    modes += [k.value.value for k in node.keywords if k.arg == "mode" and isinstance(k.value, ast.Constant)]
    return any(isinstance(m, str) and set(m) <= set("rwxabtU+") and set(m) & set("wxa+") for m in modes)


def _starts_process(node: ast.AST) -> bool:
    if isinstance(node, ast.Call):
        f = node.func
        on_os = isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "os"
        return _called(node) in SPAWNS or (on_os and f.attr.startswith(OS_SPAWNS))
    return any(_uses(name, PROCESS_LIBRARIES) or name.endswith(".ProcessPoolExecutor") for name in _imports(node))


def io_offences(tree: ast.AST, *, files: bool = True, processes: bool = True) -> list[str]:
    """What in a module's source makes a file format or a file (``files``) or a process (``processes``):
    ``line: what``, one per offending node."""
    out = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if files:
            out += [f"{line}: imports {n}" for n in _imports(node) if _uses(n, FILE_LIBRARIES)][:1]
            if isinstance(node, ast.Call) and (_called(node) in WRITES or _opens_for_writing(node)):
                out.append(f"{line}: writes a file ({_called(node)})")
        if processes and _starts_process(node):
            out.append(f"{line}: starts a process")
    return out


def _offences_in(packages: tuple[str, ...], **kinds) -> list[str]:
    return [
        f"{m}:{o}"
        for m, tree in TREES.items()
        if any(m == p or m.startswith(p + ".") for p in packages)
        for o in io_offences(tree, **kinds)
    ]


def test_the_model_and_the_stages_hold_data():
    """No file format, no file written, no process under the audit: the envelope's tables, the TRAJ
    and LEGS files and the plots are the reports', ``auditor.trajio``'s and the commands'."""
    bad = _offences_in(PURE)
    assert not bad, "I/O in the model or a stage:\n" + "\n".join(sorted(bad))


def test_the_reports_start_no_process():
    """A renderer writes files; starting the Rerun viewer is the ``view`` command's."""
    bad = _offences_in(("reports",), files=False)
    assert not bad, "processes started by the reports:\n" + "\n".join(sorted(bad))


@pytest.mark.parametrize(
    "source",
    [
        "import csv",
        "import pandas as pd",
        "from io import StringIO",
        "def plot():\n    import matplotlib.pyplot as plt",
        "def f(path):\n    with open(path, 'w', newline='') as f:\n        pass",
        "def f(path):\n    path.open(mode='a')",
        "def f(p, x):\n    p.write_text(x)",
        "def f(fig, p):\n    fig.savefig(p)",
        "def f(df, p):\n    df.to_csv(p)",
        "import subprocess",
        "from multiprocessing import Pool",
        "from concurrent.futures import ProcessPoolExecutor",
        "def f(c):\n    c.spawn(port=1)",
        "import os\nos.system('rerun')",
        "import os\nos.execv('/bin/rerun', [])",
    ],
)
def test_the_io_check_finds_io(source):
    """The check can fail: each of these is found."""
    assert io_offences(ast.parse(source))


def test_the_io_check_passes_data_and_reading():
    """Reading a configuration file, a thread pool and arrays are no I/O of the model's."""
    source = (
        "from concurrent.futures import ThreadPoolExecutor\nimport os\nimport tomllib\nimport numpy as np\n"
        "def f(path):\n    with open(path, 'rb') as fh:\n        d = tomllib.load(fh)\n"
        "    os.environ.get('X')\n    return np.asarray(d['x'])\n"
    )
    assert io_offences(ast.parse(source)) == []


def test_a_module_rule_allows_that_module_only():
    """The reports may import the model's envelope and sine results, not the rest of the model (a
    renderer computes nothing new); the commands may import all of it."""
    assert _allowed("auditor.platform.envelope", RULES["reports"])
    assert not _allowed("auditor.platform.dynamics", RULES["reports"])
    assert not _allowed("auditor.platform", RULES["reports"])
    assert _allowed("auditor.platform.dynamics", RULES["auditor.commands"])


def test_an_annotation_import_keeps_to_the_layers_but_makes_no_cycle():
    """An import under ``if TYPE_CHECKING:`` is an edge of the layer check (auditor.trajio names the
    model's ActuatorLoads that way) and not of the cycle check, since it never runs."""
    assert "auditor.platform.dynamics" in GRAPH["auditor.trajio"]
    assert "auditor.platform.dynamics" not in RUNTIME_GRAPH["auditor.trajio"]
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import a\nimport b\n")
    assert len(_type_checking_only(tree)) == 2  # the import and its alias, not ``import b``
