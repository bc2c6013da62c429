"""``auditor check LOG``: is this flight feasible on this platform?"""

import os
import secrets
import sys
import tempfile
import time
from pathlib import Path

import auditor
from auditor.commands import options, set_stage
from auditor.core.errors import OutputError
from auditor.core.models import MODELS
from auditor.core.recorder import ProgressLine, Recorder, Update
from auditor.outputs import Output, OutputSet
from auditor.startup import T_START
from auditor.status import ExitStatus

#: Keys of the reports :func:`reports.write_reports` writes.
REPORTS = ("json", "markdown", "html", "junit")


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
    p.add_argument(
        "--perception",
        metavar="NAME|FILE",
        help="perception set (name or TOML file) the fidelity is scored with (default: bruschetta-benson)",
    )
    p.add_argument("--scale", type=options.scale, default=1.0, metavar="K", help=options.SCALE_HELP)
    p.add_argument("--model", choices=MODELS, default="paper", help="dynamics model (default: paper)")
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
    p.add_argument(
        "--with-optimal",
        action="store_true",
        help="also solve the optimal cueing (preset `optimal`) on this flight and platform and report its "
        "fidelity beside the audited cue's (fidelity.optimal: the best cue found, a reference; docs/optimal.md)",
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when the audit is not faithful (a source below 10 Hz, a reboot, gaps in the log, under "
        "10 s of data), even if every limit holds",
    )
    p.add_argument("--system", type=int, metavar="N", help="MAVLink system id to read (tlog)")
    p.add_argument("--component", type=int, metavar="N", help="MAVLink component id to read (tlog)")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the verdict line")
    p.add_argument("--profile", action="store_true", help="print where the time went, stage by stage, on stderr")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    # Imported here, not at the top: `check --help` needs none of them, and they load numpy,
    # the readers, the cueing and the model (about 0.5 s of start-up).
    import reports
    from auditor.commands import envelope, view
    from auditor.platform import load_platform
    from cueing import load_cueing
    from perception import load_perception

    envelope.check_envelope_path(args.envelope)
    rrd = args.rrd
    if args.view and rrd is None:  # a name of its own: two audits of one log must not share a file
        rrd = Path(tempfile.gettempdir()) / f"{Path(args.log).stem}.{os.getpid()}-{secrets.token_hex(3)}.auditor.rrd"
    with OutputSet() as out:
        # every output is checked before the audit, not found unwritable after it
        files = {key: out.add(path, opt) for key, opt, path in _outputs(args, rrd) if path is not None}
        _not_the_log(files, args.log)
        # the configuration before the log: a bad platform or cueing file costs no read of a long log
        set_stage("reading the platform and cueing files")
        platform, params = load_platform(args.platform), load_cueing(args.cueing)
        felt = load_perception(args.perception)
        t0 = time.perf_counter()
        stages = _Stages()
        recorder = Recorder(stages)
        result = _audit(args, platform, params, felt, recorder, stages)
        envelope_line = _write(result, files, platform, args.model, recorder)
        out.commit()  # all written: now rename them all into place
        human = out.human  # stderr when a report went to stdout (`--json -`)
    set_stage(None)
    text = reports.to_text(result)
    print(text.splitlines()[0] if args.quiet else text, file=human)
    if envelope_line and not args.quiet:
        print(envelope_line, file=human)
    for w in result.warnings:
        print(f"auditor: warning: {w}", file=sys.stderr)
    if args.profile:
        _print_profile(recorder, time.perf_counter() - t0, result)
    if args.view:  # the exit status stays the verdict's, display or not
        view.show(Path(rrd))
    if args.strict and result.passed and not result.faithful:
        print(f"auditor: --strict: not faithful ({', '.join(result.not_faithful)}): exit 1", file=sys.stderr)
        return ExitStatus.FAIL
    return ExitStatus.PASS if result.passed else ExitStatus.FAIL


class _Stages:
    """The recorder's listener here: the stage an out-of-memory line names, and, on a
    terminal, a status line (silent for the first second) while the audit runs."""

    def __init__(self):
        self.line = ProgressLine(sys.stderr, quiet_s=1.0) if sys.stderr.isatty() else None

    def __call__(self, update: Update) -> None:
        set_stage(update.stage)
        if self.line is not None:
            self.line(update)

    def close(self) -> None:
        """Clear the status line and draw no more (the reports follow on the terminal)."""
        if self.line is not None:
            self.line.close()
            self.line = None


def _audit(args, platform, params, felt, recorder: Recorder, stages: _Stages):
    """:func:`auditor.check` with this command's options; the status line cleared after it."""
    try:
        return auditor.check(
            args.log,
            platform,
            params,
            perception=felt,
            scale=args.scale,
            model=args.model,
            suggest=not args.no_suggest,
            with_optimal=args.with_optimal,
            system=args.system,
            component=args.component,
            recorder=recorder,
            # only the HTML plots, the recording and the envelope read per-sample series
            series=bool(args.html or args.rrd or args.view or args.envelope),
        )
    finally:
        stages.close()


def _write(result, files: dict[str, Output], platform, model: str, recorder: Recorder) -> str | None:
    """Write every requested report to its temporary name; the envelope's line, if asked."""
    import reports  # see run

    with recorder.stage("reports", announce="writing the reports"):
        reports.write_reports(result, **{k: files.get(k) for k in REPORTS})
    if "rrd" in files:
        from reports.recording import write_recording  # rerun: about 0.3 s, only for --rrd

        with recorder.stage("recording", announce="writing the recording"):
            # the console check's process ends with its files: pyarrow may do without pandas (0.5 s)
            write_recording(result, files["rrd"], without_pandas=auditor.startup.WHOLE_PROCESS)
    if "envelope" not in files:
        return None
    from auditor.commands import envelope  # see run

    recorder.say("holding the demand against the envelope")
    return envelope.write_flight_envelope(result, platform, model, files["envelope"])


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
    for o in files.values():
        try:
            if os.path.samefile(o.target, log):
                raise OutputError(f"{o.label}: is the log being audited; refusing to overwrite it")
        except OSError:
            pass


def _print_profile(recorder: Recorder, total: float, result) -> None:
    """Stage times on stderr; cueing and model sum over all pipeline runs,
    which are counted per scale search (each at most 12) after the times."""
    startup = time.perf_counter() - T_START - total
    runs = result.suggested_scale.evaluations + 1
    lines = [f"auditor: profile ({result.samples} samples, {runs} pipeline runs)"]
    lines.append(f"  {'start-up (imports, argument parsing)':<40}{startup:>8.3f} s")
    for stage, dt in recorder.timings.items():
        lines.append(f"  {stage:<40}{dt:>8.3f} s")
    lines.append(f"  {'total':<40}{total + startup:>8.3f} s")
    lines.append("  pipeline runs")
    for name, n in {"the audit": 1, **recorder.counts}.items():
        lines.append(f"    {name:<38}{n:>8d}")
    if recorder.runs:
        lines.append(f"  {'each run':<40}{'cued':>10}{'model on':>10}")
        for i, (label, cued, evaluated) in enumerate(recorder.runs, 1):
            lines.append(f"    {f'{i:>2} {label}':<38}{cued:>10d}{evaluated:>10d}")
    print("\n".join(lines), file=sys.stderr)
