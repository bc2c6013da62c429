"""Optimal cueing: the best cue found for this rig and this flight (``mode = "optimal"``, docs/optimal.md).

A recorded flight is known from its first sample to its last, so the cue can be chosen with the future
in view: a receding-horizon optimal control of the perceived motion, with the platform's own limits as
constraints. It is "best found", not a bound: each window's problem is linearised about the last
solution, and nothing proves the whole flight's optimum.

Per segment of the flight (each from rest at home, as the washout restarts at a gap):

1. The target: the vehicle's six perception channels (body rates, and the specific force at the cueing
   reference point), the specific force's deviation from 1 g and the rates times ``--scale``, averaged
   over each knot step of ``optimal.knot_s`` (the coarse grid the motion is solved on). The specific
   force above ``optimal.feedthrough_hz`` is split off first (:mod:`~auditor.audit.feedthrough`): the
   grid cannot hold it, so it is passed to the platform as a translation of its own, and the target is
   the rest.
2. Every ``optimal.resolve_s``, a QP over the next ``optimal.horizon_s`` (:mod:`~auditor.audit.optimal_qp`):
   the decision is the jerk of P's pose (six degrees of freedom, offsets from home) per knot step; the
   cost the sum over knots and channels of the squared perceived error divided by the channel's
   threshold (the fidelity's perception set and head point), plus small weights pulling the pose and
   velocity to neutral; the constraints every leg's length, speed and force within ``optimal.margin`` of
   its limit, P's roll and pitch rates under their rotation thresholds where the vehicle's own perceived
   rate is under threshold (tilt coordination unnoticed), and rest at the horizon's end (so the last
   solution, shifted and held at rest, is a feasible start for the next window). The legs' quantities
   and the platform's channels are linearised about the last solution by differences of the full model
   (:func:`auditor.platform.inverse_dynamics`, :func:`perception.platform_channels`): central in the
   pose and the velocity, one-sided in the acceleration, exact in the last two (:data:`VEL_STEP`).
3. The first ``resolve_s`` of each solution is kept; the kept motion is the exact cubic of its jerks,
   sampled on the flight's clock with its velocity and acceleration, plus the feedthrough (each leg
   row's cap in the QP lowered by what the feedthrough adds to it over the knot's cell).
4. The motion each window keeps is checked on the full model (every limit, at the flight's samples it
   covers, and at those samples as frames sent at the flight's rate are received: the replay's backward
   differences, which look between the samples) before the next window starts from it. Where it crosses
   a limit, that window is linearised again about its own solution and solved with a margin
   :data:`SHRINK` times smaller, up to :data:`MAX_SHRINKS` times (where only the frames cross, the
   margin is cut by about as much as they do, :data:`SENT_ROOM`); then the cue is refused
   (:class:`OptimalCueError`). The whole demand is checked once more at the end, both ways. No demand
   leaves this module unchecked.

The windows are solved one after another (each starts from the state the last one kept): that loop is
inherently sequential. daqp and osqp are single-threaded, so the same inputs give the same demand bit for
bit.
"""

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

import perception
from auditor.audit import feedthrough as ft
from auditor.audit import limits as lim
from auditor.audit.optimal_qp import (
    KNOT_STATE,
    Solved,
    WindowQP,
    knot_maps,
    markov,
    mid_maps,
    solver_version,
    spline_at,
    steady_state,
    toeplitz_lower,
)
from auditor.core import frames
from auditor.core.demand import PlatformDemand, sent_demand
from auditor.core.errors import ConfigError
from auditor.core.frames import point_in_base
from auditor.core.limits import Limit
from auditor.core.series import FlightSeries
from auditor.platform import Platform, inverse_dynamics, inverse_kinematics
from cueing import CueingParams, CueResult
from cueing.params import OptimalParams
from cueing.result import sample_rate
from perception.models import discrete
from perception.params import PerceptionParams

__all__ = ["MAX_SHRINKS", "SHRINK", "OptimalCue", "OptimalCueError", "OptimalInfo", "optimal_cue"]

G = 9.80665
#: A window whose kept motion crosses a limit on the full model is solved again, linearised about its
#: own solution: first with the same margin (the linearisation's error is what crosses a limit), then
#: with the margin times this, each time.
SHRINK = 0.8
#: How many times a window may be solved again before the cue is refused.
MAX_SHRINKS = 4
#: How many windows back a window that finds no motion within the limits may go (each solved again with
#: its margin times SHRINK); at most this squared such steps back in a segment.
MAX_BACKTRACKS = 3
#: A window's solution whose kept motion reaches this utilisation on the full model has left the range
#: where its linearisation holds: it is discarded, not linearised about.
FAR = 1.25
#: Central-difference step of the linearisation in the pose (m, rad), where the outputs are nonlinear.
FD_STEP = 1e-6
#: The linearisation's steps in the velocities (m/s, rad/s) and the accelerations (m/s^2, rad/s^2). The
#: rigid bodies' outputs are exactly quadratic in the velocities and linear in the accelerations (leg
#: lengths depend on the pose alone, leg speeds on the pose and linearly on the velocity): central
#: differences in the velocity and one-sided ones in the acceleration are exact whatever their step, so
#: the steps are large, where round-off is least (tests/test_optimal.py holds the model to that).
VEL_STEP = 0.1
ACC_STEP = 1.0
#: The perception channels' rest input: no rotation, 1 g (z down).
REST_INPUT = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -G])
#: Constraint rows per knot: 18 leg quantities, 2 tilt rates, and the 6 leg speeds at the middle of the
#: step before it (a spline's velocity is quadratic between knots: its peak can lie between them).
ROWS = 26
#: A row enters a window's QP when its value at the guess is over this fraction of its cap.
SCREEN = 0.5
#: With ``weighting = "metric"``, a channel's weight is the mean RMS error over its own, its RMS error
#: taken no lower than this fraction of the mean (a channel followed all but exactly would otherwise
#: take an unbounded weight).
WEIGHT_FLOOR = 0.02
#: Rounds of adding the rows a solution crossed before the window is given up.
MAX_ROUNDS = 6
#: osqp's statuses this module accepts as a solution: an inaccurate one too, since what decides is the full
#: model's check of the motion kept, which every solution goes through.
ACCEPTED = ("solved", "solved inaccurate")
#: What a refusal suggests: what makes the flight ask less of the rig, or the solve follow it closer.
ADVICE = (
    "this flight asks more of the rig than the solve's linearisation follows there; try a lower --scale, "
    "smaller optimal.max_tilt_deg or optimal.max_yaw_deg, or a smaller optimal.knot_s"
)


#: The feedthrough (:mod:`~auditor.audit.feedthrough`) may take at most this share of each leg's margin at
#: home, by the model's linearisation there; a flight whose vibration asks more has its whole feedthrough
#: scaled down to it (``OptimalInfo.feedthrough_gain``), so the solved motion keeps the rest.
FEED_SHARE = 0.75

#: A window whose kept motion passes at its samples but not as frames sent at the flight's rate (its peaks
#: between the samples) is solved again with its margin cut to this over the frames' utilisation.
SENT_ROOM = 0.99

#: A channel whose perceived motion beyond the knot grid (:func:`beyond_grid`) is this many thresholds
#: RMS or more is warned of: that part alone is above the threshold, so it is felt, and no cue on the
#: grid follows it.
BEYOND_GRID_WARN = 1.0


class OptimalCueError(ConfigError):
    """The optimal cueing found no demand that passes: the solver failed, or the full model found a
    violation after every shrink of the margin. Exit 2: these settings cannot cue this flight."""


@dataclass(frozen=True)
class OptimalInfo:
    """What the report records of an optimal cue.

    Attributes
    ----------
    solver, solver_version : str
    horizon_s, resolve_s, knot_s : float
        The ``[optimal]`` settings used.
    margin : float
        The smallest fraction of the limits any segment was solved with (``optimal.margin``, or less
        after a shrink).
    objective : float
        The cost reached, per knot: the squared threshold-normalised perceived error summed over the six
        channels, plus the neutral weights' terms, on the knot grid, of the motion kept (its true
        channels, not the linearised ones).
    solves, shrinks : int
        QP solves (the first, coarser solve's too, with ``weighting = "metric"``), and segments of the
        cue solved again with a smaller margin.
    iterations : int or None
        The solver's iterations summed over the solves (daqp's, with osqp's for its fallbacks; osqp's
        alone with ``solver = "osqp"``). None only in a report written before daqp reported them.
    fallbacks : int
        daqp's solves that stopped short (its iteration limit, cycling) and were solved with osqp.
    weighting : str
        ``"metric"``: the channels were weighed from a first, coarser solve (``optimal.weighting``);
        ``"thresholds"``: alike; or why the metric's weights could not be had.
    channel_weights : tuple of 6 float
        Each channel's weight on its squared perceived error over its threshold (roll, pitch, yaw rate,
        then fx, fy, fz), 1 each with ``"thresholds"``.
    beyond_grid_thr : tuple of 6 float, optional
        Per channel, the perceived motion of what the solve targets (the vehicle's, less the
        feedthrough's) that the knot grid does not hold (:func:`beyond_grid`): part of the error no cue
        on this grid removes, in thresholds, RMS.
    feedthrough_hz : float
        ``optimal.feedthrough_hz``: the specific force above it is passed to the platform beside the
        solved motion (:mod:`~auditor.audit.feedthrough`); 0, none.
    feedthrough_gain : float, optional
        The share of that band passed, in (0, 1]: less than 1 where it would take more than
        :data:`FEED_SHARE` of a leg's margin at home. None without a feedthrough.
    """

    solver: str
    solver_version: str
    horizon_s: float
    resolve_s: float
    knot_s: float
    margin: float
    objective: float
    solves: int
    iterations: int | None
    shrinks: int
    fallbacks: int = 0
    weighting: str = "thresholds"
    channel_weights: tuple[float, ...] = (1.0,) * 6
    beyond_grid_thr: tuple[float, ...] | None = None
    feedthrough_hz: float = 0.0
    feedthrough_gain: float | None = None

    def to_dict(self) -> dict:
        """The report's ``cueing.optimal``."""
        return {
            "solver": self.solver,
            "solver_version": self.solver_version,
            "horizon_s": self.horizon_s,
            "resolve_s": self.resolve_s,
            "knot_s": self.knot_s,
            "margin": self.margin,
            "objective": self.objective,
            "solves": self.solves,
            "iterations": self.iterations,
            "shrinks": self.shrinks,
            "fallbacks": self.fallbacks,
            "weighting": self.weighting,
            "channel_weights": list(self.channel_weights),
            **({} if self.beyond_grid_thr is None else {"beyond_grid_thr": list(self.beyond_grid_thr)}),
            "feedthrough_hz": self.feedthrough_hz,
            **({} if self.feedthrough_gain is None else {"feedthrough_gain": self.feedthrough_gain}),
            "kind": "best found (receding horizon, linearised): not a bound",
        }

    def grid_warning(self) -> str | None:
        """A warning line when the knot grid leaves a channel's perceived motion unheld above its
        threshold, RMS (:data:`BEYOND_GRID_WARN`), else None."""
        if self.beyond_grid_thr is None:
            return None
        over = [(c, x) for c, x in zip(perception.CHANNELS, self.beyond_grid_thr) if x >= BEYOND_GRID_WARN]
        if not over:
            return None
        listed = ", ".join(f"{c} {x:.2f}" for c, x in over)
        passed = " (less the specific force the feedthrough passes)" if self.feedthrough_hz > 0 else ""
        feed = ""
        if any(c in ("fx", "fy", "fz") for c, _ in over):
            feed = (
                f"; a lower optimal.feedthrough_hz (now {self.feedthrough_hz:g}) passes more of the specific "
                f"force through"
                if self.feedthrough_hz > 0
                else "; optimal.feedthrough_hz (now 0, off) passes the specific force's part through"
            )
        return (
            f"the optimal cue's knots ({self.knot_s:g} s apart) cannot hold the vehicle's perceived motion above "
            f"about {0.5 / self.knot_s:g} Hz{passed}, and on this flight that part alone is felt ({listed} thresholds, "
            f"RMS) and stays in this cue's error, where a washout's high-pass can pass it; a smaller "
            f"optimal.knot_s holds more, at more CPU{feed}"
        )


@dataclass(frozen=True)
class OptimalCue:
    """An optimal cue checked on the full model: its :class:`~cueing.CueResult` and its :class:`OptimalInfo`."""

    result: CueResult
    info: OptimalInfo


@dataclass(frozen=True)
class _Problem:
    """What every window of a flight shares: the platform, the model, the limits, the filters."""

    platform: Platform
    model: str
    head: NDArray
    op: OptimalParams
    sos: tuple  # the six channels' filters at the knot rate
    thr: NDArray  # (6,) thresholds, SI
    weights: NDArray  # (6,) each channel's weight on its squared error over its threshold
    rest: NDArray  # (6,) what the model perceives at rest
    bounds: NDArray  # (18,) each leg quantity's limit: stroke excursion, speed, force
    mid: float
    W: NDArray  # (3, N, N + 3) :func:`knot_maps`
    Wm: NDArray  # (3, N, N + 3) :func:`mid_maps`
    jerk: NDArray  # (N, N + 3) each knot step's jerk on the window's control points


@dataclass
class _Segment:
    """One segment's solution: the spline's control points (K + 3, 6; row i is c_{i-1}), and the tally."""

    C: NDArray
    objective: float
    solves: int
    iterations: int
    shrinks: int
    margin: float
    fallbacks: int = 0
    #: (6,) each channel's squared perceived error over its threshold, summed over the knots
    squared: NDArray = dataclasses.field(default_factory=lambda: np.zeros(6))

    @property
    def knots(self) -> int:
        """The segment's knots (its control points but the two beyond its ends)."""
        return self.C.shape[0] - 2


def optimal_cue(
    flight: FlightSeries,
    platform: Platform,
    params: CueingParams,
    *,
    scale: float = 1.0,
    model: str = "paper",
    felt: PerceptionParams | None = None,
    head_point: NDArray | None = None,
) -> OptimalCue:
    """The optimal cue of a flight for a platform, checked on the full model.

    Parameters
    ----------
    flight : FlightSeries
    platform : Platform
    params : CueingParams
        Its ``optimal`` table and ``reference.offset_body_m`` are used (the mode need not be "optimal":
        ``check --with-optimal`` solves the reference of another cueing's audit).
    scale : float
        Multiplies the vehicle's motion (rates, and the specific force's deviation from 1 g) before the
        optimisation, > 0.
    model : {"paper", "exact"}
    felt : PerceptionParams, optional
        The perception set of the cost; default the default set.
    head_point : ndarray, shape (3,), optional
        Where the platform's specific force is felt, m in P; default the payload CG.

    Returns
    -------
    OptimalCue

    Raises
    ------
    OptimalCueError
        The solver failed on some window, or the full model finds a limit crossed after every shrink.
    """
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0):
        raise ConfigError(f"--scale must be a number > 0, got {scale!r}")
    # small dense algebra: one BLAS thread is faster, and its sums' order (so every bit of the demand)
    # does not depend on how many threads the machine offers. The limit reaches the BLAS libraries
    # loaded when it is set (numpy's, and scipy's for optimal_qp's LAPACK calls: imported with it)
    with threadpool_limits(limits=1):
        return _optimal_cue(flight, platform, params, scale, model, felt, head_point)


def _optimal_cue(
    flight: FlightSeries,
    platform: Platform,
    params: CueingParams,
    scale: float,
    model: str,
    felt: PerceptionParams | None,
    head_point: NDArray | None,
) -> OptimalCue:
    felt = felt if felt is not None else perception.load_perception()
    head = np.asarray(platform.payload.cg if head_point is None else head_point, dtype=float)
    target = _target(flight, params, scale)
    op = params.optimal
    limits = lim.limit_values(platform)
    feed, gain = None, None
    if op.feedthrough_hz > 0:
        feed, gain = _feedthrough(flight, target, _problem(platform, model, head, op, felt, np.ones(6)))
        target = target.copy()
        target[:, 3:6] -= feed[:, 6:9]  # the solve targets the rest
    weights, weighting = np.ones(6), "thresholds"
    first: list[_Segment] = []
    if op.weighting == "metric":
        weights, weighting, first = _metric_weights(flight, target, platform, model, head, op, felt, limits, feed)
    prob = _problem(platform, model, head, op, felt, weights)
    demand_parts, kept = _solve(flight, target, prob, limits, check=True, feed=feed)
    work = kept + first  # the solves of both, with the metric's weights
    result = _result(flight, demand_parts, platform)
    knots = sum(s.knots for s in kept)
    info = OptimalInfo(
        solver=op.solver,
        solver_version=solver_version(op.solver),
        horizon_s=op.horizon_s,
        resolve_s=op.resolve_s,
        knot_s=op.knot_s,
        margin=float(min(s.margin for s in kept)),
        objective=float(sum(s.objective for s in kept) / max(knots, 1)),
        solves=sum(s.solves for s in work),
        iterations=sum(s.iterations for s in work),
        shrinks=sum(s.shrinks for s in kept),
        fallbacks=sum(s.fallbacks for s in work),
        weighting=weighting,
        channel_weights=tuple(float(w) for w in weights),
        beyond_grid_thr=tuple(float(x) for x in beyond_grid(flight, target, op.knot_s, felt)),
        feedthrough_hz=float(op.feedthrough_hz),
        feedthrough_gain=gain,
    )
    return OptimalCue(result, info)


def _feedthrough(flight: FlightSeries, target: NDArray, prob: _Problem) -> tuple[NDArray, float]:
    """The flight's feedthrough in P (n, 9: :func:`~auditor.audit.feedthrough.translation` per segment, of
    the target's specific force) and its gain: 1, or less where the band would take more than
    :data:`FEED_SHARE` of a leg's margin at home (by the model's Jacobian there), as it is then scaled."""
    t = np.asarray(flight.t_s, dtype=float)
    n = t.shape[0]
    fs = sample_rate(flight) if n > 1 else 1.0
    u = np.zeros((n, 9))
    for a, b in list(flight.segments) or [(0, n)]:
        u[a:b] = ft.translation(t[a:b], target[a:b, 3:6], fs, prob.op.feedthrough_hz)
    home = np.asarray(prob.platform.home, dtype=float)
    _, D = _linearised(prob, np.zeros((1, 18)))
    (x, v, acc) = ft.in_base(u, np.broadcast_to(home[3:], (n, 3)), np.zeros((n, 3)), np.zeros((n, 3)))
    legs = D[0, :18][:, _TRANSLATION] / prob.bounds[:, None]  # (18, 9): utilisation per unit of motion
    worst = float(np.max(np.abs(np.concatenate([x, v, acc], axis=1) @ legs.T), initial=0.0))
    gain = 1.0 if worst <= FEED_SHARE * prob.op.margin else FEED_SHARE * prob.op.margin / worst
    return u * gain, gain


#: The state columns of P's translation: position, velocity, acceleration (x, y, z each).
_TRANSLATION = np.r_[0:3, 6:9, 12:15]


def _solve(
    flight: FlightSeries,
    target: NDArray,
    prob: _Problem,
    limits: dict[str, Limit],
    check: bool,
    feed: NDArray | None = None,
) -> tuple[list[PlatformDemand], list[_Segment]]:
    """Every segment of the flight solved (each from rest at home): its demands and its solutions. With
    ``check``, each window's kept motion is checked on the full model (and solved again where it crosses
    a limit, :func:`_solve_segment`) and each segment's whole demand once more, as the audit will;
    without, each window's first solution is kept as it is and no demand is made (the metric weights'
    first solve, whose motion is never used: only its errors are). ``feed``: the feedthrough (n, 9,
    :func:`_feedthrough`), added to the solved motion (and allowed for in each window's rows)."""
    n = len(flight)
    parts, kept = [], []
    for a, b in list(flight.segments) or [(0, n)]:
        t = np.asarray(flight.t_s[a:b])
        seg_feed = None if feed is None else (t, feed[a:b])
        seg = _solve_segment(t, target[a:b], prob, limits, check, seg_feed)
        kept.append(seg)
        if not check:
            continue
        part = _sampled(t, seg.C, prob, feed=seg_feed)
        # each window's kept motion was checked as it was kept; the whole, once more, as the audit will and
        # as frames at the flight's rate are sent
        worst, crossed = _worst_of(prob, limits, part, sent_demand(t, np.column_stack([part.p_base, part.rpy])))
        if worst > 1.0 and crossed is not None:
            where = _crossing(prob.platform, crossed, prob.model, limits)
            raise OptimalCueError(
                f"the optimal cue crosses a limit on the full model ({where}, utilisation {worst:.3f}) in the "
                f"segment at {t[0]:.2f}-{t[-1]:.2f} s: {ADVICE}"
            )
        parts.append(part)
    return parts, kept


def _coarser(op: OptimalParams) -> OptimalParams:
    """The first solve's settings for ``weighting = "metric"``: knots twice as long, the horizon rounded
    to them, re-solved every half horizon (or every ``resolve_s``, if longer), the channels weighed
    alike. Its windows' cost is mostly fixed (a 15-knot window cost 0.6 of a 30-knot one), so their
    number is what the first solve costs: re-solved every ``resolve_s``, it was 40 % of the solving.
    Every half horizon it has a quarter of the windows, and the weights it gives cued every flight of
    the corpus as well or slightly better (total_thr 0.0 to 0.7 % lower)."""
    k = 2.0 * op.knot_s
    horizon = k * max(4, round(op.horizon_s / k))
    resolve = min(k * max(1, round(max(op.resolve_s, 0.5 * horizon) / k)), horizon)
    return dataclasses.replace(op, knot_s=k, horizon_s=horizon, resolve_s=resolve, weighting="thresholds")


def _metric_weights(
    flight: FlightSeries,
    target: NDArray,
    platform: Platform,
    model: str,
    head: NDArray,
    op: OptimalParams,
    felt: PerceptionParams,
    limits: dict[str, Limit],
    feed: NDArray | None = None,
) -> tuple[NDArray, str, list[_Segment]]:
    """The channels' weights that make the cost the fidelity's ``total_thr`` to first order, how they
    were had, and the first solve's segments (its solves count with the cue's).

    ``total_thr`` is the mean over the six channels of ``r_j = sqrt(S_j / n)``, the RMS of the perceived
    error over the threshold. At the RMS errors ``r0`` of a first solve, ``sqrt`` is majorised by its
    tangent: ``r_j <= r0_j / 2 + S_j / (2 n r0_j)``, so the cue whose cost is ``sum_j S_j / r0_j`` lowers a
    bound on ``total_thr`` that touches it at ``r0`` (one step of iteratively reweighted least squares).
    The weights are ``mean(r0) / r0_j``, ``r0_j`` no lower than :data:`WEIGHT_FLOOR` of the mean. The
    first solve is :func:`_coarser`'s, each window's first solution kept without the full model's check
    and the solves again it would call for (its motion is never used, only its errors): a small part
    of the final solve's cost. If it finds no cue, the channels are weighed alike.
    """
    first = _coarser(op)
    try:
        prob = _problem(platform, model, head, first, felt, np.ones(6))
        _, kept = _solve(flight, target, prob, limits, check=False, feed=feed)
    except OptimalCueError:
        return np.ones(6), "thresholds: the first, coarser solve found no cue", []
    knots = sum(s.knots for s in kept)
    r0 = np.sqrt(sum(s.squared for s in kept) / max(knots, 1))
    mean = float(np.mean(r0))
    if not mean > 0:
        return np.ones(6), "metric", kept
    return mean / np.maximum(r0, WEIGHT_FLOOR * mean), "metric", kept


def beyond_grid(flight: FlightSeries, target: NDArray, knot_s: float, felt: PerceptionParams) -> NDArray:
    """The vehicle's perceived motion that a motion on knots ``knot_s`` apart does not hold, per channel.

    The target's six channels (``target``, (n, 6), SI) as perceived (:func:`perception.perceive`, on the
    flight's clock, each segment from its start), less their means over each knot cell interpolated
    linearly between the knots (the cells as the solve takes them, :func:`_knot_means`): what is left is
    the content above about ``1 / (2 knot_s)``, which a spline on those knots cannot follow, so it stays
    in the perceived error of any such cue. Returns its RMS over the flight's samples over each channel's
    threshold, (6,). An indicator, not a bound: a cubic between the knots follows a little of it.
    """
    t = np.asarray(flight.t_s, dtype=float)
    n = t.shape[0]
    segments = tuple(flight.segments) or ((0, n),)
    v = perception.perceive(t, target, perception.channel_models(felt), segments)
    left = np.zeros(6)
    for a, b in segments:
        ts, vs = t[a:b], v[a:b]
        tau = ts[0] + knot_s * np.arange(max(1, math.ceil((ts[-1] - ts[0]) / knot_s - 1e-9)) + 1)
        means = _knot_means(ts, vs, tau, knot_s)
        smooth = np.stack([np.interp(ts, tau, means[:, j]) for j in range(6)], axis=1)
        left += np.sum((vs - smooth) ** 2, axis=0)
    return np.sqrt(left / max(n, 1)) / np.asarray(felt.thresholds.si, dtype=float)


def _target(flight: FlightSeries, params: CueingParams, scale: float) -> NDArray:
    """The vehicle's six channels at the reference point, scaled about rest (n, 6)."""
    from auditor.audit.fidelity import vehicle_input  # fidelity imports the result types; no cycle at load

    v = np.array(vehicle_input(flight, params), dtype=float)
    return REST_INPUT + scale * (v - REST_INPUT)


def _problem(
    platform: Platform, model: str, head: NDArray, op: OptimalParams, felt: PerceptionParams, weights: NDArray
) -> _Problem:
    fs = 1.0 / op.knot_s
    sos = tuple(discrete(m, fs) for m in perception.channel_models(felt))
    limits = lim.limit_values(platform)
    bounds = np.repeat([limits["stroke"].value, limits["speed"].value, limits["force"].value], 6)
    N, dt = op.knots, op.knot_s
    jerk = np.zeros((N, N + 3))
    for k in range(N):
        jerk[k, k : k + 4] = np.array([-1.0, 3.0, -3.0, 1.0]) / dt**3
    return _Problem(
        platform,
        model,
        head,
        op,
        sos,
        np.asarray(felt.thresholds.si, dtype=float),
        np.asarray(weights, dtype=float),
        perception.rest_perceived(felt),
        bounds,
        float(platform.actuator.mid_length),
        knot_maps(dt, N),
        mid_maps(dt, N),
        jerk,
    )


def _knot_means(t: NDArray, x: NDArray, tau: NDArray, dt: float) -> NDArray:
    """Each column of ``x`` (samples at ``t``) averaged over the knot cell ``[tau - dt/2, tau + dt/2]``
    (within the segment): the target on the coarse grid, without aliasing what the grid cannot hold."""
    if t.shape[0] == 1:
        return np.repeat(x[:1], tau.shape[0], axis=0)
    steps = np.diff(t)[:, None]
    integral = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(0.5 * steps * (x[1:] + x[:-1]), axis=0)])
    lo, hi = np.clip(tau - dt / 2, t[0], t[-1]), np.clip(tau + dt / 2, t[0], t[-1])
    width = hi - lo
    at_lo = np.stack([np.interp(lo, t, integral[:, j]) for j in range(x.shape[1])], axis=1)
    at_hi = np.stack([np.interp(hi, t, integral[:, j]) for j in range(x.shape[1])], axis=1)
    point = np.stack([np.interp(tau, t, x[:, j]) for j in range(x.shape[1])], axis=1)
    w = width[:, None]
    return np.where(w > 1e-12, (at_hi - at_lo) / np.where(w > 1e-12, w, 1.0), point)


def _filter(sos: NDArray, x: NDArray, zi: NDArray) -> tuple[NDArray, NDArray]:
    from auditor.core.sosfilter import sosfilt

    y, zf = sosfilt(sos, x[:, None], zi[:, :, None], final=True)
    return y[:, 0], zf[:, :, 0]


def _perceived(prob: _Problem, x: NDArray, start: NDArray | None = None) -> NDArray:
    """Each channel of ``x`` (K, 6) through its knot-rate filter, from the steady state of ``start`` (6,;
    default the first row)."""
    x0 = x[0] if start is None else start
    return np.stack([_filter(s, x[:, j], steady_state(s, x0[j]))[0] for j, s in enumerate(prob.sos)], axis=1)


def _demand(prob: _Problem, S: NDArray) -> PlatformDemand:
    """The demand of states ``S`` (m, 18, float; q, qd, qdd of the six degrees of freedom from home),
    not checked again: its columns are views of this module's own array (three a window: 3,256 on the
    cruise's 4 minutes, and their checks were a twentieth of the cue's CPU)."""
    home = np.asarray(prob.platform.home, dtype=float)
    return PlatformDemand._valid(
        t_s=np.arange(S.shape[0], dtype=float),
        p_base=home[:3] + S[:, 0:3],
        rpy=home[3:] + S[:, 3:6],
        v_base=S[:, 6:9],
        rpy_rate=S[:, 9:12],
        a_base=S[:, 12:15],
        rpy_acc=S[:, 15:18],
    )


def _outputs(prob: _Problem, S: NDArray) -> NDArray:
    """The leg quantities and the platform's channels of states ``S`` (m, 18; q, qd, qdd of the six
    degrees of freedom from home): (m, 24) = leg length from mid, leg speed, force (6 each), then the
    six perception channels. The model runs in its compiled kernels, whatever the flight's length: a
    window's linearisation asks for 31 states a knot, batches of a few thousand, and on those numpy's
    path was a fifth of a violent flight's CPU."""
    d = _demand(prob, S)
    loads = inverse_dynamics(prob.platform, d, prob.model, condition=False, compiled=True)
    kin = loads.kinematics
    ch = perception.platform_channels(d.rpy, d.rpy_rate, d.rpy_acc, d.a_base, prob.head)
    return np.concatenate([kin.length - prob.mid, kin.speed, loads.force, ch], axis=1)


def _steps(n: int) -> NDArray:
    """The first ``n`` state variables' difference steps (:data:`FD_STEP`, :data:`VEL_STEP`, :data:`ACC_STEP`)."""
    return np.repeat([FD_STEP, VEL_STEP, ACC_STEP], 6)[:n]


def _linearised(prob: _Problem, S: NDArray) -> tuple[NDArray, NDArray]:
    """The outputs at ``S`` (N, 18) and their Jacobian (N, 24, 18), by differences of the full model:
    central in the pose and the velocity, one-sided in the acceleration (:data:`FD_STEP`,
    :data:`VEL_STEP`, :data:`ACC_STEP`), 31 states a point."""
    n = S.shape[0]
    h = _steps(18)
    step = np.diag(h)
    batch = np.concatenate([S[:, None, :], S[:, None, :] + step[None], S[:, None, :] - step[None, :12]], axis=1)
    out = _outputs(prob, batch.reshape(-1, 18)).reshape(n, 31, 24)
    if not np.all(np.isfinite(out)):
        raise OptimalCueError("the optimal cue's linearisation met a singular pose of the platform")
    central = (out[:, 1:13] - out[:, 19:31]) / (2 * h[:12, None])
    forward = (out[:, 13:19] - out[:, :1]) / h[12:, None]
    return out[:, 0], np.concatenate([central, forward], axis=1).transpose(0, 2, 1)


def _speeds_linearised(prob: _Problem, S: NDArray) -> tuple[NDArray, NDArray]:
    """The leg speeds at ``S`` (N, 18) and their Jacobian (N, 6, 18), from the kinematics alone: central
    differences in the pose, one-sided in the velocity (speeds are linear in it), none in the
    acceleration (speeds do not depend on it), 19 states a point."""
    n = S.shape[0]
    h = _steps(12)
    plus = np.diag(h)
    step = np.pad(np.concatenate([plus, -plus[:6]]), ((0, 0), (0, 6)))  # + pose, + velocity, - pose
    batch = np.concatenate([S[:, None, :], S[:, None, :] + step[None]], axis=1)
    speed = inverse_kinematics(prob.platform, _demand(prob, batch.reshape(-1, 18)), compiled=True).speed
    speed = speed.reshape(n, 19, 6)
    if not np.all(np.isfinite(speed)):
        raise OptimalCueError("the optimal cue's linearisation met a singular pose of the platform")
    D = np.zeros((n, 18, 6))
    D[:, :6] = (speed[:, 1:7] - speed[:, 13:19]) / (2 * h[:6, None])
    D[:, 6:12] = (speed[:, 7:13] - speed[:, :1]) / h[6:, None]
    return speed[:, 0], D.transpose(0, 2, 1)


def _solve_segment(
    t: NDArray,
    target: NDArray,
    prob: _Problem,
    limits: dict[str, Limit],
    check: bool = True,
    feed: tuple[NDArray, NDArray] | None = None,
) -> _Segment:
    """One segment from rest at home, window by window (the receding horizon).

    ``C`` holds the spline's control points, row ``i`` = ``c_{i-1}``; those not solved yet repeat the
    last solved one (rest at the last pose): the reference the next window is linearised about. The
    motion each window keeps is checked on the full model at the flight's samples it covers; where it
    crosses a limit, the window is linearised again about that solution and solved with its margin
    :data:`SHRINK` times smaller, up to :data:`MAX_SHRINKS` times. A window that still crosses one
    has been left a start with no motion within the limits: the window before it is solved again with
    its margin :data:`SHRINK` times smaller, up to :data:`MAX_BACKTRACKS` windows back. ``check=False``
    keeps each window's first solution unchecked (a motion that is never sent nor reported). ``feed``:
    the segment's times and feedthrough (n, 9), added to the motion checked and allowed for in the rows.
    """
    op = prob.op
    dt, N, r = op.knot_s, op.knots, op.kept
    K = max(1, math.ceil((t[-1] - t[0]) / dt - 1e-9))
    tau = t[0] + dt * np.arange(K + 1 + N)
    V = _knot_means(t, target, tau, dt)
    # the vehicle has felt its first sample for ever, as the fidelity takes it (perception.perceive): the
    # first knot's mean is over half a cell only, and a vibration's half cell is far from its first sample
    Pv = _perceived(prob, V, target[0])
    T = [toeplitz_lower(markov(s, N)) for s in prob.sos]
    # the platform's filter states before the first knot's input, and that input: rest
    zi = [steady_state(s, REST_INPUT[j]) for j, s in enumerate(prob.sos)]
    y0 = REST_INPUT.copy()
    C = np.zeros((K + N + 4, 6))
    qp = WindowQP(6 * N, op.tolerance, op.solver)
    solves = iterations = shrinks = 0
    smallest = op.margin
    b = 0
    # the last windows' starts (b, control points, filter states, margin solved with), to go back to when a
    # window's start leaves it no motion within the limits; and the margins windows must start below
    kept: deque[tuple[int, NDArray, list[NDArray], NDArray, float]] = deque(maxlen=MAX_BACKTRACKS)
    start_margin: dict[int, float] = {}
    backtracks = 0
    while b < K:
        kc = min(r, K - b)
        rows = np.flatnonzero((t >= tau[b] - 1e-9) & ((t < tau[b + kc] - 1e-9) | (b + kc == K)))
        margin = start_margin.get(b, op.margin)
        before = C[b : b + N + 3].copy()  # what this window changes; the rest repeats its last row
        for attempt in range(MAX_SHRINKS + 1):
            warm = C[b + 3 : b + N + 3].T.ravel()
            z, it = _window(prob, qp, b, C, Pv, T, zi, y0, margin, warm, K, feed, tau)
            solves, iterations = solves + 1, iterations + it
            C[b + 3 : b + N + 3] = z.reshape(6, N).T
            C[b + N + 3 :] = C[b + N + 2]
            # the kept motion at the flight's samples, and the step after it at quarter steps: the control
            # points this window fixes for the next one (c_{b+kc-1} .. c_{b+kc+1}) all but make that step;
            # the last window has no next one (the demand ends with the flight)
            plan = tau[b + kc] + dt * np.arange(0.25, 1.0 + 1e-9, 0.25) if b + kc < K else np.empty(0)
            times = np.concatenate([t[rows], plan[plan > (t[rows[-1]] if rows.size else -np.inf)]])
            worst = w_motion = w_sent = 0.0
            crossed: PlatformDemand | None = None
            if check:
                motion, sent = _sampled(times, C, prob, t0=t[0], feed=feed), _as_sent(prob, C, t, rows, feed)
                w_motion, w_sent = _worst_of(prob, limits, motion)[0], _worst_of(prob, limits, sent)[0]
                worst, crossed = (w_motion, motion) if w_motion >= w_sent else (w_sent, sent)
            if worst <= 1.0:
                break
            if attempt == MAX_SHRINKS:
                break
            if worst > FAR:
                # so far from the linearisation that it says nothing: linearised again about the motion
                # before this window's solve, with a smaller margin
                _restore(C, b, before)
                margin *= SHRINK
            elif w_motion <= 1.0:
                # only the frames as sent cross, between the samples checked: by a little, so the margin is
                # cut by about as much, not by SHRINK
                margin *= max(SHRINK, SENT_ROOM / w_sent)
            elif attempt > 0:  # the first retry is linearised about the first try's solution, same margin
                margin *= SHRINK
            shrinks += 1
        if worst > 1.0:
            # this window's start leaves no motion within the limits: the window before is solved again
            # with a smaller margin (its kept state the cause), up to MAX_BACKTRACKS windows back in all
            if not kept or backtracks >= MAX_BACKTRACKS * MAX_BACKTRACKS:
                assert crossed is not None  # worst > 1 was measured on it
                where = _crossing(prob.platform, crossed, prob.model, limits)
                raise OptimalCueError(
                    f"the optimal cue crosses a limit on the full model ({where}, utilisation {worst:.3f}) after "
                    f"{tau[b]:.2f} s, even at margin {margin:.3f}: {ADVICE}"
                )
            b, before, zi, y0, used = kept.pop()
            _restore(C, b, before)
            start_margin[b] = used * SHRINK
            backtracks += 1
            continue
        kept.append((b, before, zi, y0, margin))
        smallest = min(smallest, margin)
        y = _outputs(prob, _knot_states(C, dt, b + 1, b + kc + 1).reshape(kc, 18))[:, 18:]
        inputs = np.concatenate([y0[None], y[:-1]], axis=0)
        zi = [_filter(s, inputs[:, j], zi[j])[1] for j, s in enumerate(prob.sos)]
        y0 = y[-1]
        b += kc
    C = C[: K + 3]
    objective, squared = _objective(prob, C, Pv[: K + 1])
    return _Segment(C, objective, solves, iterations, shrinks, smallest, qp.fallbacks, squared)


def _restore(C: NDArray, b: int, rows: NDArray) -> None:
    """Put back the control points window ``b`` started from, in place: ``rows`` (``C[b : b + N + 3]``
    then), and after them its last, which every row beyond repeats until a window solves them."""
    C[b : b + rows.shape[0]] = rows
    C[b + rows.shape[0] :] = rows[-1]


def _screened(
    qp: WindowQP,
    P: NDArray,
    q: NDArray,
    rows: NDArray,
    mid: NDArray,
    cap: NDArray,
    terminal: NDArray,
    warm: NDArray,
    elastic: str | None = None,
) -> Solved:
    """Solve with the rows that may bind: those over :data:`SCREEN` of their cap at the guess ``warm``
    (the last solution, shifted), and any row the solution then crosses, added until none does (each
    round solves again from the last solution). Rows in utilisation units: ``-cap <= rows z + mid <= cap``.
    The rest-at-the-end rows (``terminal z = 0``) are always in.

    ``elastic``: some rows may be crossed, as little as they can be (:meth:`WindowQP.solve`'s elastic
    mode, one slack a row): "crossed", the rows the guess crosses, the others held (the guess meets
    them, so the problem has a solution whatever the start); "screened", every row screened in."""
    z = warm
    value = rows @ z + mid
    active = np.isfinite(cap) & (np.abs(value) > SCREEN * cap)
    soft = active & (np.abs(value) > cap) if elastic == "crossed" else np.zeros_like(active)
    zero = np.zeros(terminal.shape[0])
    iterations = 0
    for _ in range(MAX_ROUNDS):
        if elastic == "screened":
            soft = active
        hard = active & ~soft
        A = np.concatenate([rows[soft], rows[hard], terminal], axis=0)
        lo = np.concatenate([-cap[soft] - mid[soft], -cap[hard] - mid[hard], zero])
        hi = np.concatenate([cap[soft] - mid[soft], cap[hard] - mid[hard], zero])
        res = qp.solve(P, q, A, lo, hi, z, elastic=int(soft.sum()) if elastic else None)
        iterations += res.iterations
        if res.status not in ACCEPTED or not np.all(np.isfinite(res.z)):
            return res
        value = rows @ res.z + mid
        crossed = ~active & (np.abs(value) > cap * (1.0 + 1e-6))
        if not crossed.any():
            res.iterations = iterations
            return res
        active |= crossed | (np.isfinite(cap) & (np.abs(value) > SCREEN * cap))
        z = res.z
    res.status = f"rows still crossed after {MAX_ROUNDS} rounds of screening"
    return res


def _knot_states(C: NDArray, dt: float, a: int, b: int) -> NDArray:
    """The spline's state (pose, velocity, acceleration) at knots ``a..b-1``, (b - a, 3, 6)."""
    idx = np.arange(a, b)[:, None] + np.arange(3)[None, :]  # c_{k-1}, c_k, c_{k+1}: rows k, k+1, k+2
    scale = np.array([1.0, 1.0 / dt, 1.0 / dt**2])
    return np.einsum("oi,kid->kod", KNOT_STATE * scale[:, None], C[idx])


def _terminal(N: int) -> NDArray:
    """Rest at the horizon's end, (12, 6 N): ``c_{N-1} = c_N = c_{N+1}`` for each degree of freedom."""
    out = np.zeros((2, 6, 6, N))
    for d in range(6):
        out[0, d, d, N - 3], out[0, d, d, N - 2] = 1.0, -1.0
        out[1, d, d, N - 1], out[1, d, d, N - 2] = 1.0, -1.0
    return out.reshape(12, 6 * N)


def _window(
    prob: _Problem,
    qp: WindowQP,
    b: int,
    C: NDArray,
    Pv: NDArray,
    T: list[NDArray],
    zi: list[NDArray],
    y0: NDArray,
    margin: float,
    warm: NDArray,
    end: int,
    feed: tuple[NDArray, NDArray] | None = None,
    tau: NDArray | None = None,
) -> tuple[NDArray, int]:
    """One window's QP from knot ``b``: its control points (6 N, degree-of-freedom major) and the
    solver's iterations. Every row is scaled to its limit (a utilisation), so the solver sees rows
    of one size. Knots after ``end`` (the segment's last) lie past the flight: no perceived error is
    asked of them, only the limits, the pull to neutral and rest at the horizon's end. ``feed`` (the
    segment's times and feedthrough) with the knot times ``tau``: each leg row's cap is lowered by what
    the feedthrough adds to it over the knot's cell (:func:`_allowance`)."""
    op = prob.op
    N = op.knots
    W = prob.W
    fixed = C[b : b + 3]  # c_{b-1}, c_b, c_{b+1}: the state at knot b, kept
    dt = op.knot_s
    # the knots b+1..b+N and the middles of the steps before them: their states with the variables at 0,
    # the reference (the last solution), and the linear map of the variables
    c = np.einsum("okf,fd->kod", W[:, :, :3], fixed).reshape(N, 18)
    cm = np.einsum("okf,fd->kod", prob.Wm[:, :, :3], fixed).reshape(N, 18)
    steps = np.arange(b, b + N)
    mids = np.stack(spline_at(C, dt, np.full(N, 0.5), steps), axis=1).reshape(N, 18)
    S = _knot_states(C, dt, b + 1, b + N + 1).reshape(N, 18)
    Q0, D = _linearised(prob, S)
    Qm0, Dm = _speeds_linearised(prob, mids)
    Qc = Q0 + np.einsum("krs,ks->kr", D, c - S)
    Qm = Qm0 + np.einsum("krs,ks->kr", Dm, cm - mids)
    # A[k, r, d, j] = sum_o D[k, r, o, d] M[o, k, j], as one batched product
    M = W[:, :, 3:]
    A = (D.reshape(N, 24, 3, 6).transpose(0, 1, 3, 2) @ M.transpose(1, 0, 2)[:, None]).reshape(N, 24, 6 * N)
    Mm = prob.Wm[:, :, 3:]
    Am = (Dm.reshape(N, 6, 3, 6).transpose(0, 1, 3, 2) @ Mm.transpose(1, 0, 2)[:, None]).reshape(N, 6, 6 * N)
    # cost: the perceived error, per channel over the threshold
    P = np.zeros((6 * N, 6 * N))
    q = np.zeros(6 * N)
    live = (np.arange(b + 1, b + N + 1) <= end).astype(float)  # the flight's knots; past its end none
    for j in range(6):
        s = prob.sos[j]
        free = _filter(s, np.concatenate([[y0[j]], np.zeros(N)]), zi[j])[0][1:]
        e_b = live * (Pv[b + 1 : b + N + 1, j] - free - T[j] @ Qc[:, 18 + j])
        E = live[:, None] * (T[j] @ A[:, 18 + j, :])
        w = prob.weights[j] / prob.thr[j] ** 2
        P += 2 * w * E.T @ E
        q -= 2 * w * E.T @ e_b
    # neutral: pose and velocity to home, and a little jerk; each degree's block on its own points
    weights = np.array([op.position_weight] * 3 + [op.angle_weight] * 3)
    jf, jv = prob.jerk[:, :3], prob.jerk[:, 3:]
    for d in range(6):
        sl = slice(d * N, (d + 1) * N)
        for o, wo in ((0, weights[d]), (1, op.velocity_weight)):
            P[sl, sl] += 2 * wo * M[o].T @ M[o]
            q[sl] += 2 * wo * M[o].T @ c[:, o * 6 + d]
        P[sl, sl] += 2 * op.jerk_weight * jv.T @ jv
        q[sl] += 2 * op.jerk_weight * jv.T @ (jf @ fixed[:, d])
    # constraints: legs within the margin, tilt rates unnoticed, rest at the end; rows over their limits
    quiet = np.abs(Pv[b + 1 : b + N + 1, :2] - prob.rest[:2]) < prob.thr[:2]
    tilt = np.where(quiet, margin, np.inf)
    unit = np.concatenate([prob.bounds, prob.thr[:2], prob.bounds[6:12]])
    rows = (np.concatenate([A[:, :20, :], Am], axis=1) / unit[None, :, None]).reshape(N * ROWS, 6 * N)
    mid = (np.concatenate([Qc[:, :20], Qm], axis=1) / unit).ravel()
    legs = np.full((N, 18), margin)
    legs_mid = legs[:, :6]
    if feed is not None and tau is not None:
        home = np.asarray(prob.platform.home, dtype=float)
        t_f, u_f = feed
        knot_t = tau[b + 1 : b + N + 1]
        allow = _allowance(D[:, :18], home[3:] + S[:, 3:6], t_f, u_f, knot_t - 0.5 * dt, dt)
        legs = np.maximum(margin - allow / prob.bounds, 0.0)
        legs_mid = np.maximum(
            margin - _allowance(Dm, home[3:] + mids[:, 3:6], t_f, u_f, knot_t - dt, dt) / prob.bounds[6:12], 0.0
        )
    cap = np.concatenate([legs, tilt, legs_mid], axis=1).ravel()
    # P's roll and pitch within max_tilt_deg, its yaw within max_yaw_deg, at every knot: linear in the
    # variables (no linearisation)
    angle_max = np.radians([op.max_tilt_deg, op.max_tilt_deg, op.max_yaw_deg])
    angle_rows = np.zeros((3 * N, 6 * N))
    for i, d in enumerate((3, 4, 5)):
        angle_rows[i * N : (i + 1) * N, d * N : (d + 1) * N] = M[0] / angle_max[i]
    rows = np.concatenate([rows, angle_rows])
    mid = np.concatenate([mid, *(c[:, d] / angle_max[i] for i, d in enumerate((3, 4, 5)))])
    cap = np.concatenate([cap, np.ones(3 * N)])
    P = 0.5 * (P + P.T)
    res = _screened(qp, P, q, rows, mid, cap, _terminal(N), warm)
    if res.status not in ACCEPTED:
        # a start the rows cannot reach (a fast rotation's tilt-rate rows, a margin shrunk below where the
        # kept state already is): the rows the guess crosses made elastic, crossed as little as they can be,
        # the others held (a few slacks, not one a screened row: the elastic solve is dense, and its size
        # was most of a violent flight's CPU); then, should that still fail, every screened row. The full
        # model judges what either gives.
        res = _screened(qp, P, q, rows, mid, cap, _terminal(N), warm, elastic="crossed")
        if res.status not in ACCEPTED:
            res = _screened(qp, P, q, rows, mid, cap, _terminal(N), warm, elastic="screened")
    if res.status not in ACCEPTED or not np.all(np.isfinite(res.z)):
        raise OptimalCueError(f"the optimal cue's solver ({op.solver}) failed at t = knot {b}: {res.status}")
    return res.z, res.iterations


def _allowance(D: NDArray, att: NDArray, t: NDArray, u: NDArray, starts: NDArray, dt: float) -> NDArray:
    """What the feedthrough adds to each row of a knot's linearisation, at most, over the samples of its
    cell: (N, r), ``max |D[k] x(s)|`` over the samples ``s`` of the segment (times ``t``) within
    ``[starts[k], starts[k] + dt]``, ``x`` the feedthrough ``u`` (n, 9, in P) turned into B by the knot's
    attitude ``att[k]`` (rad; P's rotation on it adds terms a thousandth the size, left to the full
    model's check). ``D``: (N, r, 18), the rows' Jacobian in the state."""
    N = starts.shape[0]
    lo = np.searchsorted(t, starts - 1e-9, "left")
    hi = np.searchsorted(t, starts + dt + 1e-9, "right")
    m = int(np.max(hi - lo, initial=0))
    if m == 0:
        return np.zeros((N, D.shape[1]))
    idx = lo[:, None] + np.arange(m)[None, :]
    valid = idx < hi[:, None]
    x = u[np.minimum(idx, t.shape[0] - 1)] * valid[:, :, None]  # (N, m, 9): u, u', u'' in P
    R = frames.matrices_from_rpy(frames.euler_trig(att))
    xb = np.einsum("kij,kmcj->kmci", R, x.reshape(N, m, 3, 3)).reshape(N, m, 9)
    return np.abs(np.einsum("krj,kmj->kmr", D[:, :, _TRANSLATION], xb)).max(axis=1)


def _objective(prob: _Problem, C: NDArray, Pv: NDArray) -> tuple[float, NDArray]:
    """The cost of the kept motion on the knot grid, with its true channels (summed over knots), and each
    channel's squared perceived error over its threshold summed over the knots, unweighed (6,)."""
    K1 = Pv.shape[0]
    dt = prob.op.knot_s
    states = _knot_states(C, dt, 0, K1)
    y = _outputs(prob, states.reshape(K1, 18))[:, 18:]
    # the platform starts at rest: its filters' state is rest's, as the windows' was
    p = np.stack([_filter(s, y[:, j], steady_state(s, REST_INPUT[j]))[0] for j, s in enumerate(prob.sos)], axis=1)
    squared = np.sum(((Pv - p) / prob.thr) ** 2, axis=0)
    err = float(np.sum(prob.weights * squared))
    op = prob.op
    w = np.array([op.position_weight] * 3 + [op.angle_weight] * 3)
    neutral = float(np.sum(w * states[:, 0] ** 2) + op.velocity_weight * np.sum(states[:, 1] ** 2))
    jerk = np.diff(C, n=3, axis=0) / dt**3
    return err + neutral + op.jerk_weight * float(np.sum(jerk**2)), squared


def _sampled(
    t: NDArray, C: NDArray, prob: _Problem, t0: float | None = None, feed: tuple[NDArray, NDArray] | None = None
) -> PlatformDemand:
    """The motion at times ``t`` (s, within the segment that starts at ``t0``, default ``t[0]``): the
    spline of control points ``C``, with its own derivatives, and with ``feed`` (the segment's times and
    feedthrough, (n, 9) in P) the feedthrough's translation added (:func:`~auditor.audit.feedthrough.in_base`;
    interpolated linearly at a time between the segment's samples)."""
    dt = prob.op.knot_s
    K = C.shape[0] - 3
    x = (t - (t[0] if t0 is None else t0)) / dt
    k = np.clip(np.floor(x + 1e-9).astype(np.int64), 0, K - 1)
    q, qd, qdd = spline_at(C, dt, x - k, k)
    home = np.asarray(prob.platform.home, dtype=float)
    p, rpy = home[:3] + q[:, :3], home[3:] + q[:, 3:]
    v, a = qd[:, :3], qdd[:, :3]
    if feed is not None:
        t_f, u_f = feed
        u = np.stack([np.interp(t, t_f, u_f[:, j]) for j in range(9)], axis=1)
        dp, dv, da = ft.in_base(u, rpy, qd[:, 3:], qdd[:, 3:])
        p, v, a = p + dp, v + dv, a + da
    return PlatformDemand(t, p, rpy, v, qd[:, 3:], a, qdd[:, 3:])


def _as_sent(
    prob: _Problem, C: NDArray, t: NDArray, rows: NDArray, feed: tuple[NDArray, NDArray] | None
) -> PlatformDemand | None:
    """The kept motion at the segment's samples ``rows`` as frames at the flight's rate are received
    (:func:`auditor.core.demand.sent_demand`, the replay's own check): differenced from the two samples
    before them (the motion kept so far, or rest at home before the segment's first sample), which only
    seed the differences. A spline checked at its samples can still pass its limits between them, where a
    backward difference looks (half a sample back): the optimal cue is for replay, so it holds both. None
    for no rows."""
    if rows.size == 0:
        return None
    lo = max(int(rows[0]) - 2, 0)
    times = t[lo : int(rows[-1]) + 1]
    motion = _sampled(times, C, prob, t0=t[0], feed=feed)
    pose = np.column_stack([motion.p_base, motion.rpy])
    pad = 2 - (int(rows[0]) - lo)  # samples before the segment's first: at rest where it starts
    if pad:
        step = t[1] - t[0] if t.shape[0] > 1 else 1.0
        times = np.concatenate([times[0] - step * np.arange(pad, 0, -1), times])
        pose = np.concatenate([np.repeat(pose[:1], pad, axis=0), pose])
    return sent_demand(times, pose).rows(slice(2, None))


def _worst_of(
    prob: _Problem, limits: dict[str, Limit], *demands: PlatformDemand | None
) -> tuple[float, PlatformDemand | None]:
    """The largest utilisation of the ``demands`` on the full model, and the demand it is in."""
    worst, crossed = 0.0, None
    for d in demands:
        if d is None or len(d) == 0:
            continue
        w = _worst_utilisation(prob.platform, d, prob.model, limits)
        if crossed is None or w > worst:
            worst, crossed = w, d
    return worst, crossed


def _crossing(platform: Platform, demand: PlatformDemand, model: str, limits: dict[str, Limit]) -> str:
    """Which limit a demand crosses worst, and where: "force, leg 3, at 177.32 s" (for a refusal's line)."""
    loads = inverse_dynamics(platform, demand, model, condition=True)
    util = lim.utilisations(lim.checked_values(platform, loads), limits)
    name, u = max(util.items(), key=lambda kv: float(np.nan_to_num(kv[1], nan=np.inf).max()))
    u = np.nan_to_num(u, nan=np.inf)
    i = np.unravel_index(int(np.argmax(u)), u.shape)
    leg = f", leg {int(i[1]) + 1}" if u.ndim == 2 else ""
    return f"{name}{leg}, at {float(demand.t_s[i[0]]):.2f} s"


def _worst_utilisation(platform: Platform, demand: PlatformDemand, model: str, limits: dict[str, Limit]) -> float:
    """The largest utilisation of any limit, leg and sample on the full model (the audit's own checks)."""
    from auditor.core.chunks import map_chunks

    def chunk(sl: slice) -> dict:
        loads = inverse_dynamics(platform, demand.rows(sl), model, condition=True)
        util = lim.utilisations(lim.checked_values(platform, loads), limits)
        worst = np.max([u if u.ndim == 1 else u.max(axis=1) for u in util.values()], axis=0)
        return {"worst": worst}

    worst = map_chunks(chunk, len(demand))["worst"]
    return float(np.max(worst)) if np.all(np.isfinite(worst)) else math.inf


def _result(flight: FlightSeries, parts: list[PlatformDemand], platform: Platform) -> CueResult:
    """The segments' demands joined into one :class:`CueResult`: the translation is the cueing point's
    displacement from its home position, the rotation P's Euler angles from home, no tilt channel."""
    names = ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc")
    joined = {k: np.concatenate([getattr(p, k) for p in parts], axis=0) for k in names}
    demand = PlatformDemand(np.asarray(flight.t_s), **joined)
    home = np.asarray(platform.home, dtype=float)
    cg = np.asarray(platform.payload.cg, dtype=float)
    c_home = point_in_base(home, cg)
    poses = np.concatenate([demand.p_base, demand.rpy], axis=1)
    c_now = _points(poses, cg)
    return CueResult(
        demand=demand,
        events=(),
        translation=c_now - c_home,
        tilt=np.zeros((len(demand), 3)),
        rotation=demand.rpy - home[3:],
        mode="optimal",
        segments=tuple(flight.segments) if len(flight.segments) > 1 else (),
    )


def _points(poses: NDArray, c: NDArray) -> NDArray:
    """``p + R(rpy) c`` per pose (n, 6): where the point c of P is, in B."""
    (rc,) = frames.rotate(frames.euler_trig(poses[:, 3:]), np.broadcast_to(c, (poses.shape[0], 3)))
    return poses[:, :3] + rc
