"""The ``auditor`` command line (httpie's split).

- argument definitions live in each command module's ``add_parser``;
- :func:`main` maps exceptions to one line on stderr and an
  :class:`~auditor.status.ExitStatus`;
- the work is each module's ``run(args) -> ExitStatus``, which raises;
- :func:`run` is the process (the console script and ``python -m auditor``):
  :func:`main`, with the garbage collector told that what exists before and
  after it is never garbage.

A command's module is imported only when that command runs (or its own
``--help`` is asked for): :data:`COMMANDS` holds each command's name and
one-line help, so ``auditor --version`` and ``auditor --help`` import no
command module, and ``auditor check ...`` builds check's parser alone (the
other commands get a bare parser with their one-line help). Within a
command module, heavy imports (the readers, the model, scipy, pandas,
rerun) stay inside ``run`` (see :mod:`auditor.commands`).
"""

import argparse  # noqa: E402
import gc  # noqa: E402
import importlib  # noqa: E402
import sys  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

from auditor import commands, startup  # noqa: E402  (startup: its T_START is where start-up is counted from)
from auditor.failures import classify  # noqa: E402
from auditor.outputs import PipeSafe  # noqa: E402
from auditor.status import ExitStatus  # noqa: E402
from auditor.version import __version__  # noqa: E402

#: Every command, in the order --help lists them: its name (its module is ``auditor.commands.NAME``,
#: whose ``add_parser`` defines it) and the one-line help ``auditor --help`` shows, which must be the
#: one its ``add_parser`` gives (tests/test_startup.py holds them equal).
COMMANDS: tuple[tuple[str, str], ...] = (
    ("check", "audit a flight log against a platform: exit 0 pass, 1 fail, 2 could not audit"),
    ("batch", "audit every log x platform x cueing into a results table: exit 0 all pass, 1 any not"),
    ("tune", "tune the classical washout for flights: the best fidelity that passes every limit at scale 1"),
    ("serve", "run the audit service: upload a log over HTTP or the web page, get a verdict, reports, a recording"),
    ("submit", "audit a log on an `auditor serve` service; with --wait, its summary and exit code are check's"),
    ("replay", "stream an audited demand to a motion platform in real time (audits first; refuses what fails)"),
    ("emulate", "a motion platform on UDP that checks every set-point it receives (to rehearse replay)"),
    ("view", "open a recording written by `check --rrd` in the Rerun viewer, at the worst violation"),
    ("inspect", "duration, vehicles, message counts and rates, chosen sources, gaps and warnings of a log"),
    ("export", "write the flight series of a log as CSV (t,roll,pitch,yaw,p,q,r,fx,fy,fz)"),
    ("cue", "motion cueing: flight log or CSV -> platform demand (TRAJ.csv)"),
    ("cueing", "cueing parameters (show)"),
    ("platform", "show a platform description"),
    ("demand", "leg lengths, speeds and forces for a platform trajectory (TRAJ CSV)"),
    ("sine", "per-leg peaks of one sinusoidal DOF (paper Eq 18) and where each limit binds"),
    (
        "envelope",
        "largest sinusoid amplitude per DOF and frequency the platform can follow (Eq 18), "
        "or the heaviest payload against frequency (Eq 17)",
    ),
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line and exit code 2."""

    def error(self, message):
        self.exit(ExitStatus.ERROR, f"{self.prog}: error: {message}\n")


def build_parser(full: frozenset[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser: one sub-command per entry of :data:`COMMANDS`.

    ``full`` names the commands whose own parser (their module's
    ``add_parser``, which imports the module) is built; the others get a
    bare parser that has only their one-line help, enough for
    ``auditor --help`` and for a usage error naming every command. None:
    every command in full (the documentation test walks them all).
    """
    parser = _Parser(
        prog="auditor",
        description="Audit a flight log against a Stewart motion platform's limits.",
        epilog="Exit status: 0 pass, 1 a limit is exceeded, 2 unusable input or option, 3 internal error (a bug).",
    )
    parser.add_argument("--version", action="version", version=f"auditor {__version__}")
    parser.add_argument("--traceback", action="store_true", help=TRACEBACK_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, help_ in COMMANDS:
        if full is None or name in full:
            importlib.import_module(f"auditor.commands.{name}").add_parser(sub)
        else:
            sub.add_parser(name, help=help_)
    for p in _subparsers(parser):
        # also after the sub-command; SUPPRESS keeps a value given before it
        p.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS, help=TRACEBACK_HELP)
    return parser


def chosen_command(argv: list[str]) -> str | None:
    """The command ``argv`` runs: its first word that is not a top-level option, or None if that
    names no command (argparse then says so)."""
    names = {name for name, _ in COMMANDS}
    for i, word in enumerate(argv):
        if word == "--":
            word = argv[i + 1] if i + 1 < len(argv) else ""
        elif word.startswith("-") and word != "-":
            continue  # the top-level options take no value: the next word may be the command
        return word if word in names else None
    return None


TRACEBACK_HELP = "on an error, print the Python traceback too (for a bug report)"


def _subparsers(parser):
    """Every sub-command parser below ``parser``, nested ones included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in dict.fromkeys(action.choices.values()):  # aliases map to the same parser
                yield p
                yield from _subparsers(p)


def main(argv=None) -> int:
    """Run the command line; return the exit status instead of raising.

    0 and 1 are the command's verdict; 2 an input or option it cannot use,
    with one line on stderr naming the file or option; 3 an internal error
    (a bug), one line unless ``--traceback``. Python warnings raised while
    the command runs are held back: after a failure (2 or 3) they are
    dropped, as the one line says what went wrong; after a run that
    finishes they are printed once each, one line apiece, as
    ``auditor: warning: ...``.
    """
    words = sys.argv[1:] if argv is None else list(argv)
    command = chosen_command(words)
    parser = build_parser(frozenset(() if command is None else (command,)))
    try:
        args = parser.parse_args(words)
    except SystemExit as e:  # --help (0) or a usage error (2)
        return int(e.code or 0)
    if not hasattr(args, "run"):  # argparse found a command chosen_command did not: every parser in full
        args = build_parser().parse_args(words)
    show_tb = bool(getattr(args, "traceback", False))
    commands.set_stage(None)
    stdout, sys.stdout = sys.stdout, PipeSafe(sys.stdout)  # `| head` ends the printing, not the command
    try:
        with warnings.catch_warnings(record=True) as caught:  # the filters in force stay; only the output is held
            status, line = _run(args, show_tb)
    finally:
        sys.stdout = stdout
    if line:
        print(line, file=sys.stderr)
    elif caught and status in (ExitStatus.PASS, ExitStatus.FAIL):  # a command's own exit 2 printed its line
        for text in dict.fromkeys(_warning_line(w) for w in caught):
            print(text, file=sys.stderr)
    return status


#: Commands that stream frames to a rig in real time: no compile-ahead child competes with them for the
#: cores (each kernel they call is compiled in their own process, before the first frame leaves).
REAL_TIME = ("replay", "emulate")


def _run(args, show_tb: bool) -> tuple[int, str | None]:
    """Run the command: (exit status, the one error line or None). The line is
    :func:`auditor.failures.classify`'s, as batch rows and service jobs report it."""
    try:
        if args.command not in REAL_TIME:
            from auditor import ahead  # the first long read on an empty numba cache: kernels compiled aside

            ahead.enable()
        return int(args.run(args)), None
    except KeyboardInterrupt:
        return 130, "auditor: interrupted"
    except Exception as e:
        _traceback(show_tb)
        stage = commands.current_stage() or f"running `{args.command}`"
        status, line = classify(e, name=_input_name(args), stage=stage)
        if status == ExitStatus.ERROR:
            return int(status), f"auditor: error: {line}"
        return int(status), f"auditor: {line}" + ("" if show_tb else " (--traceback for details)")


def _input_name(args) -> str | None:
    """The input file a command was given (an out-of-memory line starts with it)."""
    return next((str(getattr(args, k)) for k in ("log", "input", "traj") if getattr(args, k, None)), None)


def _traceback(show: bool) -> None:
    if show:
        traceback.print_exc(file=sys.stderr)


def _warning_line(w: warnings.WarningMessage) -> str:
    where = f"{Path(w.filename).name}:{w.lineno}" if w.filename else ""
    msg = str(w.message).strip().splitlines()[0] if str(w.message).strip() else ""
    return f"auditor: warning: {w.category.__name__}: {msg}" + (f" ({where})" if where else "")


def run() -> None:
    """The whole process: :func:`main`'s status as the exit status.

    Everything alive before the command (the modules imported) and after it
    is long-lived by then, so it is frozen out of the garbage collector's
    reach (:func:`gc.freeze`). At the end this matters: the interpreter's
    finalisation runs full collections over every object still tracked, and
    after numba has loaded a kernel (its type system and registries, about a
    million objects) they took 0.4-0.6 s of a one-hour check's exit. Objects
    are still freed by their reference counts; only cyclic garbage made
    before a freeze stays. In-process callers of :func:`main` (tests, a
    program) keep their own collector as it is. It also marks the process as
    the command's alone (:data:`auditor.startup.WHOLE_PROCESS`), which lets
    ``check --rrd`` record without pandas.
    """
    startup.WHOLE_PROCESS = True
    gc.freeze()
    status = main()
    gc.freeze()
    sys.exit(status)


if __name__ == "__main__":
    run()
