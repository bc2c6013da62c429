"""``auditor export LOG --out FLIGHT.csv``: the flight series the pipeline uses."""

import sys

from auditor.commands import options, set_stage
from auditor.outputs import OutputSet
from auditor.status import ExitStatus


def add_parser(subparsers):
    """Define ``auditor export``."""
    p = subparsers.add_parser(
        "export",
        help="write the flight series of a log as CSV (t,roll,pitch,yaw,p,q,r,fx,fy,fz)",
        description="Read a log and write its flight series: t (s), roll, pitch, yaw (rad), p, q, r "
        "(rad/s, body), fx, fy, fz (specific force, m/s^2, body), on a uniform time base.",
    )
    p.add_argument("log", metavar="LOG", help="flight log (.tlog, .bin, .ulg, .csv)")
    p.add_argument("--out", required=True, metavar="FLIGHT.csv", help="CSV file to write")
    p.add_argument(
        "--system", type=int, default=None, metavar="N", help="MAVLink system id (tlog; default: the autopilot)"
    )
    p.add_argument("--component", type=int, default=None, metavar="N", help="MAVLink component id (tlog)")
    p.add_argument("--rate", type=options.rate_hz, default=None, metavar="HZ", help=options.RATE_HELP)
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    """Write the CSV; warnings go to stderr, one per line."""
    from auditor.logs import read_flight, write_csv  # lazy: the readers, see auditor.commands

    with OutputSet() as out:
        csv = out.add(args.out, "--out")
        set_stage("reading the log")
        series = read_flight(args.log, system=args.system, component=args.component, rate_hz=args.rate)
        set_stage("writing the CSV")
        with csv.writing() as tmp:
            write_csv(series, tmp)
        out.commit()
        human = out.human
    for w in series.warnings:
        print(f"auditor: warning: {w}", file=sys.stderr)
    rate = 1 / (series.t_s[1] - series.t_s[0])
    where = "stdout" if args.out == "-" else args.out
    print(f"{where}: {len(series)} samples, {series.t_s[-1]:.2f} s at {rate:.4g} Hz", file=human)
    return ExitStatus.PASS
