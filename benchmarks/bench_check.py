"""`auditor check` and `export` on every flight of the corpus, against pymavlink reading the same log.

    python benchmarks/bench_check.py                      # the corpus's one-hour flights
    python benchmarks/bench_check.py --minutes 10         # a quick run on 10-minute flights
    python benchmarks/bench_check.py --flight tilt --flight rotation --command check
    python benchmarks/bench_check.py --tree /path/to/old/clone --tree .   # two trees, same run
    python benchmarks/bench_check.py --hours 10 --flight sample          # a ten-hour log

The flights are :mod:`corpus`'s (written on first use and cached under
``$TMPDIR/auditor_corpus/``): ``sample``, ``cruise``, ``aggressive``,
``tilt``, ``rotation`` and, when the shared real logs are beside the clone,
``real``. For each flight, measured in the same run, each as a separate
process (so imports count):

- pymavlink: ``mavlink_connection`` + ``recv_match`` over the messages the
  audit uses, to the end of the file (the usual script's floor,
  ``_common.read_with_pymavlink``);
- ``check``: ``auditor check LOG --json F --profile`` (with the suggested-scale
  search); the runs per search are read from its profile and its JSON
  (``suggested_scale``);
- ``rrd``: the same with ``--rrd F`` and no profile;
- ``nosuggest``: ``check --json F --no-suggest``;
- ``export``: ``auditor export LOG --out F.csv``;
- ``floor`` (only with ``--command floor``): a process that only reads
  the log into a flight series (numpy, the reader, and for a long log
  numba's fixed cost with the reader's kernels), no audit: auditor's own
  floor. (It imported scipy.signal too while the washout's filters needed
  it; they are compiled now, and a check imports no scipy.signal.)

Each row gives the flight's samples, the runs of the search, the wall time,
the ratio ``pymavlink time / auditor time`` (how many times faster than
pymavlink: above 1 is faster), the same by CPU time (user + system, all
threads: steadier than wall time on a shared machine, but it counts both
cores of a threaded run) and the peak resident memory of the process.
The summary judges each command by its WORST flight against the issue 15
targets (10x faster for ``check``, 5x with ``--rrd``, 20x with
``--no-suggest``, 30x for ``export``).

``--tree PATH`` runs the CLI of another clone (``PYTHONPATH=PATH``), once
per tree given, so an old tree and the new one are compared in the same run
on the same flights and the same pymavlink baseline. Each tree first
audits ``samples/flight.tlog`` and the first flight once, untimed in the
table, so that every compiled kernel is in its cache before the first flight
is timed (the model's kernels load only for flights of 150,000 samples or
more; those runs' times are printed: they include any compilation). ``--hours N`` makes each flight N
times as long, one copy after another on one clock (:mod:`long_log`: a
plain concatenation repeats the vehicle's stamps, which the reader drops as
stale), and measures pymavlink on one copy, multiplied by N.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "samples"))  # long_log
import corpus  # noqa: E402
import long_log  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COMMON = Path(__file__).with_name("_common.py")

# Runs a command and reports its peak resident memory (kB) and CPU time (s) as the last stderr line.
PEAK = (
    "import resource, subprocess, sys; p = subprocess.run(sys.argv[1:]); "
    "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
    "print('PEAK', u.ru_maxrss, u.ru_utime + u.ru_stime, file=sys.stderr); "
    "sys.exit(p.returncode)"
)

#: command -> target ratio (pymavlink time / auditor time), issue 15's Targets table
TARGETS = {"check": 10.0, "rrd": 5.0, "nosuggest": 20.0, "export": 30.0}
#: Not run unless asked: auditor's own floor, what any audit must do before its first cue.
FLOOR = "import sys; from auditor.logs import read_flight; read_flight(sys.argv[1])"
LABELS = {
    "floor": "floor: read only",
    "check": "check --json (with search)",
    "rrd": "check --json --rrd",
    "nosuggest": "check --json --no-suggest",
    "export": "export",
}


@dataclass
class Run:
    """One timed child process."""

    seconds: float
    rss_mb: float
    cpu_s: float
    stderr: str
    returncode: int


@dataclass
class Row:
    """One flight, one command, one tree."""

    tree: str
    flight: str
    command: str
    samples: int | None
    runs: str
    run: Run
    ratio: float
    cpu_ratio: float
    notes: list[str] = field(default_factory=list)


def timed(cmd, env=None, repeat=1, cwd=None):
    """The fastest of ``repeat`` runs of a child process: wall time (s), peak RSS (MB), stderr, exit code."""
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", PEAK, *cmd], capture_output=True, text=True, env=env, cwd=cwd)
        dt = time.perf_counter() - t0
        lines = p.stderr.strip().splitlines()
        last = lines[-1].split() if lines else []
        if len(last) == 3 and last[0] == "PEAK":
            rss_mb, cpu_s, lines = int(last[1]) / 1024, float(last[2]), lines[:-1]
        else:
            rss_mb = cpu_s = float("nan")
        run = Run(dt, rss_mb, cpu_s, "\n".join(lines), p.returncode)
        if best is None or run.seconds < best.seconds:
            best = run
    assert best is not None
    return best


def tree_env(tree):
    """The environment that runs ``tree``'s auditor: its root first on PYTHONPATH, and Python's default
    of writing bytecode caches (an installed auditor has them; without, every process compiles the
    project's sources again, 0.2 s)."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPATH"] = str(tree)
    return env


def search_runs(report, profile):
    """Runs of the suggested-scale search, as the JSON and ``--profile`` give them.

    The JSON's ``suggested_scale.evaluations`` is the search's pipeline runs
    (a number, or runs per search); the profile's header counts every
    pipeline run of the process, and any profile line about the search's
    runs is kept as it is.
    """
    parts = []
    ev = (report or {}).get("suggested_scale", {}).get("evaluations")
    if isinstance(ev, dict):
        parts.append("/".join(f"{k[:5]} {v}" for k, v in ev.items()))
    elif ev is not None:
        parts.append(str(ev))
    for line in profile.splitlines():
        m = re.search(r"(\d+) pipeline runs", line)
        if m:
            parts.append(f"({m.group(1)} in all)")
        elif "search" in line and "run" in line:
            parts.append(line.strip())
    return " ".join(parts) or "-"


def command_line(command, log, tmp):
    """The auditor arguments of ``command`` on ``log``, writing into ``tmp``."""
    json_f = os.path.join(tmp, "r.json")
    if command == "check":
        return ["check", str(log), "--json", json_f, "-q", "--profile"]
    if command == "rrd":
        return ["check", str(log), "--json", json_f, "--rrd", os.path.join(tmp, "r.rrd"), "-q"]
    if command == "nosuggest":
        return ["check", str(log), "--json", json_f, "--no-suggest", "-q"]
    if command == "export":
        return ["export", str(log), "--out", os.path.join(tmp, "f.csv")]
    raise ValueError(command)


def measure(tree, flight, log, command, mav, repeat):
    """Run one command of one tree on one flight."""
    with tempfile.TemporaryDirectory() as tmp:
        if command == "floor":
            cmd = [sys.executable, "-c", FLOOR, str(log)]
        else:
            cmd = [sys.executable, "-m", "auditor", *command_line(command, log, tmp)]
        # from the temporary folder: `python -m` puts the working folder first on sys.path, ahead of
        # PYTHONPATH, so run from inside a clone it would run that clone, whatever --tree says
        run = timed(cmd, env=tree_env(tree), repeat=repeat, cwd=tmp)
        json_f = Path(tmp) / "r.json"
        report = json.loads(json_f.read_text()) if json_f.exists() else None
    notes = []
    if run.returncode not in (0, 1):
        first = next((line for line in run.stderr.splitlines() if line.strip()), "")
        notes.append(f"exit {run.returncode}: {first[:120]}")
    samples = report["samples"] if report else None
    runs = search_runs(report, run.stderr) if command == "check" else "-"
    return Row(str(tree), flight, command, samples, runs, run, mav.seconds / run.seconds, mav.cpu_s / run.cpu_s, notes)


def flight_logs(names, minutes, hours):
    """name -> tlog path of the selected flights (skipping ``real`` when absent), and the skip notes."""
    logs, skipped = {}, []
    for name in names:
        path = corpus.flight_path(name, minutes)
        if path is None:
            skipped.append(f"{name}: skipped, no shared real tlog in {corpus.SHARED_LOGS}")
            continue
        if hours > 1:
            long = path.with_name(f"{path.stem}_x{hours}_shifted.tlog")
            if not long.exists():
                long_log.make(path, long, hours)
            path = long
        logs[name] = path
    return logs, skipped


def print_row(row, tree_label):
    r = row.run
    samples = "-" if row.samples is None else f"{row.samples:,}"
    print(
        f"{tree_label:8s} {row.flight:10s} {LABELS[row.command]:27s} {samples:>10s} {row.runs:>18s} "
        f"{r.seconds:8.2f} {row.ratio:8.2f}x {r.cpu_s:8.2f} {row.cpu_ratio:8.2f}x {r.rss_mb:7.0f}  "
        + " ".join(row.notes),
        flush=True,
    )


#: Flights judged by their seconds, not a ratio: the real logs are 2.4 MB that pymavlink reads in about a
#: second, where a process's fixed costs (imports, numba's set-up) are the whole comparison (issue 28).
FIXED_COST_FLIGHTS = ("real",)


def summary(rows, trees, commands):
    """Each command judged by its worst one-hour flight, per tree; the real logs by their seconds."""
    print("\nworst one-hour flight per command (ratio = pymavlink time / auditor time, higher is faster):")
    for tree in trees:
        for command in commands:
            every = [r for r in rows if r.tree == str(tree) and r.command == command]
            mine = [r for r in every if r.flight not in FIXED_COST_FLIGHTS]
            for r in every:
                if r.flight in FIXED_COST_FLIGHTS and command in TARGETS:
                    label = f"{_label(tree, trees):8s} {LABELS[command]:27s}"
                    print(f"  {label} {r.flight}: {r.run.seconds:.2f} s (fixed costs)")
            if not mine or command not in TARGETS:
                continue
            worst = min(mine, key=lambda r: r.ratio)
            worst_cpu = min(mine, key=lambda r: r.cpu_ratio)
            target = TARGETS[command]
            verdict = "met" if worst.ratio >= target else "NOT met"
            peak = max(mine, key=lambda r: r.run.rss_mb)
            print(
                f"  {_label(tree, trees):8s} {LABELS[command]:27s} worst {worst.ratio:6.2f}x ({worst.flight}), "
                f"target {target:g}x: {verdict}; by CPU time {worst_cpu.cpu_ratio:.2f}x ({worst_cpu.flight}); "
                f"peak RSS {peak.run.rss_mb:.0f} MB ({peak.flight})"
            )


def _label(tree, trees):
    return "tree" if len(trees) == 1 else f"tree{trees.index(tree) + 1}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flight", action="append", choices=corpus.FLIGHTS, help="only these flights (repeatable)")
    ap.add_argument(
        "--command",
        action="append",
        choices=tuple(LABELS),
        help="only these commands (repeatable; floor: only if asked)",
    )
    ap.add_argument("--minutes", type=float, default=60.0, help="length of each generated flight (default 60)")
    ap.add_argument("--hours", type=int, default=1, help="concatenate each flight N times (default 1)")
    ap.add_argument("--tree", action="append", type=Path, help="run this clone's CLI (repeatable; default: this one)")
    ap.add_argument("--repeat", type=int, default=1, help="keep the fastest of N runs of each (default 1)")
    ap.add_argument("--profile", action="store_true", help="also print each check run's --profile (stage times)")
    args = ap.parse_args(argv)
    trees = [t.resolve() for t in (args.tree or [ROOT])]
    commands = args.command or list(TARGETS)
    logs, skipped = flight_logs(args.flight or corpus.FLIGHTS, args.minutes, args.hours)
    # the sample is too short for the model's compiled kernels; the first flight is not
    first = next(iter(logs.values()), ROOT / "samples" / "flight.tlog")
    for tree in trees:
        warm = [
            timed([sys.executable, "-m", "auditor", "check", str(log), "-q"], tree_env(tree), cwd=tempfile.gettempdir())
            for log in (ROOT / "samples" / "flight.tlog", first)
        ]
        print(
            f"{_label(tree, trees)}: {tree} (warm-up checks of samples/flight.tlog and {first.name}: "
            f"{warm[0].seconds:.1f} s, {warm[1].seconds:.1f} s)"
        )
    for note in skipped:
        print(note)
    print(
        f"\n{'tree':8s} {'flight':10s} {'command':27s} {'samples':>10s} {'search runs':>18s} "
        f"{'seconds':>8s} {'ratio':>9s} {'CPU s':>8s} {'CPU ratio':>9s} {'RSS MB':>7s}",
        flush=True,
    )
    rows = []
    for name, log in logs.items():
        one = log if args.hours == 1 else corpus.flight_path(name, args.minutes)
        mav1 = timed([sys.executable, str(COMMON), str(one)], repeat=args.repeat)
        mav = Run(mav1.seconds * args.hours, mav1.rss_mb, mav1.cpu_s * args.hours, "", mav1.returncode)
        note = f" (one copy measured, x{args.hours})" if args.hours > 1 else ""
        print(
            f"{'':8s} {name:10s} {'pymavlink recv_match read':27s} {'':>10s} {'':>18s} {mav.seconds:8.2f} "
            f"{'':>9s} {mav.cpu_s:8.2f} {'':>9s} {mav.rss_mb:7.0f}  {log.stat().st_size / 1e6:.0f} MB{note}",
            flush=True,
        )
        for command in commands:
            for tree in trees:
                row = measure(tree, name, log, command, mav, args.repeat)
                rows.append(row)
                print_row(row, _label(tree, trees))
                if args.profile and command == "check":
                    print("\n".join(" " * 10 + line for line in row.run.stderr.splitlines() if "warning" not in line))
    summary(rows, trees, commands)


if __name__ == "__main__":
    main()
