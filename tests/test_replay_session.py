"""Replay's session as typed data: :func:`run_session` returns a frozen :class:`ReplayOutcome`
whose frames are the ones that went out; :class:`Frames`, :class:`Packet` and :class:`Feedback`
check themselves when made and are read-only; a session's options and the numeric options of
replay and emulate are refused in one line.

The reference for what a session sent is the ``csv://`` sink: every packet, as the protocol wrote
it to the file, read back with the protocol's own decoder (9 significant digits).
"""

import dataclasses
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from auditor.core.errors import ConfigError, ShapeError
from auditor.platform import load_platform
from auditor.replay.link import FileLink
from auditor.replay.plan import FLIGHT, Frames, sent_demand, utilisation_by_limit, velocity_steps
from auditor.replay.protocols import Feedback, Packet, make_protocol
from auditor.replay.session import Options, ReplayOutcome, Watch, run_session

ROOT = Path(__file__).resolve().parents[1]
PLATFORM = load_platform()
HOME = np.asarray(PLATFORM.home, dtype=float)
RATE = 100.0


def _frames(n: int = 120) -> Frames:
    """A gentle heave and roll about neutral at 100 Hz (2 mm, 2 mrad, 0.5 Hz: about a third of the
    Table 1 platform's leg speed), from rest at home:
    ``home + a (1 - cos(w t))``, so the first frame is home at rest, as a plan's ramp in leaves it."""
    t = np.arange(n) / RATE
    u = 1.0 - np.cos(2 * np.pi * 0.5 * t)
    pose = HOME + np.outer(u, [0.0, 0.0, -0.002, 0.002, 0.0, 0.0])
    step = np.max(np.abs(velocity_steps(pose, RATE)), axis=0)
    return Frames(t, pose, np.full(n, FLIGHT, dtype=np.int8), RATE, 0.0, 0.0, {"stroke": 0.1}, step)


class _StopAfter:
    """The csv link, which sets ``stop`` once ``n`` pose lines have gone out (a Ctrl-C mid-flight)."""

    def __init__(self, link, n: int, stop: threading.Event):
        self.link, self.n, self.stop, self.poses = link, n, stop, 0

    def send(self, datagrams):
        self.link.send(datagrams)
        self.poses += sum(d.split(b",")[1] == b"pose" for d in datagrams)
        if self.poses >= self.n:
            self.stop.set()

    def answers(self):
        return []

    def close(self):
        self.link.close()


def _packets(path: Path) -> list[Packet]:
    proto = make_protocol("csv", PLATFORM)
    lines = path.read_bytes().splitlines(keepends=True)[1:]  # after the header
    return [proto.decode(line) for line in lines]


def test_an_interrupted_session_returns_what_it_sent_and_ends_at_rest_at_home(tmp_path):
    """Stopped after 40 frames: the outcome's frames are the file's (the flight's 40, then the stop's),
    the stop ends exactly at home and at rest, and every frame as sent, differenced one-sidedly as the
    platform sees them, is within every limit; then one PARK. The outcome is frozen, its arrays
    read-only, and its to_dict is the schema's ``sent``."""
    import jsonschema

    path = tmp_path / "frames.csv"
    stop = threading.Event()
    link = _StopAfter(FileLink(str(path)), 40, stop)
    frames = _frames()
    try:
        out = run_session(link, make_protocol("csv", PLATFORM), frames, PLATFORM, Options(max_late_s=5.0), stop)
    finally:
        link.close()
    assert isinstance(out, ReplayOutcome)
    assert out.stopped == "interrupted" and out.frames_sent == 40 and out.stop_ramp_frames > 0
    packets = _packets(path)
    poses = [p for p in packets if p.kind == "pose"]
    assert [p.kind for p in packets if p.kind != "pose"] == ["engage", "park"] and packets[-1].kind == "park"
    assert len(poses) == out.frames_sent + out.stop_ramp_frames == out.timing["frames"] == len(out.sent_pose)
    sent = np.array([p.pose for p in poses])
    np.testing.assert_allclose(out.sent_pose, sent, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(out.sent_t, [p.t_s for p in poses], atol=1e-6)
    # the flight's frames sent, by their time (a frame more than a period late is skipped, on a busy machine)
    flight = np.round(out.sent_t[:40] * RATE).astype(int)
    np.testing.assert_allclose(out.sent_pose[:40], frames.pose[flight], rtol=1e-12)
    np.testing.assert_allclose(sent[-1], HOME, atol=1e-8)
    assert np.max(np.abs(sent[-1] - sent[-2])) * RATE < 1e-3  # at rest: the last frame's speed, m/s and rad/s
    worst = utilisation_by_limit(PLATFORM, sent_demand(out.sent_t, out.sent_pose))
    assert max(worst.values()) <= 1.0 and out.stop_utilisation is not None and out.stop_utilisation <= 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        out.stopped = ""  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        out.sent_pose[0, 0] = 1.0
    with pytest.raises(TypeError):
        out.timing["frames"] = 0  # type: ignore[index]
    schema = json.loads((ROOT / "reports" / "schema" / "replay-1.schema.json").read_text())
    jsonschema.validate(json.loads(json.dumps(out.to_dict())), schema["properties"]["sent"])


def test_a_session_that_sends_every_frame_reports_them_all(tmp_path):
    """Not stopped: every frame once (sent or, on a busy machine, skipped), no stop frames, no stop
    utilisation, then PARK."""
    path = tmp_path / "frames.csv"
    link = FileLink(str(path))
    frames = _frames(30)
    try:
        out = run_session(link, make_protocol("csv", PLATFORM), frames, PLATFORM, Options(max_late_s=5.0))
    finally:
        link.close()
    d = out.to_dict()
    assert (d["stopped"], d["stop_ramp_frames"], d["stop_utilisation"]) == ("", 0, None)
    assert d["frames_sent"] + d["timing"]["skipped"] == 30 and d["frames_sent"] == d["timing"]["frames"]
    poses = [p.pose for p in _packets(path) if p.kind == "pose"]
    np.testing.assert_allclose(out.sent_pose, poses, rtol=1e-8, atol=1e-9)
    assert out.sent_pose.shape == (out.frames_sent, 6) and out.feedback == ()


@pytest.mark.parametrize("make, words", [
    (lambda f: dataclasses.replace(f, t_s=f.t_s[::-1].copy()), "strictly increasing"),
    (lambda f: dataclasses.replace(f, pose=np.where(np.eye(len(f), 6, dtype=bool), np.nan, f.pose)), "finite"),
    (lambda f: dataclasses.replace(f, pose=f.pose[:, :5]), "shape (120, 6)"),
    (lambda f: dataclasses.replace(f, phase=np.full(len(f), 7, dtype=np.int8)), "phases of RAMP_IN"),
    (lambda f: dataclasses.replace(f, rate_hz=0.0), "`Frames.rate_hz` must be > 0"),
    (lambda f: dataclasses.replace(f, ramp_in_s=-1.0), "`Frames.ramp_in_s` must be >= 0"),
    (lambda f: dataclasses.replace(f, utilisation={"force": float("nan")}), "`Frames.utilisation[force]`"),
    (lambda f: dataclasses.replace(f, max_step=-np.ones(6)), "velocity steps >= 0"),
])  # fmt: skip
def test_frames_are_checked_when_made(make, words):
    with pytest.raises((ShapeError, ConfigError)) as e:
        make(_frames())
    assert words in str(e.value)


def test_frames_packets_and_feedback_are_read_only():
    """Before, ``frames.pose[i] = ...`` after the plan's check changed what was sent unchecked."""
    f = _frames()
    for a in (f.t_s, f.pose, f.phase, f.max_step, Packet("pose", 0, HOME).pose, Feedback("engaged", HOME).pose):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0
    with pytest.raises(TypeError):
        f.utilisation["stroke"] = 0.0  # type: ignore[index]


@pytest.mark.parametrize("make, words", [
    (lambda: Packet("estop", 0, HOME), "`kind` of a packet must be one of dof_mode, engage, pose, park"),
    (lambda: Packet("pose", -1, HOME), "`seq` of a packet must be an integer >= 0"),
    (lambda: Packet("pose", True, HOME), "`seq` of a packet must be an integer >= 0"),
    (lambda: Packet("pose", 1, HOME[:5]), "shape (6)"),
    (lambda: Packet("pose", 1, HOME + np.nan), "finite"),
    (lambda: Packet("pose", 1, HOME, float("inf")), "`Packet.t_s` must be a finite number"),
    (lambda: Feedback("flying", HOME), "`state` of feedback must be one of idle"),
    (lambda: Feedback("engaged", np.full(6, np.inf)), "finite"),
    (lambda: Feedback("engaged", HOME, -1), "`faults` of feedback must be an integer >= 0"),
    (lambda: Feedback("engaged", HOME, 0, "yes"), "`dof_mode` of feedback must be true or false"),
])  # fmt: skip
def test_packets_and_feedback_are_checked_when_made(make, words):
    with pytest.raises(ValueError) as e:  # ConfigError and ShapeError both: what a decoder's caller catches
        make()
    assert words in str(e.value)


def test_a_datagram_of_nan_is_never_a_pose_or_feedback():
    """A moog6dof command of NaN is unreadable to the emulator (ValueError); a response of NaN, and a
    udp-json answer with a NaN pose, are no feedback (None). A udp-json state no platform has is
    "unknown", which stops a flight as any state but engaged does."""
    moog, js = make_protocol("moog6dof", PLATFORM), make_protocol("udp-json", PLATFORM)
    good = moog.encode(Packet("pose", 3, HOME))[0]
    nan = good[:4] + np.full(6, np.nan, dtype=">f4").tobytes() + good[28:]
    with pytest.raises(ValueError):
        moog.decode(nan)
    answer = bytearray(moog.encode_feedback(Feedback("engaged", HOME)))
    answer[12:16] = np.array([np.nan], dtype=">f4").tobytes()
    assert moog.decode_feedback(bytes(answer)) is None
    assert js.decode_feedback(b'{"proto":"auditor-feedback/1","state":"engaged","pose":[0,0,NaN,0,0,0]}') is None
    odd = js.decode_feedback(b'{"proto":"auditor-feedback/1","state":"flying","pose":[0,0,0,0,0,0]}')
    assert odd is not None and odd.state == "unknown"


def test_the_watchdog_stops_a_flight_whose_feedback_is_nan():
    """Before, feedback of NaN passed the tolerance check (``|NaN - pose| > tol`` is false) and the
    flight went on unwatched; now it is no feedback, and silence past the timeout stops the flight."""
    js = make_protocol("udp-json", PLATFORM)
    nan = json.dumps({"proto": "auditor-feedback/1", "state": "engaged", "pose": [float("nan")] * 6}).encode()
    watch = Watch(js, timeout_s=0.05, required=True)
    assert watch.check([nan], 0.0, HOME) == ""
    time.sleep(0.1)
    assert watch.check([nan], 0.01, HOME) == "no feedback for 0.05 s"
    ok = js.encode_feedback(Feedback("engaged", HOME))
    assert watch.check([ok], 0.02, HOME) == "" and watch.last_state == "engaged"


@pytest.mark.parametrize("kwargs, words", [
    ({"max_late_s": 0.0}, "`max_late_s` must be > 0"),
    ({"engage_timeout_s": float("nan")}, "`engage_timeout_s` must be a finite number"),
    ({"feedback_tolerance": (0.05,)}, "`feedback_tolerance` must be (m, rad)"),
    ({"feedback_tolerance": (0.05, -0.1)}, "`feedback_tolerance` must be > 0"),
    ({"model": "Exact"}, "`model` must be one of paper, exact"),
])  # fmt: skip
def test_a_sessions_options_are_checked_when_made(kwargs, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        Options(**kwargs)


@pytest.mark.parametrize("argv, message", [
    (["emulate", "--listen", "127.0.0.1:99999"], "--listen 127.0.0.1:99999: expected HOST:PORT (a port 0 to 65535)"),
    (["replay", "LOG", "--to", "csv://x", "--scale", "2000"], "argument --scale: expected a number > 0 or 'suggested'"),
    (["replay", "LOG", "--to", "csv://x", "--scale", "inf"], "argument --scale: expected a number > 0 or 'suggested'"),
    (["replay", "LOG", "--to", "csv://x", "--scale", "0"], "argument --scale: expected a number > 0 or 'suggested'"),
])  # fmt: skip
def test_the_last_numeric_options_of_replay_and_emulate_are_one_line_and_exit_2(capsys, monkeypatch, tmp_path,
                                                                                  argv, message):  # fmt: skip
    """Before, ``emulate --listen HOST:99999`` was an internal error (OverflowError from bind, exit 3)
    and ``replay --scale 2000`` audited at a gain ``check --scale`` refuses; now the port is checked
    and --scale is the shared cue scale (0 < K <= 1000) or ``suggested``."""
    from auditor.cli import main

    monkeypatch.chdir(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


class _FailingCheck:
    """A watchdog check that raises on its ``n``-th call: a bug in the middle of the flight."""

    def __init__(self, n: int):
        self.n, self.calls = n, 0

    def __call__(self, answers, t_s, pose):
        self.calls += 1
        if self.calls >= self.n:
            raise ZeroDivisionError("a bug in the watchdog")
        return ""


def test_an_error_mid_flight_still_brings_the_motion_to_rest_and_parks_before_it_is_raised(tmp_path, monkeypatch):
    """An exception while a frame is checked (here the feedback check, 30 frames in) is not a reason to
    leave the platform where it is: the stop's frames take it to home at rest within every limit, one
    PARK follows, and only then is the error raised (``auditor replay`` then exits 3), chained to the
    original one. Before, it escaped from the loop: no stop and no park."""
    import auditor.replay.session as session

    real_watch = session.Watch
    check = _FailingCheck(30)

    class _Watch(real_watch):  # the csv sink has no feedback: give the session a watchdog whose check fails
        def check(self, answers, t_s=0.0, pose=None):
            return check(answers, t_s, pose)

    path = tmp_path / "frames.csv"
    link = FileLink(str(path))
    proto = make_protocol("csv", PLATFORM)
    monkeypatch.setattr(type(proto), "has_feedback", True, raising=False)
    monkeypatch.setattr(type(proto), "feedback_required", False, raising=False)
    monkeypatch.setattr(session, "Watch", _Watch)
    try:
        with pytest.raises(RuntimeError, match="brought to rest and parked") as info:
            run_session(link, proto, _frames(), PLATFORM, Options(max_late_s=5.0))
    finally:
        link.close()
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    packets = _packets(path)
    poses = np.array([p.pose for p in packets if p.kind == "pose"])
    assert packets[-1].kind == "park" and len(poses) > 30  # the flight's 30 frames, then the stop's
    np.testing.assert_allclose(poses[-1], HOME, atol=1e-8)
    assert np.max(np.abs(poses[-1] - poses[-2])) * RATE < 1e-3
    t = np.arange(len(poses)) / RATE
    assert max(utilisation_by_limit(PLATFORM, sent_demand(t, poses)).values()) <= 1.0


def test_a_link_that_fails_mid_flight_is_still_asked_to_stop_and_park(tmp_path):
    """The link itself raising (a socket error) stops the flight the same way: the stop and the PARK are
    still attempted on it, and the first error is raised after them."""

    class _Breaks:
        def __init__(self, link):
            self.link, self.poses = link, 0

        def send(self, datagrams):
            if any(d.split(b",")[1] == b"pose" for d in datagrams):
                self.poses += 1
                if self.poses == 25:
                    raise OSError(101, "Network is unreachable")
            self.link.send(datagrams)

        def answers(self):
            return []

        def close(self):
            self.link.close()

    path = tmp_path / "frames.csv"
    link = _Breaks(FileLink(str(path)))
    try:
        with pytest.raises(RuntimeError, match="internal error at frame 24: OSError") as info:
            run_session(link, make_protocol("csv", PLATFORM), _frames(), PLATFORM, Options(max_late_s=5.0))
    finally:
        link.close()
    assert isinstance(info.value.__cause__, OSError)
    packets = _packets(path)
    assert packets[-1].kind == "park"
    poses = np.array([p.pose for p in packets if p.kind == "pose"])
    assert len(poses) > 24 and np.allclose(poses[-1], HOME, atol=1e-8)
