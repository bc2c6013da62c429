"""Benchmark: size and write time of the Rerun recording of a one-hour audit, and what ``--rrd`` adds.

Run: ``/work/venv/bin/python benchmarks/bench_recording.py [LOG]`` from the
repository root. LOG defaults to ``/tmp/auditor_hour.tlog`` when it exists,
otherwise a synthetic one-hour 50 Hz flight (as ``bench_cueing.py``). Prints

- the audit's wall time (the baseline, measured in the same run) and the
  best of 3 write times of :func:`reports.recording.write_recording`, also
  as a fraction of the audit;
- the file size, against the raw float64 bytes of the series it holds
  (``np.save`` of the same arrays, the other baseline);
- the size at 3D display rates of 5, 10 (default) and 25 Hz;
- the largest entities, uncompressed, read back with ``rerun.chunk``.

``--corpus`` measures instead what ``--rrd`` adds to a check, on every flight
of the corpus (``corpus.py``'s one-hour flights and the real logs where
present; ``--flight`` for some)::

    python benchmarks/bench_recording.py --corpus [--repeat 3] [--tree OLD --tree .]

Each repeat runs, one after another, as separate processes (imports count)
from the temporary folder, ``auditor check LOG --json F -q --profile``
(``check``), the same with ``--rrd R`` (``rrd``) and
``check LOG --json F --no-suggest -q`` (``nosuggest``). Per flight it prints
the medians of the wall and the CPU time (user + system, all threads), the
recording stage's own time from ``--profile``, and the addition
``rrd - check`` as a fraction of ``nosuggest``; the summary judges by the
worst flight against issue 28's target (the addition at most half of
``check --no-suggest``). Both differences are of medians of runs made in the
same run, so a loaded machine moves all three; the CPU figures are the
steadier. ``--tree`` runs another clone's CLI (as ``bench_check.py``), each
tree warmed once first (its compiled kernels, rerun's bytecode).
"""

import argparse
import re
import statistics
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from auditor import check  # noqa: E402
from reports.recording import DISPLAY_RATE_HZ, write_recording  # noqa: E402

HOUR_LOG = Path("/tmp/auditor_hour.tlog")
#: Issue 28's target: what --rrd adds to a check at most this fraction of check --no-suggest.
TARGET = 0.5
COMMANDS = ("check", "rrd", "nosuggest")


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def corpus_command(command, log, tmp):
    """The ``auditor`` arguments of one of :data:`COMMANDS` on ``log``, writing into ``tmp``."""
    json_f = str(Path(tmp) / "r.json")
    if command == "check":
        return ["check", str(log), "--json", json_f, "-q", "--profile"]
    if command == "rrd":
        return ["check", str(log), "--json", json_f, "--rrd", str(Path(tmp) / "r.rrd"), "-q", "--profile"]
    if command == "nosuggest":
        return ["check", str(log), "--json", json_f, "--no-suggest", "-q"]
    raise ValueError(command)


def recording_stage(stderr):
    """The recording stage's seconds in a ``--profile`` (NaN without one)."""
    m = re.search(r"^\s*recording\s+([0-9.]+) s", stderr, re.MULTILINE)
    return float(m.group(1)) if m else float("nan")


def measure_flight(tree, log, repeat):
    """command -> list of bench_check.Run, ``repeat`` rounds of the three commands in turn."""
    import bench_check

    runs = {c: [] for c in COMMANDS}
    for _ in range(repeat):
        for command in COMMANDS:
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [sys.executable, "-m", "auditor", *corpus_command(command, log, tmp)]
                run = bench_check.timed(cmd, env=bench_check.tree_env(tree), cwd=tmp)
            if run.returncode not in (0, 1):
                raise SystemExit(f"{command} on {log} exited {run.returncode}: {run.stderr.strip()[:300]}")
            runs[command].append(run)
    return runs


def flight_row(runs):
    """Medians of one flight's runs: wall and CPU of each command, the recording stage, the additions."""
    med = {
        c: (statistics.median(r.seconds for r in rs), statistics.median(r.cpu_s for r in rs)) for c, rs in runs.items()
    }
    add, add_cpu = med["rrd"][0] - med["check"][0], med["rrd"][1] - med["check"][1]
    return {
        "med": med,
        "stage": statistics.median(recording_stage(r.stderr) for r in runs["rrd"]),
        "add": add,
        "add_cpu": add_cpu,
        "frac": add / med["nosuggest"][0],
        "frac_cpu": add_cpu / med["nosuggest"][1],
    }


def corpus_main(args):
    import bench_check
    import corpus

    trees = [t.resolve() for t in (args.tree or [ROOT])]
    logs, skipped = bench_check.flight_logs(args.flight or corpus.FLIGHTS, args.minutes, 1)
    first = next(iter(logs.values()))
    for i, tree in enumerate(trees):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "auditor", "check", str(first), "-q", "--no-suggest", "--rrd", f"{tmp}/w.rrd"]
            warm = bench_check.timed(cmd, env=bench_check.tree_env(tree), cwd=tmp)
        print(f"tree{i + 1}: {tree} (warm-up check --rrd of {first.name}: {warm.seconds:.1f} s)", flush=True)
    for note in skipped:
        print(note)
    print(
        f"\nmedians of {args.repeat} runs each; s wall / s CPU; addition = rrd - check; "
        f"fraction = addition / nosuggest (target <= {TARGET:g})"
    )
    print(
        f"{'tree':6s} {'flight':10s} {'check':>12s} {'rrd':>12s} {'nosuggest':>12s} {'stage':>6s} "
        f"{'addition':>12s} {'fraction':>12s}",
        flush=True,
    )
    rows = []
    for name, log in logs.items():
        for i, tree in enumerate(trees):
            row = flight_row(measure_flight(tree, log, args.repeat))
            rows.append((i, name, row))
            cell = {c: f"{row['med'][c][0]:5.1f} /{row['med'][c][1]:5.1f}" for c in COMMANDS}
            print(
                f"tree{i + 1:<2d} {name:10s} {cell['check']:>12s} {cell['rrd']:>12s} {cell['nosuggest']:>12s} "
                f"{row['stage']:6.2f} {row['add']:5.2f} /{row['add_cpu']:5.2f} "
                f"{row['frac']:5.2f} /{row['frac_cpu']:5.2f}",
                flush=True,
            )
    print("\nworst flight (largest fraction):")
    for i in range(len(trees)):
        mine = [(name, row) for j, name, row in rows if j == i]
        name, worst = max(mine, key=lambda x: x[1]["frac"])
        name_cpu, worst_cpu = max(mine, key=lambda x: x[1]["frac_cpu"])
        verdict = "met" if worst["frac"] <= TARGET else "NOT met"
        print(
            f"  tree{i + 1} {worst['frac']:.2f} ({name}), target <= {TARGET:g}: {verdict}; "
            f"by CPU time {worst_cpu['frac_cpu']:.2f} ({name_cpu})"
        )


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", nargs="?", help="the log of the write-time and size measurement")
    ap.add_argument("--corpus", action="store_true", help="what --rrd adds to check, on every corpus flight")
    ap.add_argument("--flight", action="append", help="with --corpus: only these flights (repeatable)")
    ap.add_argument("--minutes", type=float, default=60.0, help="with --corpus: generated flights' length (60)")
    ap.add_argument("--repeat", type=int, default=3, help="with --corpus: runs of each command (median; 3)")
    ap.add_argument("--tree", action="append", type=Path, help="with --corpus: this clone's CLI (repeatable)")
    args = ap.parse_args(argv)
    if args.corpus:
        return corpus_main(args)
    return write_main([args.log] if args.log else [])


def write_main(argv):
    if argv:
        log = argv[0]
    elif HOUR_LOG.is_file():
        log = str(HOUR_LOG)
    else:
        from bench_cueing import flight

        log = flight()
    t0 = time.perf_counter()
    result = check(log, suggest=False)
    t_audit = time.perf_counter() - t0
    name = log if isinstance(log, str) else "synthetic one-hour flight"
    print(
        f"{name}: {result.samples} samples, {result.duration_s / 3600:.2f} h, "
        f"{len(result.violations)} violations; audit {t_audit:.2f} s (baseline)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "hour.rrd"
        t_write = best(lambda: write_recording(result, out))
        size = out.stat().st_size
        raw = Path(tmp) / "raw.npy"
        keys = ("rpy", "omega_body", "f_body", "p_base", "rpy_platform", "leg_length", "leg_speed", "leg_force")
        np.save(raw, np.hstack([result.t_s[:, None]] + [getattr(result.series, k) for k in keys]))
        print(f"write (best of 3): {t_write:.2f} s = {t_write / t_audit:.2f} x the audit")
        print(
            f"file: {size / 2**20:.1f} MiB = {size / raw.stat().st_size:.2f} x the raw float64 series "
            f"({raw.stat().st_size / 2**20:.1f} MiB), {size / result.samples:.0f} B per sample"
        )
        for rate in (5.0, DISPLAY_RATE_HZ, 25.0):
            write_recording(result, out, display_rate_hz=rate)
            print(f"  3D at {rate:4.0f} Hz: {out.stat().st_size / 2**20:.1f} MiB")

        import rerun as rr

        write_recording(result, out)
        sizes = Counter()
        for chunk in rr.chunk.RrdReader(out).stream():
            path = chunk.entity_path
            key = path.split("/violations/")[0] + "/violations/*" if "/violations/" in path else path
            sizes[key] += chunk.to_record_batch().nbytes
        print("largest entities (uncompressed, incl. row ids and time):")
        for key, n in sizes.most_common(8):
            print(f"  {key:38s} {n / 2**20:6.1f} MiB")


if __name__ == "__main__":
    main(sys.argv[1:])
