"""``auditor replay LOG --to PROTOCOL://HOST:PORT``: send an audited demand to a motion platform."""

import argparse
import json
import sys

from auditor.commands import options
from auditor.commands.options import bounded
from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.outputs import OutputSet
from auditor.status import ExitStatus

#: The numeric options, checked as the line is parsed (one line, exit 2).
FRAME_RATE = bounded(1.0, 1000.0, "a frame rate in Hz")
LATE_MS = bounded(0.0, 60_000.0, "a lateness in ms", open_low=True)
TIMEOUT = bounded(0.0, 3600.0, "a time in s", open_low=True)
TOLERANCE = bounded(0.0, 10.0, "a tolerance (m, then rad)", open_low=True)


def scale_or_suggested(text: str) -> float | str:
    """``--scale K|suggested``: the shared cue scale (:func:`auditor.commands.options.scale`), or the
    audit's own search."""
    if text == "suggested":
        return text
    try:
        return options.scale(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected a number > 0 or 'suggested' (a cue scale K, 0 < K <= {options.MAX_SCALE:g}), got {text}"
        ) from None


def add_parser(sub):
    p = sub.add_parser(
        "replay",
        help="stream an audited demand to a motion platform in real time (audits first; refuses what fails)",
        description=(
            "Audit LOG as `check` does; if the audit fails, print its summary and the suggested scale and send "
            "nothing (exit 1). Otherwise send the platform's poses at a fixed rate, each frame at its absolute "
            "deadline: a ramp from neutral to the first pose, the flight, a ramp back to neutral, then park. "
            "The ramps are planned within the platform's limits and every frame, as sent, is checked by the "
            "model first. Ctrl-C, SIGTERM, a frame later than --max-late-ms, or lost feedback ramp to neutral "
            "within limits and park (exit 2); the hardware E-stop is never sent. Protocols: moog6dof (UDP), "
            "udp-json (UDP), csv (a file). Rehearse with `auditor emulate`."
        ),
    )
    p.add_argument("log", metavar="LOG", help="flight log (.tlog, .bin, .ulg, .csv)")
    p.add_argument(
        "--to", required=True, metavar="URL", help="moog6dof://HOST:PORT, udp-json://HOST:PORT or csv://FILE"
    )
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument("--cueing", metavar="C.toml|PRESET", help="cueing file or preset (default: built-in tuning)")
    p.add_argument("--scale", type=scale_or_suggested, default=1.0, metavar="K|suggested",
                   help=f"cue scale, 0 < K <= {options.MAX_SCALE:g}, or the suggested one (default 1)")  # fmt: skip
    p.add_argument("--model", choices=MODELS, default="paper", help="dynamics model (default: paper)")
    p.add_argument("--rate", type=FRAME_RATE, metavar="HZ",
                   help="frames per second, 1 to 1000 (default: the protocol's)")  # fmt: skip
    p.add_argument("--max-late-ms", type=LATE_MS, default=100.0, metavar="MS",
                   help="a frame later than this stops the replay (default 100)")  # fmt: skip
    p.add_argument("--feedback-timeout-s", type=TIMEOUT, default=1.0, metavar="S",
                   help="a platform that answers, silent this long, stops the replay (default 1)")  # fmt: skip
    p.add_argument("--engage-timeout-s", type=TIMEOUT, default=30.0, metavar="S",
                   help="a platform that answers must report engaged within this (default 30)")  # fmt: skip
    p.add_argument("--park-timeout-s", type=TIMEOUT, default=30.0, metavar="S",
                   help="a moog6dof base must report idle within this of PARK (default 30)")  # fmt: skip
    p.add_argument("--feedback-tolerance", type=TOLERANCE, nargs=2, default=(0.05, 0.1), metavar=("M", "RAD"),
                   help="feedback this far from the pose sent stops the replay (default 0.05 m 0.1 rad)")  # fmt: skip
    p.add_argument("--no-feedback", action="store_true", help="do not wait for or watch the platform's answers")
    p.add_argument("--dry-run", action="store_true", help="audit and plan, print the plan, send nothing")
    p.add_argument("--rrd", metavar="F", help="write a Rerun recording: the poses sent against those fed back")
    p.add_argument("--json", metavar="F", help="write what was sent and its timing as JSON (- for stdout)")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    import reports
    from auditor.platform import load_platform
    from auditor.replay.link import open_link, parse_target
    from auditor.replay.plan import plan_frames
    from auditor.replay.protocols import make_protocol, protocols
    from auditor.replay.session import Options, run_session
    from cueing import load_cueing

    target = parse_target(args.to)
    protocol = protocols()[target.protocol]
    rate = float(args.rate or protocol.rate_hz)
    if not 1.0 <= rate <= 1000.0:
        raise ConfigError(f"--rate {args.rate}: between 1 and 1000 Hz")
    for flag in ("max_late_ms", "feedback_timeout_s", "engage_timeout_s", "park_timeout_s"):
        value = getattr(args, flag)
        if not 0 < value < float("inf"):
            raise ConfigError(f"--{flag.replace('_', '-')} {value:g}: a number > 0")
    if args.dry_run and args.rrd:
        raise ConfigError("--rrd: a dry run sends nothing to record")
    platform, params = load_platform(args.platform), load_cueing(args.cueing)
    with OutputSet() as out:  # checked before the audit and before the link opens; written at the end
        js = out.add(args.json, "--json") if args.json else None
        rrd = out.add(args.rrd, "--rrd") if args.rrd else None
        scale, result = _audit(args, platform, params)
        if not result.passed:
            print(reports.to_text(result), file=out.human)
            s = result.suggested_scale.overall
            hint = f"; it passes at --scale {s:.4g} (or --scale suggested)" if s else ""
            print(f"auditor replay: refused: the audit fails at scale {scale:g}{hint}; nothing was sent",
                  file=sys.stderr)  # fmt: skip
            return ExitStatus.FAIL
        frames = plan_frames(result, platform, rate, args.model)
        plan = {"frames": len(frames), "rate_hz": rate, "scale": scale, "ramp_in_s": frames.ramp_in_s,
                "ramp_out_s": frames.ramp_out_s, "duration_s": round(len(frames) / rate, 3),
                "utilisation": {k: round(v, 4) for k, v in frames.utilisation.items()}}  # fmt: skip
        if args.dry_run:
            print(f"auditor replay: dry run: {_plan_line(plan)}; nothing sent", file=out.human)
            if js is not None:
                js.write_text(json.dumps({"schema": "auditor.replay/1", "plan": plan, "sent": None}, indent=2) + "\n")
            out.commit()
            return ExitStatus.PASS
        options = Options(args.max_late_ms / 1e3, args.feedback_timeout_s, args.engage_timeout_s, args.park_timeout_s,
                          tuple(args.feedback_tolerance), not args.no_feedback, args.model)  # fmt: skip
        link = open_link(target)
        try:
            session = run_session(link, make_protocol(target.protocol, platform), frames, platform, options)
        finally:
            link.close()
        outcome = session.to_dict()
        if rrd is not None:
            from auditor.replay.record import write_replay_recording

            with rrd.writing() as tmp:
                fb = session.feedback
                write_replay_recording(tmp, session.sent_t, session.sent_pose, [f[0] for f in fb], [f[1] for f in fb])
        if js is not None:
            js.write_text(json.dumps({"schema": "auditor.replay/1", "plan": plan, "sent": outcome}, indent=2) + "\n")
        out.commit()
    timing = outcome["timing"]
    lateness = "" if timing["p50_ms"] is None else (
        f"; lateness p50 {timing['p50_ms']} ms, p99 {timing['p99_ms']} ms, max {timing['max_ms']} ms; "
        f"{timing['late']} late, {timing['skipped']} skipped")  # fmt: skip
    print(f"auditor replay: {outcome['frames_sent']} of {len(frames)} frames to {args.to} at {rate:g} Hz{lateness}",
          file=out.human)  # fmt: skip
    if outcome["clamped_frames"]:  # the audit said it could not happen: a bug, whatever else happened
        print(f"auditor replay: error: a clamp of the platform file cut {outcome['clamped_frames']} frames, "
              "which the plan had checked within it", file=sys.stderr)  # fmt: skip
        return ExitStatus.INTERNAL
    if outcome["stopped"]:
        print(f"auditor replay: stopped ({outcome['stopped']}): {_how_it_ended(outcome)}", file=sys.stderr)
        return ExitStatus.ERROR
    return ExitStatus.PASS


def _audit(args, platform, params):
    """The audit replay acts on: (the scale it sends at, the result there). A failing result
    carries its suggested scale (the search runs only then, for the hint). The log is read once:
    each audit after the first takes the flight the first read."""
    from auditor.audit.result import ScaleStatus
    from auditor.run import Outcome, RunConfig, run_check  # the readers and the model: not for --help

    def audit(source, scale: float, suggest: bool, sha256: str | None = None) -> Outcome:
        outcome = run_check(source, RunConfig(platform, params, scale=scale, model=args.model, suggest=suggest),
                            sha256=sha256)  # fmt: skip
        outcome.rewarn()  # printed by the command line when the command finishes, as check's
        return outcome

    if args.scale == "suggested":
        found = audit(args.log, 1.0, suggest=True)
        if found.result.passed and found.result.suggested_scale.status == ScaleStatus.NOT_SEARCHED:
            # the audit ran no search (the optimal cue is solved to pass at the scale given): scale 1 passes
            return 1.0, found.result
        k = found.result.suggested_scale.overall
        if k is None:
            raise ConfigError("--scale suggested: no cue scale in (0, 1] passes for this log and platform")
        scale = min(float(k), 1.0)
        outcome = audit(found.flight, scale, suggest=False, sha256=found.sha256)
    else:
        scale = float(args.scale)
        outcome = audit(args.log, scale, suggest=False)
    if outcome.result.passed:
        return scale, outcome.result
    return scale, audit(outcome.flight, scale, suggest=True, sha256=outcome.sha256).result


def _how_it_ended(outcome: dict) -> str:
    """What replay did after the stop: the frames home, and whether the base confirmed the park."""
    if outcome["frames_sent"] == 0 and outcome["stop_ramp_frames"] == 0:
        what = "no frame was sent"
    else:
        what = f"ramped to neutral in {outcome['stop_ramp_frames']} frames"
    if "report idle after PARK" in outcome["stopped"]:
        return f"{what}; sent PARK, the base did not confirm it"
    if outcome["last_state"] is None and outcome["frames_sent"] == 0:
        return f"{what}; sent PARK"
    return f"{what} and parked"


def _plan_line(plan: dict) -> str:
    worst = max(plan["utilisation"], key=plan["utilisation"].get)
    return (f"{plan['frames']} frames at {plan['rate_hz']:g} Hz ({plan['duration_s']:g} s, ramps "
            f"{plan['ramp_in_s']:g} s in and {plan['ramp_out_s']:g} s out), scale {plan['scale']:.4g}; "
            f"as sent, {worst} at {100 * plan['utilisation'][worst]:.0f} % of its limit")  # fmt: skip
