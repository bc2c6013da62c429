"""A motion platform on UDP, for rehearsing replay on a laptop: ``auditor emulate``.

:class:`Emulator` receives a protocol's packets and behaves as a base does:

- States (:data:`auditor.replay.protocols.STATES`): it starts "idle", not in
  DOF mode. DOF_MODE sets DOF mode (its answers then carry the DOF-mode bit).
  ENGAGE, in DOF mode, makes it "standby" for ``engage_s`` and then
  "engaged"; set-points are followed only while "engaged" (the others are
  counted as ``not_engaged``). PARK makes it "parking" for ``park_s``, the
  actuators returning to neutral, then "idle". For a protocol without a
  handshake (udp-json: its host sends each command once and does not wait)
  engage and park take no time and no mode is needed.
- Actuators: each moves toward its set-point's length with a first-order lag
  (time constant ``tau_s``), at most the platform's actuator speed
  (``actuator.max_speed``) and, with ``max_accel``, at most that
  acceleration (m/s^2; the platform file has none). They stop at the ends of
  their stroke.
- Faults: a set-point with a leg beyond its stroke (``actuator.min_length``,
  ``max_length``), or one whose leg speed or acceleration from the set-points
  before it (one-sided differences on the sender's timeline, sequence number
  over the rate) exceeds the actuator's speed or ``max_accel`` by more than
  :data:`FOLLOW_MARGIN` (a jump no actuator could follow: a servo's following
  error would trip), puts it in "fault" with :data:`FAULT_BITS` latched. It
  then ignores set-points and settles to neutral; a fault is never cleared.
- It answers every datagram with its feedback (its state and its pose,
  solved from the six actuator lengths by
  :func:`auditor.platform.pose_from_lengths`) where the protocol has it.

:meth:`Emulator.summary` checks every set-point it followed with the model,
the velocities and accelerations one-sided differences of what arrived on the
sender's timeline (:func:`auditor.replay.plan.sent_demand`, the judge replay
plans with), and counts what a platform's operator wants to know: frames,
gaps in arrival, reordered and repeated packets, packets it could not read or
that came while it was not engaged, the largest step between consecutive
set-points, the limits the set-points exceed, any fault, and where the
platform was left.
"""

import contextlib
import math
import socket
import threading
import time

import numpy as np
from numpy.typing import NDArray

from auditor.platform import leg_lengths, pose_from_lengths
from auditor.replay.plan import sent_demand, utilisation_by_limit
from auditor.replay.protocols import Feedback, Packet, make_protocol

__all__ = ["FAULT_BITS", "FOLLOW_MARGIN", "Emulator", "leg_lengths", "pose_from_lengths"]

#: How far beyond an actuator's speed or acceleration limit a set-point may ask before it faults the
#: emulator (0.05: 5 %). Within it the actuator lags (its limits hold) and the summary's check reports it.
FOLLOW_MARGIN = 0.05

#: The emulator's latched fault bits (its own, not a real base's).
FAULT_BITS = {"stroke": 0x1, "speed": 0x2, "acceleration": 0x4}

#: The integration step of acceleration-limited actuators, s (at most; tau_s / 5 if shorter).
_STEP_S = 1e-3


class Emulator:
    """Listen on ``host:port`` for ``protocol`` packets, as a platform of ``platform`` would.

    Parameters
    ----------
    platform : Platform
    protocol : str
        A protocol's name (:func:`auditor.replay.protocols.protocols`).
    host, port : str, int
        Where to listen (port 0: any free one; :attr:`address` says which).
    rate_hz : float, optional
        The sender's frame rate (default: the protocol's), for its timeline.
    tau_s : float
        The actuators' time constant, s.
    model : {"paper", "exact"}
        The dynamics model of the summary's check.
    engage_s, park_s : float
        How long engaging (standby) and parking take, s.
    max_accel : float, optional
        Each actuator's acceleration limit, m/s^2 (None: none).
    """

    def __init__(self, platform, protocol: str, host: str = "127.0.0.1", port: int = 0, *, rate_hz=None,
                 tau_s: float = 0.05, model: str = "paper", engage_s: float = 3.0, park_s: float = 3.0,
                 max_accel: float | None = None):  # fmt: skip
        self.platform, self.model, self.tau_s = platform, model, float(tau_s)
        self.protocol = make_protocol(protocol, platform)
        self.rate_hz = float(rate_hz or self.protocol.rate_hz)
        handshake = self.protocol.handshake
        self.engage_s, self.park_s = (float(engage_s), float(park_s)) if handshake else (0.0, 0.0)
        self.max_accel = None if max_accel is None else float(max_accel)
        self.sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.settimeout(0.1)
        self.address = self.sock.getsockname()[:2]
        self.state = "idle"
        self.dof_mode = not handshake  # a protocol without a mode command needs none
        self.faults, self.fault = 0, ""
        self.pose = np.asarray(platform.home, dtype=float).copy()
        self._home_length = leg_lengths(platform, self.pose)[0]
        self.length = self._home_length.copy()
        self.speed = np.zeros(6)  # m/s, each actuator's
        self._target = self.length.copy()
        self._until = 0.0  # when standby or parking ends (monotonic s)
        self._parked_at: float | None = None  # when the first park after engaging came
        self._last_sp: tuple[int, NDArray, NDArray] | None = None  # (seq, lengths, leg speeds) of the last followed
        self.received: list[tuple[float, int, np.ndarray]] = []  # (arrival s, seq, pose) of followed set-points
        self.counts = {"dof_mode": 0, "engage": 0, "park": 0, "invalid": 0, "not_engaged": 0}
        self._t = time.monotonic()  # the actuators' state is at this time
        self._last_arrival: float | None = None

    # --- the loop ------------------------------------------------------------

    def serve(self, stop: threading.Event | None = None, until_park: bool = True, idle_s: float | None = None):
        """Receive until ``stop``, ``idle_s`` without a packet, or (``until_park``) once parked: "idle"
        after a park, or a park ``park_s`` old in "fault" (a faulted base stays so)."""
        quiet_since = time.monotonic()
        while not (stop is not None and stop.is_set()):
            try:
                data, sender = self.sock.recvfrom(65536)
            except TimeoutError:
                now = time.monotonic()
                self._advance(now)
                if until_park and self._parked(now):
                    break
                if idle_s is not None and now - quiet_since > idle_s:
                    return
                continue
            quiet_since = time.monotonic()
            self._receive(data, sender)
            if until_park and self._parked(time.monotonic()):
                break
        self.settle()

    def _parked(self, now: float) -> bool:
        if self._parked_at is None:
            return False
        return self.state == "idle" or (self.state == "fault" and now - self._parked_at >= self.park_s)

    def _receive(self, data: bytes, sender) -> None:
        now = self._last_arrival = time.monotonic()
        self._advance(now)
        try:
            packet = self.protocol.decode(data)
        except ValueError:
            self.counts["invalid"] += 1
            packet = None
        if packet is not None:
            self._command(packet, now)
        if self.protocol.has_feedback:
            self._update_pose()
            answer = self.protocol.encode_feedback(Feedback(self.state, self.pose, self.faults, self.dof_mode))
            if answer is not None:
                self.sock.sendto(answer, sender)

    def _command(self, packet: Packet, now: float) -> None:
        """The state machine (see the module doc)."""
        kind = packet.kind
        if kind in self.counts:
            self.counts[kind] += 1
        if kind == "dof_mode":
            if self.state == "idle":
                self.dof_mode = True
        elif kind == "engage":
            if self.state == "idle" and self.dof_mode:
                self.state, self._until, self._parked_at, self._last_sp = "standby", now + self.engage_s, None, None
                self._advance(now)
        elif kind == "park":
            if self._parked_at is None:
                self._parked_at = now
            if self.state in ("standby", "engaged"):
                self.state, self._until = "parking", now + self.park_s
                self._target = self._home_length.copy()
                self._advance(now)
        elif self.state != "engaged":
            self.counts["not_engaged"] += 1
        else:
            self._follow(packet, now)

    def _follow(self, packet: Packet, now: float) -> None:
        """A set-point while engaged: fault it, or make it the actuators' target."""
        pose = np.asarray(packet.pose, dtype=float)
        target = leg_lengths(self.platform, pose)[0]
        a = self.platform.actuator
        if self._last_sp is None:  # from rest where the actuators are, one period before
            self._last_sp = (packet.seq - 1, self.length.copy(), np.zeros(6))
        seq0, length0, speed0 = self._last_sp
        fault = ""
        beyond = np.maximum(a.min_length - target, target - a.max_length)
        if np.any(beyond > 0):
            i = int(np.argmax(beyond))
            fault = (f"stroke: set-point {packet.seq} puts leg {i + 1} at {target[i]:.4f} m, beyond its stroke "
                     f"[{a.min_length:g}, {a.max_length:g}] m")  # fmt: skip
        elif packet.seq > seq0:
            dt = (packet.seq - seq0) / self.rate_hz
            speed = (target - length0) / dt
            accel = (speed - speed0) / dt
            i, j = int(np.argmax(np.abs(speed))), int(np.argmax(np.abs(accel)))
            if abs(speed[i]) > a.max_speed * (1 + FOLLOW_MARGIN):
                fault = (f"speed: set-point {packet.seq} needs leg {i + 1} at {abs(speed[i]):.3g} m/s, beyond its "
                         f"{a.max_speed:g} m/s")  # fmt: skip
            elif self.max_accel is not None and abs(accel[j]) > self.max_accel * (1 + FOLLOW_MARGIN):
                fault = (f"acceleration: set-point {packet.seq} needs leg {j + 1} at {abs(accel[j]):.3g} m/s^2, "
                         f"beyond --max-accel {self.max_accel:g} m/s^2")  # fmt: skip
            else:
                self._last_sp = (packet.seq, target, speed)
        if fault:
            self.state, self.fault = "fault", fault
            self.faults |= FAULT_BITS[fault.split(":")[0]]
            self._target = self._home_length.copy()  # a faulted base settles to neutral
            return
        self.received.append((now, packet.seq, pose))
        self._target = target

    # --- the actuators ---------------------------------------------------------

    def _advance(self, now: float) -> None:
        """Move the actuators to ``now`` and end a standby or a parking that is over."""
        if self.state in ("standby", "parking") and now >= self._until:
            self._move(self._until)
            self.state = "engaged" if self.state == "standby" else "idle"
        self._move(now)

    def _move(self, now: float) -> None:
        dt = now - self._t
        if dt <= 0:
            return
        self._t = now
        if self.max_accel is None:
            self.length, self.speed = _lag_speed_limited(self.length, self._target, dt, self.tau_s,
                                                         self.platform.actuator.max_speed)  # fmt: skip
        else:
            self.length, self.speed = _lag_accel_limited(self.length, self.speed, self._target, dt, self.tau_s,
                                                         self.platform.actuator.max_speed, self.max_accel)  # fmt: skip
        a = self.platform.actuator
        self.length = np.clip(self.length, a.min_length, a.max_length)  # the end stops

    def _update_pose(self) -> None:
        with contextlib.suppress(np.linalg.LinAlgError):  # a singular pose: keep the last one reported
            self.pose = pose_from_lengths(self.platform, self.length, self.pose)

    def settle(self) -> None:
        """The actuators' state long after the last packet (the summary's final pose): at their targets."""
        self.length, self.speed = self._target.copy(), np.zeros(6)
        self._update_pose()

    # --- the summary -----------------------------------------------------------

    def summary(self) -> dict:
        """What was received and whether every set-point is within the platform's limits (see the module doc)."""
        n = len(self.received)
        out: dict = {"frames": n, **self.counts, "gaps": 0, "reordered": 0, "repeated": 0, "largest_step": None,
               "limits": {}, "over_limits": [], "final_pose": [float(x) for x in self.pose],
               "final_offset_from_home": float(np.max(np.abs(self.pose - self.platform.home))),
               "state": self.state, "faults": self.faults, "fault": self.fault}  # fmt: skip
        if n == 0:
            return out
        arrival = np.array([r[0] for r in self.received])
        seq = np.array([r[1] for r in self.received], dtype=np.int64)
        pose = np.array([r[2] for r in self.received])
        out["gaps"] = int(np.count_nonzero(np.diff(arrival) > 1.5 / self.rate_hz))
        out["reordered"] = int(np.count_nonzero(np.diff(seq) < 0))
        out["repeated"] = int(n - np.unique(seq).size)
        order = np.argsort(seq, kind="stable")
        seq, pose = seq[order], pose[order]
        keep = np.concatenate([[True], np.diff(seq) > 0])
        seq, pose = seq[keep], pose[keep]
        if pose.shape[0] > 1:
            step = np.max(np.abs(np.diff(pose, axis=0)), axis=0)
            names = ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")
            out["largest_step"] = {k: float(v) for k, v in zip(names, step)}
            t = (seq - seq[0]) / self.rate_hz
            worst = utilisation_by_limit(self.platform, sent_demand(t, pose), self.model)
            out["limits"] = {k: round(v, 4) for k, v in worst.items()}
            out["over_limits"] = [k for k, v in worst.items() if v > 1.0]
        return out

    def close(self) -> None:
        self.sock.close()


def _lag_speed_limited(length: NDArray, target: NDArray, dt: float, tau: float, vmax: float):
    """Lengths and speeds after ``dt`` of a first-order lag whose speed is capped at ``vmax``, exactly.

    Each actuator's speed is ``(target - L) / tau`` clipped to ``vmax``: while
    the error ``e`` is beyond ``vmax tau`` it closes at ``vmax`` (for
    ``t1 = (|e| - vmax tau) / vmax``), then decays as ``exp(-t / tau)``.
    """
    e = target - length
    mag = np.abs(e)
    saturated = np.minimum(dt, np.maximum(0.0, (mag - vmax * tau) / vmax))
    e_end = np.sign(e) * (mag - vmax * saturated) * np.exp(-(dt - saturated) / tau)
    return target - e_end, np.clip(e_end / tau, -vmax, vmax)


def _lag_accel_limited(length: NDArray, speed: NDArray, target: NDArray, dt: float, tau: float, vmax: float,
                       amax: float):  # fmt: skip
    """Lengths and speeds after ``dt`` when each actuator's speed also changes at most ``amax``.

    The speed the lag asks for, ``clip((target - L) / tau, vmax)``, is
    followed at most ``amax`` m/s^2: a sequential integration (explicit
    steps of at most :data:`_STEP_S`), vectorised over the six actuators,
    ended early once every actuator is at its target and at rest.
    """
    h = min(_STEP_S, tau / 5)
    n = math.ceil(dt / h)
    h = dt / n
    L, v = length.copy(), speed.copy()
    for _ in range(n):
        if np.max(np.abs(target - L)) < 1e-12 and np.max(np.abs(v)) < 1e-12:
            return target.copy(), np.zeros_like(v)
        want = np.clip((target - L) / tau, -vmax, vmax)
        v = v + np.clip(want - v, -amax * h, amax * h)
        L = L + v * h
    return L, v
