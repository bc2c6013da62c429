"""Start-up: the command line imports a command's module only when that command runs, and the
kernels avoid constructs whose compilation costs seconds on an empty numba cache.

The import cases run ``auditor.cli.main`` in a fresh interpreter and read its ``sys.modules``
afterwards: what ``auditor --version`` loaded is exactly what it paid for at start-up.
"""

import argparse
import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from auditor import cli

ROOT = Path(__file__).resolve().parents[1]

_PROBE = """
import contextlib, io, json, sys
from auditor import cli
with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    code = cli.main({argv!r})
print(json.dumps([code, sorted(sys.modules)]))
"""

#: Libraries no start-up may load: numpy, and what comes with the work (readers, model, reports).
HEAVY = ("numpy", "scipy", "numba", "pandas", "matplotlib", "rerun", "pymavlink", "pyulog", "llvmlite")
#: Project packages that only a command's work loads.
WORK = ("auditor.logs", "auditor.platform", "auditor.audit", "auditor.replay", "cueing", "perception", "reports")


def _loaded(argv: list[str]) -> tuple[int, list[str]]:
    """Exit status of ``auditor ARGV`` and every module it loaded, in a fresh interpreter."""
    code = _PROBE.format(argv=argv)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    status, modules = json.loads(r.stdout.strip().splitlines()[-1])
    return status, modules


def _offenders(modules: list[str], allowed_commands: tuple[str, ...] = ()) -> list[str]:
    """The heavy libraries, work packages and command modules (other than ``allowed_commands``) loaded."""
    bad = []
    for m in modules:
        heavy = m.split(".")[0] in HEAVY or any(m == w or m.startswith(w + ".") for w in WORK)
        command = m.startswith("auditor.commands.") and m.split(".")[2] not in ("options", *allowed_commands)
        if heavy or command:
            bad.append(m)
    return bad


@pytest.mark.parametrize("argv", [["--version"], ["--help"], [], ["no-such-command"], ["--traceback", "--version"]])
def test_the_top_level_loads_no_command_and_no_numpy(argv):
    """``auditor --version`` and ``--help`` (and a usage error) import no command module and no
    numpy: before the lazy registry they imported all sixteen command modules, numpy and the
    platform model (0.5-0.8 s, against 0.3-0.5 s for ``python -c 'import numpy'``)."""
    status, modules = _loaded(argv)
    assert status == (0 if "--version" in argv or "--help" in argv else 2)
    assert not _offenders(modules), _offenders(modules)


def test_a_command_help_loads_its_own_module_only():
    """``auditor check --help`` builds check's parser alone: its module, none of the others', and
    no numpy (the envelope and the model are imported when check runs)."""
    status, modules = _loaded(["check", "--help"])
    assert status == 0
    assert "auditor.commands.check" in modules
    assert not _offenders(modules, ("check",)), _offenders(modules, ("check",))


def test_the_probe_sees_what_a_command_loads():
    """The probe can fail: a command that runs loads its module and its work (numpy, the model)."""
    status, modules = _loaded(["platform", "show"])
    assert status == 0
    assert "auditor.commands.platform" in modules and "numpy" in modules
    assert _offenders(modules, ("platform",))


def test_a_washout_check_loads_no_optimal_solver(tmp_path):
    """``auditor check`` of a washout does not import the optimal cueing's solver: scipy.sparse
    and osqp came with the evaluator's import of the optimal module (0.13-0.16 s of the sample's
    check); ``--cueing optimal`` imports them when it solves."""
    sample = str(ROOT / "samples" / "flight.tlog")
    status, modules = _loaded(["check", sample, "--no-suggest", "--json", str(tmp_path / "r.json")])
    assert status in (0, 1)
    assert "auditor.audit.pipeline" in modules  # the probe saw the audit
    assert not [m for m in modules if m in ("scipy.sparse", "osqp", "auditor.audit.optimal")]


def _choices(parser: argparse.ArgumentParser) -> argparse._SubParsersAction:
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def test_the_registry_is_every_command_with_its_own_help():
    """``cli.COMMANDS`` lists every module of ``auditor/commands`` with the one-line help its
    ``add_parser`` gives, in the order of --help; the light top-level help is the full one."""
    modules = sorted(
        p.stem for p in (ROOT / "auditor" / "commands").glob("*.py") if p.stem not in ("__init__", "options")
    )
    assert sorted(name for name, _ in cli.COMMANDS) == modules
    full = _choices(cli.build_parser())
    assert [(a.dest, a.help) for a in full._choices_actions] == list(cli.COMMANDS)
    assert cli.build_parser(frozenset()).format_help() == cli.build_parser().format_help()


@pytest.mark.parametrize("name", [name for name, _ in cli.COMMANDS])
def test_a_chosen_command_has_its_full_parser(name):
    """Built alone, a command's parser (its usage, options and nested actions) is the one the full
    parser has."""
    alone = _choices(cli.build_parser(frozenset({name}))).choices[name]
    full = _choices(cli.build_parser()).choices[name]
    assert alone.format_help() == full.format_help()
    for sub_alone, sub_full in zip(cli._subparsers(alone), cli._subparsers(full), strict=True):
        assert sub_alone.format_help() == sub_full.format_help()


@pytest.mark.parametrize(
    "argv, command",
    [
        (["check", "LOG"], "check"),
        (["--traceback", "check", "LOG", "--json", "F"], "check"),
        (["--trace", "inspect", "LOG"], "inspect"),  # argparse takes a prefix of a long option
        (["--", "export", "LOG"], "export"),
        (["platform", "show"], "platform"),
        (["--version"], None),
        ([], None),
        (["chek", "LOG"], None),
        (["-", "check"], None),
    ],
)
def test_the_chosen_command(argv, command):
    assert cli.chosen_command(argv) == command


def test_a_command_runs_through_the_light_parser(capsys):
    """``main`` parses with the chosen command's parser and runs it (exit 0, its output)."""
    assert cli.main(["platform", "show"]) == 0
    assert "base" in capsys.readouterr().out.lower()


# -- the kernels: what costs seconds to compile ------------------------------------------------

KERNEL_MODULES = (
    "auditor/platform/_compiled.py",
    "auditor/logs/_fast.py",
    "cueing/_compiled.py",
)


def _jitted(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and any("njit" in ast.unparse(d) for d in node.decorator_list):
            yield node


def _slice_assignments(tree: ast.Module) -> list[str]:
    """Every assignment to an array slice inside a jitted function of ``tree``."""
    found = []
    for fn in _jitted(tree):
        for node in ast.walk(fn):
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
                targets = [node.target]
            else:
                continue
            for sub in (s for t in targets for s in ast.walk(t)):
                if isinstance(sub, ast.Subscript) and any(isinstance(x, ast.Slice) for x in ast.walk(sub.slice)):
                    found.append(f"{fn.name}: {ast.unparse(node)[:60]}")
    return found


@pytest.mark.parametrize("path", KERNEL_MODULES)
def test_no_kernel_assigns_to_a_slice(path):
    """No compiled kernel assigns to an array slice (``A[:, :] = B``).

    For every slice assignment from an array numba compiles the ValueError it raises on a shape
    mismatch, whose message is formatted at run time (``str`` of each dimension, ``join``, an
    f-string): the unicode machinery. One ``M6[:, :] = A`` in ``_compiled.dynamics`` made it
    compile in 9.3-11.8 s of CPU on an empty cache, 4.3 s without it (``ol_raise_with_shape_context``
    and the string overloads it pulls in were 7 s of the inclusive compile times). A loop over
    the elements is the same copy and compiles in milliseconds.
    """
    found = _slice_assignments(ast.parse((ROOT / path).read_text()))
    assert not found, found


def test_the_slice_check_can_fail():
    """The check above finds slice assignments where there are, and none in plain Python."""
    code = (
        "import numba\n@numba.njit(cache=True)\ndef f(a, b):\n    a[:, :] = b\n    a[0, 1:] += 1.0\n    a[0, 0] = 1.0\n"
        "def g(a, b):\n    a[:] = b\n"
    )
    assert [f.split(":")[0] for f in _slice_assignments(ast.parse(code))] == ["f", "f"]


def test_the_process_entry_freezes_the_collector_and_exits_with_mains_status(monkeypatch):
    """`auditor` (cli.run): main's status is the exit status, and what exists before and after the
    command is frozen out of the collector (the finalisation's full collections over numba's objects
    took 0.4-0.6 s of a long check's exit); in-process main() leaves the collector alone."""
    import gc

    from auditor import cli

    seen = []
    real = cli.main
    monkeypatch.setattr(cli, "main", lambda: seen.append(gc.get_freeze_count()) or 1)
    gc.unfreeze()
    try:
        with pytest.raises(SystemExit) as e:
            cli.run()
        assert e.value.code == 1
        assert seen[0] > 0 and gc.get_freeze_count() > 0  # frozen before main, and again after it
    finally:
        gc.unfreeze()
    assert real(["--version"]) == 0 and gc.get_freeze_count() == 0
