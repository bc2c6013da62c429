"""``auditor cue INPUT --out TRAJ.csv``: a flight into a platform demand.

Reads a flight log or flight CSV (``auditor.logs.read_flight``), runs the
motion cueing of :mod:`cueing` and writes the TRAJ format of ``auditor demand`` with all
derivative columns, ready for ``auditor demand``.
"""

from auditor.commands import options, set_stage
from auditor.core.errors import FilterDesignError
from auditor.outputs import OutputSet
from auditor.platform import load_platform
from auditor.status import ExitStatus


def add_parser(subparsers) -> None:
    """Define ``auditor cue``."""
    p = subparsers.add_parser(
        "cue",
        help="motion cueing: flight log or CSV -> platform demand (TRAJ.csv)",
        description=(
            "Wash a flight out into a platform demand: pose of the platform frame P "
            "in the base frame B with velocities and accelerations (TRAJ format)."
        ),
    )
    p.add_argument(
        "input", metavar="INPUT", help="flight log (.tlog, .bin, .ulg) or flight CSV (t,roll,pitch,yaw,p,q,r,fx,fy,fz)"
    )
    p.add_argument("--out", required=True, metavar="TRAJ.csv", help="demand to write")
    p.add_argument(
        "--cueing", metavar="C.toml", help="cueing parameters: a TOML file or a preset name (default: built-in)"
    )
    p.add_argument("--scale", type=options.scale, default=1.0, metavar="K", help=options.SCALE_HELP)
    p.add_argument(
        "--platform",
        metavar="P.toml",
        help="platform file: its home pose, and its payload CG as the cueing point (default: the embedded platform)",
    )
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    """Cue ``args.input`` and write ``args.out``; events summarised on stdout."""
    # lazy (scipy.signal, the readers, pandas): see auditor.commands
    import cueing
    from auditor.logs import read_flight
    from auditor.trajio import write_demand_csv

    with OutputSet() as out:
        traj = out.add(args.out, "--out")
        params = cueing.load_cueing(args.cueing)
        if args.scale != 1.0 and params.mode != "optimal":
            params = params.scaled(args.scale)
        platform = load_platform(args.platform)
        set_stage("reading the flight")
        flight = read_flight(args.input)
        set_stage("cueing")
        try:
            result = _cue(flight, params, platform, args.scale)
        except FilterDesignError as e:  # the input's sample rate is what the filters cannot take
            raise FilterDesignError(f"{args.input}: {e}") from None
        set_stage("writing the demand")
        with traj.writing() as tmp:
            write_demand_csv(tmp, result.demand)
        out.commit()
    summary = ", ".join(f"{k} {v}" for k, v in result.event_counts().items()) or "none"
    print(
        f"{args.out}: {len(result.demand)} samples, {params.mode} cueing "
        f"({params.name}), scale {args.scale:g}; cue clipped: {summary}"
    )
    return ExitStatus.PASS


def _cue(flight, params, platform, scale: float):
    """The washout's cue, or for ``mode = "optimal"`` the optimal cue at ``scale`` (solved with the
    platform's model and checked on it: :func:`auditor.audit.optimal.optimal_cue`)."""
    import cueing  # see run

    if params.mode != "optimal":
        return cueing.washout(flight, params, home=platform.home, cg_platform=platform.payload.cg)
    from auditor.audit.optimal import optimal_cue  # the model, perception and the QP solver: only for this mode

    return optimal_cue(flight, platform, params, scale=scale).result
