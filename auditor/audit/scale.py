"""The largest cue scale at which a flight passes, in a bounded number of runs.

Leg lengths and forces are not linear in the cue scale k (the geometry is
not linear, the limiters bend the cue, gravity does not scale), so the
search runs the pipeline at every trial k. A *run* is one cue of the whole
flight at that trial's scales (every segment; the filters have memory),
with the demand made and the model run only on the candidate samples that
can bind (:func:`candidates`). A candidate that fails decides that k fails;
when they all pass, k passes on them, provisionally. The search's answer
is then verified by one run on every sample; if a sample outside the
candidates fails there, the search runs again as it did before (every
provisional pass decided on the whole flight, :class:`_Runs`), so the
answer is always decided on the whole flight. Runs are what ``auditor
check --profile`` (with the samples each cued and evaluated) and the
report's ``evaluations`` count. Each search takes at most :data:`MAX_RUNS`
runs, whatever the flight (:func:`search_scale` states the bound and proves
it), plus the verification, plus a second search only when the
verification fails.

The answer k passes and ``(1 + TOLERANCE) k`` fails, unless k = 1; both
runs are among those counted. Trials lie on the grid ``k_j = (1 +
TOLERANCE) ** -j``, j = 0 .. :data:`GRID`, so that two neighbours are the
answer and its check. The search goes no lower than the grid's floor
:data:`K_MIN`: a flight that fails at ``(1 + TOLERANCE) K_MIN`` (about
3.8e-5), the lowest scale run, is reported as having no passing scale,
with a note saying so; a one-channel search stops at 0.0062
(:data:`CHANNEL_GRID`).

:func:`suggest_scale` runs it for the audit: the overall scale, then each
channel alone.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from auditor.audit.evaluator import FIDELITY, Evaluator, Margins
from auditor.audit.fidelity import platform_part
from auditor.audit.limits import worst_utilisation
from auditor.audit.result import ScaleStatus, SuggestedScale
from auditor.core import indexsets
from auditor.core.chunks import Rows

__all__ = [
    "CHANNEL_GRID",
    "FRACTION_FROM_FULL",
    "FRACTION_FROM_TRIAL",
    "GRID",
    "K_MIN",
    "MAX_RUNS",
    "TOLERANCE",
    "Search",
    "candidates",
    "search_scale",
    "suggest_scale",
]

TOLERANCE = 0.01
#: Pipeline runs one search may take (each of overall, translational, rotational).
MAX_RUNS = 12
#: Grid points below k = 1: ``2 ** 10``, so bisection closes the grid in 10 runs.
#: (A floor of 1.01 ** -512, 0.0061, was too high: an aggressive multirotor
#: flight on the embedded platform needs 0.0056.)
GRID = 1024
#: The grid's floor, ``(1 + TOLERANCE) ** -GRID``, about 3.8e-5: never run
#: itself, the lowest scale run is one grid step above it.
K_MIN = (1.0 + TOLERANCE) ** -GRID
#: The grid of a one-channel search, whose first run (at k = 0) leaves 11:
#: ``2 ** 9`` steps, floor about 0.0061, keep two runs for false position.
CHANNEL_GRID = 512

#: Candidates from the full-cue run, where the limiters reorder samples most.
FRACTION_FROM_FULL = 0.25
#: Candidates from a trial run, whose neighbours in the bracket are close in scale.
FRACTION_FROM_TRIAL = 0.5


@dataclass(frozen=True)
class Search:
    """What :func:`search_scale` found.

    Attributes
    ----------
    k : float or None
        The answer: passes, and ``(1 + tolerance) k`` fails unless k = 1.
    runs : int
        Calls of ``worst`` it took (pipeline runs).
    floor : bool
        True when k is None because the lowest scale searched,
        ``(1 + TOLERANCE) * K_MIN``, fails while the flight passes with no
        cue (``w_zero <= 1``); False when even no cue fails.
    platform_input : ndarray, shape (n, 6), optional
        The platform's perception channels at k
        (:func:`~auditor.audit.fidelity.platform_input`), from the run that
        verified k, when the search was asked to keep them; None otherwise.
    """

    k: float | None
    runs: int
    floor: bool = False
    platform_input: NDArray | None = field(default=None, compare=False, repr=False)


def _grid_k(j: int, tolerance: float) -> float:
    return 1.0 if j == 0 else (1.0 + tolerance) ** -j


def _false_position(f: tuple[float, float], p: tuple[float, float], tolerance: float) -> float:
    """Grid index (real) where the line through (k, w) at the failing end ``f``
    and the passing end ``p`` crosses w = 1, the line drawn in k: speed-like
    utilisations are proportional to the cue."""
    (kf, wf), (kp, wp) = f, p
    k = kp + (1.0 - wp) * (kf - kp) / (wf - wp) if wf > wp else 0.5 * (kf + kp)
    return -math.log(max(k, 1e-300)) / math.log1p(tolerance)


def _shrink(w_new: float, w_old: float) -> float:
    """Anderson-Bjorck's factor for the end that stayed while the other moved
    from ``w_old`` to ``w_new``: by how much the moving end's margin to 1
    shrank (a flat margin barely shrinks, so the stale end weighs less at
    once), or a half when that is no smaller."""
    m = 1.0 - (w_new - 1.0) / (w_old - 1.0) if w_old != 1.0 else 0.0
    return m if m > 0.0 else 0.5


def search_scale(
    worst: Callable[[float], float],
    w_full: float,
    w_zero: float | None,
    tolerance: float = TOLERANCE,
    max_runs: int = MAX_RUNS,
    grid: int = GRID,
) -> Search:
    """Largest k in (0, 1] with ``worst(k) <= 1``, in at most ``max_runs`` calls.

    Each call is one pipeline run (module doc) and tells the worst
    utilisation at k: a value <= 1 means k passes on the whole flight.

    The search keeps a bracket of grid indices ``f < p`` on ``k_j = (1 +
    tolerance) ** -j``: ``k_f`` fails (f = 0 is k = 1, failing by
    ``w_full``) and ``k_p`` passes, or p = ``grid``, the floor, never run.
    It ends when p = f + 1. Then, unless p is the floor, ``k_p`` passes and
    ``k_f = (1 + tolerance) k_p`` fails: the definition, whether or not the
    margin is monotonic (a non-monotonic margin gives some such k, not
    necessarily the largest). Both were runs; no scale is run twice. A
    trial is placed by false position (the line through the bracket's ends
    in k; at the grid point just below its crossing of 1, where one more
    step up closes the bracket, or just above it after a pass, where a fail
    closes it: a line that keeps falling short then costs one run, not one
    a grid step), or at the bracket's middle (bisection).

    **Bound.** Let R be the runs left. Invariant: ``p - f <= 2 ** R``. It
    holds at the start: ``grid = 2 ** 10`` with R = 12, or 11 after the
    call at ``k = 0`` that an unknown ``w_zero`` costs (a one-channel
    search's :data:`CHANNEL_GRID` is ``2 ** 9``). Each trial j is kept in
    the *safe zone* ``p - 2 ** (R - 1) <= j <= f + 2 ** (R - 1)``, not
    empty by the invariant: whichever way it goes, the bracket left, ``[f,
    j]`` or ``[j, p]``, is at most ``2 ** (R - 1)`` wide, with R - 1 runs
    left, so the invariant holds after it. A bracket of width >= 2 has R >=
    1, so a run is always there, and the width falls by at least one a run:
    the search ends (width 1) within ``max_runs`` calls, whatever ``worst``
    returns. Where false position aims inside the zone, the trial is there;
    else it is clamped to the zone's nearer end. With runs to spare the zone
    is the whole bracket; with none (``p - f = 2 ** R``) it is the midpoint
    alone, and the search is bisection. False position may so spend the
    runs bisection would not need (2 of 12 for the overall scale, 2 of the
    11 left after the call at k = 0 for one channel), and every run it
    saves widens the zone again. (Bisecting whenever false position
    fails to halve the bracket would also bound it, but a good first guess
    just above a crossing at k = 0.05 leaves 717 of the 1024 steps, and the
    bisection at k = 0.0014 that would follow it is wasted: the next false
    position closes the bracket.) Anderson-Bjorck weighting keeps false
    position from creeping one grid step a run along a plateau of w just
    under or over 1; when it still does, the zone narrows to bisection.

    Parameters
    ----------
    worst : callable
        ``worst(k) -> float``, the largest utilisation at scale k.
    w_full : float
        ``worst(1)``, known to the caller.
    w_zero : float or None
        The utilisation with no cue (k = 0): known (the overall scale's
        limit at home) or None (one call finds it).
    tolerance : float
        The grid's ratio: the result k passes and ``(1 + tolerance) k``
        fails, unless k = 1.
    max_runs : int
        The bound on calls; at least ``ceil(log2(grid))`` (+ 1 when
        ``w_zero`` is None).
    grid : int
        Grid points below 1; the floor is ``(1 + tolerance) ** -grid``.

    Returns
    -------
    Search
        k None when even k = 0 fails, or (``floor``) when the lowest grid
        scale run, ``(1 + tolerance) k_min``, fails.
    """
    if w_full <= 1.0:
        return Search(1.0, 0)
    runs = 0
    if w_zero is None:
        w_zero, runs = worst(0.0), 1
    if w_zero > 1.0:
        return Search(None, runs)
    if grid > 1 << (max_runs - runs):  # the invariant at the start (docstring)
        raise ValueError(f"max_runs {max_runs} cannot close a grid of {grid} (need {(grid - 1).bit_length() + runs})")
    f, p = 0, grid  # p = grid: the floor, never run
    w_f, w_p, k_p = w_full, w_zero, 0.0  # the floor's line goes through k = 0
    # Anderson-Bjorck: when the same end moved twice in a row, the other
    # end's margin (w - 1) is scaled down on the line, which then moves past it
    weight_f = weight_p = 1.0
    last = ""
    while p - f > 1:
        ends = (_grid_k(f, tolerance), 1.0 + weight_f * (w_f - 1.0)), (k_p, 1.0 + weight_p * (w_p - 1.0))
        x = _false_position(*ends, tolerance)
        # after a pass, aim just above the crossing (a fail there closes the
        # bracket from above); otherwise just below it
        aim = math.floor(x) if last == "p" else math.ceil(x)
        # the safe zone: whichever way the trial goes, what is left of the
        # bracket can still be closed by bisection in the runs then left
        half = 1 << min(max_runs - runs - 1, 62)
        j = min(max(aim, f + 1, p - half), p - 1, f + half)
        k = _grid_k(j, tolerance)
        w = worst(k)
        runs += 1
        if w <= 1.0:
            weight_f = weight_f * _shrink(w, w_p) if last == "p" else 1.0
            p, w_p, k_p, weight_p, last = j, w, k, 1.0, "p"
        else:
            weight_p = weight_p * _shrink(w, w_f) if last == "f" else 1.0
            f, w_f, weight_f, last = j, w, 1.0, "f"
    return Search(k_p, runs) if p < grid else Search(None, runs, floor=True)


def candidates(excess: NDArray, fraction: float) -> NDArray:
    """Samples that can bind at cue scales near the one ``excess`` came from.

    ``excess`` is each sample's worst utilisation above its limit's home
    value (:class:`~auditor.audit.evaluator.Margins`). A sample whose excess
    is under ``fraction`` of the largest can become the worst one only if the
    scale changes the motion's shape a great deal, so the search runs the
    model on the others only. A trial that passes on them is run on all the
    other samples too (:class:`_Runs`), so a wrong guess costs time, never
    correctness.

    Returns
    -------
    ndarray of int
        Indices into ``excess``.
    """
    top = float(np.max(excess))
    if not top > 0:
        return np.arange(excess.shape[0])
    return np.flatnonzero(excess >= fraction * top)


_NO_MARGINS = Margins(np.zeros(0), np.zeros(0))

#: The cue scales of one search at its parameter k: (translational, rotational).
Pair = Callable[[float], tuple[float, float]]


class _Runs:
    """``worst(k)`` of one search: each call one pipeline run, on the candidates.

    The cue runs over the whole flight (its filters have memory), but its
    demand is made only at the candidate samples (``CueBlocks(rows=)``), and
    the model runs only there. If a candidate fails, so does k (the flight
    fails where any sample does), and the value is their worst, a lower
    bound of the flight's, which is all false position needs. If they all
    pass, k passes on them: a provisional pass, which :meth:`verify` settles
    for the search's answer alone, with one run on every sample. After a
    failing call the candidates are narrowed to the samples that can bind
    near its scale (:func:`candidates`), always keeping every sample seen to
    fail; a provisional pass keeps them (it says nothing of the samples it
    did not run, so it cannot tell which of its own matter less).

    ``whole=True`` is the search before issue 28 (the reference the tests
    compare with, and the retry after a failed verification): a trial whose
    candidates all pass runs the model on the rest of the flight too, so
    every value it returns is decided on the whole flight.
    """

    def __init__(self, ev: Evaluator, pair: Pair, start: NDArray, whole: bool = False, label: str = "scale search"):
        self.ev, self.pair, self.whole, self.label = ev, pair, whole, label
        self.platform_input: NDArray | None = None
        self.pinned = np.zeros(0, dtype=np.int64)
        self.samples = indexsets.unique(start)

    def __call__(self, k: float) -> float:
        if self.whole:
            return self._whole(k)
        ev, idx = self.ev, self.samples
        got = [
            ev.margins(cue.demand) if len(cue.demand) else _NO_MARGINS
            for _, cue in ev.timed(ev.cue_blocks(*self.pair(k), record_events=False, rows=idx, label=self.label))
        ]
        util = np.concatenate([m.utilisation for m in got])
        excess = np.concatenate([m.excess for m in got])
        w = float(util.max())
        if w > 1.0:  # narrowed only where k is decided: a pass on the candidates says nothing of the others
            self.pinned = indexsets.union(self.pinned, idx[util > 1.0])
            self.samples = indexsets.union(idx[candidates(excess, FRACTION_FROM_TRIAL)], self.pinned)
        return w

    def verify(self, k: float, head_point: NDArray | None = None) -> NDArray:
        """One run at ``k`` on every sample: the samples that fail there (none: k passes on the
        whole flight). They are pinned to the candidates of any later call. ``head_point`` (m, in
        P): keep the platform's perception channels of this run (:attr:`platform_input`), for
        the fidelity at the answer without a cue run of its own."""
        ev = self.ev
        failing = []
        felt = Rows(len(ev.flight)) if head_point is not None else None
        for sl, cue in ev.timed(ev.cue_blocks(*self.pair(k), record_events=False, label=self.label)):
            failing.append(sl.start + np.flatnonzero(ev.margins(cue.demand).utilisation > 1.0))
            if felt is not None and head_point is not None:
                with ev.recorder.stage(FIDELITY):
                    felt.put(platform_part(cue.demand, head_point), sl)
        self.platform_input = felt.result() if felt is not None else None
        bad = np.concatenate(failing)
        self.pinned = indexsets.union(self.pinned, bad)
        self.samples = indexsets.union(self.samples, bad)
        return bad

    def _whole(self, k: float) -> float:
        ev = self.ev
        idx = self.samples
        got, rest = [], []  # margins of the candidates, and of the other samples while none has failed
        failed = False
        for sl, cue in ev.timed(ev.cue_blocks(*self.pair(k), record_events=False, label=self.label)):
            lo, hi = np.searchsorted(idx, [sl.start, sl.stop])
            m = ev.margins(cue.demand.rows(idx[lo:hi] - sl.start)) if hi > lo else _NO_MARGINS
            got.append(m)
            failed = failed or bool(m.utilisation.size and m.utilisation.max() > 1.0)
            if not failed:
                # every candidate so far passes: the others of this block too, on this block's
                # cue, needed if the trial passes (a block's cue is not kept)
                others = np.setdiff1d(np.arange(sl.start, sl.stop), idx[lo:hi], assume_unique=True)
                if others.size:
                    rest.append((others, ev.margins(cue.demand.rows(others - sl.start))))
            del cue
        util = np.concatenate([m.utilisation for m in got])
        excess = np.concatenate([m.excess for m in got])
        if not util.max() > 1.0 and rest:
            idx = np.concatenate([idx, *(r for r, _ in rest)])
            util = np.concatenate([util, *(m.utilisation for _, m in rest)])
            excess = np.concatenate([excess, *(m.excess for _, m in rest)])
        self.pinned = indexsets.union(self.pinned, idx[util > 1.0])
        self.samples = indexsets.union(idx[candidates(excess, FRACTION_FROM_TRIAL)], self.pinned)
        return float(util.max())


def _search(
    ev: Evaluator,
    pair: Pair,
    name: str,
    w_full: float,
    w_zero: float | None,
    start: NDArray,
    grid: int = GRID,
    whole: bool = False,
    head_point: NDArray | None = None,
) -> Search:
    """:func:`search_scale` on the pipeline from the candidates ``start``,
    its runs counted on the evaluator's recorder as ``scale search: name``.

    The trials run on the candidates (:class:`_Runs`); the answer is then
    verified with one run on every sample. If a sample outside the
    candidates fails there, the search runs again as before issue 28
    (``whole``: every provisional pass decided on the whole flight), from
    the candidates and every sample seen to fail, so the answer is always
    decided on the whole flight. ``head_point``: keep the platform's
    perception channels of the verifying run (:attr:`Search.platform_input`;
    None after a second search, whose answer no single run verified)."""
    label = f"scale search: {name}"
    runs = _Runs(ev, pair, start, whole=whole, label=label)
    found = search_scale(runs, w_full, w_zero, grid=grid)
    total = found.runs
    kept = None
    if not whole and found.k is not None and found.k < 1.0:
        total += 1
        if runs.verify(found.k, head_point).size:
            ev.recorder.say(f"scale search ({name}): k = {found.k:.4g} fails outside the candidates; searching again")
            again = search_scale(_Runs(ev, pair, runs.samples, True, label), w_full, w_zero, grid=grid)
            found, total = again, total + again.runs
        else:
            kept = runs.platform_input
    ev.recorder.count(label, total)
    return Search(found.k, total, found.floor, kept)


def _both(k: float) -> tuple[float, float]:
    return (k, k)


def _translation(k: float) -> tuple[float, float]:
    return (k, 1.0)


def _rotation(k: float) -> tuple[float, float]:
    return (1.0, k)


def _lowest(grid: int) -> str:
    """The lowest scale a search on ``grid`` runs, for a note."""
    return f"{(1 + TOLERANCE) ** (1 - grid):.2g}"


def suggest_scale(
    ev: Evaluator, base_scale: float, main_margins: Margins | None, head_point: NDArray | None = None
) -> tuple[SuggestedScale, NDArray | None]:
    """Overall, translational-only and rotational-only scales (see module doc), and, with
    ``head_point`` (m, in P), the platform's perception channels at the overall scale when the run
    that verified it kept them (:attr:`Search.platform_input`; else None).

    Scales are absolute: a value to pass to ``--scale``, whatever
    ``base_scale`` this run used (``main_margins``, that run's
    :meth:`Evaluator.margins_of`, used when ``base_scale`` is 1; otherwise
    one more run at full scale, counted as ``scale search: full scale``).
    Each search takes at most :data:`MAX_RUNS` runs (:func:`search_scale`).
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
        return SuggestedScale(None, None, None, 0, tuple(notes), status=ScaleStatus.FAILS_AT_HOME), None
    if base_scale == 1.0 and main_margins is not None:
        w_full, excess_1 = float(main_margins.utilisation.max()), main_margins.excess
    else:
        at_1 = ev.worst(1.0, 1.0, "scale search: full scale")
        ev.recorder.count("scale search: full scale", 1)
        w_full, excess_1 = at_1.worst, at_1.excess
    cand = candidates(excess_1, FRACTION_FROM_FULL)
    overall = _search(ev, _both, "overall", w_full, w_home, cand, head_point=head_point)
    if overall.k is None:
        notes.append(
            f"no cue scale passes down to {_lowest(GRID)}, the lowest searched"
            if overall.floor
            else "no cue scale passes"
        )
    trans = rot = Search(None, 0)
    if overall.k is not None and overall.k < 1.0:
        trans = _search(ev, _translation, "translational", w_full, None, cand, CHANNEL_GRID)
        rot = _search(ev, _rotation, "rotational", w_full, None, cand, CHANNEL_GRID)
        for found, what in ((trans, "specific-force (translational and tilt)"), (rot, "body-rate (rotational)")):
            if found.k is None:
                down = f" (not even at {_lowest(CHANNEL_GRID)}, the lowest scale searched)" if found.floor else ""
                notes.append(f"scaling the {what} cues alone cannot pass{down}")
    if overall.k is not None:
        status = ScaleStatus.FOUND
    else:
        status = ScaleStatus.NONE_ABOVE_FLOOR if overall.floor else ScaleStatus.FAILS_AT_HOME
    answer = SuggestedScale(overall.k, trans.k, rot.k, ev.runs - runs0, tuple(notes), status=status)
    return answer, overall.platform_input
