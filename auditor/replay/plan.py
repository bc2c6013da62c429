"""The frames replay sends: the audited demand at the replay rate, between two ramps, all checked.

:func:`plan_frames` takes an audit (with its series) and gives the frame
sequence: a ramp from the platform's neutral pose into the flight's first
frames, the flight's platform poses at the replay rate (a cubic spline
through the audit's samples), and a ramp back to neutral.

Every stop, the normal ramp out included, is :func:`stop_from` the last frame
sent: from that frame's pose, velocity and acceleration (as the frames sent
have them) a :func:`brake` to rest, then a minimum-jerk move home
(``s = 10 u^3 - 15 u^4 + 6 u^5``, at rest at both ends) whose duration is
doubled from 2 s until the model finds it within every limit with a margin
(:data:`RAMP_MARGIN`). The ramp in is the same built backwards from the
flight's first frames. The brake and the frames before it are checked
together, so the junction is. Then the whole sequence, exactly as it will be
sent, is checked once more by the model with its velocities and
accelerations from one-sided differences of the frames (:func:`sent_demand`),
as the platform will see them: a frame the model does not pass is never sent
(:class:`NotReplayable`). :func:`stop_after` plans the stop of a replay
interrupted after any frame.
"""

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from auditor.audit import limits as lim
from auditor.core.demand import PlatformDemand, sent_demand
from auditor.core.errors import AuditorError, ShapeError
from auditor.core.limits import utilisations
from auditor.core.validate import check_array, check_number, check_times, frozen, uniform_rate
from auditor.platform import inverse_dynamics

#: A ramp's worst utilisation of any limit may be at most this.
RAMP_MARGIN = 0.8

#: The shortest and the longest ramp tried, s.
RAMP_S = (2.0, 64.0)

#: Phases of the frames.
RAMP_IN, FLIGHT, RAMP_OUT, STOP = 0, 1, 2, 3


class NotReplayable(AuditorError):
    """The frames cannot be sent within the platform's limits (exit 2: replay refuses)."""


@dataclass(frozen=True)
class Frames:
    """The frames to send, one a period of the replay rate; checked when made, read-only.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        The replay's timeline, s: flight time, the ramp in before 0.
    pose : ndarray, shape (n, 6)
        x, y, z (m) and roll, pitch, yaw (rad) of P in B.
    phase : ndarray, shape (n,)
        :data:`RAMP_IN`, :data:`FLIGHT`, :data:`RAMP_OUT`.
    rate_hz : float
    ramp_in_s, ramp_out_s : float
    utilisation : mapping
        Limit name -> the worst utilisation over the frames as sent (one-sided differences).
    max_step : ndarray, shape (6,)
        Per axis, the largest one-frame velocity change between consecutive
        frames of the flight (m/s, rad/s): what a stop's brake keeps within.

    Raises
    ------
    ShapeError
        Times not finite and strictly increasing, poses not (n, 6) finite,
        phases not (n,) of the four, a step not (6,) finite and >= 0.
    ConfigError
        A rate, ramp or utilisation that is not a finite number in range.
    """

    t_s: NDArray[np.float64]
    pose: NDArray[np.float64]
    phase: NDArray[np.int8]
    rate_hz: float
    ramp_in_s: float
    ramp_out_s: float
    utilisation: Mapping[str, float]
    max_step: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        t = check_times(self.t_s, "Frames.t_s")
        n = t.shape[0]
        pose = check_array(self.pose, "Frames.pose", (n, 6))
        phase = np.asarray(self.phase)
        if phase.shape != (n,) or not np.isin(phase, (RAMP_IN, FLIGHT, RAMP_OUT, STOP)).all():
            raise ShapeError(f"expected ({n},) phases of RAMP_IN, FLIGHT, RAMP_OUT, STOP, for `Frames.phase`")
        step = check_array(self.max_step, "Frames.max_step", (6,))
        if np.any(step < 0):
            raise ShapeError("expected velocity steps >= 0, for `Frames.max_step`")
        set_ = object.__setattr__
        set_(self, "t_s", frozen(t))
        set_(self, "pose", frozen(pose))
        set_(self, "phase", frozen(phase.astype(np.int8)))
        set_(self, "max_step", frozen(step))
        set_(self, "rate_hz", check_number(self.rate_hz, "Frames.rate_hz", minimum=0.0, strict=True))
        for name in ("ramp_in_s", "ramp_out_s"):
            set_(self, name, check_number(getattr(self, name), f"Frames.{name}", minimum=0.0))
        used = {str(k): check_number(v, f"Frames.utilisation[{k}]", minimum=0.0) for k, v in self.utilisation.items()}
        set_(self, "utilisation", MappingProxyType(used))

    def __len__(self) -> int:
        return self.t_s.shape[0]


def utilisation_by_limit(platform, demand: PlatformDemand, model: str = "paper") -> dict[str, float]:
    """Limit name -> the largest checked value over its limit, over the demand's samples (the
    per-limit form of :func:`auditor.audit.limits.worst_utilisation`)."""
    loads = inverse_dynamics(platform, demand, model)
    u = utilisations(lim.checked_values(platform, loads), lim.limit_values(platform))
    return {k: float(np.max(v)) if v.size else 0.0 for k, v in u.items()}


def ramp(start, end, duration_s: float, rate_hz: float) -> tuple[NDArray, PlatformDemand]:
    """A minimum-jerk move from pose ``start`` to ``end``: its frame times from 0 (n,) and its demand
    with exact derivatives (the last frame at ``end``, at rest)."""
    n = max(int(np.ceil(duration_s * rate_hz)), 1)
    t = np.arange(n + 1) / rate_hz
    u = t / t[-1]
    s = u**3 * (10 - 15 * u + 6 * u**2)
    ds = 30 * u**2 * (1 - u) ** 2 / t[-1]
    dds = 60 * u * (1 - 3 * u + 2 * u**2) / t[-1] ** 2
    d = np.asarray(end, dtype=float) - np.asarray(start, dtype=float)
    pose = start + s[:, None] * d
    v, a = ds[:, None] * d, dds[:, None] * d
    return t, PlatformDemand(t, pose[:, :3], pose[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])


def safe_ramp(platform, start, end, rate_hz: float, model: str = "paper") -> tuple[float, NDArray]:
    """The shortest ramp (doubling from :data:`RAMP_S`'s first) within :data:`RAMP_MARGIN` of every
    limit: its duration (s) and poses (n, 6); :class:`NotReplayable` when none up to the longest."""
    duration = RAMP_S[0]
    while duration <= RAMP_S[1]:
        _, demand = ramp(start, end, duration, rate_hz)
        worst = utilisation_by_limit(platform, demand, model)
        if max(worst.values()) <= RAMP_MARGIN:
            return duration, np.column_stack([demand.p_base, demand.rpy])
        duration *= 2
    name = max(worst, key=worst.get)  # type: ignore[arg-type]
    raise NotReplayable(f"no ramp of up to {RAMP_S[1]:g} s keeps the platform within its {name} limit "
                        f"({worst[name]:.2f} of it)")  # fmt: skip


def flight_poses(result, rate_hz: float) -> tuple[NDArray, NDArray]:
    """The audit's platform poses at the replay rate: times from 0 (n,) and poses (n, 6).

    A cubic spline through the audit's samples; a flight with gaps (several
    segments) is refused, since the platform would have to cross each gap in
    a way nobody audited.
    """
    s = result.series
    if s is None or s.p_base is None or s.rpy_platform is None:
        raise NotReplayable("the audit kept no platform poses (audit with series=True)")
    if result.gaps:
        raise NotReplayable(f"the flight has {len(result.gaps)} gaps; replay needs one continuous piece")
    t = np.asarray(result.t_s, dtype=float)
    spline = CubicSpline(t, np.column_stack([s.p_base, s.rpy_platform]), axis=0)
    tt = np.arange(0.0, t[-1] - t[0] + 1e-9, 1.0 / rate_hz) + t[0]
    return tt - t[0], spline(tt)


def plan_frames(result, platform, rate_hz: float = 60.0, model: str = "paper") -> Frames:
    """Ramp in, the flight, ramp out; every frame checked as sent (see the module doc).

    The ramp out is :func:`stop_from` the flight's last frame: a brake from
    its pose, velocity and acceleration to rest, then home. The ramp in is
    the same built backwards in time from the flight's first frames: from
    neutral to a rest point, then a quartic that arrives with the flight's
    first velocity and acceleration, so neither junction has a step.
    """
    t_flight, flight = flight_poses(result, rate_hz)
    max_step = np.max(np.abs(velocity_steps(flight, rate_hz)), axis=0) if len(flight) > 2 else np.zeros(6)
    into = stop_from(platform, flight[:3][::-1], rate_hz, model, max_step)
    ramp_in = np.concatenate([into.pose[::-1], flight[:1]])  # from home (its first frame), ends at flight[0]
    out = stop_from(platform, flight, rate_hz, model, max_step)
    period = 1.0 / rate_hz
    t_in = (np.arange(ramp_in.shape[0] - 1) - (ramp_in.shape[0] - 1)) * period  # ends one period before 0
    t_out = t_flight[-1] + (np.arange(1, len(out) + 1)) * period
    t = np.concatenate([t_in, t_flight, t_out])
    pose = np.concatenate([ramp_in[:-1], flight, out.pose])
    phase = np.concatenate([np.full(t_in.size, RAMP_IN), np.full(t_flight.size, FLIGHT),
                            np.full(t_out.size, RAMP_OUT)]).astype(np.int8)  # fmt: skip
    _check_clamps(platform, t, pose)
    worst = utilisation_by_limit(platform, sent_demand(t, pose), model)
    over = {k: u for k, u in worst.items() if u > 1.0}
    if over:
        name = max(over, key=over.get)  # type: ignore[arg-type]
        own = uniform_rate(result.t_s)  # one segment: flight_poses refuses gaps
        at_own = abs(own - rate_hz) <= 1e-6 * rate_hz
        hint = "" if at_own else f" (at the flight's own {own:.6g} Hz the frames are its audited samples)"
        raise NotReplayable(f"the frames as sent at {rate_hz:g} Hz would exceed the {name} limit "
                            f"({over[name]:.2f} of it) though the audit passed: try another --rate{hint}")  # fmt: skip
    return Frames(t, pose, phase, rate_hz, t_in.size * period, t_out.size * period, worst, max_step)


AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def _check_clamps(platform, t: NDArray, pose: NDArray) -> None:
    """Refuse frames beyond the platform file's ``[replay]`` clamps (they would be cut at send)."""
    clamp = platform.replay_clamp
    if clamp is None:
        return
    excess = np.abs(pose - platform.home) - clamp
    if np.any(excess > 1e-12):
        i, axis = np.unravel_index(np.argmax(excess), excess.shape)
        unit = "m" if axis < 3 else "rad"
        raise NotReplayable(f"the frames go beyond the platform file's [replay] clamp on {AXES[axis]} by "
                            f"{excess[i, axis]:.4g} {unit} (at t = {t[i]:.2f} s)")  # fmt: skip


def clamped(platform, pose: NDArray) -> tuple[NDArray, bool]:
    """``pose`` within the platform file's clamps (the last line of defence at send), and whether a
    clamp acted: it cannot, for frames :func:`plan_frames` or :func:`stop_ramp` planned."""
    clamp = platform.replay_clamp
    if clamp is None:
        return pose, False
    home = np.asarray(platform.home)
    cut = home + np.clip(pose - home, -clamp, clamp)
    return cut, bool(np.any(cut != pose))


#: The brake durations tried, s (a factor sqrt 2 apart), in two batches for the model.
BRAKE_S = (tuple(0.25 * 2 ** (k / 2) for k in range(7)), tuple(0.25 * 2 ** (k / 2) for k in range(7, 15)))


#: How much of the last frame's acceleration a brake keeps, tried in turn: all of it first (the smoothest
#: continuation), less where that takes a limit past what the last frame used (stopped at a speed
#: peak, carrying on accelerating for a frame would).
KEEP_ACCEL = (1.0, 0.5, 0.0)


def frame_state(poses: NDArray, rate_hz: float) -> tuple[NDArray, NDArray, NDArray]:
    """The state of the motion at the last of ``poses`` (k, 6), frames sent ``1 / rate_hz`` apart.

    Pose, velocity and acceleration (m, rad; per s; per s^2) of the parabola
    through the last three frames, at the last: its velocity is the last
    backward difference plus half a period of the last acceleration, so a
    motion continued from it keeps the velocity and acceleration the frames
    as sent have. With fewer than three frames the platform was at rest
    before the first (as :func:`sent_demand` takes it).
    """
    p = np.asarray(poses, dtype=float).reshape(-1, 6)
    p = np.concatenate([np.repeat(p[:1], max(3 - len(p), 0), axis=0), p[-3:]])
    dt = 1.0 / rate_hz
    v_back, v_before = (p[2] - p[1]) / dt, (p[1] - p[0]) / dt
    a = (v_back - v_before) / dt
    return p[2], v_back + 0.5 * a * dt, a


def brake(p0, v0, a0, duration_s: float, rate_hz: float) -> NDArray:
    """The frames (k, 6) at ``dt, 2 dt, ... T`` of the smoothest motion from pose ``p0`` moving at ``v0``
    with ``a0`` to rest (velocity and acceleration 0) at ``T``, ``duration_s`` rounded up to frames.

    The minimum-jerk motion with a free end pose is a quartic (the end's
    natural condition makes the quintic term vanish): ``p(t) = p0 + v0 t +
    a0 t^2 / 2 + c3 t^3 + c4 t^4`` with ``c3 = -(2 a0 / 3) / T - v0 / T^2``
    and ``c4 = (v0 + a0 T / 2) / (2 T^3)``; it comes to rest
    ``v0 T / 2 + a0 T^2 / 12`` from ``p0``.
    """
    k = max(int(np.ceil(duration_s * rate_hz - 1e-9)), 1)
    T = k / rate_hz
    t = (np.arange(1, k + 1) / rate_hz)[:, None]
    v0, a0 = np.asarray(v0, dtype=float), np.asarray(a0, dtype=float)
    c3 = -(2.0 * a0 / 3.0) / T - v0 / T**2
    c4 = (v0 + a0 * T / 2.0) / (2.0 * T**3)
    return np.asarray(p0, dtype=float) + v0 * t + 0.5 * a0 * t**2 + c3 * t**3 + c4 * t**4


def row_utilisation(platform, demand: PlatformDemand, model: str = "paper") -> NDArray:
    """The worst utilisation of any limit at each of the demand's samples (n,)."""
    loads = inverse_dynamics(platform, demand, model)
    u = utilisations(lim.checked_values(platform, loads), lim.limit_values(platform))
    n = len(demand)
    return np.max(np.column_stack([np.reshape(v, (n, -1)) for v in u.values()]), axis=1)


def velocity_steps(pose: NDArray, rate_hz: float) -> NDArray:
    """The one-frame velocity changes (k - 2, 6) of consecutive frames ``pose`` (k, 6): the change
    between the backward differences at frames i and i + 1 (m/s, rad/s), as the frames were sent."""
    v = np.diff(np.asarray(pose, dtype=float), axis=0) * rate_hz
    return np.diff(v, axis=0)


@dataclass(frozen=True)
class Stop:
    """The frames after a last frame sent, to neutral, and how they were checked.

    Attributes
    ----------
    pose : ndarray, shape (k, 6)
        The brake to rest, then the minimum-jerk ramp home (its last frame at home).
    brake_frames : int
        How many of them are the brake.
    worst : float
        The worst utilisation of any limit over them, differenced with the frames before them as sent.
    within_steps : bool
        Whether each of its one-frame velocity changes is within the flight's largest, per axis.
    """

    pose: NDArray[np.float64]
    brake_frames: int
    worst: float
    within_steps: bool

    def __len__(self) -> int:
        return self.pose.shape[0]


def stop_from(platform, sent: NDArray, rate_hz: float, model: str = "paper", max_step=None) -> Stop:
    """The stop after the frames ``sent`` (k >= 1, 6): from the state of the last (pose, velocity and
    acceleration, :func:`frame_state`) a :func:`brake` to rest, then :func:`safe_ramp` to neutral.

    The brake is the shortest of :data:`BRAKE_S` (keeping the first of
    :data:`KEEP_ACCEL` that gives one) whose frames, differenced
    one-sidedly together with the last frames sent (so the junction counts),
    are within every limit by :data:`RAMP_MARGIN` or by what the last frame
    sent already used (a brake cannot start gentler than the motion it
    stops), stay within the platform file's clamps and, when ``max_step``
    (6,) is given, change velocity by at most that per frame on each axis.
    Failing the steps everywhere, the least used within the limits; failing
    those, the least bad (its ``worst`` says how bad: the caller refuses a
    plan over 1 and reports a stop over 1).
    """
    home = np.asarray(platform.home, dtype=float)
    sent = np.asarray(sent, dtype=float).reshape(-1, 6)
    context = np.concatenate([np.repeat(sent[:1], max(3 - len(sent), 0), axis=0), sent[-3:]])
    p0, v0, a0 = frame_state(sent, rate_hz)
    v_back = v0 - 0.5 * a0 / rate_hz  # the last frame's backward difference
    batches: Iterable[list[NDArray]]
    if np.any(v0 != 0.0) or np.any(a0 != 0.0):
        batches = ([brake(p0, v_back + 0.5 * k * a0 / rate_hz, k * a0, T, rate_hz) for T in group]
                   for k in KEEP_ACCEL for group in BRAKE_S)  # fmt: skip
    else:  # at rest: no brake
        batches = [[np.zeros((0, 6))]]
    best: tuple | None = None
    for brakes in batches:
        for b, (u_last, u) in zip(brakes, _check_after(platform, context, brakes, rate_hz, model)):
            allowed = min(max(RAMP_MARGIN, u_last), 1.0)
            steps = np.abs(velocity_steps(np.concatenate([context, b]), rate_hz))
            steps_ok = max_step is None or bool(np.all(steps <= np.asarray(max_step) + 1e-12))
            inside = u <= allowed + 1e-12 and _within_clamps(platform, b)
            rank = (not inside, not steps_ok, u)
            if best is None or rank < best[0]:
                best = (rank, b, u, steps_ok)
            if inside and steps_ok:
                break
        if best is not None and not any(best[0][:2]):
            break
    assert best is not None
    _, b, u_brake, steps_ok = best
    rest = b[-1] if len(b) else p0
    home_ramp = _ramp_home(platform, rest, rate_hz, model) if np.any(rest != home) else home[None]
    pose = np.concatenate([b, home_ramp[1:]]) if len(home_ramp) > 1 else b
    if len(pose) == 0:  # at rest at home already: one frame there, so a park follows a frame
        pose = home[None].copy()
    pose[-1] = home  # exactly (the ramp's last frame is home to rounding)
    ((_, u_all),) = _check_after(platform, context, [pose], rate_hz, model)
    return Stop(pose, len(b), max(u_all, u_brake), steps_ok)


def _ramp_home(platform, rest: NDArray, rate_hz: float, model: str) -> NDArray:
    """:func:`safe_ramp` from ``rest`` home; when none is within the margin, the longest (a stop must
    still go home: the caller's check of the whole says how far over it is)."""
    home = np.asarray(platform.home, dtype=float)
    try:
        return safe_ramp(platform, rest, home, rate_hz, model)[1]
    except NotReplayable:
        _, d = ramp(rest, home, RAMP_S[1], rate_hz)
        return np.column_stack([d.p_base, d.rpy])


def _check_after(platform, context: NDArray, tails: list, rate_hz: float, model: str) -> list:
    """For each tail (k, 6) after the three frames ``context``: the worst utilisation at the last
    context frame and over the tail, differenced one-sidedly through the junction (one model run)."""
    pieces, sizes = [], []
    for tail in tails:
        seq = np.concatenate([context, tail])
        d = sent_demand(np.arange(len(seq)) / rate_hz, seq)
        pieces.append([np.asarray(getattr(d, f))[2:] for f in ("p_base", "rpy", "v_base", "rpy_rate", "a_base",
                                                               "rpy_acc")])  # fmt: skip
        sizes.append(len(seq) - 2)
    joined = [np.concatenate([p[i] for p in pieces]) for i in range(6)]
    n = sum(sizes)
    u = row_utilisation(platform, PlatformDemand(np.arange(n) / rate_hz, *joined), model)
    out, at = [], 0
    for size in sizes:
        rows = u[at : at + size]
        out.append((float(rows[0]), float(np.max(rows[1:])) if size > 1 else 0.0))
        at += size
    return out


def _within_clamps(platform, pose: NDArray) -> bool:
    clamp = platform.replay_clamp
    return clamp is None or not np.any(np.abs(pose - platform.home) - clamp > 1e-12)


def stop_after(platform, frames: Frames, last: int, model: str = "paper") -> Stop:
    """The stop of a replay whose last frame sent is ``frames`` index ``last`` (-1: none sent, nothing
    to stop): :func:`stop_from` those frames, the flight's largest velocity step as the bound."""
    if last < 0:
        return Stop(np.zeros((0, 6)), 0, 0.0, True)
    return stop_from(platform, frames.pose[: last + 1], frames.rate_hz, model, frames.max_step)
