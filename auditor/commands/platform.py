"""``auditor platform show [P.toml] [--json]``: the resolved platform."""

import json

import numpy as np

from auditor.platform import load_platform
from auditor.status import ExitStatus


def add_parser(sub):
    p = sub.add_parser("platform", help="show a platform description")
    psub = p.add_subparsers(dest="action", metavar="ACTION")
    psub.required = True
    show = psub.add_parser("show", help="print the resolved platform (SI units)")
    show.add_argument("file", nargs="?", metavar="P.toml", help="platform file (default: embedded Table 1)")
    show.add_argument("--json", action="store_true", help="print JSON (the keys the README documents)")
    show.set_defaults(run=run)


def run(args) -> ExitStatus:
    pf = load_platform(args.file)
    if args.json:
        print(json.dumps(pf.to_dict(), indent=2))
        return ExitStatus.PASS
    a, pay, h = pf.actuator, pf.payload, pf.home
    lines = [
        f"platform: {pf.name or '(unnamed)'}  [{pf.source}]",
        f"home: x={h[0]:g} y={h[1]:g} z={h[2]:g} m, roll={np.rad2deg(h[3]):g} pitch={np.rad2deg(h[4]):g} "
        f"yaw={np.rad2deg(h[5]):g} deg",
        f"payload: {pay.mass:g} kg, CG {pay.cg.tolist()} m in P, inertia diag "
        f"{np.diag(pay.inertia).tolist()} kg m^2 about the CG",
        f"actuator: length {a.min_length:g}..{a.max_length:g} m, speed {a.max_speed:g} m/s, force {a.max_force:g} N",
        f"  rod m1={a.m1:g} kg d1={a.d1:g} m I1c={a.I1c:g} kg m^2; "
        f"cylinder m2={a.m2:g} kg l2={a.l2:g} m I2c={a.I2c:g} kg m^2",
        f"gravity: {pf.gravity:g} m/s^2",
        f"singularity: condition number at most {pf.max_condition[0]:.4g} ({pf.max_condition[1]})",
        "leg  base joint in B [m]         platform joint in P [m]",
    ]
    for i in range(6):
        b, r = pf.base_joints[i], pf.platform_joints[i]
        lines.append(f"{i + 1:>3}  ({b[0]:+.4f}, {b[1]:+.4f}, {b[2]:+.4f})  ({r[0]:+.4f}, {r[1]:+.4f}, {r[2]:+.4f})")
    print("\n".join(lines))
    return ExitStatus.PASS
