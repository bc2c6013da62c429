"""Peak memory and time of ``auditor check`` on long flights, per audited sample.

Each run is ``auditor check`` in its own process (``python -m auditor``); its
peak RSS comes from ``os.wait4``'s resource usage. Bytes per sample are the
peak above the same configuration's run on a tiny flight (the interpreter,
numpy, scipy and the cueing's imports), divided by the samples audited.

Inputs:

- ``csv-N``: an export-format CSV of N rows at 50 Hz (written with
  ``write_csv``'s 12 significant digits, about 150 B a row; 330 000 rows is
  50 MB);
- ``csv-dense-50MB``: the same motion with t to 0.01 s and 4 significant
  digits (about 79 B a row: 635 000 rows, 3.5 h, in 50 MB);
- ``hour``: the one-hour benchmark tlog (44 MB, :func:`_common.ensure_hour_log`), if present
  or ``--make-hour`` is given;
- ``hour-xN``: that hour N times on one clock (:mod:`long_log`; ``--hours``, default 10:
  the ten-hour flight, 440 MB).

Usage::

    python benchmarks/bench_memory.py                      # csv 10^6 rows, 50 MB csvs, the hour tlog
    python benchmarks/bench_memory.py --rows 10000000      # the issue's 55-hour CSV (1.5 GB of text)
    python benchmarks/bench_memory.py --configs json       # only `check --json` (with and without --no-suggest)
    python benchmarks/bench_memory.py --profile csv-1000000  # tracemalloc: what holds memory at the peak
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "samples"))  # long_log
import long_log  # noqa: E402
from _common import DEFAULT, ROOT, ensure_hour_log  # noqa: E402

TMP = Path(tempfile.gettempdir()) / "auditor_bench_memory"
#: the source tree whose `auditor` runs (--tree: compare with another checkout)
TREE = ROOT

#: name -> extra arguments of `auditor check` (the report paths are filled in per run)
CONFIGS = {
    "json": ["--json", "{out}.json"],
    "json --no-suggest": ["--json", "{out}.json", "--no-suggest"],
    "html": ["--json", "{out}.json", "--html", "{out}.html"],
    "rrd": ["--json", "{out}.json", "--rrd", "{out}.rrd"],
}


def write_flight_csv(path: Path, rows: int, digits: int = 12) -> Path:
    """An export-format CSV of ``rows`` samples at 50 Hz: a slow manoeuvring flight.

    Written in blocks, so making a 10^7-row file needs little memory.
    """
    if path.exists():
        return path
    tmp = path.with_suffix(".part")
    block = 200_000
    with open(tmp, "w") as fh:
        fh.write("t,roll,pitch,yaw,p,q,r,fx,fy,fz\n")
        for i0 in range(0, rows, block):
            t = np.arange(i0, min(i0 + block, rows)) / 50.0
            # gentle enough for the Table 1 platform's 0.02 m/s: a few violations, not one per second
            roll = 0.1 * np.sin(2 * np.pi * t / 40.0) + 0.005 * np.sin(2 * np.pi * t / 7.3)
            pitch = 0.03 * np.sin(2 * np.pi * t / 53.0 + 1.0)
            yaw = np.mod(0.01 * t, 2 * np.pi) - np.pi
            p = 0.1 * 2 * np.pi / 40.0 * np.cos(2 * np.pi * t / 40.0)
            q = 0.03 * 2 * np.pi / 53.0 * np.cos(2 * np.pi * t / 53.0 + 1.0)
            r = np.full_like(t, 0.01)
            fx = 0.2 * np.sin(2 * np.pi * t / 31.0)
            fy = 9.80665 * np.sin(roll) * 0.05
            fz = -9.80665 * np.cos(roll) * np.cos(pitch) + 0.05 * np.sin(2 * np.pi * t / 13.1)
            table = np.column_stack((t, roll, pitch, yaw, p, q, r, fx, fy, fz))
            np.savetxt(fh, table, delimiter=",", fmt=["%.12g" if digits >= 12 else "%.2f"] + [f"%.{digits}g"] * 9)
    tmp.rename(path)
    return path


def run_check(log: Path, config: str) -> dict:
    """``auditor check LOG`` with ``config``'s options in a fresh process: peak RSS (B), wall and CPU
    (user + system) time (s), exit code. On a shared machine the CPU time is the steadier of the two."""
    out = TMP / f"out-{os.getpid()}"
    args = [a.format(out=out) for a in CONFIGS[config]]
    cmd = [sys.executable, "-m", "auditor", "check", str(log), "-q", *args]
    env = dict(os.environ, PYTHONPATH=str(TREE))
    t0 = time.perf_counter()
    # run from the tree: `python -m` puts the working folder ahead of PYTHONPATH
    proc = subprocess.Popen(cmd, env=env, cwd=TREE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    dt = time.perf_counter() - t0
    err = proc.stderr.read().decode(errors="replace")
    proc.stdout.close()
    proc.stderr.close()
    rc = os.waitstatus_to_exitcode(status)
    if rc not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} exited {rc}: {err.strip()[-400:]}")
    import json

    try:
        samples = json.loads(Path(f"{out}.json").read_text())["samples"]
    except (OSError, ValueError, KeyError) as e:
        raise SystemExit(f"{' '.join(cmd)}: no JSON report ({e}); stderr: {err.strip()[-400:]}") from None
    cpu = usage.ru_utime + usage.ru_stime
    return {"rss": usage.ru_maxrss * 1024, "time": dt, "cpu": cpu, "rc": rc, "samples": samples}


def inputs(args) -> dict:
    TMP.mkdir(exist_ok=True)
    logs = {"tiny-csv": write_flight_csv(TMP / "tiny.csv", 3000)}
    for n in args.rows:
        logs[f"csv-{n}"] = write_flight_csv(TMP / f"flight-{n}.csv", n)
    if args.mb50:
        logs["csv-50MB"] = write_flight_csv(TMP / "flight-50MB.csv", 330_000)
        logs["csv-dense-50MB"] = write_flight_csv(TMP / "flight-dense-50MB.csv", 635_000, digits=4)
    hour = Path(args.hour)
    if args.make_hour:
        ensure_hour_log(hour)
    if hour.exists():
        logs["tiny-tlog"] = ROOT / "samples" / "flight.tlog"
        logs["hour"] = hour
        for h in args.hours:
            long = TMP / f"hour_x{h}.tlog"
            if not long.exists():
                # in a child: a child's peak RSS (os.wait4) starts from its parent's at the fork
                long_log.make(hour, long, h)
            logs[f"hour-x{h}"] = long
    return logs


def table(args) -> None:
    logs = inputs(args)
    cols = f"{'input':<18}{'config':<20}{'MB':>7}{'samples':>10}{'peak RSS MB':>13}{'B/sample':>10}"
    print(f"{cols}{'time s':>8}{'CPU s':>8}")
    for config in args.configs:
        base = {kind: run_check(logs[f"tiny-{kind}"], config) for kind in ("csv", "tlog") if f"tiny-{kind}" in logs}
        for name, log in logs.items():
            if name.startswith("tiny-"):
                continue
            r = run_check(log, config)
            b = base["tlog" if log.suffix == ".tlog" else "csv"]
            n = r["samples"] or 0
            per = (r["rss"] - b["rss"]) / (n - b["samples"]) if n else float("nan")
            print(
                f"{name:<18}{config:<20}{log.stat().st_size / 1e6:>7.1f}{n:>10}{r['rss'] / 2**20:>13.0f}"
                f"{per:>10.0f}{r['time']:>8.1f}{r['cpu']:>8.1f}",
                flush=True,
            )
        print(
            f"{'(baseline)':<18}{config:<20}"
            + "".join(f"  {k}: {v['rss'] / 2**20:.0f} MB, {v['samples']} samples" for k, v in base.items())
        )


def profile(args) -> None:
    """tracemalloc in process: the peak of each stage of `check` and what is held after it (no reports)."""
    import tracemalloc

    logs = {"file": Path(args.profile)} if Path(args.profile).is_file() else inputs(args)
    key = "file" if "file" in logs else args.profile
    sys.path.insert(0, str(TREE))
    import auditor
    from auditor.audit import evaluator, pipeline

    stages = []

    def watch(owner, name, label):
        fn = getattr(owner, name)

        def wrapped(*a, **k):
            before = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
            out = fn(*a, **k)
            now, peak = tracemalloc.get_traced_memory()
            stages.append((label, before, peak, now))
            return out

        setattr(owner, name, wrapped)

    import auditor.logs

    watch(auditor.logs, "read_flight", "read the log")
    import cueing.classical

    watch(cueing.classical, "classical_washout", "washout (one block)")
    watch(cueing.classical, "_translation", "  washout: translation")
    watch(cueing.classical, "_finish", "  washout: demand")
    watch(evaluator.Evaluator, "series", "model, a reported block")
    watch(evaluator.Evaluator, "report", "reported run (all blocks)")
    watch(evaluator.Evaluator, "channels_at", "attribution's cue again")
    watch(evaluator.Evaluator, "margins", "model, search trial")
    watch(pipeline, "attribute_at", "attribution")
    watch(pipeline, "suggest_scale", "suggested scale (all)")
    tracemalloc.start()
    result = auditor.check(str(logs[key]), suggest=not args.no_suggest, series=args.series)
    n = result.samples
    print(f"{args.profile}: {n} samples; MiB (B/sample) before, at the peak, after each stage")
    seen = set()
    for label, before, peak, now in stages:
        if label in seen and ("trial" in label or "washout" in label):
            continue
        seen.add(label)
        print(f"  {label:<26}" + "".join(f"{x / 2**20:9.0f} ({x / n:5.0f})" for x in (before, peak, now)))
    print(f"  result held: {tracemalloc.get_traced_memory()[0] / n:.0f} B/sample")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="*", default=[1_000_000], help="CSV sizes (rows at 50 Hz)")
    ap.add_argument("--no-50mb", dest="mb50", action="store_false", help="skip the two 50 MB CSVs")
    ap.add_argument("--hour", default=str(DEFAULT), help="the one-hour tlog (used if it exists)")
    ap.add_argument("--make-hour", action="store_true", help="write the hour tlog if missing (about 3 min)")
    ap.add_argument("--hours", type=int, nargs="*", default=[10], help="longer tlogs: the hour, N times on one clock")
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--profile", metavar="INPUT", help="tracemalloc snapshot of one input instead of the table")
    ap.add_argument("--no-suggest", action="store_true", help="with --profile: skip the scale search")
    ap.add_argument("--series", action="store_true", help="with --profile: keep the series (as --html/--rrd do)")
    ap.add_argument("--tree", default=str(ROOT), help="run the auditor of this source tree (default: this one)")
    args = ap.parse_args(argv)
    global TREE
    TREE = Path(args.tree)
    profile(args) if args.profile else table(args)


if __name__ == "__main__":
    main()
