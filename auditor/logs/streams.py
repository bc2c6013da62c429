"""From raw per-message streams to one FlightSeries on a uniform time base.

Every reader reduces its log to three :class:`Stream` objects (attitude,
body rates, specific force), each with the vehicle's own clock. This module
does what is common to all formats:

1. **clock cleaning** (:func:`clean_clock`): a step back of more than
   ``RESET_S`` is a reset (reboot) and starts a new segment; within a
   segment a sample whose time is not later than every earlier one (a
   duplicate or a small step back) is dropped and counted. Segments are laid
   end to end: the gap between them is the receive-clock gap when the log
   has one (tlog), else one median interval.
2. **alignment**: streams on different clock bases (e.g. boot time and
   Unix time) are put on the attitude stream's base through the receive
   clock; streams on the same base are left alone.
3. **resampling** (:func:`resample`) onto ``t_s = k / rate_hz`` over the
   span every quantity covers. A source faster than 1.5 times the rate is
   averaged over each output interval (a box filter, so vibration does not
   alias into the cue); a slower one is interpolated linearly, and the
   series says so in ``warnings``. Angles are unwrapped before either; yaw
   stays unwrapped (continuous) in the result, roll is wrapped back to
   (-pi, pi].
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.errors import LogFormatError
from auditor.logs.series import FlightSeries

DEFAULT_RATE_HZ = 50.0
"""Default output rate: well above the 0.1-5 Hz band washout filters and
actuator speed limits act on, and the usual ATTITUDE / IMU stream rate."""

MIN_FAITHFUL_RATE_HZ = 10.0
"""Below this source rate an audit is not faithful: motion above half the
rate (5 Hz at 10 Hz), which drives actuator speed and force, is absent."""

RESET_S = 1.0
"""A step back in vehicle time larger than this is a clock reset (reboot)."""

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
    """

    t_s: NDArray[np.float64]
    values: NDArray[np.float64]
    source: str
    receive_s: NDArray[np.float64] | None = None
    clock_field: str = ""


@dataclass(frozen=True)
class CleanClock:
    """Result of :func:`clean_clock`.

    Attributes
    ----------
    keep : ndarray of bool, shape (n,)
        Samples kept (strictly increasing time within and across segments).
    t_s : ndarray, shape (n,)
        Continuous time, s, on the first segment's clock (for all samples;
        only ``t_s[keep]`` is strictly increasing).
    resets, steps_back, duplicates : int
    segment_offsets_s : tuple of float
        Offset added to each segment's vehicle time.
    """

    keep: NDArray[np.bool_]
    t_s: NDArray[np.float64]
    resets: int
    steps_back: int
    duplicates: int
    segment_offsets_s: tuple


def clean_clock(t_s, receive_s=None, reset_s: float = RESET_S) -> CleanClock:
    """Make a vehicle clock strictly increasing, keeping resets in order.

    Parameters
    ----------
    t_s : array_like, shape (n,)
        Vehicle time of each sample in file order, s.
    receive_s : array_like, shape (n,), optional
        Receive time of each sample, s; places segments after a reset.
    reset_s : float
        A step back larger than this starts a new segment.

    Returns
    -------
    CleanClock
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = t.shape[0]
    if n == 0:
        return CleanClock(np.zeros(0, bool), t, 0, 0, 0, ())
    d = np.diff(t)
    starts = np.concatenate(([0], np.flatnonzero(d < -reset_s) + 1, [n]))
    good = d[(d > 0) & (d < 10)]
    median_dt = float(np.median(good)) if good.size else 0.02
    out = t.copy()
    offsets = []
    last = -np.inf
    last_recv = None
    for a, b in zip(starts[:-1], starts[1:]):
        if a == 0:
            off = 0.0
        else:
            gap = median_dt
            if receive_s is not None:
                gap = max(gap, float(receive_s[a] - last_recv))
            off = last + gap - t[a]
        out[a:b] = t[a:b] + off
        offsets.append(off)
        last = float(np.max(out[a:b]))
        last_recv = None if receive_s is None else float(np.max(receive_s[a:b]))
    prev_max = np.concatenate(([-np.inf], np.maximum.accumulate(out)[:-1]))
    keep = out > prev_max
    dup = int(np.count_nonzero(out == prev_max))
    back = int(np.count_nonzero(out < prev_max))
    return CleanClock(keep, out, len(offsets) - 1, back, dup, tuple(offsets))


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


def resample(t_src: NDArray, x_src: NDArray, t_out: NDArray, rate_hz: float) -> NDArray:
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

    Returns
    -------
    x_out : ndarray, shape (n, k)
        Each output sample is the mean of the source samples within half an
        output interval of it when there is at least one (and the source is
        faster than 1.5 x ``rate_hz``), else the linear interpolation.
    """
    x_src = np.asarray(x_src, dtype=np.float64)
    out = np.column_stack([np.interp(t_out, t_src, x_src[:, k]) for k in range(x_src.shape[1])])
    if median_rate_hz(t_src) > 1.5 * rate_hz:
        h = 0.5 / rate_hz
        lo = np.searchsorted(t_src, t_out - h, side="left")
        hi = np.searchsorted(t_src, t_out + h, side="left")
        cs = np.vstack((np.zeros((1, x_src.shape[1])), np.cumsum(x_src, axis=0)))
        cnt = (hi - lo)[:, None]
        avg = (cs[hi] - cs[lo]) / np.maximum(cnt, 1)
        out = np.where(cnt > 0, avg, out)
    return out


def _clock_base_offset(ref: Stream, other: Stream) -> float:
    """Offset to add to ``other``'s clock to put it on ``ref``'s base."""
    if ref.receive_s is None or other.receive_s is None:
        return 0.0
    d = float(np.median(ref.receive_s - ref.t_s) - np.median(other.receive_s - other.t_s))
    return d if abs(d) > 1.0 else 0.0


def assemble_series(
    streams: dict, *, name: str, rate_hz: float | None = None, warnings=(), extra_sources=None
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

    Raises
    ------
    LogFormatError
        When a quantity has fewer than two usable samples or the quantities
        do not overlap in time.
    """
    rate = float(rate_hz) if rate_hz is not None else DEFAULT_RATE_HZ
    if not np.isfinite(rate) or rate <= 0:
        raise LogFormatError(f"{name}: expected a positive rate in Hz, got {rate_hz}")
    warns = list(warnings)
    ref = streams["attitude"]
    cleaned = {}
    clock = {"field": ref.clock_field, "resets": 0, "steps_back": 0, "duplicates": 0, "gaps": 0}
    for q in QUANTITIES:
        s = streams[q]
        finite = np.isfinite(s.t_s) & np.all(np.isfinite(s.values), axis=1)
        if not finite.all():
            warns.append(f"{q}: dropped {int(np.count_nonzero(~finite))} samples with NaN or infinite values")
        t, v = s.t_s[finite], s.values[finite]
        r = None if s.receive_s is None else s.receive_s[finite]
        c = clean_clock(t, r)
        if c.resets or c.steps_back or c.duplicates:
            warns.append(
                f"{q} ({s.source}): clock had {c.resets} reset(s), {c.steps_back} step(s) back and "
                f"{c.duplicates} duplicate time(s); samples out of order were dropped, "
                "segments after a reset placed by the receive clock"
                if r is not None else
                f"{q} ({s.source}): clock had {c.resets} reset(s), {c.steps_back} step(s) back and "
                f"{c.duplicates} duplicate time(s); samples out of order were dropped, "
                "segments after a reset placed one interval apart"
            )  # fmt: skip
        for k in ("resets", "steps_back", "duplicates"):
            clock[k] += getattr(c, k)
        tk = c.t_s[c.keep] + _clock_base_offset(ref, s)
        vk = v[c.keep]
        if tk.shape[0] < 2:
            raise LogFormatError(f"{name}: too few usable {q} samples ({tk.shape[0]}) from {s.source}")
        cleaned[q] = (tk, vk)
    t0 = max(cleaned[q][0][0] for q in QUANTITIES)
    t1 = min(cleaned[q][0][-1] for q in QUANTITIES)
    if t1 <= t0:
        raise LogFormatError(f"{name}: attitude, rates and specific force do not overlap in time")
    n = int(np.floor((t1 - t0) * rate + 1e-9)) + 1
    # Work in time from t0: clocks near the Unix epoch (PX4 SITL) hold ~1.7e9 s,
    # where a float64 resolves only ~0.2 us, and t0 + k/rate - t0 would not be uniform.
    t_out = np.arange(n) / rate
    rates, faithful, out = {}, True, {}
    for q in QUANTITIES:
        tq, vq = cleaned[q]
        tq = tq - t0
        if q == "attitude":
            vq = np.unwrap(vq, axis=0)
        out[q] = resample(tq, vq, t_out, rate)
        rates[q] = round(median_rate_hz(tq), 3)
        if rates[q] < rate / 1.5:
            warns.append(
                f"{q}: the log holds it at {rates[q]:g} Hz; interpolated linearly to {rate:g} Hz, "
                f"so nothing above {rates[q] / 2:g} Hz is in the series"
            )
        if rates[q] < MIN_FAITHFUL_RATE_HZ:
            faithful = False
            warns.append(
                f"{q} at {rates[q]:g} Hz is below {MIN_FAITHFUL_RATE_HZ:g} Hz: too slow for a faithful audit "
                f"(motion above {rates[q] / 2:g} Hz, which drives actuator speed and force, is missing)"
            )
        gaps = find_gaps(tq)
        clock["gaps"] += len(gaps)
        if gaps:
            worst = max(gaps, key=lambda g: g[1])
            warns.append(
                f"{q}: {len(gaps)} gap(s) in the data, longest {worst[1]:.3g} s at t = {worst[0]:.3f} s; "
                f"bridged by linear interpolation"
            )
            if worst[1] > 1.0:
                faithful = False
    rpy = out["attitude"].copy()
    rpy[:, 0] = np.angle(np.exp(1j * rpy[:, 0]))
    rpy[:, 1] = np.angle(np.exp(1j * rpy[:, 1]))
    clock["t0_s"] = float(t0)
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
    )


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


def pick(candidates: list, min_ratio: float = 1.2):
    """The preferred candidate, unless a later one has clearly more samples.

    Parameters
    ----------
    candidates : list of (Stream, n_samples)
        In order of preference; empty entries already removed.
    min_ratio : float
        A later candidate wins when it has more than ``min_ratio`` times the
        samples of the current choice.
    """
    best = None
    for c in candidates:
        if best is None or c[1] > min_ratio * best[1]:
            best = c
    return None if best is None else best[0]
