"""Running the vestibular filters over a series with segments.

- **Rate.** The filters run at ``m`` times the series' rate, ``m`` the
  smallest integer that brings it to 100 Hz or more (1 when the series is
  already that fast): the otolith's 0.016 s pole needs it. The series'
  samples are then every ``m``-th sample of the filter's grid, so the
  outputs are read on the series' own samples, without interpolating them.
  The inputs are interpolated linearly between the series' samples.
- **Start.** Each filter starts in the steady state of its first input
  (``sosfilt_zi`` times that input): as if the motion had been held at the
  first sample for ever. A constant input therefore gives a constant output
  from the first sample (zero for the canal, ``K`` times it for the otolith).
- **Segments.** Nothing is known across a gap (a time with no samples), so
  each segment is filtered as a series of its own, restarted in the steady
  state of its own first input. All segments are filtered in a few calls,
  not one per segment: segments of similar length are stacked as the
  columns of one 2-D array (padded past their ends with their last input,
  which a causal filter never feeds back into the samples kept), and
  ``sosfilt`` runs along the time axis with one initial state per column.

The filters are linear and time-invariant and the start is linear in the
first input, so filtering a difference equals the difference of the
filtered (tests/test_perception.py checks both routes agree).
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.core import filter_design
from auditor.core.errors import ShapeError
from auditor.core.sosfilter import sosfilt
from auditor.core.validate import check_array, check_times, uniform_rate
from perception.models import Zpk, discrete

#: The slowest rate the filters run at, Hz.
MIN_FILTER_RATE_HZ = 100.0


def _segments(segments, n: int) -> tuple[NDArray, NDArray]:
    """Segment starts and stops (half-open) as int arrays; the whole series when none are given."""
    seg = np.asarray(segments if len(segments) else ((0, n),), dtype=np.int64).reshape(-1, 2)
    starts, stops = seg[:, 0], seg[:, 1]
    if starts[0] != 0 or stops[-1] != n or np.any(stops <= starts) or np.any(starts[1:] != stops[:-1]):
        raise ShapeError(f"expected segments that tile 0..{n} in order, got {seg.tolist()[:4]}..., for `segments`")
    return starts, stops


def upsampling(fs_hz: float) -> int:
    """The integer factor ``m`` that brings ``fs_hz`` to :data:`MIN_FILTER_RATE_HZ` or more."""
    return max(1, math.ceil(MIN_FILTER_RATE_HZ / fs_hz - 1e-9))


def _fine_grid(starts: NDArray, stops: NDArray, n: int, m: int):
    """Where each sample lands on the filter's grid (``m`` steps per sample step within a segment).

    Returns
    -------
    pos : (n,) int
        Each sample's index on the grid.
    src, frac : (N,) int and float
        Each grid point's sample to the left and its fraction of the step to the next.
    fine_starts, fine_stops : int arrays
        The segments on the grid.
    """
    last = np.zeros(n, dtype=bool)
    last[stops - 1] = True
    reps = np.where(last, 1, m)
    pos = np.cumsum(reps) - reps
    src = np.repeat(np.arange(n), reps)
    frac = (np.arange(src.size) - pos[src]) / m
    return pos, src, frac, pos[starts], pos[stops - 1] + 1


def _buckets(starts: NDArray, stops: NDArray):
    """The segments stacked as columns: per group of segments whose lengths share a power of two,
    ``gather`` (L, c) indices of each column's samples (padded with its last one), and the flat
    positions in the (L * c) stack of the real samples with the samples they are."""
    lengths = stops - starts
    key = np.floor(np.log2(lengths)).astype(np.int64)
    out = []
    for k in np.unique(key).tolist():  # at most ~log2(n) groups
        cols = np.flatnonzero(key == k)
        steps = np.arange(int(lengths[cols].max()))[:, None]
        valid = steps < lengths[cols][None, :]
        gather = starts[cols][None, :] + np.minimum(steps, lengths[cols][None, :] - 1)
        src = np.flatnonzero(valid)
        out.append((gather, src, gather.ravel()[src]))
    return out


def _filter_segments(sos: NDArray, x: NDArray, buckets: list | None) -> NDArray:
    """``sosfilt`` of ``x`` (N, k) along time, restarted at each segment (``buckets``, from
    :func:`_buckets`; None: one segment) in the steady state of its first row."""
    zi_unit = filter_design.sosfilt_zi(sos)  # (sections, 2): the state for a unit step held for ever
    if buckets is None:
        return sosfilt(sos, x, zi_unit[:, :, None] * x[0][None, None])
    y = np.empty_like(x)
    for gather, src, dst in buckets:  # one call per group of segments, not per segment
        block = x[gather]  # (L, c, k)
        zi = zi_unit[:, :, None, None] * block[0][None, None]
        out = sosfilt(sos, block, zi)
        y[dst] = out.reshape(-1, x.shape[1])[src]
    return y


@dataclass(frozen=True)
class Grid:
    """Where a series' samples sit on the filters' grid (:func:`grid`): what :func:`perceive` needs of
    the time base and the segments, built once for every channel filtered on that series.

    Attributes
    ----------
    n : int
        Samples of the series.
    fs_hz : float
        The series' rate, Hz (uniform within its segments).
    m : int
        Grid steps per sample step (:func:`upsampling`).
    pos, src, nxt, frac : ndarray
        Each sample's index on the grid; each grid point's sample to the left, the one after it, and its
        fraction of the step between them (the linear interpolation of the inputs).
    buckets : list or None
        The segments stacked for one ``sosfilt`` call per group (:func:`_buckets`); None: one segment.
    """

    n: int
    fs_hz: float
    m: int
    pos: NDArray
    src: NDArray
    nxt: NDArray
    frac: NDArray
    buckets: list | None


def grid(t_s, segments=()) -> Grid:
    """The filters' grid for a series: its time ``t_s`` (s, uniform within each segment) and its
    ``segments`` (half-open sample ranges that tile it; none: one segment).

    Raises
    ------
    ShapeError
        Segments that do not tile the series, or a time base not uniform within its segments.
    """
    t = check_times(t_s)
    n = t.shape[0]
    starts, stops = _segments(segments, n)
    fs = uniform_rate(t, starts[1:]) if n > 1 else MIN_FILTER_RATE_HZ
    m = upsampling(fs)
    pos, src, frac, fine_starts, fine_stops = _fine_grid(starts, stops, n, m)
    nxt = np.minimum(src + 1, n - 1)
    buckets = _buckets(fine_starts, fine_stops) if starts.size > 1 else None
    return Grid(n, float(fs), m, pos, src, nxt, frac, buckets)


def perceive(t_s, x, models: tuple[Zpk, ...], segments=(), *, on: Grid | None = None) -> NDArray:
    """The perceived signals: each column of ``x`` through its channel's model.

    Parameters
    ----------
    t_s : array_like, shape (n,)
        Time, s, uniform within each segment.
    x : array_like, shape (n, c, k) or (n, c)
        Inputs in the units of their channel (rad/s, m/s^2); column ``j`` of
        axis 1 goes through ``models[j]``, every slice of axis 2 alike
        (e.g. vehicle and platform side by side).
    models : tuple of Zpk, length c
        From :func:`perception.models.channel_models`.
    segments : sequence of (int, int), optional
        Half-open sample ranges between gaps, tiling ``0..n`` (as
        ``FlightSeries.segments``); none: one segment.
    on : Grid, optional
        :func:`grid` of ``t_s`` and ``segments``, when the caller filters
        several inputs on one series (then ``t_s`` and ``segments`` are not
        read again).

    Returns
    -------
    ndarray, same shape as ``x``
        The perceived signals on the series' own samples, same units.

    Raises
    ------
    ShapeError
        Wrong shapes, non-finite values, segments that do not tile the
        series, or a time base not uniform within its segments.
    """
    n = on.n if on is not None else check_times(t_s).shape[0]
    a = np.asarray(x, dtype=float)
    shape = a.shape
    if a.ndim == 2:
        a = a[:, :, None]
    a = check_array(a, "x", (n, len(models), None))
    g = on if on is not None else grid(t_s, segments)
    m = g.m
    out = np.empty_like(a)
    for j, model in enumerate(models):  # six channels, each its own filter
        col = a[:, j, :]
        fine = col[g.src] + g.frac[:, None] * (col[g.nxt] - col[g.src]) if m > 1 else col
        y = _filter_segments(discrete(model, m * g.fs_hz), fine, g.buckets)
        out[:, j, :] = y[g.pos] if m > 1 else y
    return out.reshape(shape)
