"""`auditor check` on a long tlog, against pymavlink merely reading it.

    python benchmarks/bench_check.py [--log /tmp/auditor_hour.tlog] [--hours N]

Measured in the same run, each as a separate process (so imports count):

1. pymavlink: ``mavlink_connection`` + ``recv_match`` over the messages the
   audit uses, to the end of the file (the usual script's floor);
2. ``auditor check LOG --json F`` (with the suggested-scale search);
3. the same with ``--rrd F``;
4. auditor's own floor: a process that only imports scipy.signal (which
   the cueing needs) and reads the log into a flight series, no audit;

and prints the ratios, the peak resident memory of each auditor run and
auditor's own stage profile (``--profile``). ``--hours N`` first writes an
N-hour log by concatenating the one-hour log N times (the vehicle clock
restarts at each seam, which the reader treats as a reboot) and skips
pymavlink beyond one hour (it scales linearly; its one-hour time is
multiplied by N and marked as such). Targets (issue 8): the audit in at most
1/10 of pymavlink's time, at most 1/5 with ``--rrd``; time and memory linear
in the log's length, under 4 GB for ten hours.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ensure_hour_log  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


# Runs a command and reports its peak resident memory (kB) as the last stderr line.
PEAK = (
    "import resource, subprocess, sys; p = subprocess.run(sys.argv[1:]); "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); "
    "sys.exit(p.returncode)"
)


# What any audit must do before its first cue: import the filters and read the log.
FLOOR = "import sys, scipy.signal; from auditor.logs import read_flight; read_flight(sys.argv[1])"


def timed(cmd):
    """Wall time (s) and peak RSS (MB) of a child process, its stderr and exit code."""
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", PEAK, *cmd], capture_output=True, text=True)
    dt = time.perf_counter() - t0
    lines = p.stderr.strip().splitlines()
    rss_mb = int(lines[-1]) / 1024 if lines and lines[-1].isdigit() else float("nan")
    return dt, rss_mb, "\n".join(lines[:-1]), p.returncode


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", type=Path, default=Path("/tmp/auditor_hour.tlog"))
    ap.add_argument("--hours", type=int, default=1)
    args = ap.parse_args()
    ensure_hour_log(args.log)
    log = args.log
    if args.hours > 1:
        log = Path(tempfile.gettempdir()) / f"auditor_{args.hours}h.tlog"
        if not log.exists():
            data = args.log.read_bytes()
            with open(log, "wb") as f:
                for _ in range(args.hours):
                    f.write(data)
    size = log.stat().st_size / 1e6
    auditor = [sys.executable, "-m", "auditor"]
    env_note = ""
    t_mav, _, _, _ = timed([sys.executable, str(Path(__file__).parent / "_common.py"), str(args.log)])
    if args.hours > 1:
        t_mav *= args.hours
        env_note = f" (one hour measured, x{args.hours})"
    with tempfile.TemporaryDirectory() as tmp:
        json_f, rrd_f = os.path.join(tmp, "r.json"), os.path.join(tmp, "r.rrd")
        t_chk, rss_chk, prof, rc = timed([*auditor, "check", str(log), "--json", json_f, "-q", "--profile"])
        t_rrd, rss_rrd, _, _ = timed([*auditor, "check", str(log), "--json", json_f, "--rrd", rrd_f, "-q"])
        rrd_mb = os.path.getsize(rrd_f) / 2**20 if os.path.exists(rrd_f) else float("nan")
    t_floor, _, _, _ = timed([sys.executable, "-c", FLOOR, str(log)])
    print(f"log: {log} ({size:.0f} MB, {args.hours} h)")
    print(f"pymavlink read (mavlink_connection + recv_match): {t_mav:8.2f} s{env_note}")
    print(
        f"auditor check --json (with suggested scale):       {t_chk:8.2f} s  "
        f"= {t_chk / t_mav:.3f} x pymavlink (target <= 0.1), peak RSS {rss_chk:.0f} MB, exit {rc}"
    )
    print(
        f"auditor check --json --rrd:                        {t_rrd:8.2f} s  "
        f"= {t_rrd / t_mav:.3f} x pymavlink (target <= 0.2), peak RSS {rss_rrd:.0f} MB, .rrd {rrd_mb:.0f} MiB"
    )
    print(
        f"floor: import scipy.signal + read_flight:          {t_floor:8.2f} s  "
        f"= {t_floor / t_mav:.3f} x pymavlink (no cueing or model yet)"
    )
    print("\n".join(line for line in prof.splitlines() if not line.startswith("auditor: warning")))


if __name__ == "__main__":
    main()
