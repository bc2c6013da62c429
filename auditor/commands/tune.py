"""``auditor tune LOG... --out tuned.toml``: a washout tuned for these flights (docs/tune.md)."""

import dataclasses
import hashlib
import os
import sys
from pathlib import Path

from auditor.commands import options, set_stage
from auditor.commands.cueing import to_toml
from auditor.core.errors import ConfigError, FilterDesignError, OutputError
from auditor.core.recorder import ProgressLine, Recorder
from auditor.outputs import OutputSet
from auditor.status import ExitStatus
from auditor.version import __version__

#: ``--budget-s`` default and range, s.
BUDGET_S = 90.0
MAX_BUDGET_S = 86_400.0
#: ``--generations`` default and range.
GENERATIONS = 1000
MAX_GENERATIONS = 100_000


def add_parser(sub) -> None:
    """Define ``auditor tune``."""
    p = sub.add_parser(
        "tune",
        help="tune the classical washout for flights: the best fidelity that passes every limit at scale 1",
        description=(
            "Choose the classical washout's gains, high-pass cut-offs and damping, tilt low-pass, and tilt rate "
            "and angle limits (the tilt rate at most the perception set's roll and pitch thresholds) for the lowest "
            "total_thr (the perceived error over the thresholds) among the cueings that pass every limit at "
            "scale 1 on every flight; with several flights, the lowest largest total_thr. Differential evolution "
            "with a seed; the winner is checked on the full audit. Prints the fidelity and worst utilisation of "
            "the start, of each cueing preset at its suggested scale, and of the result. Exit status: 0 the result "
            "passes every flight at scale 1 (and --out is written), 1 no candidate does (nothing is written), "
            "2 unusable input or option, 3 internal error."
        ),
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="flight logs to tune for (.tlog, .bin, .ulg, export .csv)")
    p.add_argument("--out", required=True, metavar="tuned.toml", help="write the tuned cueing file here")
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument(
        "--cueing", metavar="START", help="the classical cueing to start from, file or preset (default: built-in)"
    )
    p.add_argument("--perception", metavar="SET", help="perception set, name or file (default: the default set)")
    p.add_argument(
        "--seed",
        type=options.bounded(0, 2**32 - 1, "a seed", integer=True),
        default=0,
        metavar="N",
        help="the search's seed (default 0): the same seed and flights give the same result",
    )
    p.add_argument(
        "--budget-s",
        type=options.bounded(0.0, MAX_BUDGET_S, "a budget in s", open_low=True),
        default=BUDGET_S,
        metavar="S",
        help=f"stop the search after the generation in which S seconds have passed (default {BUDGET_S:g})",
    )
    p.add_argument(
        "--generations",
        type=options.bounded(1, MAX_GENERATIONS, "a number of generations", integer=True),
        default=GENERATIONS,
        metavar="N",
        help=f"stop the search after N generations (default {GENERATIONS}; the budget usually ends it first)",
    )
    p.add_argument(
        "--holdout",
        nargs="+",
        metavar="LOG",
        default=(),
        help="flights the tuning does not see: their pass rate at scale 1, and total_thr at the suggested scale "
        "beside the default cueing's",
    )
    p.set_defaults(run=run)


def _same(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def _check_paths(args, out_target) -> None:
    """Refuse an output that is a log, and a flight both tuned for and held out."""
    for log in (*args.logs, *args.holdout):
        if _same(str(out_target), log):
            raise OutputError(f"--out {args.out}: is the log {log}; refusing to overwrite it")
    for h in args.holdout:
        if any(_same(h, log) for log in args.logs):
            raise ConfigError(
                f"--holdout {h}: is also a flight to tune for; a held-out flight must be one the tuning does not see"
            )


def _sha256(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def run(args) -> ExitStatus:
    """Tune, print the tables, write ``--out`` when the result passes."""
    import cueing  # lazy, see auditor.commands
    import perception
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from auditor.tuning import at_scale, at_suggested, knobs, rotation_threshold_deg_s, tune

    with OutputSet() as out:
        target = out.add(args.out, "--out")
        _check_paths(args, target.target)
        set_stage("reading the platform, cueing and perception files")
        platform = load_platform(args.platform)
        start = cueing.load_cueing(args.cueing)
        felt = perception.load_perception(args.perception)
        knobs(start, rotation_threshold_deg_s(felt))  # a start that cannot be tuned costs no read of a log
        flights, holdout = [], []
        for log in args.logs:
            set_stage(f"reading {log}")
            flights.append(read_flight(log))
        for log in args.holdout:
            set_stage(f"reading {log}")
            holdout.append(read_flight(log))
        names = [Path(log).name for log in args.logs]
        line = ProgressLine(sys.stderr, quiet_s=1.0) if sys.stderr.isatty() else None
        rec = Recorder(line)
        try:
            rows, seeds = _before(flights, names, platform, start, felt, rec, at_scale, at_suggested, cueing)
            set_stage("tuning")
            result = tune(
                flights, platform, start, felt,
                seed=args.seed, budget_s=args.budget_s, generations=args.generations, seeds=tuple(seeds), recorder=rec,
            )  # fmt: skip
            held = _holdout(holdout, args.holdout, platform, result.params, felt, rec, at_scale, at_suggested)
        except FilterDesignError as e:
            raise FilterDesignError(f"{', '.join(args.logs)}: {e}") from None
        finally:
            if line is not None:
                line.close()
        set_stage(None)
        if result.params is not None:
            tuned = dataclasses.replace(
                result.params,
                name=f"tuned by auditor tune for {', '.join(names)}",
                source="auditor tune: a search over the classical washout for these flights; not a published tuning",
                notes=_notes(args, names, platform, start, felt, result),
            )
            rows += [("tuned", n, c) for n, c in zip(names, result.checks, strict=True)]
            target.write_text(to_toml(tuned.to_dict()))
            out.commit()
    print(_table(rows))
    print(_summary(result, rows, args))
    if held:
        print(_holdout_table(held))
    return ExitStatus.PASS if result.params is not None else ExitStatus.FAIL


def _before(flights, names, platform, start, felt, rec, at_scale, at_suggested, cueing) -> tuple[list, list]:
    """The table's rows before the search, and the search's seed cueings (the
    start and each classical preset at the smallest of its suggested scales)."""
    rows: list = []
    seeds = []
    label = f"start ({start.name})"
    for name, flight in zip(names, flights, strict=True):
        rec.say(f"tuning: the start on {name}")
        rows.append((label, name, at_scale(flight, platform, start, felt)))
    # the washout presets: the optimal cueing is no washout to start from (and its solve costs minutes an hour)
    washouts = [(p, c) for p in cueing.presets() if (c := cueing.load_cueing(p)).mode != "optimal"]
    for cue_label, params in [(label, start), *washouts]:
        checks = []
        for name, flight in zip(names, flights, strict=True):
            rec.say(f"tuning: {cue_label} at its suggested scale on {name}")
            checks.append(at_suggested(flight, platform, params, felt))
            rows.append((cue_label, name, checks[-1]))
        ks = [c.scale for c in checks]
        if params.mode == "classical" and all(k is not None for k in ks):
            seeds.append(params.scaled(min(ks)))
    return rows, seeds


def _holdout(flights, logs, platform, tuned, felt, rec, at_scale, at_suggested) -> list:
    """Per held-out flight: (name, tuned at 1, tuned at its suggested scale, the default at its suggested scale)."""
    import cueing  # see run

    if not flights or tuned is None:
        return []
    default = cueing.CueingParams()
    out = []
    for log, flight in zip(logs, flights, strict=True):
        rec.say(f"tuning: the held-out {Path(log).name}")
        out.append(
            (
                Path(log).name,
                at_scale(flight, platform, tuned, felt),
                at_suggested(flight, platform, tuned, felt),
                at_suggested(flight, platform, default, felt),
            )
        )
    return out


def _notes(args, names, platform, start, felt, result) -> str:
    """What made the tuning, for the file's ``notes``."""
    flights = "; ".join(f"{n} (sha256 {_sha256(log)})" for n, log in zip(names, args.logs, strict=True))
    pf = "embedded default" if args.platform is None else f"{args.platform} (sha256 {_sha256(args.platform)})"
    ended = {"budget": "the budget", "generations": "the generation limit", "converged": "convergence"}[result.stopped]
    return (
        f"Made by auditor {__version__} tune. Flights: {flights}. Platform: {platform.name}, {pf}. "
        f"Perception set: {felt.name} ({args.perception or 'the default set'}). Start: {start.name}. "
        f"Seed {args.seed}; budget {args.budget_s:g} s; {result.generations} generations of at most "
        f"{args.generations}, {result.evaluations} candidates evaluated, ended by {ended}. "
        f"Checked on the full audit: passes every flight at scale 1."
    )


def _num(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def _table(rows) -> str:
    """The fidelity table: cueing, flight, scale, verdict, worst utilisation, total_thr, cues felt."""
    head = ("cueing", "flight", "scale", "verdict", "worst util", "total_thr", "cues felt %")
    body = [
        (
            cue,
            flight,
            "none passes" if c.scale is None else f"{c.scale:.3g}",
            "-" if c.scale is None else ("pass" if c.passed else "fail"),
            _num(c.worst_utilisation, ".3f"),
            _num(c.total_thr, ".3f"),
            _num(c.cues_felt_pct, ".1f"),
        )
        for cue, flight, c in rows
    ]
    return _render(head, body)


def _render(head, body) -> str:
    width = [max(len(str(r[i])) for r in (head, *body)) for i in range(len(head))]
    line = lambda r: "  ".join(str(v).ljust(w) if i < 2 else str(v).rjust(w) for i, (v, w) in enumerate(zip(r, width)))  # noqa: E731
    return "\n".join([line(head), *(line(r) for r in body)])


def _summary(result, rows, args) -> str:
    """What the tuning bought, against the default cueing at its suggested scale, in one or two lines."""
    if result.params is None:
        return (
            f"tune: no candidate passes every flight at scale 1 ({result.evaluations} evaluated, "
            f"{result.full_checked} checked on the full audit); {args.out} not written"
        )
    default = [c for cue, _, c in rows if cue.startswith("start") and c.scale is not None and c.scale != 1.0]
    tuned = max(c.total_thr for cue, _, c in rows if cue == "tuned")
    where = {
        "search": "the search's best passing candidate",
        "scaled": "the search's best candidates failed in full: one scaled down to pass",
        "seed": "a seed cueing (no search candidate passed in full, nor did better scaled down)",
    }
    text = (
        f"tune: wrote {args.out}: passes every flight at scale 1, largest total_thr {tuned:.3f}; "
        f"{where[result.source]}, {result.generations} generations, {result.evaluations} candidates "
        f"(ended by {result.stopped})"
    )
    if default and all(c.total_thr for c in default):
        ref = max(c.total_thr for c in default)
        text += f"\ntune: {tuned / ref:.2f} of the start's largest total_thr at its suggested scale ({ref:.3f})"
    return text


def _holdout_table(held) -> str:
    """Held-out flights: the tuned cueing at scale 1 and at its suggested scale, beside the default's."""
    head = ("held-out flight", "tuned @1", "tuned scale", "tuned total_thr", "default scale", "default total_thr")
    body = [
        (
            name,
            "pass" if one.passed else "fail",
            _num(sug.scale, ".3g"),
            _num(sug.total_thr, ".3f"),
            _num(dflt.scale, ".3g"),
            _num(dflt.total_thr, ".3f"),
        )
        for name, one, sug, dflt in held
    ]
    passed = sum(one.passed for _, one, _, _ in held)
    return _render(head, body) + f"\nholdout: passes at scale 1 on {passed} of {len(held)} held-out flights"
