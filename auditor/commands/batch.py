"""``auditor batch LOGS...|DIR``: audit a library of logs, locally or on Dask."""

import sys
from pathlib import Path

from auditor.commands import options
from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.core.recorder import ProgressLine, Recorder
from auditor.outputs import OutputSet, check_output_path, is_step_summary
from auditor.status import ExitStatus


def add_parser(sub):
    p = sub.add_parser(
        "batch",
        help="audit every log x platform x cueing into a results table: exit 0 all pass, 1 any not",
        description=(
            "Audit every combination of log, platform and cueing, in parallel (local processes, "
            "or a Dask cluster with --scheduler), into a results table with one row per "
            "combination, plus a Markdown and an HTML summary. A log that cannot be audited is "
            "a row with its error. A re-run skips the combinations already in the table (same "
            "log content, same configuration) unless --force. Exit status: 0 every combination "
            "passes, 1 some combination fails or could not be audited, 2 the batch could not "
            "run (bad option, platform, cueing or perception file, no logs) or no log could be audited, "
            "3 some audit hit an internal error (a bug in auditor; its rows say which)."
        ),
    )
    p.add_argument(
        "logs",
        nargs="+",
        metavar="LOG|DIR",
        help="log files, or directories searched recursively for .tlog .bin .ulg .csv",
    )
    p.add_argument(
        "--platform",
        action="append",
        metavar="P.toml",
        help="platform file; repeat for several (default: embedded Table 1)",
    )
    p.add_argument(
        "--cueing",
        action="append",
        metavar="C.toml",
        help="cueing file or preset name; repeat for several (default: built-in tuning)",
    )
    p.add_argument(
        "--perception",
        metavar="NAME|FILE",
        help="perception set (a shipped set's name or a TOML file) the fidelity columns are scored with "
        "(default: bruschetta-benson)",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="F.parquet|F.csv",
        help="results table; read first to skip finished combinations",
    )
    p.add_argument("--summary-md", metavar="F", help="Markdown summary (default: OUT's stem + .summary.md)")
    p.add_argument("--summary-html", metavar="F", help="HTML summary (default: OUT's stem + .summary.html)")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: one per core; 1: no pool)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (tcp://host:8786, or a scheduler .json file)",
    )
    p.add_argument("--force", action="store_true", help="audit every combination again")
    p.add_argument("--scale", type=options.scale, default=1.0, metavar="K", help=options.SCALE_HELP)
    p.add_argument("--model", choices=MODELS, default="paper", help="dynamics model (default: paper)")
    p.add_argument("--no-suggest", action="store_true", help="skip the suggested-scale search (several times faster)")
    p.add_argument(
        "--with-optimal",
        action="store_true",
        help="also solve the optimal cueing's reference on every flight (column optimal_total_thr; as check's)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print only the summary line")
    p.set_defaults(run=run)


def summary_paths(out, md=None, html=None) -> tuple[Path, Path]:
    """The summary files: as given, else next to the table (``results.summary.md``)."""
    out = Path(out)
    stem = out.with_suffix("")
    return (
        Path(md) if md else stem.with_name(stem.name + ".summary.md"),
        Path(html) if html else stem.with_name(stem.name + ".summary.html"),
    )


def run(args) -> ExitStatus:
    # Imported here, not at the top: the CLI imports every command's module to build its
    # parser, and the summaries load the audit (numpy, scipy.signal, the model: about 0.5 s).
    from reports.batch import summary_html, summary_markdown

    if args.scheduler and args.workers is not None:
        raise ConfigError(
            "--workers sets the local pool; with --scheduler the cluster's "
            "workers are used (size the cluster where it is started)"
        )
    md, html = summary_paths(args.out, args.summary_md, args.summary_html)
    check_output_path(args.out, "--out")  # before any audit; the table itself is checkpointed as audits finish
    with OutputSet() as out:
        summaries = (out.add(md, "--summary-md"), out.add(html, "--summary-html"))
        for s in summaries:
            if s.target.resolve() == Path(args.out).resolve():
                raise ConfigError(f"{s.label}: the same file as --out {args.out}")
        run_ = _run(args, md, html)
        summaries[0].write_text(summary_markdown(run_.table), append=is_step_summary(summaries[0].target))
        summaries[1].write_text(summary_html(run_.table))
        out.commit()
    _report(args, run_, md, html)
    return run_.status


def _run(args, md, html):
    """run_batch with this command's options and, on a terminal, its progress bar."""
    from auditor.batch import run_batch  # see run

    progress = ProgressLine(sys.stderr) if sys.stderr.isatty() else None
    try:
        run_ = run_batch(
            args.logs,
            args.platform,
            args.cueing,
            out=args.out,
            model=args.model,
            scale=args.scale,
            suggest=not args.no_suggest,
            perception=args.perception,
            with_optimal=args.with_optimal,
            workers=args.workers,
            scheduler=args.scheduler,
            force=args.force,
            recorder=Recorder(progress),
            exclude=(md, html),
        )
    finally:
        if progress:
            progress.close()
    return run_


def _report(args, run_, md, html) -> None:
    """The summary line, counts and error rows."""
    from reports.batch import batch_summary  # see run

    s = batch_summary(run_.table, max_errors=5)
    rate = "-" if s["pass_rate"] is None else f"{100 * s['pass_rate']:.1f}%"
    print(
        f"{run_.status.name}: {_n(s['rows'], 'combination')} ({_n(run_.n_logs, 'log')} x "
        f"{_n(run_.n_configs, 'configuration')}): {s['pass']} pass, {s['fail']} fail, "
        f"{s['error']} error; pass rate {rate}"
    )
    if not args.quiet:
        print(
            f"audited {run_.audited}, reused {run_.reused} from {args.out}"
            + (f", dropped {run_.dropped} rows no longer in the batch" if run_.dropped else "")
        )
        if s["binding"]:
            print("binding limit: " + ", ".join(f"{k} {n}" for k, n in s["binding"].items()))
        print(f"results: {args.out}; summary: {md}, {html}")
    for r in s["errors"]:
        print(f"auditor: error row: {r['log']} [{r['platform']}, {r['cueing']}]: {r['error']}", file=sys.stderr)
    if s["errors_not_listed"]:
        print(f"auditor: ... and {s['errors_not_listed']} more error rows (see {md})", file=sys.stderr)


def _n(n: int, what: str) -> str:
    return f"{n} {what}{'s' * (n != 1)}"
