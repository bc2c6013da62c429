"""``auditor envelope``: the platform's performance envelope (paper Eqs 17-18).

Also :func:`write_flight_envelope`, which ``auditor check --envelope F``
calls to hold the audited flight against the envelope.
"""

import json

import numpy as np

from auditor.commands import options
from auditor.commands.sine import parse_quantity
from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.outputs import Output, OutputSet
from auditor.platform import Platform, load_platform
from auditor.platform.envelope import (
    Envelope,
    PayloadCurve,
    check_dofs,
    envelope,
    flight_spectrum,
    frequency_grid,
    payload_curve,
    unit_of,
)
from auditor.status import ExitStatus
from reports import envelope as tables
from reports import envelope_plot

PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def add_parser(sub):
    p = sub.add_parser(
        "envelope",
        help="largest sinusoid amplitude per DOF and frequency the platform can follow (Eq 18), "
        "or the heaviest payload against frequency (Eq 17)",
        description=(
            "For each DOF and frequency, the largest amplitude A1 of A1 cos(omega t) about home "
            "(rotations about the payload CG unless --about says otherwise) at which every leg "
            "stays within stroke, speed and force, and the limit that binds. With --payload DOF "
            "--amplitude A: the heaviest payload that meets the force limit, per frequency."
        ),
    )
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument(
        "--dof",
        default="all",
        metavar="DOF[,DOF...]",
        help="surge, sway, heave, roll, pitch, yaw, comma-separated, or all (default)",
    )
    freq = options.bounded(0.0, options.MAX_FREQ_HZ, "a frequency, Hz,", open_low=True)
    p.add_argument("--freq-min", type=freq, default=0.01, metavar="HZ", help="lowest frequency (default 0.01 Hz)")
    p.add_argument(
        "--freq-max",
        type=freq,
        default=10.0,
        metavar="HZ",
        help=f"highest frequency, <= {options.MAX_FREQ_HZ:g} Hz (default 10 Hz)",
    )
    p.add_argument(
        "--points",
        type=options.bounded(1, options.MAX_POINTS, "a number of points", integer=True),
        default=50,
        metavar="N",
        help=f"log-spaced frequencies, 1 to {options.MAX_POINTS} (default 50)",
    )
    p.add_argument("--model", choices=MODELS, default="paper", help="dynamics model (default: paper)")
    p.add_argument("--about", metavar="X,Y,Z", help="rotation point in P, m (default: payload CG)")
    p.add_argument("--payload", metavar="DOF", help="instead: heaviest payload against frequency for this DOF")
    p.add_argument("--amplitude", metavar="A1", help="with --payload: amplitude, m or rad, or 5cm, 10deg")
    p.add_argument("--csv", metavar="F", help="write the table as CSV")
    p.add_argument("--json", metavar="F", help="write the table as JSON (auditor.envelope/1 or auditor.payload/1)")
    p.add_argument("--plot", metavar="F", help="draw it (PNG, SVG, PDF)")
    p.add_argument("-q", "--quiet", action="store_true", help="do not print the table")
    p.set_defaults(run=run)


def _check_plot_path(path):
    if path and not str(path).lower().endswith(PLOT_SUFFIXES):
        raise ConfigError(f"--plot {path}: expected a .png, .svg or .pdf file")


def run(args) -> ExitStatus:
    _check_plot_path(args.plot)
    f_hz = frequency_grid(args.freq_min, args.freq_max, args.points)
    with OutputSet() as out:  # checked before the computation, renamed together after it
        files = {k: out.add(getattr(args, k), f"--{k}") for k in ("csv", "json", "plot") if getattr(args, k)}
        status = _run(args, f_hz, files)
        out.commit()
    return status


def _run(args, f_hz, files) -> ExitStatus:
    """The envelope or payload curve, printed and written to ``files``' temporary names."""
    about = options.parse_about(args.about)
    pf = load_platform(args.platform)
    result: Envelope | PayloadCurve
    if args.payload:
        (dof,) = check_dofs([args.payload])
        if not args.amplitude:
            raise ConfigError("--payload needs --amplitude A1")
        amp = parse_quantity(args.amplitude, unit_of(dof) == "rad")
        result = payload_curve(pf, dof, amp, f_hz, model=args.model, about=about)
        if not args.quiet:
            _print_payload(result, pf)
        failed = _payload_verdict(result, pf)
    else:
        if args.amplitude:
            raise ConfigError("--amplitude is for --payload; the envelope finds the amplitude")
        result = envelope(pf, check_dofs(args.dof), f_hz, model=args.model, about=about)
        failed = False  # an envelope is a capability, not a pass or fail: `sine` gives one at a point
        if not args.quiet:
            _print_envelope(result)
    _write(result, pf, files)
    return ExitStatus.FAIL if failed else ExitStatus.PASS


def _write(result: Envelope | PayloadCurve, pf: Platform, files) -> None:
    """Write the table (CSV, JSON) and the plot that ``files`` asks for, to their temporary names."""
    if "csv" in files:
        with files["csv"].writing() as tmp:
            if isinstance(result, PayloadCurve):
                tables.write_payload_csv(result, tmp)
            else:
                tables.write_envelope_csv(result, tmp)
    if "json" in files:
        d = tables.payload_to_dict(result) if isinstance(result, PayloadCurve) else tables.envelope_to_dict(result)
        files["json"].write_text(json.dumps(d, indent=1) + "\n")
    if "plot" in files:
        with files["plot"].writing() as tmp:
            if isinstance(result, PayloadCurve):
                envelope_plot.plot_payload(result, tmp, platform=pf.name or pf.source)
            else:
                envelope_plot.plot_envelope(result, tmp)


def _payload_verdict(curve, pf) -> bool:
    """Print whether the platform file's payload can be carried through the motion at every
    frequency of the grid; True when it cannot (exit 1)."""
    m0 = float(pf.payload.mass)
    heavy = ~(np.nan_to_num(curve.mass, nan=-np.inf) >= m0)  # heavier than the heaviest (or none)
    bad = heavy | ~np.asarray(curve.kinematic_ok, dtype=bool)
    f = np.asarray(curve.frequency_hz)
    if not bad.any():
        print(f"PASS: the file's {m0:g} kg payload can be carried at every frequency, {f[0]:.4g} to {f[-1]:.4g} Hz")
        return False
    j = int(np.argmax(bad))
    why = (
        "the motion exceeds stroke or speed whatever the payload"
        if not curve.kinematic_ok[j]
        else f"the heaviest payload there is {curve.mass[j]:.4g} kg"
        if np.isfinite(curve.mass[j])
        else "no payload can be carried there"
    )
    n = int(bad.sum())
    print(f"FAIL: the file's {m0:g} kg payload fails at {n} of {f.size} frequencies, from {f[j]:.4g} Hz ({why})")
    return True


def _print_envelope(env):
    print(
        f"envelope of {env.platform} ({env.model} model), largest A1 of A1 cos(omega t) about home; "
        "m for translations, deg for rotations; binding limit and leg (a capability, not a verdict: "
        "`auditor sine` says pass or fail at one amplitude and frequency)"
    )
    head = "   f Hz " + "".join(f"{d:>19}" for d in env.dofs)
    print(head)
    for j, f in enumerate(env.frequency_hz):
        cells = []
        for i, d in enumerate(env.dofs):
            a = env.amplitude[i, j]
            a = np.rad2deg(a) if unit_of(d) == "rad" else a
            b = env.binding[i, j]
            leg = f"{env.leg[i, j]}" if env.leg[i, j] else "-"
            cells.append(f"{a:>10.4g} {b:>6} {leg:>1}")
        print(f"{f:>8.4g}" + "".join(f"{c:>19}" for c in cells))
    if env.feasible_above.any():
        print(
            "note: at some cells a larger amplitude passes again above the first boundary "
            "(feasible_above in the JSON/CSV)"
        )


def _print_payload(curve, pf):
    a = np.rad2deg(curve.amplitude) if unit_of(curve.dof) == "rad" else curve.amplitude
    unit = "deg" if unit_of(curve.dof) == "rad" else "m"
    print(
        f"heaviest payload (Eq 17, {curve.model} model) for {curve.dof} A1 = {a:g} {unit} on "
        f"{pf.name or pf.source} (file: {pf.payload.mass:g} kg)"
    )
    print("   f Hz   mass kg  leg  at wt deg  force N  stroke+speed")
    for j, f in enumerate(curve.frequency_hz):
        if np.isnan(curve.mass[j]):
            row = f"{'none':>9}  {'-':>3}  {'-':>9}  {'-':>7}"
        else:
            row = (
                f"{curve.mass[j]:>9.4g}  {curve.leg[j]:>3}  {np.rad2deg(curve.phase[j]):>9.1f}  {curve.force[j]:>7.4g}"
            )
        print(f"{f:>8.4g} {row}  {'ok' if curve.kinematic_ok[j] else 'exceeded'}")


def write_flight_envelope(result, platform, model: str, path) -> str:
    """Hold an audit's platform demand against the envelope; write a plot or JSON.

    Parameters
    ----------
    result : AuditResult
        Uses ``t_s``, ``series.p_base`` and ``series.rpy_platform``.
    platform : str, Path, Platform or None
        The platform the audit used (``--platform``).
    model : {"paper", "exact"}
    path : str, Path or auditor.outputs.Output
        ``.json`` for the numbers (schema ``auditor.flight-envelope/1``),
        ``.png``, ``.svg`` or ``.pdf`` for the plot. A path is written
        atomically; an ``Output`` is written to its temporary name and left
        for its set's commit.

    Returns
    -------
    str
        One line for the terminal.
    """
    with OutputSet() as own:
        o = path if isinstance(path, Output) else own.add(path, "--envelope")
        is_json = str(o.target).lower().endswith(".json")
        if not is_json:
            _check_plot_path(o.target)
        pf = platform if isinstance(platform, Platform) else load_platform(platform)
        spec = flight_spectrum(pf, result.t_s, result.series.p_base, result.series.rpy_platform, model=model)
        with o.writing() as tmp:
            if is_json:
                with open(tmp, "w") as f:
                    json.dump(tables.flight_envelope_to_dict(spec), f, indent=1)
                    f.write("\n")
            else:
                envelope_plot.plot_flight_spectrum(spec, tmp)
        own.commit()
    return f"envelope: {tables.flight_envelope_summary(spec)} ({o.target})"


def check_envelope_path(path) -> None:
    """Fail before auditing when ``--envelope`` names a file type it cannot write."""
    if path and not str(path).lower().endswith((".json", *PLOT_SUFFIXES)):
        raise ConfigError(f"--envelope {path}: expected a .json, .png, .svg or .pdf file")
