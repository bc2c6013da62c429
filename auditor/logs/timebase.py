"""One time base for every quantity of a vehicle.

A log's vehicle clock is the truth about *when* a sample was taken, and it
is shared by every message of the vehicle: two samples the vehicle stamped
with the same boot time must land on the same series time, whatever stream
they came in. This module turns the raw clocks of several streams into that
common time base.

Per stream (:func:`clean_clock`), on the vehicle clock alone:

- **outliers**: a run of at most :data:`OUTLIER_MAX_RUN` samples stamped more
  than ``RESET_S`` ahead of the sample after them, while that sample
  continues the sequence before them (one CRC-valid frame stamped 4e6 s
  ahead, a corrupt DataFlash ``TimeMS``), is dropped and counted;
- **stale samples**: a step back of more than ``RESET_S`` whose stream comes
  back above the latest time already covered within a few samples (fewer
  than :data:`STALE_DENSITY` times what the stream's rate would give over
  the depth of the step, at most :data:`STALE_MAX_SAMPLES`) is late or
  repeated data: those samples are dropped and counted. A new boot cannot
  do that: its clock runs at 1 s/s, so it needs the full depth of the step
  to get back above the old time;
- **resets**: any other step back of more than ``RESET_S`` starts a new boot;
- within a boot, a sample not later than every earlier one (a duplicate or
  a step back of up to ``RESET_S``) is dropped and counted.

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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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

_EDGE = 20  # samples at each end of a boot its receive-minus-vehicle time is measured on


@dataclass(frozen=True)
class CleanClock:
    """Result of :func:`clean_clock`.

    Attributes
    ----------
    keep : ndarray of bool, shape (n,)
        Samples kept.
    t_s : ndarray, shape (n,)
        This stream alone on one continuous time, s (boots laid end to end
        by :func:`common_time` on this stream only); only ``t_s[keep]`` is
        meaningful and strictly increasing.
    boot : ndarray of int, shape (n,)
        Boot of each sample (0, 1, ... in file order; -1 where dropped).
    resets, steps_back, duplicates, stale, outliers : int
        Counts: new boots, small steps back, repeated times, stale samples
        (late or repeated data after a larger step back), isolated outliers.
    segment_offsets_s : tuple of float
        Offset added to each boot's vehicle time in ``t_s``.
    """

    keep: NDArray[np.bool_]
    t_s: NDArray[np.float64]
    boot: NDArray[np.int64]
    resets: int
    steps_back: int
    duplicates: int
    stale: int
    outliers: int
    segment_offsets_s: tuple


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
    for w in range(1, OUTLIER_MAX_RUN + 1):
        if n < w + 2:
            break
        low = np.lib.stride_tricks.sliding_window_view(t, w).min(axis=1)  # low[i] = min t[i:i+w]
        prev, run, nxt = t[: n - w - 1], low[1 : n - w], t[w + 1 :]
        i = np.flatnonzero((nxt > prev) & (run > nxt + reset_s)) + 1
        np.add.at(mark, i, 1)
        np.add.at(mark, i + w, -1)
    out |= np.cumsum(mark[:n]) > 0
    if n >= 3 and t[0] > t[1] + reset_s and t[2] > t[1]:
        out[0] = True  # the first sample alone ahead of all the rest
    return out


def clean_clock(t_s, receive_s=None, reset_s: float = RESET_S) -> CleanClock:
    """Classify the samples of one stream's vehicle clock.

    Parameters
    ----------
    t_s : array_like, shape (n,)
        Vehicle time of each sample in file order, s.
    receive_s : array_like, shape (n,), optional
        Receive time of each sample, s; only used to lay boots end to end in
        ``CleanClock.t_s`` (see :func:`common_time`).
    reset_s : float
        Steps back up to this are dropped as jitter; larger ones are stale
        data or a reset.

    Returns
    -------
    CleanClock

    Raises
    ------
    LogFormatError
        When the clock steps back more than :data:`MAX_CLOCK_EVENTS` times
        (no vehicle clock to speak of); the message has no file name, the
        caller adds it.
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = t.shape[0]
    if n == 0:
        return CleanClock(np.zeros(0, bool), t, np.zeros(0, np.int64), 0, 0, 0, 0, 0, ())
    out = _outliers(t, reset_s)
    idx = np.flatnonzero(~out)
    tt = t[idx]
    m = tt.shape[0]
    rate = 1.0 / median_interval_s(tt)
    triggers = np.flatnonzero(np.diff(tt) < -reset_s) + 1
    if triggers.shape[0] > MAX_CLOCK_EVENTS:
        raise LogFormatError(f"vehicle clock unusable: it steps back {triggers.shape[0]} times in {n} samples")
    drop = np.zeros(m, dtype=bool)
    starts = [0]
    run_max, scanned, boot_first, stale, late_out = -np.inf, 0, tt[0] if m else 0.0, 0, 0
    for k in triggers.tolist():
        if k < scanned:
            continue  # inside a stale run already dropped
        # the boot's latest time, without the last few samples when they stand above it (a spike
        # the vectorised pass missed because the sample after it is damaged too)
        cut = max(scanned, k - OUTLIER_MAX_RUN)
        if cut > scanned:
            run_max = max(run_max, float(np.max(tt[scanned:cut])))
        tail = np.arange(cut, k)
        spike = tail[tt[tail] > run_max + reset_s] if np.isfinite(run_max) else tail[:0]
        rest = np.setdiff1d(tail, spike)
        base = max([run_max] + tt[rest].tolist())
        scanned = k
        if tt[k] >= base - reset_s:
            drop[spike] = True
            late_out += spike.shape[0]
            run_max = base
            continue
        depth = base - tt[k]
        w_lim = int(min(STALE_DENSITY * depth * rate + 2, STALE_MAX_SAMPLES))
        above = np.flatnonzero(tt[k : k + w_lim + 1] > base)
        if above.size:
            drop[spike] = True
            late_out += spike.shape[0]
            drop[k : k + above[0]] = True
            stale += int(above[0])
            scanned = k + int(above[0])
            run_max = base
        elif k + w_lim + 1 >= m and tt[k] >= boot_first:
            drop[k:] = True  # the last few samples step back inside the span covered: stale
            stale += m - k
            scanned = m
            break
        else:
            starts.append(k)
            run_max, boot_first = float(tt[k]), float(tt[k])
    starts.append(m)
    boot_c = np.full(m, -1, dtype=np.int64)
    keep_c = np.zeros(m, dtype=bool)
    dup = back = 0
    for b, (a, z) in enumerate(zip(starts[:-1], starts[1:])):
        seg = np.where(drop[a:z], -np.inf, tt[a:z])
        prev = np.concatenate(([-np.inf], np.maximum.accumulate(seg)[:-1]))
        ok = (seg > prev) & ~drop[a:z]
        dup += int(np.count_nonzero((seg == prev) & ~drop[a:z]))
        back += int(np.count_nonzero((seg < prev) & ~drop[a:z]))
        keep_c[a:z] = ok
        boot_c[a:z][ok] = b
    keep = np.zeros(n, dtype=bool)
    keep[idx] = keep_c
    boot = np.full(n, -1, dtype=np.int64)
    boot[idx] = boot_c
    single = common_time({"s": (t, None if receive_s is None else np.asarray(receive_s, np.float64), keep, boot)})
    cont = np.where(keep, t + single.offsets["s"][np.maximum(boot, 0)], t)
    return CleanClock(
        keep, cont, boot, len(starts) - 2, back, dup, stale, int(np.count_nonzero(out)) + late_out,
        tuple(float(x) for x in single.offsets["s"]),
    )  # fmt: skip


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
    """

    offsets: dict
    boots: int
    boot_offsets_s: tuple
    warnings: tuple = ()


def _edges(t, r, n_edge=_EDGE):
    """Receive minus vehicle time, median over the first and the last n_edge samples."""
    e = r - t
    return float(np.median(e[:n_edge])), float(np.median(e[-n_edge:]))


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
    boot_off = _boot_offsets(parts, groups, with_receive, warns)
    offsets = {key: np.zeros(max([p.boot + 1 for p in parts if p.key == key], default=1)) for key in streams}
    for g, members in enumerate(groups):
        for i in members:
            offsets[parts[i].key][parts[i].boot] = boot_off[g]
    return CommonTime(offsets, max(len(groups), 1), tuple(boot_off), tuple(warns))


@dataclass(frozen=True)
class _Part:
    """The kept samples of one boot of one stream: vehicle time ``t`` and receive time ``r`` (s, or None)."""

    key: str
    boot: int
    t: NDArray[np.float64]
    r: NDArray[np.float64] | None


def _boot_parts(streams: dict) -> list[_Part]:
    """Every (stream, boot) that kept samples, in stream then boot order."""
    parts = []
    for key, (t, r, keep, boot) in streams.items():
        nb = int(boot[keep].max()) + 1 if np.any(keep) else 0
        for b in range(nb):
            sel = keep & (boot == b)
            if np.any(sel):
                parts.append(_Part(key, b, t[sel], None if r is None else r[sel]))
    return parts


def _group_by_receive(parts: list[_Part]) -> list[list[int]]:
    """Parts grouped into boots of the vehicle by the receive clock, groups in boot order.

    A part joins the latest group whose receive-minus-vehicle time, near the
    part's first receive stamp, matches its own within :data:`BOOT_MATCH_S`.
    """
    groups: list[list[int]] = []  # each: list of part indices, in boot order
    pooled: list[tuple[NDArray, NDArray]] = []  # per group: (r sorted, e = r - t)
    recv = [p.r for p in parts if p.r is not None]
    assert len(recv) == len(parts), "grouping by receive time needs every part's receive clock"
    for i in sorted(range(len(parts)), key=lambda i: recv[i][0]):
        t, r = parts[i].t, recv[i]
        e_start = _edges(t, r)[0]
        hit = None
        for g in range(len(groups) - 1, -1, -1):
            rg, eg = pooled[g]
            j = int(np.searchsorted(rg, r[0]))
            near = eg[max(0, j - _EDGE) : j + _EDGE] if j < rg.shape[0] else eg[-_EDGE:]
            if abs(e_start - float(np.median(near))) < BOOT_MATCH_S:
                hit = g
                break
        if hit is None:
            groups.append([i])
            pooled.append((r, r - t))
        else:
            groups[hit].append(i)
            rg = np.concatenate([recv[j] for j in groups[hit]])
            eg = np.concatenate([recv[j] - parts[j].t for j in groups[hit]])
            o = np.argsort(rg, kind="stable")
            pooled[hit] = (rg[o], eg[o])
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


def _boot_offsets(parts: list[_Part], groups: list[list[int]], with_receive: bool, warns: list[str]) -> list[float]:
    """The offset (s) of each boot: by the receive clock when it has one, else one sample interval after the last."""
    dt = float(np.median([float(np.median(np.diff(p.t))) for p in parts if p.t.shape[0] > 1] or [0.02]))
    boot_off = [0.0]
    for g in range(1, len(groups)):
        prev = groups[g - 1]
        t_end = max(float(parts[i].t[-1]) for i in prev) + boot_off[-1]
        t_start = min(float(parts[i].t[0]) for i in groups[g])
        off = t_end + dt - t_start
        if with_receive:
            e_end = float(np.median(np.concatenate([_lag(parts[i])[-_EDGE:] for i in prev])))
            e_start = float(np.median(np.concatenate([_lag(parts[i])[:_EDGE] for i in groups[g]])))
            by_receive = boot_off[-1] + e_start - e_end
            if by_receive + t_start > t_end:
                off = by_receive
            else:
                warns.append(
                    f"boot {g + 1} would start before boot {g} ends by the receive clock: placed one interval after it"
                )
        boot_off.append(off)
    return boot_off


def _lag(p: _Part) -> NDArray[np.float64]:
    """Receive minus vehicle time of a part that has a receive clock, s."""
    assert p.r is not None
    return p.r - p.t


def different_base(t_a: NDArray, t_b: NDArray) -> bool:
    """Whether two vehicle clocks are on different bases (e.g. boot time and Unix time).

    Decided on the vehicle clocks alone: within one base, the median times of
    two streams of one log are within their spans of each other.
    """
    span = float(np.ptp(t_a) + np.ptp(t_b))
    return abs(float(np.median(t_a) - np.median(t_b))) > max(BASE_FACTOR * span, BASE_MIN_S)


def align_by_receive(t_ref, r_ref, t, r) -> float | None:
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
