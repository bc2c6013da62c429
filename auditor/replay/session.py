"""One replay session on a link: engage, the frames, a stop if one is needed, park; what happened.

:func:`run_session` is what ``auditor replay`` does once the plan is made.

- **Handshake.** A protocol with :attr:`~auditor.replay.protocols.Protocol.handshake`
  (moog6dof) is a base with a state machine, and the host sends one
  datagram each frame period in every state: DOF_MODE until an answer says
  DOF mode, ENGAGE until the base reports "engaged" (both within
  ``engage_timeout_s``), NEW_POSITION each frame, PARK until it reports
  "idle" (within ``park_timeout_s``). A protocol without it is sent one
  engage and one park (and, where the platform must answer, waits for
  "engaged"). A timeout names the last state the base reported. Once a
  handshake base is engaged (at its own neutral), the pose it reports must
  be home within ``feedback_tolerance`` before any frame is sent (a base
  that engages to its own neutral while the platform file's ``[replay]
  heave_zero_m`` is wrong is refused there, before the first NEW_POSITION
  would move it by the error).
- **Watchdog.** Ctrl-C or SIGTERM (a signal only sets an event), a frame
  later than ``max_late_s``, feedback silent for ``feedback_timeout_s``,
  a state other than "engaged" or a fault, or a pose farther than
  ``feedback_tolerance`` from the pose sent stop the flight. So does an
  exception while a frame is made, sent or checked (a bug, a link that
  fails): the stop and the park below still run, and the error is raised
  after them (``auditor replay`` exits 3).
- **Stop.** The frames of :func:`auditor.replay.plan.stop_after` the last
  frame sent go out on the flight's own schedule (so the junction is the
  one the plan checked), unless the stop came from a stall longer than a
  period, when they start one period from now. Their skipped frames and
  lateness count with the flight's.

What happened is a :class:`ReplayOutcome` (frozen, its arrays read-only);
its :meth:`~ReplayOutcome.to_dict` is the ``sent`` of ``auditor replay
--json`` (schema ``auditor.replay/1``).
"""

import signal
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.core.validate import check_array, check_number, frozen
from auditor.replay.clock import Sent, send
from auditor.replay.plan import AXES, Frames, clamped, stop_after
from auditor.replay.protocols import Feedback, Packet


@dataclass(frozen=True)
class Options:
    """How a session watches the platform (the ``auditor replay`` options of the same names).

    Times in s, each > 0; ``feedback_tolerance`` is (m on x, y, z; rad on the angles), each > 0.
    Checked when made (ConfigError naming the field).
    """

    max_late_s: float = 0.1
    feedback_timeout_s: float = 1.0
    engage_timeout_s: float = 30.0
    park_timeout_s: float = 30.0
    feedback_tolerance: tuple = (0.05, 0.1)
    feedback: bool = True
    model: str = "paper"

    def __post_init__(self) -> None:
        for name in ("max_late_s", "feedback_timeout_s", "engage_timeout_s", "park_timeout_s"):
            object.__setattr__(self, name, check_number(getattr(self, name), name, minimum=0.0, strict=True))
        tolerance = tuple(self.feedback_tolerance)
        if len(tolerance) != 2:
            raise ConfigError(f"`feedback_tolerance` must be (m, rad), got {self.feedback_tolerance!r}")
        tolerance = tuple(check_number(v, "feedback_tolerance", minimum=0.0, strict=True) for v in tolerance)
        object.__setattr__(self, "feedback_tolerance", tolerance)
        if not isinstance(self.feedback, bool):
            raise ConfigError(f"`feedback` must be true or false, got {self.feedback!r}")
        if self.model not in MODELS:
            raise ConfigError(f"`model` must be one of {', '.join(MODELS)}, got {self.model!r}")


@dataclass(frozen=True)
class ReplayOutcome:
    """What a session did: frozen, its arrays read-only (:meth:`to_dict` is ``auditor.replay/1``'s ``sent``).

    Attributes
    ----------
    frames_sent : int
        Frames of the plan sent (the stop's not included).
    stopped : str
        Why the flight stopped or the platform was refused or not parked ("" when all went well).
    stop_ramp_frames : int
        Frames of the stop sent.
    stop_utilisation : float or None
        The worst utilisation of any limit over the stop's frames, differenced with the frames before.
    clamped_frames : int
    timing : dict
        :meth:`auditor.replay.clock.Sent.stats` over the flight's frames and the stop's.
    last_state : str or None
        The last state the platform reported (None: it never answered, or is not watched).
    engage_s, park_s : float or None
        From the first ENGAGE to "engaged", from the first PARK to "idle" (handshake only).
    sent_t, sent_pose : ndarray, shapes (k,) and (k, 6)
        Each frame sent (plan and stop), its time on the replay's timeline (s) and pose.
    feedback : tuple of (float, ndarray)
        The poses the platform reported during the flight, at the time of the frame last sent.
    """

    frames_sent: int = 0
    stopped: str = ""
    stop_ramp_frames: int = 0
    stop_utilisation: float | None = None
    clamped_frames: int = 0
    timing: Mapping = field(default_factory=lambda: Sent().stats(1.0))
    last_state: str | None = None
    engage_s: float | None = None
    park_s: float | None = None
    sent_t: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    sent_pose: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    feedback: tuple = ()

    def __post_init__(self) -> None:
        t = check_array(self.sent_t, "ReplayOutcome.sent_t", (None,))
        pose = check_array(self.sent_pose, "ReplayOutcome.sent_pose", (t.size, 6))
        object.__setattr__(self, "sent_t", frozen(t))
        object.__setattr__(self, "sent_pose", frozen(pose))
        object.__setattr__(self, "timing", MappingProxyType(dict(self.timing)))
        object.__setattr__(self, "feedback", tuple((float(t_s), frozen(np.asarray(pose, dtype=float)))
                                                   for t_s, pose in self.feedback))  # fmt: skip

    def to_dict(self) -> dict:
        """The JSON of ``sent`` (times in s to 4 decimals)."""

        def num(x):
            return None if x is None else round(float(x), 4)

        return {"frames_sent": self.frames_sent, "stopped": self.stopped, "stop_ramp_frames": self.stop_ramp_frames,
                "stop_utilisation": num(self.stop_utilisation), "clamped_frames": self.clamped_frames,
                "timing": dict(self.timing), "last_state": self.last_state, "engage_s": num(self.engage_s),
                "park_s": num(self.park_s)}  # fmt: skip


def run_session(link, proto, frames: Frames, platform, options: Options = Options(),
                stop: threading.Event | None = None) -> ReplayOutcome:  # fmt: skip
    """Engage, send ``frames``, stop if the watchdog says so, park (see the module doc).

    ``stop`` (default: a new event) is set by SIGINT and SIGTERM while the
    session runs, when it runs in the main thread; setting it from elsewhere
    stops the flight the same way.
    """
    stop = threading.Event() if stop is None else stop
    with _signals_set(stop):
        return _session(link, proto, frames, platform, options, stop)


def _session(link, proto, frames: Frames, platform, opt: Options, stop: threading.Event) -> ReplayOutcome:
    rate, home, t0 = frames.rate_hz, np.asarray(platform.home, dtype=float), float(frames.t_s[0])
    watch = None
    if proto.has_feedback and opt.feedback:
        watch = Watch(proto, opt.feedback_timeout_s, opt.feedback_tolerance, proto.feedback_required)
    hand = getattr(proto, "handshake", False) and watch is not None
    ok, why, seq, engage_s = _engage(link, proto, hand, watch, opt, rate, home, t0, stop)
    if not ok:
        # a base that never answered gets one PARK (nobody is there to wait for)
        answered = hand and watch is not None and watch.last_state is not None
        park_s, park_why, seq = _park(link, proto, answered, watch, opt, rate, seq, home, t0)
        return ReplayOutcome(stopped=why + (f"; {park_why}" if park_why else ""), engage_s=engage_s, park_s=park_s,
                             last_state=watch.last_state if watch is not None else None)  # fmt: skip

    clamp = _Clamp(platform)
    sent = send(link, proto, frames.t_s, frames.pose, rate, seq=seq, stop=stop, max_late_s=opt.max_late_s,
                check=None if watch is None else watch.check, clamp=clamp)  # fmt: skip
    frames_sent, stopped = sent.sent, sent.stopped  # the flight's (the stop's frames are added to ``sent``)
    ramp = _StopSent(sent.seq, float(frames.t_s[-1]))
    try:
        if sent.stopped:
            ramp = _stop(link, proto, frames, platform, opt, sent, clamp)
    finally:  # park even after an error in the stop (which is then raised: exit 3)
        park_s, park_why, _ = _park(link, proto, hand, watch, opt, rate, ramp.seq, home, ramp.t_end)
    if park_why:
        stopped += ("; " if stopped else "") + park_why
    if sent.error is not None:  # stopped at rest and parked: now the error is reported (exit 3)
        raise RuntimeError(f"replay stopped ({stopped}); the motion was brought to rest and parked") from sent.error
    return ReplayOutcome(
        frames_sent=frames_sent, stopped=stopped, stop_ramp_frames=ramp.frames, stop_utilisation=ramp.utilisation,
        clamped_frames=sent.clamped, timing=sent.stats(1.0 / rate),
        last_state=None if watch is None else watch.last_state, engage_s=engage_s, park_s=park_s,
        sent_t=np.concatenate([frames.t_s[sent.indices], ramp.t_s]),
        sent_pose=np.concatenate([frames.pose[sent.indices], ramp.pose]),
        feedback=() if watch is None else tuple(watch.feedback),
    )  # fmt: skip


def _engage(link, proto, hand: bool, watch, opt: Options, rate: float, home, t0: float, stop):
    """DOF mode and engage: (engaged, why not, the next sequence number, seconds to engaged or None)."""
    if not hand:
        seq = 0
        for kind in ("dof_mode", "engage"):  # once each (a protocol without a mode command has nothing for it)
            datagrams = proto.encode(Packet(kind, seq, home, t0))
            link.send(datagrams)
            seq += bool(datagrams)
        if watch is not None and watch.required and not watch.wait_engaged(link, stop, opt.engage_timeout_s):
            return False, watch.refused, seq, None
        return True, "", seq, None
    began = time.monotonic()
    ok, seq, why = _repeat(link, proto, "dof_mode", opt.engage_timeout_s, rate, 0, watch,
                           home, t0, stop, opt.engage_timeout_s)  # fmt: skip
    if not ok:
        return False, why, seq, None
    left = opt.engage_timeout_s - (time.monotonic() - began)
    ok, seq, why = _repeat(link, proto, "engage", left, rate, seq, watch, home, t0,
                           stop, opt.engage_timeout_s)  # fmt: skip
    if not ok:
        return False, why, seq, None
    # engaged, the base is at neutral: where it says it is, read with the platform file's heave zero,
    # must be home, or the first NEW_POSITION would move it by the difference
    off = np.abs(watch.last_pose - home) - watch.tolerance
    if np.any(off > 0):
        axis = int(np.argmax(off))
        hint = ": check the platform file's [replay] heave_zero_m" if axis == 2 else ""
        return False, (f"the platform reports engaged {abs(watch.last_pose[axis] - home[axis]):.4g} "
                       f"{'m' if axis < 3 else 'rad'} from neutral on {AXES[axis]}{hint}"), seq, None  # fmt: skip
    return True, "", seq, watch.first_sent_to_done


class _StopSent(NamedTuple):
    """What a stop sent: the next sequence number, the time of its last frame on the replay's timeline
    (s), the worst utilisation of its plan (None: no stop), and its frames sent, their times and poses."""

    seq: int
    t_end: float
    utilisation: float | None = None
    frames: int = 0
    t_s: NDArray = np.zeros(0)
    pose: NDArray = np.zeros((0, 6))


def _stop(link, proto, frames: Frames, platform, opt: Options, sent: Sent, clamp) -> _StopSent:
    """Send the stop after the last frame sent; its skipped frames, lateness and clamps go into ``sent``."""
    period = 1.0 / frames.rate_hz
    plan = stop_after(platform, frames, sent.last, opt.model)
    if not len(plan):
        return _StopSent(sent.seq, float(frames.t_s[-1]), plan.worst)
    last = max(sent.last, 0)
    t_back = float(frames.t_s[last]) + (1 + np.arange(len(plan), dtype=float)) * period
    slot = sent.start + (last + 1) * period
    start = slot if time.perf_counter() - slot <= period else time.perf_counter() + period
    # never stopped: a second Ctrl-C does not interrupt the way home
    ramped = send(link, proto, t_back, plan.pose, frames.rate_hz, seq=sent.seq, max_late_s=10.0, clamp=clamp,
                  start=start)  # fmt: skip
    sent.add(ramped)
    return _StopSent(ramped.seq, float(t_back[-1]), plan.worst, ramped.sent, t_back[ramped.indices],
                     plan.pose[ramped.indices])  # fmt: skip


def _park(link, proto, hand: bool, watch, opt: Options, rate: float, seq: int, home, t_s: float):
    """PARK: repeated until "idle" with a handshake, else once. (seconds to idle or None, why not, next seq)."""
    if not hand:
        link.send(proto.encode(Packet("park", seq, home, t_s)))
        return None, "", seq + 1
    ok, seq, why = _repeat(link, proto, "park", opt.park_timeout_s, rate, seq, watch,
                           home, t_s, None)  # fmt: skip
    return (watch.first_sent_to_done if ok else None), why, seq


#: What ends each command's repetition.
_DONE: dict[str, Callable[[Feedback], bool]] = {
    "dof_mode": lambda fb: fb.dof_mode,
    "engage": lambda fb: fb.state == "engaged",
    "park": lambda fb: fb.state == "idle",
}
_DOING = {"dof_mode": "answer in DOF mode", "engage": "report engaged", "park": "report idle after PARK"}


def _repeat(link, proto, kind: str, within_s: float, rate: float, seq: int, watch: "Watch", home, t_s: float,
            stop: threading.Event | None, said_within: float | None = None):  # fmt: skip
    """Send ``kind`` once a period until an answer is the state it leads to (:data:`_DONE`), for at
    most ``within_s``.

    Returns (done, the next sequence number, why not: the timeout with the
    last state reported, or "interrupted"). A fault or a disabled or
    inhibited base ends it at once, except while parking (a base parks from
    a fault).
    """
    period = 1.0 / rate
    begin = time.perf_counter()
    watch.first_sent_to_done = None
    i = 0
    while True:
        if stop is not None and stop.is_set():
            return False, seq, "interrupted"
        if time.perf_counter() - begin > within_s:
            state = watch.last_state or "no answer"
            return False, seq, (f"the platform did not {_DOING[kind]} within {said_within or within_s:g} s "
                                f"(last state reported: {state})")  # fmt: skip
        link.send(proto.encode(Packet(kind, seq, home, t_s)))
        seq += 1
        i += 1
        left = begin + i * period - time.perf_counter()
        if left > 0:
            time.sleep(left)
        for fb in watch.decode(link.answers()):
            if _DONE[kind](fb):
                watch.first_sent_to_done = time.perf_counter() - begin
                return True, seq, ""
            if kind != "park" and (fb.faults or fb.state in ("fault", "disabled", "inhibited")):
                return False, seq, f"the platform reported {watch.describe(fb)} before it was engaged"


class _Clamp:
    """The platform file's clamps as :func:`auditor.replay.clock.send` applies them."""

    def __init__(self, platform):
        self.platform = platform

    def __call__(self, pose):
        return clamped(self.platform, pose)


class _signals_set:
    """SIGINT and SIGTERM set ``stop`` while inside (in the main thread; elsewhere nothing changes)."""

    def __init__(self, stop: threading.Event):
        self.stop = stop
        self.previous: dict = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, lambda *_: self.stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc):
        for s, handler in self.previous.items():
            signal.signal(s, handler)
        return False


class Watch:
    """The platform's answers during a replay: engaged before the flight, and never silent too long."""

    def __init__(self, proto, timeout_s: float, tolerance=(0.05, 0.1), required: bool = True):
        # a platform that may answer (udp-json) is watched from its first answer on
        self.proto, self.timeout_s, self.required, self.seen = proto, timeout_s, required, required
        self.tolerance = np.repeat(np.asarray(tolerance, dtype=float), 3)  # m for x, y, z; rad for the angles
        self.last = time.monotonic()
        self.refused = ""
        self.last_state: str | None = None
        self.last_pose = np.full(6, np.nan)
        self.first_sent_to_done: float | None = None
        self.feedback: list[tuple[float, object]] = []  # (frame time, reported pose), for --rrd

    def decode(self, answers: list) -> list[Feedback]:
        """The feedback in ``answers`` (what is not feedback is left out); notes the time and state."""
        out = [fb for fb in (self.proto.decode_feedback(d) for d in answers) if fb is not None]
        if out:
            self.last, self.seen, self.last_state = time.monotonic(), True, out[-1].state
            self.last_pose = np.asarray(out[-1].pose, dtype=float)
        return out

    @staticmethod
    def describe(fb: Feedback) -> str:
        return fb.state + (f" with faults 0x{fb.faults:04x}" if fb.faults else "")

    def wait_engaged(self, link, stop: threading.Event, within_s: float = 30.0) -> bool:
        """Whether the platform reported engaged within ``within_s`` (else ``refused`` says so)."""
        end = time.monotonic() + within_s
        while time.monotonic() < end and not stop.is_set():
            if any(fb.state == "engaged" for fb in self.decode(link.answers())):
                return True
            time.sleep(0.01)
        self.refused = "interrupted" if stop.is_set() else (
            f"the platform did not report engaged within {within_s:g} s "
            f"(last state reported: {self.last_state or 'no answer'})")  # fmt: skip
        return False

    def check(self, answers: list, t_s: float = 0.0, pose=None) -> str:
        """Why the flight must stop, from the answers to the frame at ``t_s`` sent as ``pose`` ("" if not)."""
        for fb in self.decode(answers):
            self.feedback.append((t_s, fb.pose))
            if fb.faults or fb.state != "engaged":
                return f"the platform reported {self.describe(fb)}"
            off = np.abs(fb.pose - pose) - self.tolerance if pose is not None else np.zeros(6)
            if np.any(off > 0):
                axis = int(np.argmax(off))
                return f"the platform's {AXES[axis]} is {off[axis]:.3g} beyond --feedback-tolerance of the pose sent"
        if self.seen and time.monotonic() - self.last > self.timeout_s:
            return f"no feedback for {self.timeout_s:g} s"
        return ""
