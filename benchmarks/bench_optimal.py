"""The optimal cueing (issue 30) against its targets, and how its cost grows.

    python benchmarks/bench_optimal.py                   # the sample: optimal vs default (and --tuned)
    python benchmarks/bench_optimal.py --corpus          # and each flight of the corpus (--minutes, default 4)
    python benchmarks/bench_optimal.py --tuned           # also `auditor tune` (default seed and budget) per flight
    python benchmarks/bench_optimal.py --growth          # CPU per window against the horizon and the length

Per flight, each by a separate process of the command line:

- ``auditor check LOG --cueing optimal --json`` passes at scale 1 (exit 0), its ``fidelity.total_thr``
  and its CPU time (user + system of the child) and peak RSS;
- ``auditor check LOG --json``: the default washout's ``total_thr`` at its suggested scale
  (``fidelity.at_suggested``); target: optimal at most 0.5 of it;
- with ``--tuned``: ``auditor tune LOG --out T`` (default seed and budget), then ``check --cueing T``:
  the tuned washout's ``total_thr`` (at scale 1 where it passes, else at its suggested scale); target:
  optimal at most 0.8 of it.

The worst flight decides (benchmarks judge by the worst of the corpus's shapes). ``--growth`` times
:func:`auditor.audit.optimal.optimal_cue` in this process (CPU time, the median of ``--repeat`` runs) on the
sample's first 30, 60 and 120 s and, on its first 30 s, with horizons of 1.5, 3 and 6 s: the solve is a
sequence of windows, so its cost is the windows (length over ``resolve_s``) times a window's cost (which
grows with the horizon's knots).
"""

import argparse
import dataclasses
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"


def _auditor(*argv: str) -> tuple[int, str, float, float, float]:
    """Exit code, output, wall s, child CPU s and child peak RSS MB of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "auditor", *argv], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return r.returncode, r.stdout + r.stderr, wall, cpu, after.ru_maxrss / 1024


def _check(log: Path, out: Path, *extra: str):
    code, text, wall, cpu, rss = _auditor("check", str(log), "--json", str(out), "-q", *extra)
    if code not in (0, 1):
        raise SystemExit(f"check {' '.join(extra)} failed on {log}: {text.strip()}")
    return code, json.loads(out.read_text()), wall, cpu, rss


def flight_row(name: str, log: Path, tmp: Path, tuned: bool) -> dict:
    """One flight: optimal at scale 1, default at its suggested scale, tuned (optional). A refused
    optimal cue (exit 2: the solver found no motion the full model passes) is a row of its own."""
    out = tmp / "o.json"
    code, text, wall, cpu, rss = _auditor("check", str(log), "--json", str(out), "-q", "--cueing", "optimal")
    if code == 2:
        last = text.strip().splitlines()[-1]
        return {"flight": name, "exit": 2, "refused": last, "wall": wall, "cpu": cpu, "rss": rss}
    if code not in (0, 1):
        raise SystemExit(f"check --cueing optimal failed on {log}: {text.strip()}")
    o = json.loads(out.read_text())
    _, d, _, _, _ = _check(log, tmp / "d.json")
    at = d["fidelity"].get("at_suggested") or {}
    row = {
        "flight": name,
        "exit": code,
        "optimal": o["fidelity"]["total_thr"],
        "default": at.get("total_thr"),
        "default_scale": at.get("scale"),
        "tuned": None,
        "wall": wall,
        "cpu": cpu,
        "rss": rss,
        "channels": {k: c["rms_error_thr"] for k, c in o["fidelity"]["channels"].items()},
        "default_channels": {k: c["rms_error_thr"] for k, c in (at.get("channels") or {}).items()},
        "solver": o["cueing"].get("optimal"),
    }
    if tuned:
        t_file = tmp / f"{name}.toml"
        code_t, text, _, _, _ = _auditor("tune", str(log), "--out", str(t_file))
        if code_t in (0, 1) and t_file.exists():
            _, t, _, _, _ = _check(log, tmp / "t.json", "--cueing", str(t_file))
            fid = t["fidelity"] if t["verdict"] == "pass" else (t["fidelity"].get("at_suggested") or {})
            row["tuned"] = fid.get("total_thr")
            row["tuned_channels"] = {k: c["rms_error_thr"] for k, c in (fid.get("channels") or {}).items()}
    return row


def _minutes(log: Path) -> float:
    """The flight's length, min (the report's duration_s, from a check without the search)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "d.json"
        _auditor("check", str(log), "--json", str(out), "-q", "--no-suggest")
        return json.loads(out.read_text())["duration_s"] / 60.0


def table(rows: list[dict]) -> None:
    print(
        f"\n  {'flight':<12}{'exit':>5}{'optimal':>9}{'default':>9}{'ratio':>7}{'tuned':>8}{'ratio':>7}"
        f"{'wall s':>8}{'cpu s':>7}{'RSS MB':>8}"
    )
    refused = [r for r in rows if r["exit"] == 2]
    rows = [r for r in rows if r["exit"] != 2]
    for r in refused:
        print(f"  {r['flight']:<12}{2:>5}  refused after {r['cpu']:.1f} s of CPU: {r['refused']}")
    for r in rows:
        rd = r["optimal"] / r["default"] if r["default"] else float("nan")
        rt = r["optimal"] / r["tuned"] if r["tuned"] else float("nan")
        tuned = f"{r['tuned']:8.3f}" if r["tuned"] else f"{'-':>8}"
        print(
            f"  {r['flight']:<12}{r['exit']:>5}{r['optimal']:>9.3f}{(r['default'] or float('nan')):>9.3f}{rd:>7.3f}"
            f"{tuned}{rt:>7.3f}{r['wall']:>8.1f}{r['cpu']:>7.1f}{r['rss']:>8.0f}"
        )
    with_tuned = any(r.get("tuned_channels") for r in rows)
    print(
        "\n  per channel, rms_error_thr (optimal / default at its suggested scale"
        + (" / tuned)" if with_tuned else ")")
    )
    for r in rows:
        parts = []
        for k, v in r["channels"].items():
            part = f"{k} {v:.2f}/{r['default_channels'].get(k, float('nan')):.2f}"
            if with_tuned:
                part += f"/{(r.get('tuned_channels') or {}).get(k, float('nan')):.2f}"
            parts.append(part)
        print(f"  {r['flight']:<12}" + "  ".join(parts))
    print(f"\n  all pass at scale 1: {not refused and all(r['exit'] == 0 for r in rows)}")
    ratios = [(r["optimal"] / r["default"], r["flight"]) for r in rows if r["default"]]
    if ratios:
        worst_d = max(ratios)
        print(f"  worst optimal/default-at-suggested: {worst_d[0]:.3f} ({worst_d[1]}) (target <= 0.5)")
    per_hour = [(60.0 * r["cpu"] / r["minutes"], r["flight"]) for r in rows + refused if r.get("minutes")]
    if per_hour:
        worst_c = max(per_hour)
        print(f"  worst CPU per hour of flight: {worst_c[0] / 60:.1f} min ({worst_c[1]}) (target <= 10 min)")
    tuned = [(r["optimal"] / r["tuned"], r["flight"]) for r in rows if r["tuned"]]
    if tuned:
        print(f"  worst optimal/tuned: {max(tuned)[0]:.3f} ({max(tuned)[1]}) (target <= 0.8)")


def growth(repeat: int) -> None:
    """CPU time of the solve against the flight's length and the horizon (median of ``repeat`` runs)."""
    sys.path.insert(0, str(ROOT))
    import numpy as np

    from auditor.audit.optimal import optimal_cue
    from auditor.core.series import FlightSeries
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing

    fl, pf, base = read_flight(SAMPLE), load_platform(), load_cueing("optimal")

    def head(seconds):
        m = int(np.searchsorted(fl.t_s, fl.t_s[0] + seconds))
        return FlightSeries(fl.t_s[:m], fl.rpy[:m], fl.omega_body[:m], fl.f_body[:m])

    def cpu(flight, params) -> tuple[float, int]:
        times, solves = [], 0
        for _ in range(repeat):
            t0 = time.process_time()
            solves = optimal_cue(flight, pf, params).info.solves
            times.append(time.process_time() - t0)
        return statistics.median(times), solves

    optimal_cue(head(2.0), pf, base)  # warm: imports, numba's cache
    print("\n  CPU s against the flight's length (horizon 3 s, re-solve 0.5 s)")
    for seconds in (30, 60, 120):
        c, n = cpu(head(seconds), base)
        print(f"    {seconds:>4} s of flight: {c:7.2f} s, {n} solves, {1e3 * c / n:6.1f} ms a solve")
    print("  CPU s against the horizon (30 s of flight)")
    for horizon in (1.5, 3.0, 6.0):
        params = dataclasses.replace(base, optimal=dataclasses.replace(base.optimal, horizon_s=horizon))
        c, n = cpu(head(30), params)
        print(f"    horizon {horizon:>4} s: {c:7.2f} s, {n} solves, {1e3 * c / n:6.1f} ms a solve")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", action="store_true", help="also each flight of benchmarks/corpus.py")
    ap.add_argument("--minutes", type=float, default=4.0, help="the corpus's flights' length (default 4)")
    ap.add_argument("--tuned", action="store_true", help="also tune each flight (default seed and budget)")
    ap.add_argument("--growth", action="store_true", help="CPU against the horizon and the flight's length")
    ap.add_argument("--repeat", type=int, default=3, help="runs per --growth point (median)")
    args = ap.parse_args(argv)
    print(f"auditor optimal cueing benchmark; cpu_count {os.cpu_count()}; load {os.getloadavg()[0]:.1f}")
    flights = {"flight.tlog": SAMPLE}  # the project's sample (the corpus has a flight named "sample")
    if args.corpus:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import corpus

        for name in corpus.FLIGHTS:
            path = corpus.flight_path(name, args.minutes)
            if path is not None:
                flights[name] = Path(path)
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for name, log in flights.items():
            row = flight_row(name, log, Path(tmp), args.tuned)
            row["minutes"] = _minutes(log)
            rows.append(row)
            print(f"  {name}: exit {row['exit']}, {row['cpu']:.1f} s of CPU", flush=True)
    table(rows)
    if args.growth:
        growth(args.repeat)


if __name__ == "__main__":
    main()
