"""``auditor view OUT.rrd``: open an audit recording in the Rerun viewer.

Also the viewer's launcher, which ``check --view`` uses too: whether a window can open here
(:func:`has_display`), the ``rerun`` executable (:func:`viewer_executable`), a detached viewer
paused at a time (:func:`open_viewer`) and a headless one for a PNG (:func:`screenshot`). They
start processes, so they sit here, at the edge, not in :mod:`reports.recording`, which writes and
reads the file only.
"""

import os
import shlex
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

from auditor.core.errors import AuditorError
from auditor.status import ExitStatus

#: Where to open a recording when this machine has no display.
WEB_VIEWER = "https://rerun.io/viewer"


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
    if not has_display():
        print(no_display_message(path))
        return ExitStatus.PASS
    print(open_viewer(path, t_s=t_s))
    return ExitStatus.PASS


def has_display(environ=None, platform: str | None = None) -> bool:
    """Whether a viewer window can open here.

    On Linux and the BSDs: ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set. macOS
    and Windows always have one.
    """
    env = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform.startswith(("darwin", "win")):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def no_display_message(path) -> str:
    """The one line printed instead of opening a viewer."""
    where = shlex.quote(str(Path(path).resolve()))  # a bare name fails from another folder
    return (
        f"auditor: no display here (DISPLAY and WAYLAND_DISPLAY are unset); the recording is {where}: "
        f"open it on a machine with a display with `rerun {where}` "
        f"(pip install 'rerun-sdk>=0.41,<0.42'), or drop it on {WEB_VIEWER}"
    )


def viewer_executable() -> str:
    """Path of the ``rerun`` viewer shipped with rerun-sdk."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.is_file():
        return str(beside)
    found = shutil.which("rerun")
    if found:
        return found
    import rerun_cli  # type: ignore[import-untyped]  # the last fallback only; the package has no types

    return str(Path(rerun_cli.__file__).with_name("rerun"))


def open_viewer(path, *, t_s: float | None = None) -> str:
    """Open a recording in a new Rerun viewer, paused at ``t_s``.

    Parameters
    ----------
    path : str or path-like
        An ``.rrd`` written by :func:`reports.recording.write_recording`.
    t_s : float, optional
        Where to put the time cursor, s on ``flight_time``; default the
        recording's ``focus_t_s`` property (the worst violation).

    Returns
    -------
    message : str
        What was done, for the terminal.

    Notes
    -----
    The blueprint cannot place the time cursor (rerun 0.41), so the viewer
    is driven once it has the file, through ``rerun.experimental.ViewerClient``;
    if that fails the plain viewer is started on the file instead (its
    cursor then starts at the beginning). The viewer is detached: it stays
    open after ``auditor`` exits.
    """
    from reports import blueprint as bp  # lazy: rerun, see auditor.commands
    from reports.recording import read_properties

    path = Path(path).resolve()
    if not path.is_file():
        raise FileNotFoundError(2, "no such file", str(path))
    if t_s is None:
        t_s = read_properties(path).get("focus_t_s")
    exe = viewer_executable()
    try:
        from rerun.experimental import ViewerClient  # experimental: a failure falls back below

        with socket.socket() as s:  # a free port: never join a viewer the user already has
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        client = ViewerClient.spawn(port=port, executable_path=exe, detach_process=True, hide_welcome_screen=True)
        client.open(str(path))
        if t_s is not None:
            client.set_time(bp.TIMELINE, duration=float(t_s), play_state="paused")
            return f"auditor: opened {path} in the Rerun viewer, paused at {float(t_s):.2f} s"
        return f"auditor: opened {path} in the Rerun viewer"
    except Exception as e:  # the experimental client: fall back to the plain viewer
        subprocess.Popen([exe, str(path)], start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return f"auditor: opened {path} in the Rerun viewer (could not seek: {e})"


def screenshot(path, png, *, t_s: float | None = None, max_size: int | None = 1600, settle_s: float = 3.0) -> Path:
    """Render the viewer on a recording, headless, and save a PNG.

    Parameters
    ----------
    path : str or path-like
        The ``.rrd``.
    png : str or path-like
        Where to write the screenshot.
    t_s : float, optional
        Time cursor, s (default: the recording's ``focus_t_s``).
    max_size : int, optional
        Longest side of the image, px (the headless viewer is 1920x1080).
    settle_s : float
        Wait after seeking, s, so a software renderer has drawn the frame.

    Returns
    -------
    png : Path

    Notes
    -----
    Runs ``rerun`` in headless mode (no window, no X server). It needs a
    Vulkan driver: on a machine without a GPU Mesa's lavapipe software
    renderer (Debian: ``apt-get install mesa-vulkan-drivers``); without one
    the viewer stops with "No graphics adapter was found".
    """
    # rerun's experimental API: imported where it is used, so that a rerun-sdk without it
    # still writes recordings
    from rerun.experimental import ViewerClient

    from reports import blueprint as bp  # lazy: rerun, see auditor.commands
    from reports.recording import read_properties

    path, png = Path(path).resolve(), Path(png)
    if t_s is None:
        t_s = read_properties(path).get("focus_t_s")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    client = ViewerClient.spawn(headless=True, port=port, executable_path=viewer_executable(), hide_welcome_screen=True)
    try:
        client.open(str(path))
        deadline = time.monotonic() + 60.0
        while client.get_state().loading and time.monotonic() < deadline:
            time.sleep(0.2)
        if t_s is not None:
            client.set_time(bp.TIMELINE, duration=float(t_s), play_state="paused")
        time.sleep(settle_s)
        png.write_bytes(client.take_screenshot(max_size=max_size))
    finally:
        client.quit()
    return png
