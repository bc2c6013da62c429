"""``auditor inspect LOG``: what a flight log holds and what would be used."""

import json
import sys

import numpy as np

from auditor.core.errors import AuditorError, LogFormatError
from auditor.core.series import FlightSeries
from auditor.status import ExitStatus


def add_parser(subparsers):
    """Define ``auditor inspect``."""
    p = subparsers.add_parser(
        "inspect",
        help="duration, vehicles, message counts and rates, chosen sources, gaps and warnings of a log",
        description="Summarise a .tlog, .bin, .ulg or flight .csv: what it holds, which sources the "
        "flight series would use, clock resets and gaps, damage skipped. Exit 2 when `check` would "
        "refuse the file (no flight series can be built from it, or a CSV's rate is one the default "
        "cueing cannot filter): then its last line says so, and why (in --json, `check_refuses` "
        "holds the reason, else null).",
    )
    p.add_argument("log", metavar="LOG", help="flight log (.tlog, .bin, .ulg, .csv)")
    p.add_argument(
        "--system", type=int, default=None, metavar="N", help="MAVLink system id (tlog; default: the autopilot)"
    )
    p.add_argument("--component", type=int, default=None, metavar="N", help="MAVLink component id (tlog)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    """Print the inspection; exit 2 (with the reason on stderr) when the log is unusable."""
    from auditor.logs import inspect_log  # lazy: the readers, see auditor.commands

    try:
        result = inspect_log(args.log, system=args.system, component=args.component)
    except LogFormatError as e:  # nothing readable at all: --json still gets a document
        if args.json:
            doc = {"schema": "auditor.inspect/1", "path": str(args.log), "error": str(e), "check_refuses": str(e)}
            print(json.dumps(doc, indent=2))
        raise
    # the same reading as check's: an error here is a file check refuses with exit 2
    refuses = result.error or _cueing_refuses(result)
    if args.json:
        print(json.dumps({**result.to_dict(), "check_refuses": refuses}, indent=2))
    else:
        text = result.format_text()
        if refuses:
            text += f"\ncheck would refuse this file: {refuses}"
        print(text)
    if refuses:
        print(f"auditor: error: {refuses}", file=sys.stderr)
        return ExitStatus.ERROR
    return ExitStatus.PASS


def _cueing_refuses(result) -> str | None:
    """Why check's cueing would refuse this series' sample rate, or None.

    Logs are resampled to 50 Hz, where the default cueing always works; a
    flight CSV on a uniform time base is cued at its own rate, which the
    washout's filters may not take (a 1 ns step). A short series at that
    rate goes through the real washout: the same refusal, at no cost.
    """
    if result.format != "csv":
        return None
    fs = result.native_rate_hz.get("attitude")
    if not fs:
        return None
    import cueing  # lazy: scipy.signal, see auditor.commands

    n = 64
    t = np.arange(n) / float(fs)
    zeros = np.zeros((n, 3))
    f = np.tile([0.0, 0.0, -9.80665], (n, 1))
    try:
        cueing.washout(FlightSeries(t, zeros, zeros, f), cueing.CueingParams())
    except AuditorError as e:
        return f"{result.path}: {e}"
    return None
