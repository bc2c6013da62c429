"""Which cue channel drives a violation.

The classical washout builds the platform pose from three channels
(docs/cueing.md, :class:`cueing.CueResult`): the translational channel moves the
cueing point, tilt coordination and the rotational channel add Euler
angles. For each violation we take its peak sample and ask, channel by
channel, how much smaller the checked quantity (the leg's excursion, speed,
force, ...) would be *without* that channel, the other two unchanged:

    share_c = max(q_all - q_without_c, 0) / sum over channels of the same

The channel with the largest share drives the violation. Channel
velocities and accelerations are taken by differences of the channel's
pose (second order, over the five samples around the peak, all inside the
peak's segment, never across a gap in the data): the attribution needs
only their sizes, not round-off accuracy. A violation
that no channel makes worse (say, a force limit already exceeded at home)
is attributed to none.
"""

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.audit.limits import checked_values
from auditor.audit.result import Channel, Violation
from auditor.platform import Platform, PlatformDemand, demand_about_point, inverse_dynamics, inverse_kinematics
from cueing import CueResult

#: The cue channels, in the report's order of ``channel_shares``.
CHANNELS = tuple(Channel)

ATTRIBUTION_ROWS = 8192
"""Violations whose model is evaluated at once (the rows are independent: any size gives the same
values); bounds the attribution's memory on a flight with very many violations."""

#: The cue channels at given samples: ``channels_at(idx)`` -> each channel there, ``idx.shape + (3,)``.
ChannelsAt = Callable[[NDArray], dict[Channel, NDArray]]


def attribute(
    platform: Platform,
    cue: CueResult,
    model: str,
    violations: Sequence[Violation],
    window: int = 2,
    certify_below: float | None = None,
    compiled: bool = False,
) -> list[Violation]:
    """Return the violations with ``channel`` and ``channel_shares`` filled in.

    Parameters
    ----------
    platform : Platform
        The platform the violations are of.
    cue : cueing.CueResult
        Its ``translation`` (n, 3, m, B), ``tilt`` and ``rotation`` (n, 3,
        rad) contributions, ``demand.t_s`` and ``segments``: the differences
        stay inside the peak's segment; a violation in a segment shorter
        than ``2 * window + 1`` samples is left unattributed.
    model : str
        The dynamic model, "paper" or "exact".
    violations : list of Violation
        The audit's violations, each with its ``t_peak`` (s), ``limit`` and ``leg``.
    window : int
        Samples either side of the peak used for the differences.
    certify_below : float, optional
        Condition numbers certified against this singularity limit rather
        than computed exactly (see :func:`~auditor.platform.inverse_dynamics`),
        enough when no violation is a singularity one; None computes them.
    compiled : bool
        Evaluate the model with its compiled kernels (the same numbers to
        1e-12, :func:`~auditor.platform.inverse_dynamics`), as the audit of a
        long flight does.

    Returns
    -------
    list of Violation
        The same violations in the same order; ``channel`` the one with the
        largest share, None where no channel makes the quantity worse.
    """
    channels = {c: np.asarray(getattr(cue, c)) for c in CHANNELS}
    return attribute_at(
        platform,
        np.asarray(cue.demand.t_s),
        getattr(cue, "segments", ()),
        lambda idx: {c: a[idx] for c, a in channels.items()},
        model,
        violations,
        window,
        certify_below,
        compiled,
    )


def attribute_at(
    platform: Platform,
    t_s: ArrayLike,
    segments: Sequence[tuple[int, int]],
    channels_at: ChannelsAt,
    model: str,
    violations: Sequence[Violation],
    window: int = 2,
    certify_below: float | None = None,
    compiled: bool = False,
) -> list[Violation]:
    """:func:`attribute` with the cue's channels given only where they are
    needed: ``channels_at(idx)``, for an int array ``idx`` of samples of
    any shape, returns each channel (:data:`CHANNELS`) at them, shape
    ``idx.shape + (3,)`` (a long flight's cue is cued again there,
    :meth:`~auditor.audit.evaluator.Evaluator.channels_at`). ``t_s`` is the
    flight's time, ``segments`` its segments (empty: one). ``compiled``: the
    model's compiled kernels (:func:`~auditor.platform.inverse_dynamics`), as
    the audit of a long flight runs them."""
    if not violations:
        return []
    t = np.asarray(t_s)
    n = t.shape[0]
    if n < 2 * window + 1:
        return list(violations)
    peaks = np.searchsorted(t, [v.t_peak for v in violations]).clip(0, n - 1)
    # Windows of 2*window+1 samples around each peak, kept inside the peak's segment: no
    # difference is taken across a gap in the data; a shorter segment is left unattributed.
    fits, idx, centre = windows(t, segments, peaks, window)
    row = np.full(len(violations), -1)
    row[fits] = np.arange(fits.size)

    # The model's values at every window centre, with each channel removed in turn, reduced at
    # once to the one value each violation compares (its limit, its leg): the checked values of
    # all the windows at once would cost about a kB per violation (a long flight has 10^5).
    picked = {removed: np.full(fits.size, np.nan) for removed in (None, *CHANNELS)}
    if fits.size:
        parts = channels_at(idx)
        limit = np.array([violations[i].limit for i in fits.tolist()], dtype=object)
        leg = np.array([-1 if violations[i].leg is None else violations[i].leg - 1 for i in fits.tolist()])
        for a in range(0, fits.size, ATTRIBUTION_ROWS):
            sl = slice(a, a + ATTRIBUTION_ROWS)
            mine = {c: p[sl] for c, p in parts.items()}
            for removed in picked:
                d = _demand_without(platform, t[idx[sl]], mine, removed, centre[sl])
                loads = inverse_dynamics(platform, d, model, certify_below=certify_below, compiled=compiled)
                values = checked_values(platform, loads)
                picked[removed][sl] = _picks(values, limit[sl], leg[sl])
    out = []
    full_of = picked[None].tolist()
    without = [picked[c].tolist() for c in CHANNELS]
    for j, v in zip(row.tolist(), violations):
        if j < 0:
            out.append(_blamed(v, None, {}))
            continue
        full = full_of[j]
        red = {c: max(full - w[j], 0.0) for c, w in zip(CHANNELS, without)}
        total = sum(red.values())
        if not math.isfinite(full) or total <= 0 or not math.isfinite(total):
            out.append(_blamed(v, None, {}))
            continue
        shares = {c: round(red[c] / total, 4) for c in CHANNELS}
        out.append(_blamed(v, max(red, key=red.__getitem__), shares))
    return out


def _blamed(v: Violation, channel: Channel | None, shares: dict[Channel, float]) -> Violation:
    """``v`` with its channel and shares: ``dataclasses.replace`` without its per-call field
    introspection (a long flight has 10^4-10^5 violations)."""
    return Violation(v.limit, v.leg, v.t_start, v.t_end, v.t_peak, v.peak, v.limit_value, channel, shares)


def windows(
    t_s: ArrayLike, segments: Sequence[tuple[int, int]], samples: ArrayLike, window: int = 2
) -> tuple[NDArray, NDArray, NDArray]:
    """The ``2 * window + 1`` samples around each of ``samples``, inside its segment.

    Returns ``(fits, idx, centre)``: which of ``samples`` have a window (their segment is long
    enough), the windows' sample indices (len(fits), width) and where each sample lies in its.
    """
    n, width = np.asarray(t_s).shape[0], 2 * window + 1
    samples = np.asarray(samples, dtype=np.int64)
    seg = np.asarray(segments or ((0, n),), dtype=np.int64)
    k = np.searchsorted(seg[:, 0], samples, "right") - 1
    lo, hi = seg[k, 0], seg[k, 1]
    fits = np.flatnonzero(hi - lo >= width)
    start = np.clip(samples[fits] - window, lo[fits], hi[fits] - width)
    return fits, start[:, None] + np.arange(width), samples[fits] - start


class SharedChannels:
    """``channels_at`` for the attribution and for other samples known beforehand (``extra``,
    an index array) with one call: a long flight's channels are cued again for each call, and
    this makes it one. The first call fetches ``extra`` too; a later call for exactly
    ``extra`` is answered from it."""

    def __init__(self, channels_at: ChannelsAt, extra: NDArray) -> None:
        self.channels_at = channels_at
        self.extra = np.asarray(extra, dtype=np.int64)
        self._extra_part: dict[Channel, NDArray] | None = None

    def __call__(self, idx: ArrayLike) -> dict[Channel, NDArray]:
        idx = np.asarray(idx, dtype=np.int64)
        if self._extra_part is not None and idx.shape == self.extra.shape and np.array_equal(idx, self.extra):
            return self._extra_part
        both = self.channels_at(np.concatenate([idx.ravel(), self.extra.ravel()]))
        m = idx.size
        self._extra_part = {c: a[m:].reshape(self.extra.shape + (3,)) for c, a in both.items()}
        return {c: a[:m].reshape(idx.shape + (3,)) for c, a in both.items()}


def leg_lengths_at(
    platform: Platform,
    t_s: ArrayLike,
    segments: Sequence[tuple[int, int]],
    channels_at: ChannelsAt,
    samples: ArrayLike,
    window: int = 2,
) -> NDArray:
    """Every leg's length (m), shape (m, 6), at the flight samples ``samples``, from the cue
    channels there (``channels_at`` as in :func:`attribute_at`): the pose the audit checked,
    built as the attribution builds it. NaN for a sample in a segment too short for its window."""
    t = np.asarray(t_s)
    out = np.full((np.size(samples), 6), np.nan)
    fits, idx, centre = windows(t, segments, samples, window)
    if fits.size:
        d = _demand_without(platform, t[idx], channels_at(idx), None, centre)
        out[fits] = inverse_kinematics(platform, d).length
    return out


def _picks(values: dict, limit: NDArray, leg: NDArray) -> NDArray:
    """Row ``j``'s value of limit ``limit[j]``, at leg ``leg[j]`` (-1: a limit of the whole platform)."""
    out = np.full(limit.shape[0], np.nan)
    rows = np.arange(limit.shape[0])
    for name in set(limit.tolist()):
        arr = values[name]
        m = limit == name
        per_leg = m & (leg >= 0)
        whole = m & (leg < 0)
        if per_leg.any():
            out[per_leg] = arr[rows[per_leg], leg[per_leg]]
        if whole.any():
            out[whole] = arr[rows[whole]]
    return out


def _demand_without(
    platform: Platform, t_w: NDArray, parts: dict[Channel, NDArray], removed: Channel | None, centre: NDArray
) -> PlatformDemand:
    """The demand at the window centres with one channel removed; ``t_w``
    (m, w) the windows' times, ``parts`` each channel there (m, w, 3)."""
    c = np.asarray(platform.payload.cg)
    home = np.asarray(platform.home)
    c_home = platform.point_at_home(c)
    shape = t_w.shape + (3,)
    pos = c_home + (np.zeros(shape) if removed == Channel.TRANSLATION else parts[Channel.TRANSLATION])
    rpy = home[3:] + sum(parts[k] for k in (Channel.TILT, Channel.ROTATION) if k != removed)
    dt = t_w[:, 1:2, None] - t_w[:, 0:1, None]  # the time base is uniform
    rate = [np.gradient(x, axis=1, edge_order=2) / dt for x in (pos, rpy)]
    acc = [np.gradient(x, axis=1, edge_order=2) / dt for x in rate]
    rows = np.arange(t_w.shape[0])

    def at(x: NDArray) -> NDArray:
        return x[rows, centre]

    # One sample per violation; the times only need to increase.
    point = PlatformDemand(rows.astype(float), at(pos), at(rpy), at(rate[0]), at(rate[1]), at(acc[0]), at(acc[1]))
    return demand_about_point(point, c)
