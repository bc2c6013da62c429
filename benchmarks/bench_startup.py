"""Fixed costs of the command line: start-up, and the first run on an empty numba cache.

Start-up (the default): ``auditor --version``, ``auditor --help`` and
``auditor check --help``, each against ``python -c 'import numpy'`` timed in
the same run (issue 28's target: ``--version`` and ``--help`` at most twice
that), and the sample's whole audit, ``auditor check samples/flight.tlog
--json F`` (target: 1.0 s, warm: every command runs once untimed first). The
commands are run round-robin, ``--runs`` times each, so that the load of a
shared machine falls on all of them alike; each is reported by its median
wall time and median CPU time (user + system, from ``wait4``), and by their
ratios to the baseline's medians.

Every child runs with Python's default of writing bytecode caches
(``PYTHONDONTWRITEBYTECODE`` is dropped from its environment): an installed
auditor has them, and without them each process compiles the project's
sources again (0.2 s of the sample's check).

``--first-run``: ``auditor check FLIGHT --json F -q`` on an empty numba cache
(``NUMBA_CACHE_DIR`` set to a new temporary directory, so that every kernel
compiles), then the same command again with that cache (the warm run),
``--pairs`` times; the medians of both and their ratio (target: at most 2).
Between the two it waits for the compile-ahead child (``auditor.ahead``)
to finish, and says how long it went on after the first run returned; the
CPU column is the check's process alone, not the child's.
The flight is a corpus flight (``benchmarks/corpus.py``, one hour by
default, cached under ``$TMPDIR/auditor_corpus``) or any log given with
``--log``.

``--kernels``: where the first run's compilation goes. One ``check`` on an
empty cache, in a child that times every compilation of the project's
kernels (``numba``'s ``Dispatcher.compile``, CPU time, each top-level call
with the kernels it calls and the numba overloads they pull in) and prints
them with their signatures.

``--tree DIR`` (repeatable) times another checkout too, in the same run:
its root goes first on ``PYTHONPATH``.

    python benchmarks/bench_startup.py                      # start-up, 15 runs of each
    python benchmarks/bench_startup.py --tree /tmp/old --tree .
    python benchmarks/bench_startup.py --first-run          # cruise, one hour, 3 pairs
    python benchmarks/bench_startup.py --first-run --flight tilt --pairs 2
    python benchmarks/bench_startup.py --kernels            # compile time by kernel, one first run
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import corpus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ("import numpy", [sys.executable, "-c", "import numpy"])
COMMANDS = {
    "--version": ["--version"],
    "--help": ["--help"],
    "check --help": ["check", "--help"],
    "check sample": ["check", "samples/flight.tlog", "--json", os.path.join(tempfile.gettempdir(), "bench.json")],
}
#: the exit status each command should end with (the sample fails its limits)
EXPECTED = {"check sample": 1}
#: the sample's whole check, warm: at most this many seconds (issue 28's table)
SAMPLE_TARGET_S = 1.0
#: the start-up target: at most this many times ``import numpy`` (issue 28, item 4)
STARTUP_TARGET = 2.0
#: the first run's target: at most this many times the warm run (issue 28, item 5)
FIRST_RUN_TARGET = 2.0


def run(cmd: list[str], env: dict | None = None, cwd: Path | None = None) -> tuple[float, float, int]:
    """Wall time (s), CPU time of the child (user + system, s) and exit status of one process."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_utime + usage.ru_stime, p.returncode


def tree_env(tree: Path | None, **extra: str) -> dict:
    """The environment that runs ``tree``'s auditor (its root first on PYTHONPATH), or this one.

    The child also runs in the tree (:func:`tree_dir`): ``python -m`` and ``-c`` put their working
    directory first on ``sys.path``, before PYTHONPATH."""
    env = dict(os.environ, **extra)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # an installed auditor has its bytecode caches
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    return env


def tree_dir(tree: Path | None) -> Path:
    """The working directory of a child that runs ``tree``'s auditor."""
    return ROOT if tree is None else tree


def startup(trees: list[Path | None], runs: int) -> None:
    """Time the start-up commands of each tree against ``import numpy``, round-robin."""
    jobs: list[tuple] = [(None, *BASELINE, None)]
    for tree in trees:
        for label, argv in COMMANDS.items():
            jobs.append((tree, label, [sys.executable, "-m", "auditor", *argv], tree_env(tree)))
    times: dict[int, list[tuple[float, float]]] = {i: [] for i in range(len(jobs))}
    for r in range(runs + 1):  # the first round warms the caches (bytecode, numba's, the OS's), untimed
        for i, (tree, label, cmd, env) in enumerate(jobs):
            wall, cpu, code = run(cmd, env, tree_dir(tree))
            if code != EXPECTED.get(label, 0):
                sys.exit(f"bench_startup: {' '.join(cmd)} exited with {code}")
            if r:
                times[i].append((wall, cpu))
    med = {i: (statistics.median(w for w, _ in t), statistics.median(c for _, c in t)) for i, t in times.items()}
    base_wall, base_cpu = med[0]
    print(f"start-up, median of {runs} runs each, round-robin (wall s, CPU s, ratio to `import numpy`)")
    print(f"{'tree':<28}{'command':<16}{'wall':>8}{'CPU':>8}{'x wall':>9}{'x CPU':>8}  target")
    print(f"{'':<28}{'import numpy':<16}{base_wall:>8.3f}{base_cpu:>8.3f}{1.0:>9.2f}{1.0:>8.2f}")
    for i, (tree, label, _, _) in enumerate(jobs[1:], 1):
        wall, cpu = med[i]
        rw, rc = wall / base_wall, cpu / base_cpu
        met = "met" if rw <= STARTUP_TARGET else "NOT met"
        target = "" if label == "check --help" else f"  <= {STARTUP_TARGET:g}: {met}"
        if label == "check sample":
            target = f"  <= {SAMPLE_TARGET_S:g} s: {'met' if wall <= SAMPLE_TARGET_S else 'NOT met'}"
        name = str(tree) if tree is not None else "(this checkout)"
        print(f"{name[-27:]:<28}{label:<16}{wall:>8.3f}{cpu:>8.3f}{rw:>9.2f}{rc:>8.2f}{target}")


def first_run(trees: list[Path | None], log: Path, pairs: int) -> None:
    """Time ``check LOG --json F -q`` on an empty numba cache, then warm, ``pairs`` times per tree."""
    print(f"first run on an empty numba cache vs the warm run (the second in a row), {log}, {pairs} pairs")
    print(f"{'tree':<28}{'run':<8}{'wall':>8}{'CPU':>8}   (medians; each pair: first / warm)")
    for tree in trees:
        first, warm, after = [], [], []
        for _ in range(pairs):
            cache = Path(tempfile.mkdtemp(prefix="auditor_numba_"))
            try:
                with tempfile.TemporaryDirectory() as tmp:
                    cmd = [sys.executable, "-m", "auditor", "check", str(log), "--json", f"{tmp}/r.json", "-q"]
                    env = tree_env(tree, NUMBA_CACHE_DIR=str(cache))
                    for store in (first, warm):
                        wall, cpu, code = run(cmd, env, tree_dir(tree))
                        if code not in (0, 1):
                            sys.exit(f"bench_startup: {' '.join(cmd)} exited with {code}")
                        store.append((wall, cpu))
                        if store is first:
                            after.append(wait_ahead(env, tree_dir(tree)))
            finally:
                shutil.rmtree(cache, ignore_errors=True)
        name = str(tree) if tree is not None else "(this checkout)"
        fw, fc = statistics.median(w for w, _ in first), statistics.median(c for _, c in first)
        ww, wc = statistics.median(w for w, _ in warm), statistics.median(c for _, c in warm)
        each = ", ".join(f"{a[0]:.1f}/{b[0]:.1f}" for a, b in zip(first, warm))
        print(f"{name[-27:]:<28}{'first':<8}{fw:>8.2f}{fc:>8.2f}   {each} s wall")
        print(f"{'':<28}{'warm':<8}{ww:>8.2f}{wc:>8.2f}")
        verdict = "met" if fw / ww <= FIRST_RUN_TARGET else "NOT met"
        print(f"{'':<28}{'ratio':<8}{fw / ww:>8.2f}{fc / wc:>8.2f}   target <= {FIRST_RUN_TARGET:g} (wall): {verdict}")
        if any(a is not None for a in after):
            waited = ", ".join("-" if a is None else f"{a:.1f}" for a in after)
            print(f"{'':<28}the compile-ahead child went on for {waited} s (wall) after the first run returned")


#: Prints the lock a compile-ahead child holds while it compiles into this cache (auditor.ahead).
LOCK_PROBE = "from auditor.ahead import _lock_path; print(_lock_path())"


def wait_ahead(env: dict, cwd: Path) -> float | None:
    """Wait until no compile-ahead child holds the cache's lock (it goes on compiling the reader's
    kernels after the first run returns; the warm run must not share the machine with it nor miss
    its kernels). The seconds waited, or None for a tree without one."""
    import fcntl

    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", LOCK_PROBE], env=env, cwd=cwd, capture_output=True, text=True)
    if p.returncode != 0:
        return None
    with open(p.stdout.strip(), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
    return time.perf_counter() - t0


#: The child of ``--kernels``: the command line with each top-level kernel compilation timed.
KERNEL_PROBE = """
import sys, time, atexit, threading
import numba.core.dispatcher as d
compile_, local, rows = d.Dispatcher.compile, threading.local(), {}
def timed(self, sig):  # the model compiles from its worker threads: nesting is counted per thread
    depth = getattr(local, "depth", 0)
    local.depth = depth + 1
    c0 = time.thread_time()
    try:
        return compile_(self, sig)
    finally:
        local.depth = depth
        if depth == 0:
            key = (self.py_func.__module__ + "." + self.py_func.__name__, str(sig))
            rows[key] = rows.get(key, 0.0) + time.thread_time() - c0
d.Dispatcher.compile = timed
@atexit.register
def show():
    print(f"KERNELS {sum(rows.values()):.2f} s of CPU compiling, {len(rows)} kernel signatures", file=sys.stderr)
    for (name, sig), cpu in sorted(rows.items(), key=lambda kv: -kv[1]):
        print(f"KERNELS {cpu:6.2f}  {name}  {sig}", file=sys.stderr)
from auditor.cli import main
sys.exit(main(sys.argv[1:]))
"""


def kernels(trees: list[Path | None], log: Path) -> None:
    """One first run per tree on an empty cache, each kernel's compilation timed (CPU)."""
    for tree in trees:
        cache = Path(tempfile.mkdtemp(prefix="auditor_numba_"))
        try:
            with tempfile.TemporaryDirectory() as tmp:
                argv = ["check", str(log), "--json", f"{tmp}/r.json", "-q"]
                env = tree_env(tree, NUMBA_CACHE_DIR=str(cache))
                cmd = [sys.executable, "-c", KERNEL_PROBE, *argv]
                p = subprocess.run(cmd, env=env, cwd=tree_dir(tree), capture_output=True, text=True)
        finally:
            shutil.rmtree(cache, ignore_errors=True)
        print(f"{tree or '(this checkout)'}: first run of check {log.name}, compilation by kernel (CPU s)")
        lines = [line.removeprefix("KERNELS ") for line in p.stderr.splitlines() if line.startswith("KERNELS ")]
        if not lines:
            sys.exit(f"bench_startup: the probe printed nothing:\n{p.stderr}")
        for line in lines:
            print("  " + (line if len(line) < 200 else line[:197] + "..."))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=15, help="start-up: runs of each command (default 15)")
    ap.add_argument("--first-run", action="store_true", help="time the first check on an empty numba cache")
    ap.add_argument("--kernels", action="store_true", help="the first run's compile time, kernel by kernel")
    ap.add_argument("--flight", default="cruise", choices=corpus.FLIGHTS, help="--first-run, --kernels: corpus flight")
    ap.add_argument("--minutes", type=float, default=60.0, help="--first-run: corpus flight length (default 60)")
    ap.add_argument("--log", type=Path, help="--first-run: this log instead of a corpus flight")
    ap.add_argument("--pairs", type=int, default=3, help="--first-run: first/warm pairs (default 3)")
    ap.add_argument("--tree", type=Path, action="append", help="a checkout to time (repeatable; default this one)")
    args = ap.parse_args()
    trees: list[Path | None] = [t.resolve() for t in args.tree] if args.tree else [None]
    if args.first_run or args.kernels:
        log = args.log or corpus.flight_path(args.flight, args.minutes)
        if log is None:
            sys.exit(f"bench_startup: no {args.flight} flight here")
        if args.kernels:
            kernels(trees, log)
        if args.first_run:
            first_run(trees, log, args.pairs)
    else:
        startup(trees, args.runs)


if __name__ == "__main__":
    main()
