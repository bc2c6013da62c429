"""Sending frames at a fixed rate, each at its absolute deadline, and stopping safely.

:func:`send` is the one loop over frames in the project that is a loop on
purpose: each frame waits for its own deadline, ``start + i / rate``, so
lateness never accumulates. It sleeps until a millisecond before the
deadline and spins the rest. A frame more than a period late is skipped
(the next one is sent on time instead) and counted, and its lateness (how
late it was when skipped) is in the lateness figures with the frames sent:
a stall shows as late frames, not as a gap nobody counted. A stop (Ctrl-C,
SIGTERM, a deadline missed by more than ``max_late_s``, lost feedback) ends
the flight's frames: the caller then sends
:func:`auditor.replay.plan.stop_after`'s frames to neutral through the same
loop, on the same schedule, and parks.
"""

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from auditor.replay.protocols import Packet


@dataclass
class Sent:
    """What a run of :func:`send` did.

    Attributes
    ----------
    sent : int
        Frames sent.
    skipped : int
        Frames not sent: more than a period late.
    lateness_s : list of float
        Each frame's lateness after its deadline, s: of the frames sent and
        of the frames skipped (how late each was when skipped), in order.
    stopped : str
        Why the run stopped early ("" when it sent every frame).
    clamped : int
        Frames a clamp of the platform file cut (an error: planned frames never need one).
    last : int
        Index of the last frame sent (-1: none).
    seq : int
        The next sequence number (the frame after the last one sent or skipped).
    start : float
        ``time.perf_counter()`` deadline of frame 0 (the schedule; a stop continues it).
    indices : list of int
        The indices of the frames sent, in order (a skipped frame's is not there).
    error : Exception or None
        What was raised while a frame was clamped, encoded, sent or checked
        (a bug, or a link that failed): the run stopped there, and the caller
        still brings the motion to rest and parks before raising it.
    """

    sent: int = 0
    skipped: int = 0
    lateness_s: list = field(default_factory=list)
    stopped: str = ""
    last: int = -1
    seq: int = 0
    clamped: int = 0
    start: float = 0.0
    indices: list = field(default_factory=list)
    error: Exception | None = None

    def add(self, other: "Sent") -> None:
        """Count ``other``'s frames (a stop ramp's) with these: sent, skipped, lateness, clamped."""
        self.sent += other.sent
        self.skipped += other.skipped
        self.lateness_s += other.lateness_s
        self.clamped += other.clamped

    def stats(self, late_s: float) -> dict:
        """Lateness (ms: p50, p99, max) over every frame due, sent or skipped; ``late``, the frames due
        more than ``late_s`` late (the skipped ones among them); ``frames``, the frames sent."""
        a = np.asarray(self.lateness_s) * 1e3
        if a.size == 0:
            return {"frames": 0, "p50_ms": None, "p99_ms": None, "max_ms": None, "late": 0, "skipped": self.skipped}
        return {"frames": self.sent, "p50_ms": round(float(np.percentile(a, 50)), 3),
                "p99_ms": round(float(np.percentile(a, 99)), 3), "max_ms": round(float(a.max()), 3),
                "late": int(np.count_nonzero(a > late_s * 1e3)), "skipped": self.skipped}  # fmt: skip


def send(link, protocol, t_s, poses, rate_hz: float, *, seq: int = 0, stop: threading.Event | None = None,
         max_late_s: float = 0.1, check=None, clamp=None, start: float | None = None) -> Sent:  # fmt: skip
    """Send ``poses`` (n, 6) at ``rate_hz``, frame i at ``start + i / rate_hz``.

    ``start`` is a ``time.perf_counter()`` time (default: one period from now).

    ``stop`` ends the run before the next frame; so does a frame later than
    ``max_late_s`` (``stopped`` says why), and so does an exception while a
    frame is made, sent or checked (kept in ``error``, never raised here); ``check``, called after each
    frame with the link's answers, the frame's time and its pose, may return
    a reason to stop; ``clamp``,
    a function of a pose returning ``(pose, acted)``, is applied to every
    frame last (:func:`auditor.replay.plan.clamped`).
    """
    period = 1.0 / rate_hz
    start = time.perf_counter() + period if start is None else start
    out = Sent(seq=seq, start=start)
    for i in range(len(poses)):
        if stop is not None and stop.is_set():
            out.stopped = "interrupted"
            break
        deadline = start + i * period
        _wait_until(deadline)
        late = time.perf_counter() - deadline
        if late > period:
            out.skipped += 1
            out.lateness_s.append(late)
            out.seq = seq + i + 1
            if late > max_late_s:
                out.stopped = f"a frame was {late * 1e3:.0f} ms late (more than {max_late_s * 1e3:.0f} ms)"
                break
            continue
        # the counter follows the schedule (a skipped frame leaves its number out), so a receiver can
        # place every frame on the sender's timeline
        pose = poses[i]
        try:
            if clamp is not None:
                pose, acted = clamp(pose)
                out.clamped += acted
            link.send(protocol.encode(Packet("pose", seq + i, pose, float(t_s[i]))))
            out.lateness_s.append(late)
            out.indices.append(i)
            out.sent += 1
            out.last = i
            out.seq = seq + i + 1
            why = "" if check is None else check(link.answers(), float(t_s[i]), pose)
        except Exception as e:  # the flight's frames end here: the caller stops, parks, then raises it
            out.error = e
            out.stopped = f"internal error at frame {i}: {type(e).__name__}: {e}"
            break
        if why:
            out.stopped = why
            break
    return out


def _wait_until(deadline: float) -> None:
    left = deadline - time.perf_counter()
    if left > 0.002:
        time.sleep(left - 0.001)
    while time.perf_counter() < deadline:
        pass
