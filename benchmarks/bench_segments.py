"""Benchmark: a one-hour 50 Hz flight cut into 1, 100, 1000 and 5000 segments.

    python benchmarks/bench_segments.py [--segments 1 100 1000 5000] [--repeat 3] [--no-check-above N]

The same 180,000 samples (the multirotor-like flight of
``bench_cueing.py``) are split into equal segments with a gap of 1.5 s
between two (longer than the 1 s the readers bridge), as a log with
thousands of telemetry dropouts is. For each split, in its own process
(so its peak RSS is its own), it times the best of ``--repeat`` runs of

- one ``cueing.washout`` of the whole flight, and
- one ``auditor.audit.check(flight)`` with the suggested-scale search (a
  FlightSeries goes straight in; the number of cue runs is printed),

and prints both as ratios to the one-segment run measured in the same
invocation, with the process's peak RSS. The target (issue 13): a
thousand segments cost at most about twice one segment, and any split
stays within 15 s and 1 GB.
"""

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

FS = 50.0
GAP_S = 1.5


def segmented_flight(n_segments: int, seconds: float = 3600.0):
    """The one-hour flight of ``bench_cueing.flight`` as ``n_segments`` equal segments, 1.5 s gaps between."""
    import numpy as np
    from bench_cueing import flight

    from auditor.core.series import FlightSeries

    fl = flight(seconds)
    n = len(fl)
    bounds = np.linspace(0, n, n_segments + 1).round().astype(int)
    segs = tuple(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
    seg_id = np.repeat(np.arange(n_segments), np.diff(bounds))
    t = fl.t_s + GAP_S * seg_id  # each gap adds 1.5 s with no samples
    return FlightSeries(t, fl.rpy, fl.omega_body, fl.f_body, name=f"{n_segments} segments", segments=segs)


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def one_case(n_segments: int, repeat: int, with_check: bool) -> dict:
    """Run in a child process: times (s) and peak RSS (MB) of one split."""
    import cueing
    from auditor import check

    fl = segmented_flight(n_segments)
    params = cueing.load_cueing()
    cueing.washout(fl, params)  # warm the design caches and imports, as the first run of a check does
    t_wash, res = best(lambda: cueing.washout(fl, params), repeat)
    out = {"segments": n_segments, "samples": len(fl), "washout_s": t_wash, "loop_steps": res.loop_steps}
    if with_check:
        t_check, audit = best(lambda: check(fl), max(1, repeat - 1))
        s = audit.suggested_scale
        out.update(check_s=t_check, cue_runs=1 + (s.evaluations if s else 0), verdict=audit.verdict)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, nargs="+", default=[1, 100, 1000, 5000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-check-above", type=int, default=None, help="skip check() for more segments than this")
    ap.add_argument("--case", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--skip-check", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case is not None:
        print(json.dumps(one_case(args.case, args.repeat, not args.skip_check)))
        return
    rows = []
    for k in args.segments:
        cmd = [sys.executable, __file__, "--case", str(k), "--repeat", str(args.repeat)]
        if args.no_check_above is not None and k > args.no_check_above:
            cmd.append("--skip-check")
        p = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    base = next((r for r in rows if r["segments"] == 1), rows[0])
    print(f"one-hour flight at {FS:g} Hz, {base['samples']} samples, gaps of {GAP_S} s; best of {args.repeat}")
    print("| segments | washout | vs 1 | check (cue runs) | vs 1 | peak RSS |")
    print("|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        w = f"{r['washout_s']:.2f} s | {r['washout_s'] / base['washout_s']:.2f}x"
        if "check_s" in r:
            c = f"{r['check_s']:.2f} s ({r['cue_runs']}) | "
            c += f"{r['check_s'] / base['check_s']:.2f}x" if "check_s" in base else "-"
        else:
            c = "- | -"
        print(f"| {r['segments']} | {w} | {c} | {r['peak_rss_mb']:.0f} MB |")


if __name__ == "__main__":
    main()
