"""One time base for every quantity of a vehicle.

A log's vehicle clock is the truth about *when* a sample was taken, and it
is shared by every message of the vehicle: two samples the vehicle stamped
with the same boot time must land on the same series time, whatever stream
they came in. This module turns the raw clocks of several streams into that
common time base.

Per stream (:func:`clean_clock`), on the vehicle clock, and on the receive
clock where the log has a usable one:

- **wraps** (:func:`unwrap_counter`, before anything else): a uint32 ms
  counter that steps back by about its period (2**32 ms, 49.7 days) while
  the receive clock runs on (or, without one, within ``RESET_S``) is
  unwrapped;
- **outliers**: a run of at most :data:`OUTLIER_MAX_RUN` samples stamped more
  than ``RESET_S`` ahead of the sample after them, while that sample
  continues the sequence before them and none of the few samples after it
  comes back up to the run (one CRC-valid frame stamped 4e6 s ahead, a
  corrupt DataFlash ``TimeMS``), is dropped and counted. Valid samples
  after a dropout, followed by one late packet, are not such a run: the
  stream goes on at their level;
- **reboots by the lag**: with a receive clock, a rise of the
  receive-minus-vehicle time (the lag) by more than :data:`LAG_JUMP_MIN_S`
  and :data:`JITTER_FACTOR` times the link's jitter, which lasts
  (:data:`LAG_HOLD_S`), starts a new boot whatever the vehicle clock does
  there (a step back of any size, or forward). A dropout leaves the lag
  where it was; a late packet raises it for that packet only;
- **stale samples**: after a step back, samples until the stream is back
  above the latest time already covered are late or repeated data, and
  dropped and counted, when (with a receive clock) the lag there is back
  at its level before the step, or (without one) the stream gets back
  within a few samples (fewer than :data:`STALE_DENSITY` times what its
  rate gives over the depth of the step, at most
  :data:`STALE_MAX_SAMPLES`). A new boot cannot do that: its clock runs at
  1 s/s, so it needs the full depth of the step to get back above the old
  time, and its lag stays where the reboot put it;
- **resets**: any other step back that lasts (beyond the two samples of
  jitter) starts a new boot, whatever its depth;
- within a boot, a sample not later than every earlier one (a duplicate or
  a step back the stream recovers from at once) is dropped and counted.

Each boot keeps the evidence that placed its start (:attr:`CleanClock.evidence`).

Across streams (:func:`common_time`): boots are matched across the streams
of the vehicle (by receive time when the log has one, else by order), and
each boot gets ONE offset, estimated from all streams together: with a
receive clock, from the change of receive-minus-vehicle time measured at
the end of the previous boot and at the start of this one (local, so a
receive clock that does not run at 1 s/s does not matter); without one, one
median interval after the previous boot. Streams whose vehicle clocks are
on different bases (boot time and Unix time) are put on the attitude
stream's base through the receive clock, matched sample by sample at equal
receive time, and only then.
"""

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.errors import LogFormatError

RESET_S = 1.0
"""A step back in vehicle time larger than this is a reset or stale data; smaller ones are dropped."""

OUTLIER_MAX_RUN = 3
"""Longest run of samples stamped ahead of their successors that is dropped as an isolated outlier."""

STALE_DENSITY = 0.5
"""A step back is stale when the stream is back above the time covered within this fraction of the
samples its median rate gives over the step's depth (plus two)."""

STALE_MAX_SAMPLES = 256
"""At most this many samples are looked at after a step back to find where the stream resumes."""

MAX_CLOCK_EVENTS = 20_000
"""More steps back than this (after outliers) in one stream: the clock is refused as unusable."""

BOOT_MATCH_S = 5.0
"""Two streams are in the same boot when their receive-minus-vehicle times agree within this, s."""

BASE_FACTOR = 10.0
BASE_MIN_S = 1000.0
"""Two streams are on different clock bases when their median vehicle times differ by more than
BASE_FACTOR times their spans added, and BASE_MIN_S."""

LAG_JUMP_MIN_S = 0.5
"""A rise of the receive-minus-vehicle time by more than this, s (and JITTER_FACTOR times the link's
jitter), that lasts LAG_HOLD_S, is a reboot: a vehicle that reboots after being up t s makes it rise by
at least t plus the silence."""

JITTER_FACTOR = 8.0
"""The lag's rise must exceed this many times the link's jitter (1.4826 median absolute deviations of
the lag's change from sample to sample)."""

LAG_HOLD_S = 1.0
LAG_HOLD_SAMPLES = 5
"""The lag's rise must hold over this much vehicle time and this many samples: its minimum after the
rise is compared with its minimum before (a late packet raises the lag for itself only)."""

SMALL_STEP_SAMPLES = 2
"""A step back the stream recovers from within this many samples is jitter, not a boot."""

UINT32_MS_PERIOD_S = 2**32 * 1e-3
"""The period of a uint32 millisecond counter (``time_boot_ms``), s: 49.7 days."""

_EDGE = 20  # samples at each end of a boot its receive-minus-vehicle time is measured on
_OUTLIER_LOOK = OUTLIER_MAX_RUN + 2  # samples after an outlier's successor that must stay below the run
_HOLD_MAX = 4096  # samples at most in a hold window of the lag


@dataclass(frozen=True)
class CleanClock:
    """Result of :func:`clean_clock`.

    Attributes
    ----------
    keep : ndarray of bool, shape (n,)
        Samples kept.
    boot : ndarray of int32, shape (n,)
        Boot of each sample (0, 1, ... in file order; -1 where dropped).
    resets, steps_back, duplicates, stale, outliers : int
        Counts: new boots, small steps back, repeated times, stale samples
        (late or repeated data after a larger step back), isolated outliers.
    evidence : tuple of dict
        Per boot, what placed its start: ``signs`` (list of str: ``"lag
        jump"``, ``"step back"``, ``"boot time below the time since the
        log's start"``; empty for the first boot), ``step_s`` (the vehicle
        clock's step from the old boot's latest time to the new boot's
        first, s; None for the first boot) and ``lag_jump_s`` (the rise of
        the receive-minus-vehicle time, s; None without a receive clock).
    t_s : ndarray, shape (n,)
        This stream alone on one continuous time, s (boots laid end to end
        by :func:`common_time` on this stream only); only ``t_s[keep]`` is
        meaningful and strictly increasing. Computed when asked for: an
        audit places the streams together and never needs it.
    segment_offsets_s : tuple of float
        Offset added to each boot's vehicle time in ``t_s``.
    """

    keep: NDArray[np.bool_]
    boot: NDArray[np.int32]
    resets: int
    steps_back: int
    duplicates: int
    stale: int
    outliers: int
    _t: NDArray[np.float64] = field(repr=False, compare=False)
    _r: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)
    evidence: tuple = ()

    @property
    def segment_offsets_s(self) -> tuple:
        single = common_time({"s": (self._t, self._r, self.keep, self.boot)})
        return tuple(float(x) for x in single.offsets["s"])

    @property
    def t_s(self) -> NDArray[np.float64]:
        off = np.asarray(self.segment_offsets_s)
        return np.where(self.keep, self._t + off[np.maximum(self.boot, 0)], self._t)


def median_interval_s(t: NDArray) -> float:
    """Median of the positive intervals under 10 s (0.02 s when there are none)."""
    d = np.diff(np.asarray(t, dtype=np.float64))
    d = d[(d > 0) & (d < 10)]
    return float(np.median(d)) if d.size else 0.02


def _outliers(t: NDArray, reset_s: float) -> NDArray[np.bool_]:
    """Runs of up to OUTLIER_MAX_RUN samples stamped ahead of a successor that continues their predecessor."""
    n = t.shape[0]
    out = np.zeros(n, dtype=bool)
    mark = np.zeros(n + 1, dtype=np.int64)
    # later[i] = max t[i : i + _OUTLIER_LOOK] (-inf past the end): a run is ahead of the stream only
    # when the stream does not come back up to it (valid samples after a dropout, then a late packet).
    # Running maxima and minima of shifted copies: a reduction over a window of 3 to 5 samples costs
    # numpy several times more than as many element-wise maxima, for the same values.
    tail = np.concatenate((t, np.full(_OUTLIER_LOOK, -np.inf)))
    later = tail[: n + 1].copy()
    for k in range(1, _OUTLIER_LOOK):
        np.maximum(later, tail[k : k + n + 1], out=later)
    low = t.copy()  # low[i] = min t[i:i+w], for w = 1, 2, ... in turn
    for w in range(1, OUTLIER_MAX_RUN + 1):
        if n < w + 2:
            break
        if w > 1:
            low = np.minimum(low[:-1], t[w - 1 :])
        prev, run, nxt = t[: n - w - 1], low[1 : n - w], t[w + 1 :]
        ok = (nxt > prev) & (run > nxt + reset_s) & (later[w + 2 : n + 1] < run - reset_s)
        i = np.flatnonzero(ok) + 1
        np.add.at(mark, i, 1)
        np.add.at(mark, i + w, -1)
    out |= np.cumsum(mark[:n]) > 0
    if n >= 3 and t[0] > t[1] + reset_s and t[2] > t[1] and later[2] < t[0] - reset_s:
        out[0] = True  # the first sample alone ahead of all the rest
    return out


def unwrap_counter(
    t_s: ArrayLike, period_s: float, receive_s: ArrayLike | None = None, reset_s: float = RESET_S
) -> tuple[NDArray, int]:
    """A wrapping counter's time made continuous: ``period_s`` added after each wrap.

    A wrap is a step back of more than half the period after which the
    time, with the period added, goes on: by what the receive clock says
    passed there (within ``reset_s``), or, without a receive clock, within
    ``reset_s``. Anything else (a reboot, a corrupt stamp) is left to
    :func:`clean_clock`.

    Parameters
    ----------
    t_s : array_like, shape (n,)
        The counter's time, s, in file order.
    period_s : float
        The counter's period, s (:data:`UINT32_MS_PERIOD_S` for ``time_boot_ms``).
    receive_s : array_like, shape (n,), optional
        Receive time, s, at the vehicle clock's speed.

    Returns
    -------
    (t, wraps) : (ndarray, int)
        The unwrapped time (``t_s`` itself when nothing wrapped) and the wraps found.
    """
    t = np.asarray(t_s, dtype=np.float64)
    d = np.diff(t)
    cand = np.flatnonzero(d < -0.5 * period_s)
    if not cand.size:
        return t, 0
    ahead = d[cand] + period_s
    ok = (ahead > -reset_s) & (ahead <= reset_s)
    if receive_s is not None:
        dr = np.diff(np.asarray(receive_s, dtype=np.float64))[cand]
        ok |= (ahead > -reset_s) & (np.abs(ahead - dr) <= reset_s)
    k = cand[ok] + 1
    if not k.size:
        return t, 0
    add = np.zeros(t.shape[0])
    add[k] = period_s
    return t + np.cumsum(add), int(k.size)


def lag_threshold(lag: NDArray) -> float:
    """The rise of the receive-minus-vehicle time ``lag`` (s) beyond the link's jitter, s (see LAG_JUMP_MIN_S)."""
    d = np.diff(lag)
    if d.size < 3:
        return LAG_JUMP_MIN_S
    jitter = 1.4826 * float(np.median(np.abs(d - np.median(d))))
    return max(LAG_JUMP_MIN_S, JITTER_FACTOR * jitter)


def clean_clock(t_s: ArrayLike, receive_s: ArrayLike | None = None, reset_s: float = RESET_S) -> CleanClock:
    """Classify the samples of one stream's vehicle clock.

    Parameters
    ----------
    t_s : array_like, shape (n,)
        Vehicle time of each sample in file order, s (wraps already undone:
        :func:`unwrap_counter`).
    receive_s : array_like, shape (n,), optional
        Receive time of each sample, s, running at the vehicle clock's speed
        (a receive clock that does not is rescaled by the caller, or not
        given). With it, reboots are found by the lag (see the module
        docstring) and late packets told from a new boot by it; it also
        lays boots end to end in ``CleanClock.t_s`` (see :func:`common_time`).
    reset_s : float
        A step back of up to this that the stream recovers from at once is
        jitter; deeper ones are stale data or a reset.

    Returns
    -------
    CleanClock

    Raises
    ------
    LogFormatError
        When the clock steps back, beyond jitter, more than
        :data:`MAX_CLOCK_EVENTS` times (no vehicle clock to speak of); the
        message has no file name, the caller adds it.
    """
    t = np.asarray(t_s, dtype=np.float64)
    r = None if receive_s is None else np.asarray(receive_s, np.float64)
    n = t.shape[0]
    if n == 0:
        return CleanClock(np.zeros(0, bool), np.zeros(0, np.int32), 0, 0, 0, 0, 0, t, r)
    out = _outliers(t, reset_s)
    n_out = int(np.count_nonzero(out))
    idx = np.flatnonzero(~out) if n_out else None  # None: every sample (no copy of a clean clock)
    tt = t if idx is None else t[idx]
    lag = None if r is None else (r if idx is None else r[idx]) - tt
    rate = 1.0 / median_interval_s(tt)
    triggers = _lasting_steps_back(tt, reset_s)
    if triggers.shape[0] > MAX_CLOCK_EVENTS:
        raise LogFormatError(f"vehicle clock unusable: it steps back {triggers.shape[0]} times in {n} samples")
    lags = None if lag is None or r is None else _Lag(lag, r if idx is None else r[idx])
    rises = {} if lags is None else lags.rises()
    drop, starts, evidence, stale, late_out = _walk(tt, lags, sorted(set(triggers.tolist()) | set(rises)), rises,
                                                    reset_s, rate)  # fmt: skip
    keep_c, boot_c, dup, back = _per_boot(tt, drop, starts)
    if idx is None:
        keep, boot = keep_c, boot_c
    else:
        keep = np.zeros(n, dtype=bool)
        keep[idx] = keep_c
        boot = np.full(n, -1, dtype=np.int32)
        boot[idx] = boot_c
    return CleanClock(keep, boot, len(starts) - 2, back, dup, stale, n_out + late_out, t, r, tuple(evidence))


def _walk(
    tt: NDArray, lags: "_Lag | None", events: list, rises: dict, reset_s: float, rate: float
) -> tuple[NDArray, list[int], list[dict], int, int]:
    """The steps back ``events`` and the lag's rises ``rises`` of a clock without outliers, in order:
    which samples are stale, where each boot starts and why.

    Returns ``(drop, starts, evidence, stale, late_out)``: samples dropped (stale or spikes), the
    first sample of each boot after the first, the evidence of every boot, the stale samples and the
    spikes dropped.
    """
    m = tt.shape[0]
    drop = np.zeros(m, dtype=bool)
    starts = [0]
    evidence: list[dict] = [{"signs": [], "step_s": None, "lag_jump_s": None}]
    run_max, scanned, boot_first, stale, late_out = -np.inf, 0, tt[0] if m else 0.0, 0, 0
    for k in events:
        if k < scanned:
            continue  # inside a stale run already dropped
        cut, run_max, spike, base = _base(tt, run_max, scanned, k, reset_s)
        scanned_from, scanned = scanned, k
        if k in rises:  # the lag rose and stays up: a new boot, whatever the vehicle clock does here
            starts.append(k)
            evidence.append(_evidence(tt, lags, k, base, rises[k]))
            run_max, boot_first = float(tt[k]), float(tt[k])
            continue
        run = _small_spike(tt, k, max(scanned_from, cut - 1)) if base - reset_s <= tt[k] < base else 0
        if tt[k] >= base or run:
            # the step back was from a spike only; or a few samples stamped a little ahead, the stream going on
            # below them: not a boot
            spike = spike if not run else np.arange(k - run, k)
            drop[spike] = True
            late_out += spike.shape[0]
            run_max = base if not run else max([run_max] + tt[cut : k - run].tolist())
            continue
        what, j = _after_step(tt, lags, k, base, reset_s, rate, boot_first)
        if what == "back":
            drop[spike] = True
            late_out += spike.shape[0]
            if base - tt[k] > reset_s:  # late or repeated data (shallower ones: the steps back dropped below)
                drop[k:j] = True
                stale += j - k
                scanned = j
            run_max = base
        elif what == "end":
            drop[k:] = True  # the last few samples step back inside the span covered: stale
            stale += m - k
            break
        else:
            starts.append(k)
            evidence.append(_evidence(tt, lags, k, base, None))
            run_max, boot_first = float(tt[k]), float(tt[k])
    starts.append(m)
    return drop, starts, evidence, stale, late_out


def _base(tt: NDArray, run_max: float, scanned: int, k: int, reset_s: float) -> tuple[int, float, NDArray, float]:
    """The boot's latest time before sample ``k``, without the last few samples when they stand above it
    (a spike the vectorised pass missed because the sample after it is damaged too).

    Returns ``(cut, run_max, spike, base)``: where the tail looked at begins, the latest time before it,
    the spike's samples and the latest time without them, s.
    """
    cut = max(scanned, k - OUTLIER_MAX_RUN)
    if cut > scanned:
        run_max = max(run_max, float(np.max(tt[scanned:cut])))
    tail = np.arange(cut, k)
    spike = tail[tt[tail] > run_max + reset_s] if np.isfinite(run_max) else tail[:0]
    if spike.size and np.max(tt[k : k + _OUTLIER_LOOK]) > np.min(tt[spike]) - reset_s:
        spike = tail[:0]  # the stream comes back up to them: valid samples (after a dropout), not spikes
    rest = np.setdiff1d(tail, spike)
    return cut, run_max, spike, max([run_max] + tt[rest].tolist())


def _after_step(tt: NDArray, lags: "_Lag | None", k: int, base: float, reset_s: float, rate: float,
                boot_first: float) -> tuple[str, int]:  # fmt: skip
    """What a step back at sample ``k`` below ``base`` is: ``("back", j)`` when the stream is back above
    ``base`` at sample ``j`` at the lag it had before (samples ``k:j`` late or repeated), or when the
    step is not followed by :data:`LAG_HOLD_SAMPLES` samples running forward (jumbled records: a new
    boot's clock runs on); ``("end", m)`` when the last few samples step back inside the span covered; else
    ``("boot", k)``."""
    m = tt.shape[0]
    depth = base - tt[k]
    w_lim = STALE_MAX_SAMPLES if lags is not None else int(min(STALE_DENSITY * depth * rate + 2, STALE_MAX_SAMPLES))
    above = np.flatnonzero(tt[k : k + w_lim + 1] > base)
    if above.size:
        j = k + int(above[0])
        if lags is None or lags.rise(j, k) <= lags.thr:
            return "back", j
    elif k + w_lim + 1 >= m and tt[k] >= boot_first:
        return "end", m
    if not np.all(np.diff(tt[k : k + LAG_HOLD_SAMPLES + 1]) > 0):
        return "back", k  # jumbled samples (shuffled records), not a new boot: its clock runs forward
    return "boot", k


def _per_boot(tt: NDArray, drop: NDArray, starts: list) -> tuple[NDArray, NDArray, int, int]:
    """Within each boot ``starts[b]:starts[b + 1]``, the samples later than every earlier one (not dropped).

    Returns ``(keep, boot, duplicates, steps_back)``.
    """
    m = tt.shape[0]
    boot_c = np.full(m, -1, dtype=np.int32)
    keep_c = np.zeros(m, dtype=bool)
    dup = back = 0
    for b, (a, z) in enumerate(zip(starts[:-1], starts[1:])):
        seg = np.where(drop[a:z], -np.inf, tt[a:z])
        prev = np.empty_like(seg)
        prev[0] = -np.inf
        np.maximum.accumulate(seg[:-1], out=prev[1:])
        ok = (seg > prev) & ~drop[a:z]
        dup += int(np.count_nonzero((seg == prev) & ~drop[a:z]))
        back += int(np.count_nonzero((seg < prev) & ~drop[a:z]))
        del seg, prev
        keep_c[a:z] = ok
        boot_c[a:z][ok] = b
    return keep_c, boot_c, dup, back


def _small_spike(tt: NDArray, k: int, first: int) -> int:
    """Length (1 to OUTLIER_MAX_RUN) of the run just before sample ``k`` that stands above it while ``k``
    continues the sample before the run (no sample before ``first`` is looked at); 0 when there is none."""
    for w in range(1, OUTLIER_MAX_RUN + 1):
        i = k - w - 1
        if i < first:
            break
        if tt[k] > tt[i] and float(np.min(tt[k - w : k])) > tt[k]:
            return w
    return 0


def _lasting_steps_back(tt: NDArray, reset_s: float) -> NDArray:
    """Indices of the steps back that are not jitter: deeper than ``reset_s``, or not recovered from
    (back above the latest time before) within :data:`SMALL_STEP_SAMPLES` samples."""
    back = np.flatnonzero(np.diff(tt) < 0) + 1
    if not back.size:
        return back
    top = np.maximum.accumulate(tt)[back - 1]
    m = tt.shape[0]
    recovered = np.zeros(back.shape[0], dtype=bool)
    for j in range(1, SMALL_STEP_SAMPLES + 1):
        nxt = back + j
        recovered |= (nxt < m) & (tt[np.minimum(nxt, m - 1)] > top)
    return back[(top - tt[back] > reset_s) | ~recovered]


class _Lag:
    """The receive-minus-vehicle time ``lag`` (s) of one stream's samples, and what it says about reboots.

    ``r`` is the receive time (s, at the vehicle clock's speed), whose
    running maximum places the hold windows. The threshold and the running
    maximum are computed once: a clock may be asked about thousands of steps.
    """

    def __init__(self, lag: NDArray, r: NDArray):
        self.lag, self.r = lag, r
        self.thr = lag_threshold(lag)
        self._r_max = np.maximum.accumulate(r)

    def _windows(self, k: NDArray) -> tuple[NDArray, NDArray]:
        """Start of the hold window before ``k`` and end of the one from ``k``: LAG_HOLD_S of receive
        time and at least LAG_HOLD_SAMPLES samples each (so a burst of late packets is not held)."""
        m = self.lag.shape[0]
        r = self._r_max
        lo = np.minimum(np.searchsorted(r, r[np.maximum(k - 1, 0)] - LAG_HOLD_S, side="left"), k - LAG_HOLD_SAMPLES)
        hi = np.maximum(np.searchsorted(r, r[k] + LAG_HOLD_S, side="right"), k + LAG_HOLD_SAMPLES)
        # a receive clock that stalls would make a window the whole log: a few thousand samples are plenty
        return np.maximum(lo, np.maximum(k - _HOLD_MAX, 0)), np.minimum(hi, np.minimum(k + _HOLD_MAX, m))

    def rise(self, k: int, before: int | None = None) -> float:
        """Minimum lag held from sample ``k`` on, minus the minimum before sample ``before`` (default k), s."""
        b = k if before is None else before
        lo, _ = self._windows(np.array([b]))
        _, hi = self._windows(np.array([k]))
        return float(np.min(self.lag[k : hi[0]]) - np.min(self.lag[lo[0] : b])) if b > 0 else 0.0

    def rises(self) -> dict:
        """Sample index -> rise (s) of every rise of the lag beyond the jitter that holds."""
        thr = self.thr
        cand = np.flatnonzero(np.diff(self.lag) > thr) + 1
        if not cand.size:
            return {}
        lo, hi = self._windows(cand)
        padded = np.append(self.lag, np.inf)
        idx = np.empty(2 * cand.size, dtype=np.int64)
        idx[0::2], idx[1::2] = lo, cand
        before = np.minimum.reduceat(padded, idx)[0::2]
        idx[0::2], idx[1::2] = cand, hi
        after = np.minimum.reduceat(padded, idx)[0::2]
        rise = after - before
        ok = rise > thr
        return dict(zip(cand[ok].tolist(), rise[ok].tolist()))


def _evidence(tt: NDArray, lags: "_Lag | None", k: int, base: float, rise: float | None) -> dict:
    """What says a new boot starts at sample ``k``: the signs, the vehicle step (s) and the lag's rise (s)."""
    step = float(tt[k] - base)
    signs = []
    if lags is not None:
        rise = lags.rise(k) if rise is None else rise
        if rise > lags.thr:
            signs.append("lag jump")
    if step < 0:
        signs.append("step back")
    if lags is not None and tt[k] - tt[0] < lags.r[k] - lags.r[0] - lags.thr:
        signs.append("boot time below the time since the log's start")
    return {"signs": signs, "step_s": round(step, 6), "lag_jump_s": None if rise is None else round(float(rise), 6)}


@dataclass(frozen=True)
class CommonTime:
    """Result of :func:`common_time`.

    Attributes
    ----------
    offsets : dict
        Stream key -> ndarray, the offset (s) to add to each of its boots.
    boots : int
        Boots of the vehicle (resets + 1), counted once, not per stream.
    boot_offsets_s : tuple of float
        The offset of each boot of the vehicle, s.
    warnings : tuple of str
    members : tuple of tuple
        Per boot of the vehicle, the ``(stream key, stream boot)`` pairs in it.
    placed_by : tuple of str
        Per boot, how its offset was found: ``"log start"`` (the first),
        ``"receive clock"``, or ``"one interval after the previous boot"``
        (no usable receive clock, or one that would overlap the boots).
    """

    offsets: dict
    boots: int
    boot_offsets_s: tuple
    warnings: tuple = ()
    members: tuple = ()
    placed_by: tuple = ()


def _edges(t: NDArray, r: NDArray, n_edge: int = _EDGE) -> tuple[float, float]:
    """Receive minus vehicle time, median over the first and the last n_edge samples."""
    return float(np.median(r[:n_edge] - t[:n_edge])), float(np.median(r[-n_edge:] - t[-n_edge:]))


def receive_rate(t: NDArray, r: NDArray, chunk: int = 32) -> float | None:
    """Seconds of receive clock per second of vehicle clock, or None when it cannot be told.

    The median over chunks of ``chunk`` samples of the receive clock's
    advance over the vehicle clock's, so a reboot, a wrap or a dropout
    (a chunk or two) does not move it; chunks whose vehicle clock does not
    advance are left out.
    """
    t, r = np.asarray(t, np.float64), np.asarray(r, np.float64)
    m = t.shape[0]
    c = min(chunk, m // 4)
    if c < 1:
        return None
    i = np.arange(0, m - c, c)
    dt, dr = t[i + c] - t[i], r[i + c] - r[i]
    ok = dt > 0
    ratio = dr[ok] / dt[ok]
    ratio = ratio[ratio > 0]
    return float(np.median(ratio)) if ratio.size else None


def _receive_plausible(t: NDArray, r: NDArray) -> bool:
    """Whether a boot's receive stamps run forward at between half and twice the vehicle clock's speed."""
    span_t = float(t[-1] - t[0])
    if span_t < 10.0:
        return True  # too short to judge; a few stamps cannot mislead much
    span_r = float(r[-1] - r[0])
    back = np.count_nonzero(np.diff(r) < -1.0)
    return 0.5 * span_t <= span_r <= 2.0 * span_t and back <= 0.01 * r.shape[0]


def common_time(streams: dict) -> CommonTime:
    """One offset per boot of the vehicle, shared by every stream.

    Parameters
    ----------
    streams : dict
        Key -> ``(t_s, receive_s or None, keep, boot)``: vehicle time (s),
        receive time (s), kept mask and boot index as :func:`clean_clock`
        gives them. All on the same clock base.

    Returns
    -------
    CommonTime
        Add ``offsets[key][boot]`` to a kept sample's vehicle time.
    """
    parts = _boot_parts(streams)
    warns: list[str] = []
    with_receive = bool(parts) and all(p.r is not None for p in parts)
    if with_receive and not all(_receive_plausible(p.t, p.r) for p in parts if p.r is not None):
        with_receive = False
        warns.append("the receive clock does not follow the vehicle clock (it stands still, runs back or at another "
                     "speed): boots placed without it")  # fmt: skip
    groups = _group_by_receive(parts) if with_receive else _group_by_order(parts, warns)
    boot_off, placed = _boot_offsets(parts, groups, with_receive, warns)
    offsets = {key: np.zeros(max([p.boot + 1 for p in parts if p.key == key], default=1)) for key in streams}
    for g, members in enumerate(groups):
        for i in members:
            offsets[parts[i].key][parts[i].boot] = boot_off[g]
    in_boot = tuple(tuple((parts[i].key, parts[i].boot) for i in g) for g in groups)
    return CommonTime(offsets, max(len(groups), 1), tuple(boot_off), tuple(warns), in_boot, tuple(placed))


@dataclass(frozen=True)
class _Part:
    """The kept samples of one boot of one stream: vehicle time ``t`` and receive time ``r`` (s, or None)."""

    key: str
    boot: int
    t: NDArray[np.float64]
    r: NDArray[np.float64] | None


def _boot_parts(streams: dict) -> list[_Part]:
    """Every (stream, boot) that kept samples, in stream then boot order (views where a boot is the whole stream)."""
    parts = []
    for key, (t, r, keep, boot) in streams.items():
        nb = int(boot[keep].max()) + 1 if np.any(keep) else 0
        for b in range(nb):
            sel = keep & (boot == b)
            if sel.all():
                parts.append(_Part(key, b, t, r))
            elif np.any(sel):
                parts.append(_Part(key, b, t[sel], None if r is None else r[sel]))
    return parts


def _window_lag(members: list[_Part], r0: float) -> NDArray[np.float64]:
    """Receive minus vehicle time of the ``2 * _EDGE`` samples of ``members`` nearest ``r0`` in receive time.

    The window ``[j - _EDGE, j + _EDGE)`` around ``r0``'s place ``j`` in the
    members' samples pooled and sorted by receive time (stably, so ties keep
    member then sample order), found without pooling them: each member
    gives its own ``_EDGE`` samples on either side of ``r0`` and the window
    is taken from those. One member alone is used in its own order.
    """
    if len(members) == 1:
        t, r = members[0].t, _receive(members[0])
        j = int(np.searchsorted(r, r0))
        a, b = (max(0, j - _EDGE), j + _EDGE) if j < r.shape[0] else (max(0, r.shape[0] - _EDGE), r.shape[0])
        return r[a:b] - t[a:b]
    keys, lags = [], []
    for m, p in enumerate(members):
        r, t = _receive(p), p.t
        order = None if bool(np.all(r[1:] >= r[:-1])) else np.argsort(r, kind="stable")
        rs = r if order is None else r[order]
        j = int(np.searchsorted(rs, r0))
        k = np.arange(max(0, j - _EDGE), min(j + _EDGE, rs.shape[0]))
        pos = k if order is None else order[k]
        keys.append(np.column_stack((rs[k], np.full(k.shape[0], m), pos)))
        lags.append(r[pos] - t[pos])
    key = np.concatenate(keys)
    lag = np.concatenate(lags)[np.lexsort((key[:, 2], key[:, 1], key[:, 0]))]
    below = int(np.count_nonzero(key[:, 0] < r0))
    return lag[max(0, below - _EDGE) : below + _EDGE]


def _group_by_receive(parts: list[_Part]) -> list[list[int]]:
    """Parts grouped into boots of the vehicle by the receive clock, groups in boot order.

    A part joins the latest group that holds no other boot of its stream and
    whose receive-minus-vehicle time, near the part's first receive stamp,
    matches its own within :data:`BOOT_MATCH_S`.
    """
    groups: list[list[int]] = []  # each: list of part indices, in boot order
    assert all(p.r is not None for p in parts), "grouping by receive time needs every part's receive clock"
    for i in sorted(range(len(parts)), key=lambda i: _receive(parts[i])[0]):
        t, r = parts[i].t, _receive(parts[i])
        e_start = _edges(t, r)[0]
        hit = None
        for g in range(len(groups) - 1, -1, -1):
            if any(parts[j].key == parts[i].key for j in groups[g]):
                continue  # two boots of one stream are two boots of the vehicle, however close their lags
            near = _window_lag([parts[j] for j in groups[g]], float(r[0]))
            if abs(e_start - float(np.median(near))) < BOOT_MATCH_S:
                hit = g
                break
        if hit is None:
            groups.append([i])
        else:
            groups[hit].append(i)
    return groups


def _group_by_order(parts: list[_Part], warns: list[str]) -> list[list[int]]:
    """Parts grouped into boots without a receive clock: each stream's boots matched from the last one back."""
    counts: dict[str, list[int]] = {}
    for i, p in enumerate(parts):
        counts.setdefault(p.key, []).append(i)
    nb = max((len(v) for v in counts.values()), default=0)
    if len({len(v) for v in counts.values()}) > 1:
        warns.append(
            "the streams restart a different number of times and the log has no receive clock: "
            "their boots were matched from the last one back"
        )
    groups: list[list[int]] = [[] for _ in range(nb)]
    for v in counts.values():
        for k, i in enumerate(v):
            groups[nb - len(v) + k].append(i)
    return groups


def _boot_offsets(
    parts: list[_Part], groups: list[list[int]], with_receive: bool, warns: list[str]
) -> tuple[list[float], list[str]]:
    """The offset (s) of each boot, and how it was found: by the receive clock when it has one, else one
    sample interval after the last."""
    dt = float(np.median([float(np.median(np.diff(p.t))) for p in parts if p.t.shape[0] > 1] or [0.02]))
    boot_off = [0.0]
    placed = ["log start"][: len(groups)]
    for g in range(1, len(groups)):
        prev = groups[g - 1]
        t_end = max(float(parts[i].t[-1]) for i in prev) + boot_off[-1]
        t_start = min(float(parts[i].t[0]) for i in groups[g])
        off = t_end + dt - t_start
        how = "one interval after the previous boot"
        if with_receive:
            e_end = float(np.median(np.concatenate([_lag(parts[i], slice(-_EDGE, None)) for i in prev])))
            e_start = float(np.median(np.concatenate([_lag(parts[i], slice(_EDGE)) for i in groups[g]])))
            by_receive = boot_off[-1] + e_start - e_end
            if by_receive + t_start > t_end:
                off, how = by_receive, "receive clock"
            else:
                warns.append(
                    f"boot {g + 1} would start before boot {g} ends by the receive clock: placed one interval after it"
                )
        boot_off.append(off)
        placed.append(how)
    return boot_off, placed


def _receive(p: _Part) -> NDArray[np.float64]:
    """The receive clock of a part that has one, s."""
    assert p.r is not None
    return p.r


def _lag(p: _Part, which: slice = slice(None)) -> NDArray[np.float64]:
    """Receive minus vehicle time of samples ``which`` of a part that has a receive clock, s."""
    return _receive(p)[which] - p.t[which]


def different_base(t_a: NDArray, t_b: NDArray) -> bool:
    """Whether two vehicle clocks are on different bases (e.g. boot time and Unix time).

    Decided on the vehicle clocks alone: within one base, the median times of
    two streams of one log are within their spans of each other.
    """
    span = float(np.ptp(t_a) + np.ptp(t_b))
    return abs(float(np.median(t_a) - np.median(t_b))) > max(BASE_FACTOR * span, BASE_MIN_S)


def align_by_receive(t_ref: NDArray, r_ref: NDArray, t: NDArray, r: NDArray) -> float | None:
    """Offset to add to ``t`` to put it on ``t_ref``'s base, through the receive clock.

    Each sample is matched with the reference's time at the same receive
    time (interpolated), so a receive clock that drifts or a stream that
    covers part of the log does not bias it; the median of the matches is
    the offset. None when the two do not overlap in receive time.
    """
    o = np.argsort(r_ref, kind="stable")
    rr, tr = r_ref[o], t_ref[o]
    inside = (r >= rr[0]) & (r <= rr[-1])
    if not np.any(inside):
        return None
    return float(np.median(np.interp(r[inside], rr, tr) - t[inside]))
