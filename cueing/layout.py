"""Where a flight's segments lie, and the per-segment operations done at once.

A flight with gaps (:attr:`auditor.core.series.FlightSeries.segments`) is
cued as if each segment were a flight of its own (:mod:`cueing.segments`).
Running the washout once per segment costs a few milliseconds of Python per
segment, which thousands of telemetry dropouts turn into minutes. This
module does the segment-aware pieces for every segment at once:

- :func:`gradient` and :func:`unwrap` restart at each segment's edges with
  the same arithmetic as ``np.gradient`` and ``np.unwrap`` on the segment
  alone (bit for bit);
- :attr:`Layout.buckets` stacks the segments as columns of a few 2-D arrays
  (segments of similar length together, so padding at most doubles the
  data), which ``sosfilt(..., axis=0)`` filters column by column: one call
  per bucket, each column with its own initial state
  (:func:`cueing.filters.apply`).

Nothing here imports the rest of :mod:`cueing`.
"""

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from cueing.carry import CONTEXT, Carry


class Layout:
    """The segments of ``n`` samples, as arrays.

    Parameters
    ----------
    segments : sequence of (int, int)
        Half-open ranges that tile ``0..n`` in order (already checked by
        :class:`FlightSeries`).
    n : int
        Number of samples.

    Attributes
    ----------
    starts, stops, lengths : ndarray of int, shape (m,)
    count : int
        Number of segments, m.
    breaks : ndarray of int
        The first sample of every segment but the first (where runs of
        events and violations must end).
    """

    def __init__(self, segments: Sequence[tuple[int, int]] | NDArray, n: int) -> None:
        seg = np.asarray(segments if len(segments) else ((0, n),), dtype=np.int64).reshape(-1, 2)
        self.n = int(n)
        self.starts, self.stops = seg[:, 0].copy(), seg[:, 1].copy()
        self.lengths = self.stops - self.starts
        self.count = int(seg.shape[0])
        self.breaks = self.starts[1:]
        self._seg_id: NDArray | None = None
        self._buckets: list[tuple[NDArray, NDArray, NDArray]] | None = None

    @property
    def single(self) -> bool:
        """One segment: the plain, unsegmented code paths apply."""
        return self.count == 1

    @property
    def seg_id(self) -> NDArray:
        """The segment of each sample, shape (n,)."""
        if self._seg_id is None:
            self._seg_id = np.repeat(np.arange(self.count), self.lengths)
        return self._seg_id

    def first(self, x: NDArray) -> NDArray:
        """Each sample's segment's first row of ``x`` (same shape as ``x``)."""
        return x[self.starts][self.seg_id]

    @property
    def buckets(self) -> list:
        """The segments stacked as columns, a few 2-D arrays at a time.

        Returns
        -------
        list of (gather, src, dst)
            ``gather`` (L, c) int: sample indices of c segments side by side,
            column j being one segment from its first sample, padded past its
            end with that first sample (a causal filter never sees the
            padding in the samples that are kept); ``src`` indexes the
            flattened (L * c) stack at the real samples, ``dst`` the same
            samples in ``0..n``. Segments whose lengths share a power of two
            go together, so padding at most doubles a bucket, and there are
            at most ~log2(n) buckets.
        """
        if self._buckets is None:
            self._buckets = []
            key = np.floor(np.log2(self.lengths)).astype(np.int64)
            for k in np.unique(key):
                cols = np.flatnonzero(key == k)
                lengths = self.lengths[cols]
                steps = np.arange(int(lengths.max()))[:, None]
                valid = steps < lengths[None, :]
                gather = self.starts[cols][None, :] + np.where(valid, steps, 0)
                src = np.flatnonzero(valid)
                self._buckets.append((gather, src, gather.ravel()[src]))
        return self._buckets


def gradient(x: NDArray, h: float, layout: Layout | None = None, edge_order: Literal[1, 2] = 1) -> NDArray:
    """``np.gradient(x, h, axis=0, edge_order=...)`` within each segment.

    Central differences inside a segment, one-sided ones at its two edges
    (never a difference across a gap), with numpy's own formulas, so each
    segment's rows equal ``np.gradient`` of that segment alone, bit for bit.
    Every segment must have more than ``edge_order`` samples.
    """
    out = np.gradient(x, h, axis=0, edge_order=edge_order)
    if layout is None or layout.single:
        return out
    a = layout.starts[1:]  # first samples after a gap
    e = layout.stops[:-1] - 1  # last samples before one
    if edge_order == 1:
        out[a] = (x[a + 1] - x[a]) / h
        out[e] = (x[e] - x[e - 1]) / h
    else:
        out[a] = (-1.5 / h) * x[a] + (2.0 / h) * x[a + 1] + (-0.5 / h) * x[a + 2]
        out[e] = (0.5 / h) * x[e - 2] + (-2.0 / h) * x[e - 1] + (1.5 / h) * x[e]
    return out


def unwrap(p: NDArray, layout: Layout | None = None) -> NDArray:
    """``np.unwrap(p, axis=0)`` of each segment on its own (angles in rad).

    Only segments with a step of pi or more inside them are unwrapped (one
    call each); in the others ``np.unwrap`` adds zero corrections, which
    this reproduces.
    """
    if layout is None or layout.single:
        return np.unwrap(p, axis=0)
    step = np.abs(np.diff(p, axis=0)) >= np.pi
    step[layout.breaks - 1] = False  # a step across a gap is not a wrap
    out = p + 0.0  # as np.unwrap: p + a zero cumulative correction...
    out[layout.starts] = p[layout.starts]  # ...except each first sample, copied
    rows = np.flatnonzero(step.any(axis=1))
    for k in np.unique(np.searchsorted(layout.starts, rows, "right") - 1).tolist():
        a, b = int(layout.starts[k]), int(layout.stops[k])
        out[a:b] = np.unwrap(p[a:b], axis=0)
    return out


def unwrap_carried(p: NDArray, carry: Carry) -> NDArray:
    """:func:`unwrap` of a block of one segment, with ``carry`` (a
    :class:`cueing.carry.Carry`): ``np.unwrap``'s arithmetic, its running
    correction started from the one carried for the block's first sample
    (zero for a segment's first block), so the blocks together equal
    ``np.unwrap`` of the whole segment bit for bit.

    Keeps the correction at the sample a next block starts from, the
    :data:`~cueing.carry.CONTEXT`-th before this block's end.
    """
    dd = np.diff(p, axis=0)
    ddmod = np.mod(dd + np.pi, 2.0 * np.pi) - np.pi
    np.copyto(ddmod, np.pi, where=(ddmod == -np.pi) & (dd > 0))
    correct = ddmod - dd
    np.copyto(correct, 0.0, where=np.abs(dd) < np.pi)
    start = carry.states.get("unwrap", np.zeros(p.shape[1:]))
    running = np.cumsum(np.concatenate([start[None], correct]), axis=0)
    carry.states["unwrap"] = running[p.shape[0] - carry.after - CONTEXT]
    return p + running
