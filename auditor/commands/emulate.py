"""``auditor emulate --listen HOST:PORT``: a motion platform on UDP, to rehearse ``auditor replay``."""

import json
import signal
import sys
import threading

from auditor.commands.options import bounded
from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.outputs import OutputSet
from auditor.status import ExitStatus

#: The numeric options, checked as the line is parsed (one line, exit 2).
FRAME_RATE = bounded(1.0, 1000.0, "a frame rate in Hz")
TAU = bounded(0.0, 60.0, "a time constant in s", open_low=True)
DURATION = bounded(0.0, 3600.0, "a duration in s")
ACCEL = bounded(0.0, 1e6, "an acceleration in m/s^2", open_low=True)


def add_parser(sub):
    p = sub.add_parser(
        "emulate",
        help="a motion platform on UDP that checks every set-point it receives (to rehearse replay)",
        description=(
            "Listen for a replay protocol's packets (moog6dof or udp-json) and behave as a base does: "
            "DOF_MODE selects DOF mode; ENGAGE goes through STANDBY for --engage-s before ENGAGED; PARK goes "
            "through PARKING for --park-s, back to neutral, then IDLE (udp-json has no handshake: engage and "
            "park are immediate). Each actuator follows its set-point with a first-order lag within the "
            "platform's actuator speed and --max-accel; a set-point beyond a leg's stroke, or a jump no "
            "actuator could follow, puts it in FAULT, where it stays. It answers every datagram with its "
            "feedback where the protocol has it and checks every set-point with the model. Once parked (or "
            "Ctrl-C, or --idle-s without a packet) it prints a summary: frames, gaps, reordered and repeated "
            "packets, the largest step between frames, the limits the set-points exceed, any fault, and where "
            "the platform was left. Exit 1 when a set-point exceeds a limit or it faulted, else 0."
        ),
    )
    p.add_argument("--listen", default="127.0.0.1:9991", metavar="HOST:PORT", help="address (default 127.0.0.1:9991)")
    p.add_argument("--platform", metavar="P.toml", help="platform file (default: embedded Table 1)")
    p.add_argument("--protocol", default="moog6dof", help="moog6dof or udp-json (default moog6dof)")
    p.add_argument("--rate", type=FRAME_RATE, metavar="HZ",
                   help="the sender's frame rate, 1 to 1000 Hz (default: the protocol's)")  # fmt: skip
    p.add_argument("--tau-s", type=TAU, default=0.05, metavar="S",
                   help="actuator time constant, > 0 to 60 s (default 0.05)")  # fmt: skip
    p.add_argument("--model", choices=MODELS, default="paper", help="dynamics model (default: paper)")
    p.add_argument("--engage-s", type=DURATION, default=3.0, metavar="S",
                   help="how long an engage takes, in STANDBY (default 3)")  # fmt: skip
    p.add_argument("--park-s", type=DURATION, default=3.0, metavar="S",
                   help="how long a park takes, in PARKING (default 3)")  # fmt: skip
    p.add_argument("--max-accel", type=ACCEL, metavar="M/S2",
                   help="each actuator's acceleration limit, m/s^2 (default: none)")  # fmt: skip
    p.add_argument("--idle-s", type=DURATION, metavar="S", help="stop after this long without a packet, 0 to 3600 s")
    p.add_argument("--keep-going", action="store_true", help="do not stop at the first park")
    p.add_argument("--json", metavar="F", help="write the summary as JSON (- for stdout)")
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    from auditor.platform import load_platform
    from auditor.replay.emulator import Emulator
    from auditor.replay.protocols import protocols

    names = [n for n, cls in protocols().items() if n != "csv"]
    if args.protocol not in names:
        raise ConfigError(f"--protocol {args.protocol}: one of {', '.join(names)}")
    for name, value, low in (("--tau-s", args.tau_s, 0.0), ("--max-accel", args.max_accel, 0.0)):
        if value is not None and not (low < value < 1e6):
            raise ConfigError(f"{name} {value:g}: a number > 0")
    for name, value in (("--engage-s", args.engage_s), ("--park-s", args.park_s), ("--idle-s", args.idle_s)):
        if value is not None and not (0.0 <= value <= 3600.0):
            raise ConfigError(f"{name} {value:g}: between 0 and 3600 s")
    host, sep, port = args.listen.rpartition(":")
    if not sep or not port.isdigit() or int(port) > 65535:
        raise ConfigError(f"--listen {args.listen}: expected HOST:PORT (a port 0 to 65535)")
    platform = load_platform(args.platform)
    out = OutputSet()
    js = out.add(args.json, "--json") if args.json else None  # checked before it listens
    try:
        emu = Emulator(platform, args.protocol, host.strip("[]") or "127.0.0.1", int(port), rate_hz=args.rate,
                       tau_s=args.tau_s, model=args.model, engage_s=args.engage_s, park_s=args.park_s,
                       max_accel=args.max_accel)  # fmt: skip
    except OSError as e:
        raise ConfigError(f"--listen {args.listen}: {e.strerror or e}") from None
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    print(f"auditor emulate: {args.protocol} on {emu.address[0]}:{emu.address[1]}", file=sys.stderr, flush=True)
    try:
        emu.serve(stop, until_park=not args.keep_going, idle_s=args.idle_s)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        emu.close()
    summary = emu.summary()
    with out:
        if js is not None:
            js.write_text(json.dumps({"schema": "auditor.emulate/1", **summary}, indent=2) + "\n")
        out.commit()
    over = ", ".join(summary["over_limits"]) or "none"
    if summary["fault"]:
        print(f"auditor emulate: FAULT (0x{summary['faults']:x}): {summary['fault']}", file=sys.stderr)
    print(f"auditor emulate: {summary['frames']} set-points, {summary['gaps']} gaps, {summary['reordered']} "
          f"reordered, {summary['repeated']} repeated, {summary['invalid']} unreadable; limits exceeded: {over}; "
          f"left {summary['final_offset_from_home'] * 1e3:.2f} mm/mrad from neutral, {summary['state']}",
          file=sys.stderr)  # fmt: skip
    return ExitStatus.FAIL if summary["over_limits"] or summary["faults"] else ExitStatus.PASS
