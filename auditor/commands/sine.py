"""``auditor sine``: the paper's sinusoid analysis (Eq 18) for one DOF."""

import re

import numpy as np

from auditor.commands import options
from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.outputs import OutputSet
from auditor.platform import load_platform
from auditor.platform.sine import DOFS, sine_analysis
from auditor.status import ExitStatus
from reports.sine_plot import plot_sine

_UNITS = {"": 1.0, "m": 1.0, "cm": 0.01, "mm": 0.001, "rad": 1.0, "deg": 3.141592653589793 / 180}


def parse_quantity(text: str, rotation: bool) -> float:
    """A number in SI (m or rad), or with a unit suffix: mm, cm, m, rad, deg."""
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-z]*)\s*", text)
    if not m or m.group(2) not in _UNITS:
        raise ConfigError(f"cannot read {text!r} as a quantity (a number, optionally with mm, cm, m, rad or deg)")
    unit = m.group(2)
    if unit and (unit in ("rad", "deg")) != rotation:
        raise ConfigError(f"{text!r}: unit {unit} does not suit a {'rotation' if rotation else 'translation'}")
    return float(m.group(1)) * _UNITS[unit]


def add_parser(sub):
    p = sub.add_parser(
        "sine",
        help="per-leg peaks of one sinusoidal DOF (paper Eq 18) and where each limit binds",
        description=(
            "Evaluate A = A0 + A1 cos(omega t) in one DOF about the home pose over one cycle. "
            "Amplitudes are m or rad unless suffixed (15cm, 45deg)."
        ),
    )
    p.add_argument("--dof", required=True, choices=DOFS)
    p.add_argument("--amplitude", required=True, metavar="A1", help="e.g. 0.15, 15cm, 45deg")
    p.add_argument("--offset", default="0", metavar="A0", help="offset from home (default 0)")
    p.add_argument(
        "--omega",
        required=True,
        type=options.bounded(0.0, options.MAX_OMEGA_RAD_S, "an angular frequency, rad/s,", open_low=True),
        metavar="W",
        help=f"rad/s, 0 < W <= {options.MAX_OMEGA_RAD_S:g}",
    )
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument("--model", choices=MODELS, default="paper")
    p.add_argument("--about", metavar="X,Y,Z", help="rotation point in P, m (default: payload CG)")
    p.add_argument("--plot", metavar="FILE", help="draw length, speed and force over the cycle (PNG, SVG, PDF)")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    rotation = DOFS.index(args.dof) >= 3
    amp = parse_quantity(args.amplitude, rotation)
    off = parse_quantity(args.offset, rotation)
    about = options.parse_about(args.about)
    with OutputSet() as out:
        plot = out.add(args.plot, "--plot") if args.plot else None
        pf = load_platform(args.platform)
        r = sine_analysis(pf, args.dof, amp, args.omega, off, about, args.model)
        _reachable(pf, r, args)
        if plot is not None:
            with plot.writing() as tmp:
                plot_sine(r, pf, tmp)
        out.commit()
    a = pf.actuator
    unit = "deg" if rotation else "m"
    show = np.rad2deg if rotation else (lambda v: v)
    print(
        f"{args.dof}: A1 = {show(amp):g} {unit}, A0 = {show(off):g} {unit} from home, "
        f"omega = {args.omega:g} rad/s (period {2 * np.pi / args.omega:.3g} s), {args.model} model, "
        f"{pf.name or pf.source}"
    )
    print("leg   max|speed| m/s  at wt deg   max|force| N  at wt deg   length m")
    for i in range(6):
        print(
            f"{i + 1:>3}   {r.speed_peak[i]:>14.4g}  {np.rad2deg(r.speed_phase[i]):>9.1f}   "
            f"{r.force_peak[i]:>12.4g}  {np.rad2deg(r.force_phase[i]):>9.1f}   "
            f"{r.length[:, i].min():.4f}..{r.length[:, i].max():.4f}"
        )
    print("limit   value         first reached at this amplitude")
    rows = [
        ("stroke", f"{a.min_length:g}..{a.max_length:g} m"),
        ("speed", f"{a.max_speed:g} m/s"),
        ("force", f"{a.max_force:g} N"),
    ]
    for key, value in rows:
        w, leg = r.omega_limit[key], r.limit_leg[key]
        if w is None:
            when = "never"
        elif w == 0.0:
            when = f"at every frequency (leg {leg + 1})"
        else:
            when = f"omega = {w:.4g} rad/s (leg {leg + 1})"
        print(f"{key:<7} {value:<13} {when}")
    if args.plot:
        print(f"plot: {args.plot}")
    failed = _verdict(pf, r, args.omega)
    return ExitStatus.FAIL if failed else ExitStatus.PASS


def _reachable(pf, r, args) -> None:
    """Refuse a motion no platform of these actuators can make: a leg beyond its end stops."""
    a = pf.actuator
    lo, hi = float(np.min(r.length)), float(np.max(r.length))
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo < a.min_length or hi > a.max_length:
        leg = int(np.argmax(np.max(np.abs(r.length - 0.5 * (a.min_length + a.max_length)), axis=0)))
        raise ConfigError(
            f"--amplitude {args.amplitude} --offset {args.offset}: the {args.dof} motion needs leg lengths of "
            f"{lo:.4g}..{hi:.4g} m (leg {leg + 1}), beyond the actuators' end stops "
            f"{a.min_length:g}..{a.max_length:g} m: no platform of these actuators can make it"
        )


def _verdict(pf, r, omega) -> bool:
    """Print whether the requested motion passes every limit (and which leg binds); True when it fails."""
    from auditor.audit.limits import limit_values  # the audit's own limits: the same stroke margin and values

    limits = limit_values(pf)
    a = pf.actuator
    mid = 0.5 * (a.min_length + a.max_length)
    util = {
        "stroke": np.max(np.abs(r.length - mid), axis=0) / limits["stroke"].value,
        "speed": np.asarray(r.speed_peak) / limits["speed"].value,
        "force": np.asarray(r.force_peak) / limits["force"].value,
    }
    over = [(k, float(u.max()), int(np.argmax(u))) for k, u in util.items() if u.max() > 1.0]
    if over:
        parts = ", ".join(f"{k} {100 * u:.0f}% (leg {leg + 1})" for k, u, leg in over)
        print(f"FAIL at omega = {omega:g} rad/s: {parts} of the limit")
    else:
        k, u = max(((k, float(v.max())) for k, v in util.items()), key=lambda x: x[1])
        leg = int(np.argmax(util[k])) + 1
        print(f"PASS at omega = {omega:g} rad/s: every limit holds (nearest: {k} at {100 * u:.0f}%, leg {leg})")
    return bool(over)
