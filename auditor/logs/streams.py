"""From raw per-message streams to one FlightSeries on a common time base.

Every reader reduces its log to three :class:`Stream` objects (attitude,
body rates, specific force), each with the vehicle's own clock. This module
does what is common to all formats:

1. **clock cleaning and one time base** (:mod:`auditor.logs.timebase`):
   a wrapping ``time_boot_ms`` is unwrapped; a receive clock at a steady
   other speed (a simulator's) is rescaled to the vehicle clock's; isolated
   outlier stamps, stale (late or repeated) samples, duplicates and small
   steps back are dropped and counted; a lasting rise of the
   receive-minus-vehicle time, or a lasting step back, is a reset (a new
   boot), which makes the series not faithful. Every boot gets ONE offset, shared by all quantities of the
   vehicle and estimated from all streams together, so samples the vehicle
   stamped with the same time land on the same series time. Streams on
   different clock bases (boot time and Unix time) are aligned through the
   receive clock, and only they.
2. **segments**: a quantity's gap up to :data:`MAX_BRIDGE_S` (or up to
   ``GAP_FACTOR`` of its own median intervals, for a slow stream) is bridged
   by interpolation, with a warning; a longer one ends a segment. The
   series covers the stretches where every quantity is present; stretches
   shorter than :data:`MIN_SEGMENT_S` are dropped with a warning. Nothing is
   allocated for a gap.
3. **resampling** (:func:`resample`) onto ``t_s = t_seg + k / rate_hz``
   within each segment (``t_seg`` its start on the common time base, so
   ``t_s`` jumps by the gap's real length between segments). A source
   faster than 1.5 times the rate is averaged over each output interval (a
   box filter, so vibration does not alias into the cue); a slower one is
   interpolated linearly, and the series says so in ``warnings``. Angles
   are unwrapped before either; yaw stays unwrapped (continuous) in the
   result, roll and pitch are wrapped back to (-pi, pi].
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import LogFormatError
from auditor.core.series import MIN_FAITHFUL_RATE_HZ, Boot, BootEvidence, Clock, FlightSeries, Gap, GapCause
from auditor.logs.timebase import (
    RESET_S,
    CleanClock,
    CommonTime,
    align_by_receive,
    clean_clock,
    common_time,
    different_base,
    receive_rate,
    unwrap_counter,
)

__all__ = ["RESET_S", "CleanClock", "Stream", "assemble_series", "clean_clock", "find_gaps", "resample"]

DEFAULT_RATE_HZ = 50.0
"""Default output rate: well above the 0.1-5 Hz band washout filters and
actuator speed limits act on, and the usual ATTITUDE / IMU stream rate."""

MAX_BRIDGE_S = 1.0
"""The faithfulness limit for gaps, s: a longer gap is not bridged (for a
stream slower than GAP_FACTOR / MAX_BRIDGE_S, not one longer than
GAP_FACTOR of its intervals); the series is split there."""

MIN_SEGMENT_S = 0.25
MIN_SEGMENT_SAMPLES = 3
"""A stretch shorter than MIN_SEGMENT_S, or with fewer output samples, is too short to audit and dropped."""

MAX_SERIES_SAMPLES = 20_000_000
"""A series of more samples (111 h at 50 Hz, 1.6 GB) is refused before it is allocated."""

GAP_FACTOR = 5.0
GAP_MIN_S = 0.2
"""An interval is a gap when longer than GAP_FACTOR median intervals and GAP_MIN_S."""

QUANTITIES = ("attitude", "rates", "specific_force")


@dataclass(frozen=True)
class Stream:
    """One quantity as the log holds it, before cleaning.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Vehicle clock, s (boot time, or whatever the message carries).
    values : ndarray, shape (n, 3)
        SI values: rad (rpy), rad/s (body rates) or m/s^2 (specific force,
        body frame).
    source : str
        Description, e.g. ``"ATTITUDE.roll,pitch,yaw (rad)"``.
    receive_s : ndarray, shape (n,), optional
        Receive clock (tlog stamp), s since the Unix epoch.
    clock_field : str
        Name of the clock field, e.g. ``"time_boot_ms"``.
    clock_wrap_s : float, optional
        The period of the clock field when it is a counter that wraps
        (:data:`auditor.logs.timebase.UINT32_MS_PERIOD_S` for a uint32 ms
        ``time_boot_ms``), s; None for one that does not (uint64 us).
    """

    t_s: NDArray[np.float64]
    values: NDArray[np.float64]
    source: str
    receive_s: NDArray[np.float64] | None = None
    clock_field: str = ""
    clock_wrap_s: float | None = None


def find_gaps(t_s: NDArray, min_gap_s: float | None = None) -> list[tuple[float, float]]:
    """Intervals with no samples, as (start, length) in s.

    A gap is an interval longer than ``GAP_FACTOR`` median intervals and
    ``GAP_MIN_S`` (or longer than ``min_gap_s`` when given).
    """
    t = np.asarray(t_s, dtype=np.float64)
    if t.shape[0] < 3:
        return []
    d = np.diff(t)
    lim = min_gap_s if min_gap_s is not None else max(GAP_FACTOR * float(np.median(d)), GAP_MIN_S)
    i = np.flatnonzero(d > lim)
    return [(float(t[k]), float(d[k])) for k in i]


def median_rate_hz(t_s: NDArray) -> float:
    """Median sample rate, Hz (0 when fewer than two samples)."""
    d = np.diff(np.asarray(t_s, dtype=np.float64))
    d = d[d > 0]
    return float(1.0 / np.median(d)) if d.size else 0.0


def resample(
    t_src: NDArray,
    x_src: NDArray,
    t_out: NDArray,
    rate_hz: float,
    src_rate_hz: float | None = None,
    out: NDArray | None = None,
) -> NDArray:
    """Values on a uniform grid: box average or linear interpolation.

    Parameters
    ----------
    t_src : ndarray, shape (m,)
        Strictly increasing source times, s.
    x_src : ndarray, shape (m, k)
        Source values (continuous: unwrap angles first).
    t_out : ndarray, shape (n,)
        Uniform output times, s, within ``[t_src[0], t_src[-1]]``.
    rate_hz : float
        Output rate (``1 / (t_out[1] - t_out[0])``).
    src_rate_hz : float, optional
        The source's rate, Hz, when known (default: its median rate here).
    out : ndarray, shape (n, k), optional
        Where to write the result (a slice of a larger array).

    Returns
    -------
    x_out : ndarray, shape (n, k)
        Each output sample is the mean of the source samples within half an
        output interval of it when there is at least one (and the source is
        faster than 1.5 x ``rate_hz``), else the linear interpolation.
    """
    x_src = np.asarray(x_src)
    k = x_src.shape[1]
    if out is None:
        out = np.empty((t_out.shape[0], k))
    box = (median_rate_hz(t_src) if src_rate_hz is None else src_rate_hz) > 1.5 * rate_hz
    if box:
        h = 0.5 / rate_hz
        lo = np.searchsorted(t_src, t_out - h, side="left")
        hi = np.searchsorted(t_src, t_out + h, side="left")
        cnt = hi - lo
        some = cnt > 0
    for j in range(k):  # one column at a time: the temporaries are one column long
        x = np.asarray(x_src[:, j], dtype=np.float64)
        out[:, j] = np.interp(t_out, t_src, x)
        if box:
            cs = np.concatenate(([0.0], np.cumsum(x)))
            out[some, j] = ((cs[hi] - cs[lo]) / np.maximum(cnt, 1))[some]
    return out


def _intersect(a: list, b: list) -> list:
    """Intersection of two sorted lists of disjoint closed intervals ``(start, stop)``."""
    out, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if lo <= hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def _clock_counts(cleaned: dict) -> dict:
    """Steps back, duplicates, stale samples and outliers, counted once per clock (not per quantity)."""
    out = {"steps_back": 0, "duplicates": 0, "stale": 0, "outliers": 0}
    seen: list[NDArray] = []
    wraps = 0
    for q in QUANTITIES:
        t, c = cleaned[q]["t_raw"], cleaned[q]["clean"]
        if any(t.shape == u.shape and np.array_equal(t, u) for u in seen):
            continue  # the same message's clock (attitude and rates from ATTITUDE)
        seen.append(t)
        for k in out:
            out[k] += getattr(c, k)
        out["stale"] += cleaned[q]["repeated"]
        wraps += cleaned[q]["wraps"]
    return {**out, "wraps": wraps}


def _kept(a: NDArray, mask: NDArray[np.bool_]) -> NDArray:
    """``a[mask]``, or ``a`` itself when the mask keeps everything (a clean log: no copy)."""
    return a if mask.all() else a[mask]


RECEIVE_RESCALE = (0.5, 2.0)
"""A receive clock running slower or faster than this, s per s of the vehicle clock (a simulator's, run
faster or slower than real time), is rescaled to the vehicle clock's speed before it is used."""


def _receive_scale(streams: dict, warns: list) -> float | None:
    """The factor dividing every receive clock's advance, or None when the receive clock is not usable.

    Estimated on the attitude stream (one receive clock for the log); 1.0 where it runs near the vehicle
    clock's speed, its speed where it runs at a steady other one.
    """
    s = streams["attitude"]
    if s.receive_s is None:
        return None
    t, r = np.asarray(s.t_s, np.float64), np.asarray(s.receive_s, np.float64)
    fin = np.isfinite(t) & np.isfinite(r)
    rho = receive_rate(t[fin], r[fin])
    if rho is None or not 1e-3 <= rho <= 1e3:
        return None
    if np.count_nonzero(np.diff(r[fin]) < -1.0 * rho) > 0.01 * r.shape[0]:
        return None  # runs back often: no clock to judge the vehicle's by
    if RECEIVE_RESCALE[0] <= rho <= RECEIVE_RESCALE[1]:
        return 1.0
    warns.append(f"the receive clock runs at {rho:.3g} s per s of the vehicle clock (a simulator faster or slower "
                 "than real time): rescaled to the vehicle clock's speed before it is used")  # fmt: skip
    return rho


def _clean_all(streams: dict, name: str, warns: list) -> dict:
    """Finite samples of each stream, its clock classified (see :func:`auditor.logs.timebase.clean_clock`).

    A wrapping counter is unwrapped first; the receive clock (rescaled to the vehicle clock's speed where
    it runs at another) is used to find reboots and late packets when it is usable.
    """
    cleaned: dict[str, dict] = {}
    clocks: list[tuple[NDArray, CleanClock]] = []  # a clock shared by two streams is classified once
    unwrapped: list[tuple[NDArray, NDArray, int]] = []  # ... and unwrapped once
    scale = _receive_scale(streams, warns)
    r0 = None
    for q in QUANTITIES:
        s = streams[q]
        t_all = np.asarray(s.t_s, dtype=np.float64)
        v_all = np.asarray(s.values, dtype=np.float64)
        finite = np.isfinite(t_all)
        for j in range(v_all.shape[1]):
            finite &= np.isfinite(v_all[:, j])
        if not finite.all():
            warns.append(f"{q}: dropped {int(np.count_nonzero(~finite))} samples with NaN or infinite values")
        t, v = _kept(t_all, finite), _kept(v_all, finite)
        r = None if s.receive_s is None else _kept(np.asarray(s.receive_s, dtype=np.float64), finite)
        if r is not None and scale is not None and scale != 1.0:
            r0 = float(r[0]) if r0 is None else r0
            r = r0 + (r - r0) / scale
        if s.clock_wrap_s:
            t = _unwrapped_clock(s, q, t, r if scale is not None else None, unwrapped, warns)
        r_detect = r if scale is not None else None
        try:
            c = next((c for u, c in clocks if u is t), None) or clean_clock(t, r_detect)
            clocks.append((t, c))
            n_rep = 0
            if c.resets:
                t, v, r, c, n_rep = _without_repeats(t, v, r, r_detect, c)
        except LogFormatError as e:
            raise LogFormatError(f"{name}: {q} ({s.source}): {e}") from None
        if np.count_nonzero(c.keep) < 2:
            n_ok = int(np.count_nonzero(c.keep))
            raise LogFormatError(f"{name}: too few usable {q} samples ({n_ok}) from {s.source}")
        same = [p for p in cleaned if cleaned[p]["t_raw"].shape == t.shape and np.array_equal(cleaned[p]["t_raw"], t)]
        if (c.stale or n_rep or c.outliers or c.steps_back or c.duplicates) and not same:  # once per clock
            warns.append(
                f"{s.clock_field or q} ({q}): dropped {c.outliers} isolated outlier stamp(s) (far ahead of their "
                f"neighbours), {c.stale + n_rep} stale sample(s) (a step back into the time already covered: late or "
                f"repeated data), {c.steps_back} small step(s) back and {c.duplicates} duplicate time(s)"
            )
        wraps = next((u[2] for u in unwrapped if u[1] is t), 0)
        cleaned[q] = {"t_raw": t, "v": v, "r": r, "clean": c, "repeated": n_rep, "wraps": wraps}
    return cleaned


def _unwrapped_clock(s: Stream, q: str, t: NDArray, r: NDArray | None, done: list, warns: list) -> NDArray:
    """Stream ``s``'s clock ``t`` with its counter's wraps undone (:func:`unwrap_counter`), once per clock
    (``done`` holds ``(t, unwrapped, wraps)`` of the clocks seen), with a note for each clock that wrapped."""
    hit = next((u for u in done if u[0] is t), None)
    if hit is None:
        assert s.clock_wrap_s is not None
        hit = (t, *unwrap_counter(t, s.clock_wrap_s, r))
        done.append(hit)
        if hit[2]:
            warns.append(f"{s.clock_field or q}: the counter wrapped {hit[2]} time(s) (its period is "
                         f"{s.clock_wrap_s / 86400:.3g} days) and was unwrapped: the flight goes on across it, "
                         "nothing lost")  # fmt: skip
    return hit[1]


def _without_repeats(
    t: NDArray, v: NDArray, r: NDArray | None, r_detect: NDArray | None, c: CleanClock
) -> tuple[NDArray, NDArray, NDArray | None, CleanClock, int]:
    """A clock with resets, without the records repeated bit for bit when that removes resets.

    A block of records logged twice steps back into the time it covered, and one longer than the stale
    rule looks at reads as a reboot; a reboot does not repeat the old boot's values bit for bit. Such
    records (with the same receive stamp, where the log has one: a copy received again later is the
    receive clock's to place) are stale. Either copy may be the one out of place: drop the one whose
    removal leaves the fewest resets, then the fewest samples dropped.

    Returns ``(t, v, r, clean, repeated)``.
    """
    key = np.column_stack((t, v if r is None else np.column_stack((v, r))))
    later = _repeated_rows(key)
    if not later.any():
        return t, v, r, c, 0
    best: tuple[int, int, NDArray[np.bool_] | None, CleanClock] = (c.resets, c.stale, None, c)
    for rep in (later, _repeated_rows(key[::-1])[::-1]):
        c2 = clean_clock(t[~rep], None if r_detect is None else r_detect[~rep])
        best = min(best, (c2.resets, c2.stale, rep, c2), key=lambda b: b[:2])
    if best[2] is None:
        return t, v, r, c, 0
    rep = best[2]
    return t[~rep], v[~rep], None if r is None else r[~rep], best[3], int(np.count_nonzero(rep))


def _unwrapped(v: NDArray) -> NDArray:
    """``np.unwrap(v, axis=0)``, a column at a time (its temporaries are one column long).

    A column with no step of half a turn or more (roll and pitch, nearly
    always) is its own unwrapping: ``np.unwrap`` adds a correction of zeros
    then, which is done here without computing it (the same values, -0.0
    made 0.0 as there; a NaN step takes ``np.unwrap``).
    """
    out = np.empty(v.shape)
    for j in range(v.shape[1]):
        col = v[:, j]
        if np.all(abs(np.diff(col)) < np.pi):  # np.unwrap's own test of a step (discont = period / 2)
            out[:, j] = col
            out[1:, j] += 0.0
        else:
            out[:, j] = np.unwrap(col)
    return out


def _repeated_rows(rows: NDArray) -> NDArray[np.bool_]:
    """True for each row of ``rows`` (n, k) that equals an earlier row, bit for bit."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    if rows.shape[0] < 2:
        return np.zeros(rows.shape[0], dtype=bool)
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    _, first = np.unique(keys, return_index=True)
    rep = np.ones(rows.shape[0], dtype=bool)
    rep[first] = False
    return rep


def _common_base(cleaned: dict, name: str, warns: list) -> tuple[dict[str, tuple[NDArray, NDArray]], CommonTime, list]:
    """Each quantity's kept samples on the attitude stream's time base, one offset per boot.

    Returns ``({q: (T, values)}, common_time, boot_starts)``, ``boot_starts`` the
    common time (s) at which each boot after the first starts.
    """
    ref = cleaned["attitude"]
    t_ref_kept = _kept(ref["t_raw"], ref["clean"].keep)
    same = [q for q in QUANTITIES
            if not different_base(_kept(cleaned[q]["t_raw"], cleaned[q]["clean"].keep), t_ref_kept)]  # fmt: skip
    ct = common_time({q: (cleaned[q]["t_raw"], cleaned[q]["r"], cleaned[q]["clean"].keep, cleaned[q]["clean"].boot)
                      for q in same})  # fmt: skip
    warns.extend(ct.warnings)
    out: dict[str, tuple[NDArray, NDArray]] = {}
    for i, q in enumerate(same):
        c, t_raw, off = cleaned[q]["clean"], cleaned[q]["t_raw"], ct.offsets[q]
        # a clock two streams share, placed with the same offsets, is placed once
        p = next((p for p in same[:i] if cleaned[p]["t_raw"] is t_raw and cleaned[p]["clean"] is c
                  and np.array_equal(ct.offsets[p], off)), None)  # fmt: skip
        if p is not None:
            T = out[p][0]
        elif not off.any():
            T = _kept(t_raw, c.keep)  # one boot, no offset: the vehicle time itself
        else:
            T = _kept(t_raw, c.keep) + off[_kept(c.boot, c.keep)]
        out[q] = (T, _kept(cleaned[q]["v"], c.keep))
    starts = _boot_starts(cleaned, same, ct)
    for q in QUANTITIES:
        if q not in same:
            out[q] = _align_other_base(cleaned, q, out["attitude"][0], starts, name)
            warns.append(f"{q}: its clock is on another base than attitude's; aligned through the receive clock")
    for q in QUANTITIES:  # a boot placed by a broken receive clock could still overlap: keep time increasing
        T, v = out[q]
        if np.all(T[1:] > T[:-1]):
            continue
        prev = np.concatenate(([-np.inf], np.maximum.accumulate(T)[:-1]))
        ok = prev < T
        if not ok.all():
            warns.append(f"{q}: {int(np.count_nonzero(~ok))} sample(s) fell before earlier ones after the boots "
                         "were placed, and were dropped")  # fmt: skip
        out[q] = (_kept(T, ok), _kept(v, ok))
    return out, ct, starts


def _boot_starts(cleaned: dict, same: list, ct: CommonTime) -> list[float]:
    """Common time (s) at which each boot after the first starts: nothing is bridged across a reboot."""
    starts = []
    for g in range(1, ct.boots):
        firsts = [cleaned[q]["t_raw"][cleaned[q]["clean"].keep & (cleaned[q]["clean"].boot == b)][0] + ct.offsets[q][b]
                  for q in same for b in range(ct.offsets[q].shape[0])
                  if ct.offsets[q][b] == ct.boot_offsets_s[g] and np.any(cleaned[q]["clean"].boot == b)]  # fmt: skip
        if firsts:
            starts.append(min(firsts))
    return starts


def _align_other_base(cleaned: dict, q: str, T_ref: NDArray, starts: list, name: str) -> tuple[NDArray, NDArray]:
    """Quantity ``q``, whose clock has another base than attitude's, put on attitude's through the receive clock.

    One offset per piece: per boot of this stream, and per boot of the
    attitude's (by receive time). ``T_ref`` is attitude's common time (s).
    """
    ref = cleaned["attitude"]
    c, t, r = cleaned[q]["clean"], cleaned[q]["t_raw"], cleaned[q]["r"]
    what = f"{name}: {q} and attitude are on different clock bases (median {np.median(t[c.keep]):.6g} s and " \
           f"{np.median(ref['t_raw'][ref['clean'].keep]):.6g} s)"  # fmt: skip
    if r is None or ref["r"] is None:
        raise LogFormatError(f"{what} and the log has no receive clock to align them")
    r_ref = ref["r"][ref["clean"].keep]
    g_ref = np.searchsorted(np.asarray(starts), T_ref, side="right")
    r_starts = np.array([r_ref[g_ref == g].min() for g in range(1, len(starts) + 1) if np.any(g_ref == g)])
    g_s = np.searchsorted(r_starts, r, side="right")
    T, vals = [], []
    for b in range(int(c.boot[c.keep].max()) + 1):
        for g in range(len(r_starts) + 1):
            sel = c.keep & (c.boot == b) & (g_s == g)
            if not np.any(sel):
                continue
            ins = g_ref == g
            off = align_by_receive(T_ref[ins], r_ref[ins], t[sel], r[sel]) if np.any(ins) else None
            if off is None:
                off = align_by_receive(T_ref, r_ref, t[sel], r[sel])
            if off is None:
                raise LogFormatError(f"{what} and they do not overlap in receive time")
            T.append(t[sel] + off)
            vals.append(cleaned[q]["v"][sel])
    return np.concatenate(T), np.concatenate(vals)


def _coverage(T: NDArray, split_s: float, cuts: Sequence[float] = ()) -> list[tuple[float, float]]:
    """Closed intervals a quantity covers without a gap longer than ``split_s`` or a boot start in ``cuts``."""
    gap = np.diff(T) > split_s
    for c in cuts:
        gap |= (T[:-1] < c) & (T[1:] >= c)
    cut = np.flatnonzero(gap)
    starts = np.concatenate(([0], cut + 1))
    stops = np.concatenate((cut, [T.shape[0] - 1]))
    return list(zip(T[starts].tolist(), T[stops].tolist()))


def _stretches(
    placed: dict, split: dict, boot_starts: list, rate: float, name: str, warns: list
) -> tuple[list[tuple[float, float]], list[int]]:
    """The stretches every quantity covers without a gap, each long enough to audit.

    Returns ``(cover, lengths)``: ``(start_s, stop_s)`` of each stretch, on
    the common time base, and the samples it holds at ``rate`` Hz.
    """
    cover: list | None = None
    for q in QUANTITIES:
        cq = _coverage(placed[q][0], split[q], boot_starts)
        cover = cq if cover is None else _intersect(cover, cq)
    if not cover:
        raise LogFormatError(f"{name}: attitude, rates and specific force do not overlap in time")
    lengths = [int(np.floor((b - a) * rate + 1e-9)) + 1 for a, b in cover]
    ok = [(b - a) >= MIN_SEGMENT_S and m >= MIN_SEGMENT_SAMPLES for (a, b), m in zip(cover, lengths)]
    if not any(ok):
        raise LogFormatError(
            f"{name}: no stretch of at least {MIN_SEGMENT_S:g} s where attitude, rates and specific force are all "
            "present without a gap"
        )
    if not all(ok):
        short = [b - a for (a, b), k in zip(cover, ok) if not k]
        warns.append(f"{len(short)} stretch(es) shorter than {MIN_SEGMENT_S:g} s between gaps "
                     f"({sum(short):.3g} s in all) are too short to audit and were dropped")  # fmt: skip
    cover = [c for c, k in zip(cover, ok) if k]
    lengths = [m for m, k in zip(lengths, ok) if k]
    if sum(lengths) > MAX_SERIES_SAMPLES:
        raise LogFormatError(
            f"{name}: the series would hold {sum(lengths)} samples at {rate:g} Hz, over the limit of "
            f"{MAX_SERIES_SAMPLES}; use a lower rate"
        )
    return cover, lengths


def _rate_warnings(q: str, native_hz: float, rate: float, warns: list) -> bool:
    """Warn when quantity ``q``'s native rate (Hz) is too low for the output ``rate`` (Hz) or for an audit.

    Returns False when the rate is too slow for a faithful audit.
    """
    if native_hz < MIN_FAITHFUL_RATE_HZ:  # one warning, not this and the interpolation's
        warns.append(
            f"{q} at {native_hz:g} Hz is below {MIN_FAITHFUL_RATE_HZ:g} Hz: too slow for a faithful audit "
            f"(interpolated linearly to {rate:g} Hz; motion above {native_hz / 2:g} Hz, which drives actuator "
            "speed and force, is missing)"
        )
        return False
    if native_hz < rate / 1.5:
        warns.append(
            f"{q}: the log holds it at {native_hz:g} Hz; interpolated linearly to {rate:g} Hz, "
            f"so nothing above {native_hz / 2:g} Hz is in the series"
        )
    return True


def _gap_warnings(q: str, tq: NDArray, split_s: float, warns: list) -> list:
    """Quantity ``q``'s gaps as ``(q, t_start_s, length_s, bridged)``; a warning for those bridged."""
    gaps = find_gaps(tq)
    bridged = [g for g in gaps if g[1] <= split_s]
    if bridged:
        worst = max(bridged, key=lambda g: g[1])
        warns.append(
            f"{q}: {len(bridged)} gap(s) in the data up to {split_s:.3g} s, longest {worst[1]:.3g} s at "
            f"t = {worst[0]:.3f} s; bridged by linear interpolation"
        )
    return [(q, round(g[0], 6), round(g[1], 6), g[1] <= split_s) for g in gaps]


def assemble_series(
    streams: dict,
    *,
    name: str,
    rate_hz: float | None = None,
    warnings: Sequence[str] = (),
    extra_sources: dict | None = None,
    implausible: dict | None = None,
) -> FlightSeries:
    """Clean, align and resample the three streams into a FlightSeries.

    Parameters
    ----------
    streams : dict
        ``"attitude"``, ``"rates"``, ``"specific_force"`` -> :class:`Stream`.
    name : str
        File name, for messages and reports.
    rate_hz : float, optional
        Output rate, Hz; default :data:`DEFAULT_RATE_HZ`.
    warnings : sequence of str
        Reader warnings to carry (skipped bytes, chosen vehicle, ...).
    extra_sources : dict, optional
        More entries for ``sources`` (e.g. ``"vehicle"``).
    implausible : dict, optional
        Quantity -> samples the reader dropped as physically implausible
        (:func:`auditor.logs.sanity.implausible_counts`), for ``clock``.

    Returns
    -------
    FlightSeries
        With ``segments`` (one per stretch between gaps too long to bridge)
        and a :class:`~auditor.core.series.Clock` with every field filled:
        ``boots``, ``gap_causes``, ``wraps``, ``resets`` (per vehicle),
        ``steps_back``, ``duplicates``, ``stale``, ``outliers`` (per clock),
        ``gaps`` (count of gaps of any quantity), ``gap_list`` (``(t_start_s,
        length_s)`` of each gap between segments, in series time: ``t_start_s``
        is the last sample before it), ``quantity_gaps`` (``(quantity,
        t_start_s, length_s, bridged)``), ``boot_offsets_s``, ``t0_s``.

    Raises
    ------
    LogFormatError
        When a quantity has fewer than two usable samples, the quantities
        never overlap for :data:`MIN_SEGMENT_S`, or the series would exceed
        :data:`MAX_SERIES_SAMPLES`.
    """
    rate = float(rate_hz) if rate_hz is not None else DEFAULT_RATE_HZ
    if not np.isfinite(rate) or rate <= 0:
        raise LogFormatError(f"{name}: expected a positive rate in Hz, got {rate_hz}")
    warns = list(warnings)
    ref = streams["attitude"]
    cleaned = _clean_all(streams, name, warns)
    placed, ct, boot_starts = _common_base(cleaned, name, warns)
    boots, boot_offsets = ct.boots, ct.boot_offsets_s
    if boots > 1:
        warns.append(_reboot_warning(ct))
    split = {q: max(MAX_BRIDGE_S, GAP_FACTOR * float(np.median(np.diff(placed[q][0])))) for q in QUANTITIES}
    cover, lengths = _stretches(placed, split, boot_starts, rate, name, warns)
    n_out = sum(lengths)
    t0 = cover[0][0]
    # Work in time from t0: clocks near the Unix epoch (PX4 SITL) hold ~1.7e9 s,
    # where a float64 resolves only ~0.2 us, and t0 + k/rate - t0 would not be uniform.
    t_out = np.concatenate([np.asarray(a - t0) + np.arange(m) / rate for (a, _), m in zip(cover, lengths)])
    bounds = np.cumsum([0] + lengths)
    segments = tuple(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
    seg_t = [t_out[i0:i1] for i0, i1 in segments]
    rates: dict[str, float] = {}
    out: dict[str, NDArray] = {}
    faithful, qgaps = True, []
    for q in QUANTITIES:
        T, vq = placed.pop(q)
        tq = T - t0
        if q == "attitude":
            vq = _unwrapped(vq)
        rates[q] = round(median_rate_hz(tq), 3)
        col = np.empty((n_out, vq.shape[1]))
        for (a, b), grid, (i0, i1) in zip(cover, seg_t, segments):
            lo = max(int(np.searchsorted(T, a, side="left")) - 1, 0)
            hi = int(np.searchsorted(T, b, side="right")) + 1
            resample(tq[lo:hi], vq[lo:hi], grid, rate, src_rate_hz=rates[q], out=col[i0:i1])
        del vq
        out[q] = col
        lost = (t0 - T[0]) + (T[-1] - cover[-1][1])
        if lost > split[q]:
            warns.append(f"{q}: {lost:.3g} s of it lie before or after the stretch every quantity covers "
                         "and are not in the series")  # fmt: skip
        faithful &= _rate_warnings(q, rates[q], rate, warns)
        qgaps += _gap_warnings(q, tq, split[q], warns)
    gap_list = [Gap(float(t_out[a - 1]), float(t_out[a] - t_out[a - 1])) for a, _ in segments[1:]]
    boot_list = _boots(cleaned, ct, [b - t0 for b in boot_starts], t_out)
    faithful &= boots == 1  # a reboot: the platform would have had to stop and start again
    if gap_list:
        faithful = False
        worst = max(gap_list, key=lambda g: g[1])
        warns.append(
            f"{len(gap_list)} gap(s) too long to bridge (longest {worst[1]:.3g} s at t = {worst[0]:.3f} s): the series "
            f"is split into {len(segments)} segments; nothing is invented across a gap, and the audit cannot see "
            "what happened in one"
        )
    rpy = out["attitude"]  # resampled unwrapped: wrap roll and pitch back to (-pi, pi]
    for i in range(0, n_out, 1 << 16):  # in blocks: the complex temporaries stay small
        block = rpy[i : i + (1 << 16), :2]
        block[:] = np.angle(np.exp(1j * block))
    clock = Clock(field=ref.clock_field, t0_s=float(t0), resets=boots - 1, **_clock_counts(cleaned),
                  gaps=len(qgaps), gap_list=tuple(gap_list), gap_causes=_gap_causes(gap_list, boot_list, qgaps),
                  quantity_gaps=tuple(qgaps), boot_offsets_s=tuple(float(x) for x in boot_offsets),
                  boots=boot_list, implausible=implausible)  # fmt: skip
    sources = {q: streams[q].source for q in QUANTITIES}
    sources["time"] = f"{ref.clock_field} (vehicle clock), resampled to {rate:g} Hz"
    if extra_sources:
        sources.update(extra_sources)
    return FlightSeries(
        t_s=t_out,
        rpy=rpy,
        omega_body=out["rates"],
        f_body=out["specific_force"],
        sources=sources,
        warnings=tuple(warns),
        name=name,
        native_rate_hz=rates,
        faithful=faithful,
        clock=clock,
        segments=segments,
    )


def _reboot_warning(ct: CommonTime) -> str:
    """One line on the reboots and how each boot was placed (as :attr:`CommonTime.placed_by` says)."""
    later = list(ct.placed_by[1:])
    by_rx = [g + 2 for g, how in enumerate(later) if how == "receive clock"]
    if len(by_rx) == len(later):
        how = "from the receive clock (the pause of each reboot kept as a gap of its real length)"
    elif not by_rx:
        how = "one interval after the previous boot (the real pause is unknown)"
    else:
        how = (f"from the receive clock for boot(s) {', '.join(map(str, by_rx))}, one interval after the previous "
               "boot for the others")  # fmt: skip
    return (f"the vehicle clock has {ct.boots - 1} reset(s) (reboot): each boot placed with one offset for every "
            f"quantity, {how}; a reboot makes the audit not faithful")  # fmt: skip


def _boots(cleaned: dict, ct: CommonTime, starts: list, t_out: NDArray) -> tuple[Boot, ...]:
    """The boots of the vehicle as series data: ``boot`` (1, 2, ... as the warnings number them),
    ``t_start_s`` and ``t_end_s`` (its first and last series sample, s; None when none of its samples is
    in the series), ``placed_by`` and ``evidence`` (:attr:`auditor.logs.timebase.CleanClock.evidence`
    of its attitude stream, or of the first stream that has the boot)."""
    bounds = [-np.inf, *starts, np.inf]
    out = []
    for g in range(ct.boots):
        members = dict(ct.members[g]) if g < len(ct.members) else {}
        key = "attitude" if "attitude" in members else next(iter(members), None)
        ev = cleaned[key]["clean"].evidence[members[key]] if key is not None else {}
        lo, hi = (bounds[g], bounds[g + 1]) if g + 1 < len(bounds) else (np.inf, np.inf)
        i0 = int(np.searchsorted(t_out, lo - 1e-9, side="left"))
        i1 = int(np.searchsorted(t_out, hi - 1e-9, side="left"))
        inside = i1 > i0
        out.append(Boot(boot=g + 1, t_start_s=float(t_out[i0]) if inside else None,
                        t_end_s=float(t_out[i1 - 1]) if inside else None,
                        placed_by=ct.placed_by[g] if g < len(ct.placed_by) else "log start",
                        evidence=BootEvidence(**ev) if ev else None))  # fmt: skip
    return tuple(out)


def _gap_causes(gap_list: list, boots: tuple[Boot, ...], qgaps: list) -> tuple[GapCause, ...]:
    """Why each gap between segments is there: ``cause`` ``"reboot"`` (a boot starts after it) or
    ``"no_samples"`` (the link or the logging stopped), and ``quantities``, those without a sample in it."""
    starts = [b.t_start_s for b in boots[1:] if b.t_start_s is not None]
    out = []
    for a, length in gap_list:
        b = a + length
        missing = sorted({q for q, t, ln, bridged in qgaps if not bridged and t < b - 1e-9 and t + ln > a + 1e-9})
        cause = "reboot" if any(a < s <= b + 1e-9 for s in starts) else "no_samples"
        out.append(GapCause(cause, tuple(q for q in QUANTITIES if q in missing)))
    return tuple(out)


def rpy_from_quaternions(q: NDArray) -> NDArray:
    """ZYX Euler angles from Hamilton quaternions ``(w, x, y, z)``.

    Parameters
    ----------
    q : ndarray, shape (n, 4)
        Rotation body -> NED, scalar first (normalised here).

    Returns
    -------
    rpy : ndarray, shape (n, 3)
        Roll, pitch, yaw, rad.
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack((roll, pitch, yaw))


def pick(candidates: list[tuple[Any, int]], min_ratio: float = 1.2) -> Any:
    """The preferred candidate, unless a later one has clearly more samples.

    Parameters
    ----------
    candidates : list of (Stream, n_samples)
        In order of preference; empty entries already removed.
    min_ratio : float
        A later candidate wins when it has more than ``min_ratio`` times the
        samples of the current choice.

    Returns
    -------
    object
        The chosen candidate's first item (a Stream, or a reader's tuple
        holding one); None when there is none, which the readers rule out
        before they ask.
    """
    best = None
    for c in candidates:
        if best is None or c[1] > min_ratio * best[1]:
            best = c
    return None if best is None else best[0]
