"""``auditor demand TRAJ.csv --out LEGS.csv``: legs for a platform trajectory."""

import sys

import numpy as np

from auditor.commands import set_stage
from auditor.core.models import MODELS
from auditor.outputs import OutputSet
from auditor.platform import inverse_dynamics, load_platform
from auditor.status import ExitStatus


def add_parser(sub):
    p = sub.add_parser(
        "demand",
        help="leg lengths, speeds and forces for a platform trajectory (TRAJ CSV)",
        description="Evaluate inverse kinematics and dynamics for a pose trajectory of P in B.",
    )
    p.add_argument("traj", metavar="TRAJ.csv", help="t,x,y,z,roll,pitch,yaw [+ derivative columns]")
    p.add_argument("--out", required=True, metavar="LEGS.csv", help="t, L1..L6, Ldot1..Ldot6, F1..F6, cond")
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument("--model", choices=MODELS, default="paper", help="dynamics model (default: paper)")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    from auditor.trajio import read_demand_csv, write_legs_csv  # lazy: pandas, see auditor.commands

    with OutputSet() as out:
        legs = out.add(args.out, "--out")
        pf = load_platform(args.platform)
        set_stage("reading the trajectory")
        demand, warnings = read_demand_csv(args.traj)
        set_stage("evaluating the model")
        loads = inverse_dynamics(pf, demand, args.model)
        set_stage("writing the legs")
        with legs.writing() as tmp:
            write_legs_csv(tmp, demand.t_s, loads)
        out.commit()
    for w in warnings:
        print(f"auditor: warning: {w}", file=sys.stderr)
    kin = loads.kinematics
    singular = int(np.isnan(loads.force).any(axis=1).sum())
    print(
        f"{args.out}: {len(demand)} samples, {args.model} model; "
        f"length {kin.length.min():.4f}..{kin.length.max():.4f} m, "
        f"|speed| <= {np.abs(kin.speed).max():.4g} m/s, |force| <= {np.nanmax(np.abs(loads.force)):.4g} N"
        + (f"; {singular} singular samples (forces NaN)" if singular else "")
    )
    return ExitStatus.PASS
