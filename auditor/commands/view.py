"""``auditor view OUT.rrd``: open an audit recording in the Rerun viewer."""

import sys
from pathlib import Path

from auditor.core.errors import AuditorError
from auditor.status import ExitStatus


def add_parser(sub):
    """Define ``auditor view``."""
    p = sub.add_parser(
        "view",
        help="open a recording written by `check --rrd` in the Rerun viewer, at the worst violation",
        description=(
            "Open an .rrd written by `auditor check --rrd` in a new Rerun viewer, paused at the worst "
            "violation. Without a display (DISPLAY and WAYLAND_DISPLAY unset) print one line saying how "
            "to open the file elsewhere. Exit status: 0 opened or explained, 2 the file is missing or "
            "is not a recording."
        ),
    )
    p.add_argument("rrd", metavar="OUT.rrd", help="recording written by `auditor check --rrd`")
    p.add_argument(
        "--at", type=float, metavar="T", help="time to show, s from the log start (default: the worst violation)"
    )
    p.set_defaults(run=run)


def run(args) -> ExitStatus:
    """Open the viewer, or say how to open the file without a display; exit 0."""
    path = Path(args.rrd)
    if not path.is_file():
        raise FileNotFoundError(2, "no such file", str(path))
    return show(path, args.at, check_file=True)


def show(path, t_s=None, *, check_file=False) -> ExitStatus:
    """Open ``path`` in the viewer or print how to; shared with ``check --view``."""
    from reports import recording  # lazy: rerun, see auditor.commands

    if check_file:
        try:
            props = recording.read_properties(path)
        except Exception as e:  # not an rrd at all
            raise AuditorError(f"{path}: not a Rerun recording ({e})") from None
        end = props.get("duration_s")
        if t_s is not None and end is not None and not 0.0 <= t_s <= float(end):
            print(
                f"auditor: warning: --at {t_s:g} s is outside the recording, which spans 0 to {float(end):g} s",
                file=sys.stderr,
            )
    if not recording.has_display():
        print(recording.no_display_message(path))
        return ExitStatus.PASS
    print(recording.open_viewer(path, t_s=t_s))
    return ExitStatus.PASS
