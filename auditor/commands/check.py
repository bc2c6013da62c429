"""``auditor check LOG``: is this flight feasible on this platform?"""

import sys

from auditor.commands import options
from auditor.status import ExitStatus


def add_parser(sub):
    p = sub.add_parser(
        "check",
        help="audit a flight log against a platform: exit 0 pass, 1 fail, 2 could not audit",
        description=(
            "Cue the flight onto the platform, evaluate every actuator's stroke, speed and force "
            "sample by sample, and report violations and the largest safe cue scale. "
            "Exit status: 0 feasible, 1 a limit is exceeded, 2 the input could not be audited (or an output "
            "file cannot be written; every output path is checked before the audit), 3 internal error (a bug). "
            "Output files are written under temporary names and renamed together at the end: a failed run "
            "leaves none of them."
        ),
    )
    p.add_argument("log", metavar="LOG", help="flight log: .tlog, .bin, .ulg, or export-format .csv")
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument("--cueing", metavar="C.toml", help="cueing file or preset name (default: built-in tuning)")
    p.add_argument("--scale", type=options.scale, default=1.0, metavar="K", help=options.SCALE_HELP)
    p.add_argument("--model", choices=("paper", "exact"), default="paper", help="dynamics model (default: paper)")
    p.add_argument("--json", metavar="F", help="write the JSON report (schema auditor.report/1)")
    p.add_argument("--markdown", metavar="F", help="write a Markdown report (fits a CI job summary)")
    p.add_argument("--html", metavar="F", help="write a self-contained HTML report with plots")
    p.add_argument("--junit", metavar="F", help="write JUnit XML, one test case per limit")
    p.add_argument("--rrd", metavar="F", help="write a Rerun recording (.rrd) with its default blueprint")
    p.add_argument(
        "--view",
        action="store_true",
        help="open the recording in the Rerun viewer (without --rrd: a file in the temp folder)",
    )
    p.add_argument(
        "--envelope",
        metavar="F",
        help="hold the platform demand's spectrum against the "
        "platform's envelope: plot (.png/.svg/.pdf) or JSON (.json)",
    )
    p.add_argument("--no-suggest", action="store_true", help="skip the suggested-scale search")
    p.add_argument("--system", type=int, metavar="N", help="MAVLink system id to read (tlog)")
    p.add_argument("--component", type=int, metavar="N", help="MAVLink component id to read (tlog)")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the verdict line")
    p.add_argument("--profile", action="store_true", help="print where the time went, stage by stage, on stderr")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    import time
    from pathlib import Path

    from auditor.commands import set_stage
    from auditor.core.errors import FilterDesignError
    from auditor.outputs import OutputSet

    if args.envelope:
        from auditor.commands.envelope import check_envelope_path

        check_envelope_path(args.envelope)
    rrd = args.rrd
    if args.view and rrd is None:
        import tempfile

        rrd = Path(tempfile.gettempdir()) / f"{Path(args.log).stem}.auditor.rrd"
    with OutputSet() as out:
        # every output is checked before the audit, not found unwritable after it
        files = {key: out.add(path, opt) for key, opt, path in _outputs(args, rrd) if path is not None}
        _not_the_log(files, args.log)
        import reports
        from auditor.audit import check
        from auditor.platform import load_platform
        from cueing import load_cueing

        # the configuration before the log: a bad platform or cueing file costs no read of a long log
        set_stage("reading the platform and cueing files")
        platform, params = load_platform(args.platform), load_cueing(args.cueing)

        t0 = time.perf_counter()
        timings = {} if args.profile else None
        progress = _Progress() if sys.stderr.isatty() else None

        def stage(text):
            set_stage(text)
            if progress:
                progress(text)

        try:
            result = check(
                args.log,
                platform,
                params,
                scale=args.scale,
                model=args.model,
                suggest=not args.no_suggest,
                system=args.system,
                component=args.component,
                progress=stage,
                timings=timings,
                # only the HTML plots, the recording and the envelope read per-sample series
                series=bool(args.html or args.rrd or args.view or args.envelope),
            )
        except FilterDesignError as e:  # the log's sample rate is what the filters cannot take
            raise FilterDesignError(f"{args.log}: {e}") from None
        finally:
            if progress:
                progress.close()
        set_stage("writing the reports")
        t_reports = time.perf_counter()
        reports.write_reports(result, **{k: files.get(k) for k in ("json", "markdown", "html", "junit")})
        if timings is not None:
            timings["reports"] = time.perf_counter() - t_reports
        if "rrd" in files:
            from reports.recording import write_recording

            set_stage("writing the recording")
            t_rrd = time.perf_counter()
            write_recording(result, files["rrd"])
            if timings is not None:
                timings["recording"] = time.perf_counter() - t_rrd
        envelope_line = None
        if "envelope" in files:
            from auditor.commands.envelope import write_flight_envelope

            set_stage("holding the demand against the envelope")
            envelope_line = write_flight_envelope(result, platform, args.model, files["envelope"])
        out.commit()  # all written: now rename them all into place
    set_stage(None)
    text = reports.to_text(result)
    if args.quiet:
        text = text.splitlines()[0]
    print(text)
    if envelope_line and not args.quiet:
        print(envelope_line)
    for w in result.warnings:
        print(f"auditor: warning: {w}", file=sys.stderr)
    if timings is not None:
        _print_profile(timings, time.perf_counter() - t0, result)
    if args.view:  # the exit status stays the verdict's, display or not
        from auditor.commands.view import show

        show(Path(rrd))
    return ExitStatus.PASS if result.passed else ExitStatus.FAIL


def _outputs(args, rrd):
    """(key, option, path) of every file ``check`` may write."""
    return (
        ("json", "--json", args.json),
        ("markdown", "--markdown", args.markdown),
        ("html", "--html", args.html),
        ("junit", "--junit", args.junit),
        ("rrd", "--rrd" if args.rrd else "--view", rrd),
        ("envelope", "--envelope", args.envelope),
    )


def _not_the_log(files: dict, log) -> None:
    """Refuse an output path that is the log itself (it would be replaced)."""
    import os

    from auditor.core.errors import OutputError

    for o in files.values():
        try:
            if os.path.samefile(o.target, log):
                raise OutputError(f"{o.label}: is the log being audited; refusing to overwrite it")
        except OSError:
            pass


def _print_profile(timings: dict, total: float, result) -> None:
    """Stage times on stderr; cueing and model sum over all pipeline runs."""
    import time

    from auditor.cli import T_START

    startup = time.perf_counter() - T_START - total
    runs = result.suggested_scale.evaluations + 1
    lines = [f"auditor: profile ({result.samples} samples, {runs} pipeline runs)"]
    lines.append(f"  {'start-up (imports, argument parsing)':<40}{startup:>8.3f} s")
    for stage, dt in timings.items():
        lines.append(f"  {stage:<40}{dt:>8.3f} s")
    lines.append(f"  {'total':<40}{total + startup:>8.3f} s")
    print("\n".join(lines), file=sys.stderr)


class _Progress:
    """One self-overwriting status line on stderr (only used on a terminal).

    It stays silent for the first second, so short audits print nothing.
    """

    def __init__(self):
        import time

        self.clock = time.monotonic
        self.t0 = self.clock()
        self.shown = False

    def __call__(self, stage: str):
        elapsed = self.clock() - self.t0
        if elapsed < 1.0:
            return
        sys.stderr.write(f"\r\x1b[Kauditor: {stage} ({elapsed:.0f} s)")
        sys.stderr.flush()
        self.shown = True

    def close(self):
        if self.shown:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()
