"""The smooth limiter and cueing events (where a cue was clipped)."""

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.runs import intervals, run_maxima

#: Bend every sample once at least one in this many is beyond the knee: fewer, and the bend is made on
#: those alone (a gather and a scatter cost more than the bend of the others).
BEND_ALL_FROM = 4


def soft_limit(
    x: ArrayLike, limit: float | ArrayLike, linear_fraction: float
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Smooth limiter: linear up to a knee, then a tanh bend to ``limit``.

    ``y = x`` for ``|x| <= k``, ``k = linear_fraction * limit``; above,
    ``y = sign(x) (k + m tanh((|x| - k) / m))`` with ``m = limit - k``, so
    ``|y| < limit`` and ``y`` has continuous first and second derivatives.

    Parameters
    ----------
    x : ndarray, shape (n,) or (n, k)
        Values in any unit.
    limit : float or ndarray, shape (k,)
        Limit per column, same unit, > 0 (``inf`` for none).
    linear_fraction : float
        In (0, 1).

    Returns
    -------
    y, dy, d2y : ndarray, same shape as ``x``
        The limited value and its first and second derivatives w.r.t. ``x``
        (for the chain rule on a trajectory).
    active : ndarray of bool, same shape as ``x``
        Where the limiter is beyond its linear part.
    """
    x = np.asarray(x, dtype=float)
    y, active, bend = _limited(x, limit, linear_fraction)
    dy, d2y = np.ones(x.shape), np.zeros(x.shape)
    if bend is not None:
        s, th, ma = bend()
        sech2 = 1.0 - th * th
        dy[active] = sech2
        d2y[active] = -2.0 * s * th * sech2 / ma
    return y, dy, d2y, active


def soft_limited(x: ArrayLike, limit: float | ArrayLike, linear_fraction: float) -> tuple[NDArray, NDArray]:
    """:func:`soft_limit`'s ``y`` and ``active`` alone (the same bits), for a caller that needs no
    derivatives: the washout's specific force, body rates and tilt command, whose rates come from
    their filters (a fifth of a one-hour washout's time went to derivatives it threw away)."""
    y, active, _ = _limited(np.asarray(x, dtype=float), limit, linear_fraction)
    return y, active


def _limited(
    x: NDArray, limit: float | ArrayLike, linear_fraction: float
) -> tuple[NDArray, NDArray, Callable[[], tuple[NDArray, NDArray, NDArray]] | None]:
    """The limited value, where the limiter is active, and a function that gives, at the active
    samples, ``sign(x)``, the tanh and the bend's width ``m`` (None when it is active nowhere):
    called only by :func:`soft_limit`, so a caller with no derivatives makes none of their gathers."""
    limit = np.broadcast_to(np.asarray(limit, dtype=float), x.shape[1:] if x.ndim > 1 else ())
    k = linear_fraction * limit
    ax = np.abs(x)
    active = ax > k
    count = int(np.count_nonzero(active))
    if not count:
        return x.copy(), active, None
    with np.errstate(invalid="ignore"):  # an infinite limit's m is inf - inf, on no active sample
        m = limit - k
        if count * BEND_ALL_FROM < active.size:
            # few samples beyond the knee (a cue that mostly passes): the bend on those alone
            y = x.copy()
            ka = np.broadcast_to(k, x.shape)[active]
            ma = np.broadcast_to(m, x.shape)[active]
            s = np.sign(x[active])
            th = np.tanh((ax[active] - ka) / ma)
            y[active] = s * (ka + ma * th)
            return y, active, lambda: (s, th, ma)
        # many: the bend on every sample, kept where active (no gathers; numpy's elementwise results do
        # not depend on an element's place in its array, so the same bits as the branch above)
        s_all = np.sign(x)
        th_all = np.tanh((ax - k) / m)
        y = np.where(active, s_all * (k + m * th_all), x)
    return y, active, lambda: (s_all[active], th_all[active], np.broadcast_to(m, x.shape)[active])


@dataclass(frozen=True)
class CueEvent:
    """An interval during which a cue was clipped.

    Attributes
    ----------
    kind : str
        ``"limiter"`` (a smooth limiter beyond its linear part),
        ``"tilt_rate"`` (tilt-rate limit active) or ``"tilt_angle"``
        (tilt-angle limit active).
    channel : str
        What was limited: ``specific_force_x|y|z``, ``body_rate_p|q|r``,
        ``tilt_roll|pitch``, ``attitude_roll|pitch|yaw``.
    t_start, t_end : float
        First and last sample time of the interval, s.
    peak : float
        Largest magnitude of the unlimited quantity in the interval, SI
        (m/s^2, rad/s or rad).
    limit : float
        The limit it was held to, same unit.
    """

    kind: str
    channel: str
    t_start: float
    t_end: float
    peak: float
    limit: float

    def to_dict(self) -> dict:
        """Plain dict for JSON reports."""
        return {
            "kind": self.kind,
            "channel": self.channel,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "peak": self.peak,
            "limit": self.limit,
        }


def events_from_mask(
    kind: str,
    channel: str,
    t_s: ArrayLike,
    mask: NDArray,
    value: ArrayLike,
    limit: float,
    breaks: Sequence[int] | NDArray | None = None,
) -> list[CueEvent]:
    """One :class:`CueEvent` per run of True in ``mask`` (none spans a break).

    Parameters
    ----------
    kind, channel : str
    t_s : ndarray, shape (n,)
    mask : ndarray of bool, shape (n,)
    value : ndarray, shape (n,)
        The unlimited quantity whose peak magnitude is reported.
    limit : float
    breaks : array_like of int, optional
        First samples of segments after gaps: a run ends before each
        (:func:`auditor.core.runs.intervals`).
    """
    runs = intervals(mask, breaks)
    if runs.shape[0] == 0:
        return []
    a = np.abs(np.asarray(value, dtype=float))
    peaks = run_maxima(a, runs)
    t = np.asarray(t_s, dtype=float)
    limit = float(limit)
    return [
        CueEvent(kind, channel, t0, t1, peak, limit)
        for t0, t1, peak in zip(t[runs[:, 0]].tolist(), t[runs[:, 1] - 1].tolist(), peaks.tolist())
    ]


class EventLog:
    """Collects :class:`CueEvent` s as the washout finds them.

    ``EventLog(enabled=False)`` collects nothing, for runs that only need
    the demand (the suggested-scale search): building one object per
    clipped interval costs more than the limiting itself. ``breaks``: the
    first sample of each segment after a gap, where every event ends.
    """

    def __init__(self, enabled: bool = True, breaks: Sequence[int] | NDArray | None = None) -> None:
        self.enabled = enabled
        self.breaks = breaks
        self.events: list[CueEvent] = []

    def add(self, kind: str, channel: str, t_s: ArrayLike, mask: NDArray, value: ArrayLike, limit: float) -> None:
        """Add one event per run of True in ``mask`` (see :func:`events_from_mask`)."""
        if self.enabled:
            self.events += events_from_mask(kind, channel, t_s, mask, value, limit, self.breaks)
