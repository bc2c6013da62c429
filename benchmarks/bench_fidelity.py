"""What the fidelity (issue 27) adds to `auditor check`, on the sample and the corpus's one-hour flights.

    python benchmarks/bench_fidelity.py                         # the sample and the one-hour tilt flight
    python benchmarks/bench_fidelity.py --flight cruise --repeat 5

Each run is ``auditor check LOG --json F -q --profile`` in a process of its own (imports count). The
fidelity's share is read from the profile: its own stage, "fidelity (perception model)" (the
perception filters and metrics at the scale audited and at the suggested scale, and the platform's
channels from each cue block's demand). The platform's motion at the suggested scale comes from the
scale search's verifying run at that scale, which the search needs anyway; only when a second search
ran (its answer verified by no single run) does the fidelity cue once more, and then that run's
share of the "cueing" stage is added. That is set against the rest of the run's total (the
target: at most 10 %). The perception filters are designed and run without scipy.signal
(``auditor.core.filter_design`` and the compiled ``sosfilt``, as the washout's are), so the
stage pays no import.

The table gives the median over ``--repeat`` runs (the machine is shared: medians, not minima, and CPU
noise shows in the spread).
"""

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import corpus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
STAGE = "fidelity (perception model)"


def _stage(profile: str, name: str) -> float:
    m = re.search(rf"^\s+{re.escape(name)}\s+([\d.]+) s$", profile, re.M)
    return float(m[1]) if m else 0.0


def one_run(log: Path) -> dict:
    """One ``check --profile``: total, fidelity stage, cueing per pipeline run, s."""
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run(
            [sys.executable, "-m", "auditor", "check", str(log), "--json", f"{d}/r.json", "-q", "--profile"],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
    if r.returncode not in (0, 1):
        raise SystemExit(f"check failed on {log}: {r.stderr.strip()}")
    prof = r.stderr
    runs = int(re.search(r"(\d+) pipeline runs?\)", prof)[1])
    total = _stage(prof, "total")
    fid = _stage(prof, STAGE)
    # the fidelity's own cue run at the suggested scale, listed among the runs only when the search's
    # verifying run could not give it the platform's motion (a second search)
    own = len(re.findall(r"^\s+\d+ the fidelity at the suggested scale\s", prof, re.M))
    cue_run = own * _stage(prof, "cueing") / runs
    return {"total": total, "fidelity": fid, "extra_cue": cue_run, "share": (fid + cue_run) / (total - fid - cue_run)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flight", action="append", help="corpus flight (default: sample and tilt)")
    ap.add_argument("--minutes", type=float, default=60.0, help="length of the corpus flights (default 60)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per flight (default 3)")
    args = ap.parse_args(argv)
    flights = args.flight or ["sample", "tilt"]
    print(f"{'flight':<10} {'total s':>8} {'fidelity s':>10} {'+cue run s':>10} {'adds':>7}")
    for name in flights:
        log = SAMPLE if name == "sample" else corpus.flight_path(name, args.minutes)
        t0 = time.perf_counter()
        runs = [one_run(log) for _ in range(args.repeat)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(
            f"{name:<10} {med['total']:>8.2f} {med['fidelity']:>10.2f} {med['extra_cue']:>10.2f} "
            f"{100 * med['share']:>6.1f}%   ({time.perf_counter() - t0:.0f} s)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
