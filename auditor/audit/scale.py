"""The largest cue scale at which a flight passes.

Leg lengths and forces are not linear in the cue scale k (the geometry is
not linear, the limiters bend the cue, gravity does not scale), so the
search runs the pipeline at every trial k. It brackets the crossing of the
worst utilisation through 1 between a passing and a failing scale, placing
each trial by false position (Illinois variant) rather than bisecting,
until the two are 1% apart; then it checks the definition directly: the
answer k passes and 1.01 k fails (unless k = 1). If 1.01 k passes after
all (the margin is not monotonic in k), the search goes on above it.

:func:`suggest_scale` runs it for the audit: the overall scale, then each
channel alone, each search on the samples that can bind (the model runs on
ever fewer samples as the trials close in) and verified on all of them.
"""

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from auditor.audit.evaluator import Evaluator, Margins
from auditor.audit.limits import worst_utilisation
from auditor.audit.result import SuggestedScale

__all__ = [
    "FRACTION_FROM_FULL",
    "FRACTION_FROM_TRIAL",
    "MAX_GUESSES",
    "TOLERANCE",
    "candidates",
    "search_scale",
    "suggest_scale",
]

TOLERANCE = 0.01

#: Candidates from the full-cue run, where the limiters reorder samples most.
FRACTION_FROM_FULL = 0.25
#: Candidates from a trial run, whose neighbours in the bracket are close in scale.
FRACTION_FROM_TRIAL = 0.5
#: Search rounds on candidate samples before searching on all of them.
MAX_GUESSES = 3


class _Memo:
    """``worst(k)`` called at most once per k (the search revisits the bracket's ends)."""

    def __init__(self, worst: Callable[[float], float], known: dict[float, float]):
        self.worst = worst
        self.points = dict(known)

    def __call__(self, k: float) -> float:
        if k not in self.points:
            self.points[k] = self.worst(k)
        return self.points[k]


def search_scale(
    worst: Callable[[float], float],
    w_full: float,
    w_zero: float,
    tolerance: float = TOLERANCE,
    max_runs: int = 60,
    k_full: float = 1.0,
) -> float | None:
    """Largest k in (0, 1] with ``worst(k) <= 1``, guided by the margin.

    Like :func:`largest_passing_scale`, but ``worst(k)`` returns the worst
    utilisation (not only pass/fail), so each trial k is placed where the
    line through the bracket's ends crosses 1 (regula falsi), just below it,
    and the next trial just above closes the bracket: a few runs instead of a
    bisection's dozen. Safeguards keep every trial inside the bracket.

    Parameters
    ----------
    worst : callable
        ``worst(k) -> float``, the largest utilisation at scale k.
    w_full, w_zero : float
        ``worst(k_full)`` and the utilisation with no cue at all (k -> 0),
        known to the caller.
    tolerance : float
        The result k passes and ``(1 + tolerance) k`` fails, unless k = 1.
    max_runs : int
        Give up (return the best passing k found, which may be less tight)
        after this many calls; never reached on well-behaved margins.
    k_full : float
        Where ``w_full`` was measured: 1, or a smaller scale already known to
        fail (``w_full > 1``), which then bounds the search from above.

    Returns
    -------
    k : float or None
        None when even k -> 0 fails (``w_zero > 1``).
    """
    if w_full <= 1.0:
        return 1.0
    if w_zero > 1.0:
        return None
    at = _Memo(worst, {0.0: w_zero, k_full: w_full})
    points = at.points
    lo, hi = 0.0, k_full
    # Illinois variant of false position: when one end of the bracket has
    # stayed put twice, its margin is halved towards 1 so the line moves.
    weight_lo = weight_hi = 1.0
    last = None
    for _ in range(max_runs):
        if lo > 0 and hi <= lo * (1 + tolerance):
            up = lo * (1 + tolerance)
            if up >= 1.0 or at(up) > 1.0:
                return lo
            lo = up  # the margin is not monotonic here: search on above it
            hi = min(k for k, w in points.items() if k > lo and w > 1.0)
            weight_lo = weight_hi = 1.0
            continue
        w_lo = 1.0 + weight_lo * (points[lo] - 1.0)
        w_hi = 1.0 + weight_hi * (points[hi] - 1.0)
        k_line = lo + (1.0 - w_lo) * (hi - lo) / (w_hi - w_lo) if w_hi > w_lo else 0.5 * (lo + hi)
        if lo > 0 and k_line <= lo * (1 + tolerance):
            k = lo * (1 + tolerance)  # the crossing is within tolerance: test the top of it
        else:
            k = k_line * (1 - tolerance / 2)  # just below the crossing
        # keep each trial off the bracket's ends, where false position stalls;
        # above a passing end, one tolerance step is far enough (a step of 2%
        # of a wide bracket would overshoot a crossing just above it)
        span = hi - lo
        low_step = 0.02 * span if lo == 0 else min(0.02 * span, tolerance * lo)
        k = min(max(k, lo + low_step), hi - 0.02 * span)
        side = "lo" if at(k) <= 1.0 else "hi"
        if side == "lo":
            lo, weight_lo = k, 1.0
            weight_hi = weight_hi / 2 if last == "lo" else 1.0
        else:
            hi, weight_hi = k, 1.0
            weight_lo = weight_lo / 2 if last == "hi" else 1.0
        last = side
    return lo if lo > 0 else None


def candidates(excess: NDArray, fraction: float) -> NDArray:
    """Samples that can bind at cue scales near the one ``excess`` came from.

    ``excess`` is each sample's worst utilisation above its limit's home
    value (:class:`~auditor.audit.evaluator.Margins`). A sample whose excess
    is under ``fraction`` of the largest can become the worst one only if the
    scale changes the motion's shape a great deal, so the search runs the
    model on the others only. Every answer is verified on all samples
    (adding any that fail), so a wrong guess costs time, never correctness.

    Returns
    -------
    ndarray of int
        Indices into ``excess``.
    """
    top = float(np.max(excess))
    if not top > 0:
        return np.arange(excess.shape[0])
    return np.flatnonzero(excess >= fraction * top)


#: The cue scales of one search at its parameter k: (translational, rotational).
Pair = Callable[[float], tuple[float, float]]


class _Round:
    """One round of :func:`_largest_scale`: ``worst(k)`` on a narrowing set of samples.

    Each trial runs the model on ``samples``, then narrows them to those
    that can bind near that trial's scale (:func:`candidates`), always
    keeping ``pinned`` (samples seen to fail).
    """

    def __init__(self, ev: Evaluator, pair: Pair, samples: NDArray, pinned: NDArray):
        self.ev, self.pair, self.pinned = ev, pair, pinned
        self.samples = np.union1d(samples, pinned)

    def __call__(self, k: float) -> float:
        trial = self.ev.worst(*self.pair(k), samples=self.samples)
        keep = self.samples[candidates(trial.excess, FRACTION_FROM_TRIAL)]
        self.samples = np.union1d(keep, self.pinned)
        return trial.worst


def _largest_scale(ev: Evaluator, pair: Pair, w_full: float, w_zero: float | None, start: NDArray) -> float | None:
    """Guided search on the candidate samples, verified on all of them.

    After each trial the candidates are narrowed to the samples that can
    bind near that trial's scale (:func:`candidates`): the trials close in
    on the crossing, so the model runs on ever fewer samples. A verification
    that fails tells three things, all used by the next round: the scale
    fails on the whole flight (the new top of the bracket), which samples
    fail (never narrowed away again, so each round holds more of them), and
    which bind there (the new candidates). After :data:`MAX_GUESSES` missed
    rounds the search runs on every sample, which its verification cannot
    contradict.
    """
    pinned = np.zeros(0, dtype=np.int64)
    every = np.arange(len(ev.flight))
    cand = start
    k_top, w_top = 1.0, w_full
    for guess in range(MAX_GUESSES + 1):
        if guess == MAX_GUESSES:
            cand = pinned = every
        worst = _Memo(_Round(ev, pair, cand, pinned), {})
        w0 = w_zero if w_zero is not None else worst(0.0)
        k = search_scale(worst, w_top, w0, k_full=k_top)
        if k is None or k == 1.0:
            return k
        trial = ev.worst(*pair(k))
        if trial.worst <= 1.0:
            return k
        # The guess missed these samples: search again with them, below k,
        # which is now known to fail on the whole flight, on the samples
        # that bind there.
        pinned = np.union1d(pinned, trial.failing)
        k_top, w_top = k, trial.worst
        cand = candidates(trial.excess, FRACTION_FROM_FULL)
    raise AssertionError("unreachable: the last round searches every sample")


def _both(k: float) -> tuple[float, float]:
    return (k, k)


def _translation(k: float) -> tuple[float, float]:
    return (k, 1.0)


def _rotation(k: float) -> tuple[float, float]:
    return (1.0, k)


def suggest_scale(ev: Evaluator, base_scale: float, main_margins: Margins | None) -> SuggestedScale:
    """Overall, translational-only and rotational-only scales (see module doc).

    Scales are absolute: a value to pass to ``--scale``, whatever
    ``base_scale`` this run used (``main_margins``, that run's
    :meth:`Evaluator.margins_of`, used when ``base_scale`` is 1).
    """
    notes = []
    runs0 = ev.runs
    home_values = ev.home_values
    w_home = worst_utilisation(home_values, ev.limits)
    if w_home > 1.0:
        worst = max(home_values, key=lambda k: ev.limits[k].utilisation(float(np.max(home_values[k]))))
        notes.append(
            f"no cue scale passes: the platform exceeds its {worst} limit at home, with no motion "
            f"({float(np.max(home_values[worst])):.4g} against {ev.limits[worst].value:.4g})"
        )
        return SuggestedScale(None, None, None, 0, tuple(notes))
    if base_scale == 1.0 and main_margins is not None:
        w_full, excess_1 = float(main_margins.utilisation.max()), main_margins.excess
    else:
        at_1 = ev.worst(1.0, 1.0)
        w_full, excess_1 = at_1.worst, at_1.excess
    cand = candidates(excess_1, FRACTION_FROM_FULL)
    overall = _largest_scale(ev, _both, w_full, w_home, cand)
    if overall is None:
        notes.append("no cue scale passes")
    trans = rot = None
    if overall is not None and overall < 1.0:
        trans = _largest_scale(ev, _translation, w_full, None, cand)
        rot = _largest_scale(ev, _rotation, w_full, None, cand)
        if trans is None:
            notes.append("scaling the specific-force (translational and tilt) cues alone cannot pass")
        if rot is None:
            notes.append("scaling the body-rate (rotational) cues alone cannot pass")
    return SuggestedScale(overall, trans, rot, ev.runs - runs0, tuple(notes))
