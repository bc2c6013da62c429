"""A long flight cued block by block, in the memory of a block.

The washout of a whole flight holds about 400 B per sample while it runs
(its channels, their rates and accelerations, the demand). A long flight is
cued instead in blocks of at most :data:`BLOCK` samples, each handed to its
caller (the model) and dropped, so the cue's memory is a block's whatever
the flight's length:

- a segment longer than a block is cut into pieces of nearly equal length,
  each cued on from the state the piece before left (:mod:`cueing.carry`):
  the filters carry their section states, bit for bit the whole segment's
  arithmetic; the tilt limiter carries its state, the same to round-off;
  differences see a few samples of context on either side;
- segments that fit are cued together, whole, several to a block where
  they fit (each restarted from rest, as always, :mod:`cueing.segments`);
- a cue event that runs across the end of a piece is joined with its
  continuation in the next, as if the segment had been cued whole.

A flight of one block is cued exactly as :func:`cueing.washout` cues it.
"""

from collections.abc import Iterator, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.errors import ConfigError
from auditor.core.series import FlightSeries
from cueing.carry import CONTEXT, Carry
from cueing.classical import at_rows, attitude_replay, classical_washout
from cueing.limiters import CueEvent
from cueing.params import OPTIMAL_NEEDS_MODEL, CueingParams
from cueing.result import CueResult, sample_rate
from cueing.segments import per_segment, segment_of

__all__ = ["BLOCK", "Block", "CueBlocks", "PrecomputedBlocks", "plan_blocks"]

#: Samples per block: 22 minutes at 50 Hz, about 25 MB of cue (the washout
#: of a block peaks at about 26 MB more).
BLOCK = 1 << 16


class Block(NamedTuple):
    """Flight rows ``start:stop``; for a piece of a long segment, that
    segment's ``(start, stop)`` and the piece's number in it (0 first), else
    None and -1 (whole segments)."""

    start: int
    stop: int
    segment: tuple[int, int] | None
    piece: int


def plan_blocks(segments: Sequence[tuple[int, int]], n: int, block: int = BLOCK) -> list[Block]:
    """The blocks a flight of ``n`` samples with these ``segments`` is cued in.

    Parameters
    ----------
    segments : sequence of (int, int)
        :attr:`~auditor.core.series.FlightSeries.segments` (empty: one).
    n : int
    block : int
        At most this many samples per block, >= 4.

    Returns
    -------
    list of Block
        In flight order, covering ``0..n``.
    """
    if block < 2 * CONTEXT:
        raise ValueError(f"a block holds at least {2 * CONTEXT} samples, got {block}")
    seg = list(segments) or [(0, n)]
    out: list[Block] = []
    group: int | None = None  # first sample of the group of whole segments being gathered
    for a, b in seg:
        if group is not None and b - group > block:
            out.append(Block(group, a, None, -1))
            group = None
        if b - a <= block:
            group = a if group is None else group
            continue
        pieces = -(-(b - a) // block)
        edges = np.linspace(a, b, pieces + 1).round().astype(int).tolist()
        out += [Block(lo, hi, (a, b), i) for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:]))]
    if group is not None:
        out.append(Block(group, seg[-1][1], None, -1))
    return out


class CueBlocks:
    """The cue of a flight, block by block: iterate for ``(rows, CueResult)``.

    Parameters
    ----------
    flight : FlightSeries
    params : CueingParams
        Already scaled.
    home, cg_platform : array_like
        As for :func:`cueing.washout`.
    record_events : bool
    block : int
        Samples per block (:func:`plan_blocks`).
    rows : ndarray of int, optional
        Increasing sample indices of the flight: each block's result is then
        at its rows among these only (its demand made only there; the
        filters still run over every sample up to it), and the blocks after
        the last of them are not cued at all (the cue is causal: nothing
        later changes it). Default: every sample.

    After the iteration, :attr:`events` holds every block's events, those
    cut by the end of a piece joined, in time order; :attr:`warnings` and
    :attr:`loop_steps` are summed over the blocks. A flight of one block
    yields :func:`cueing.washout`'s result for it.
    """

    def __init__(
        self,
        flight: FlightSeries,
        params: CueingParams,
        *,
        home: ArrayLike,
        cg_platform: ArrayLike,
        record_events: bool = True,
        block: int = BLOCK,
        rows: ArrayLike | None = None,
    ) -> None:
        self.flight, self.params = flight, params
        self.rows = None if rows is None else np.asarray(rows, dtype=np.int64)
        self.home, self.cg = np.asarray(home, dtype=float), np.asarray(cg_platform, dtype=float)
        self.record_events = record_events
        self.plan = plan_blocks(flight.segments, len(flight), block)
        self.events: tuple[CueEvent, ...] = ()
        self.warnings: tuple[str, ...] = ()
        self.loop_steps = 0
        #: samples cued so far (fewer than the flight's when ``rows`` ends early)
        self.cued = 0

    def __iter__(self) -> Iterator[tuple[slice, CueResult]]:
        flight = self.flight
        if self.params.mode == "optimal":
            raise ConfigError(OPTIMAL_NEEDS_MODEL)
        cue = attitude_replay if self.params.mode == "attitude_replay" else classical_washout
        # every block's filters are the flight's design, as if it were cued whole
        fs = sample_rate(flight) if len(self.plan) > 1 else None
        kw: dict[str, Any] = {"home": self.home, "cg_platform": self.cg, "record_events": self.record_events, "fs": fs}
        events: list[CueEvent] = []
        joins: set[tuple[float, float]] = set()  # (last t of a piece, first t of the next)
        warnings: list[str] = []
        carry = Carry()
        for blk in self.plan:
            a, b, seg, piece = blk
            if self.rows is not None and (self.rows.size == 0 or a > self.rows[-1]):
                break  # no row asked for from here on; a causal cue needs nothing later
            local = None
            if self.rows is not None:
                lo, hi = np.searchsorted(self.rows, [a, b])
                local = self.rows[lo:hi] - a
            if seg is None:
                if len(self.plan) == 1:
                    res = cue(flight, self.params, rows=local, **kw)
                else:  # whole segments; one too short to cue is held at home, as in a whole flight
                    res = per_segment(cue, self.params.mode, _rows(flight, a, b), self.params, **kw)
                    res = res if local is None else at_rows(res, local)
            else:
                if piece == 0:
                    carry = Carry()
                else:
                    joins.add((float(flight.t_s[a - 1]), float(flight.t_s[a])))
                carry.before, carry.after = min(CONTEXT, a - seg[0]), min(CONTEXT, seg[1] - b)
                block = segment_of(flight, a - carry.before, b + carry.after)
                res = cue(block, self.params, carry=carry, rows=local, **kw)
            events += res.events
            warnings += [w for w in res.warnings if w not in warnings]
            self.loop_steps += res.loop_steps
            self.cued += b - a
            yield slice(a, b), res
        self.events = tuple(sorted(_joined(events, joins), key=lambda e: e.t_start))
        self.warnings = tuple(warnings)


def _rows(flight: FlightSeries, a: int, b: int) -> FlightSeries:
    """Rows ``a:b`` of ``flight``, whole segments, as a flight of their own."""
    return segment_of(flight, a, b, tuple((s - a, e - a) for s, e in flight.segments if a <= s and e <= b))


def _joined(events: list[CueEvent], joins: set[tuple[float, float]]) -> list[CueEvent]:
    """Events in block order, with each one cut by the end of a piece joined to its continuation."""
    out: list[CueEvent] = []
    last: dict[tuple[str, str], int] = {}  # (kind, channel) -> its latest event in out
    for e in events:
        key = (e.kind, e.channel)
        j = last.get(key)
        if j is not None and (out[j].t_end, e.t_start) in joins:
            prev = out[j]
            out[j] = CueEvent(e.kind, e.channel, prev.t_start, e.t_end, max(prev.peak, e.peak), e.limit)
        else:
            out.append(e)
            last[key] = len(out) - 1
    return out


class PrecomputedBlocks:
    """A cue already made, handed out as :class:`cueing.blocks.CueBlocks` hands out the washout's:
    iterate for ``(rows, CueResult)``, block by block; ``rows`` as there (the demand at those samples only).

    The audit's :class:`~auditor.audit.evaluator.Evaluator` uses it for the optimal cue
    (:mod:`auditor.audit.optimal`), which is solved once, before the audit, and checked on the
    full model; it lives here, beside the washout's blocks, so an audit of a washout does not
    import the optimal cueing's solvers (daqp, osqp and scipy.sparse).
    """

    def __init__(self, cue: CueResult, block: int, rows: NDArray | None = None):
        self.cue, self.block = cue, block
        self.rows = None if rows is None else np.asarray(rows, dtype=np.int64)
        self.events: tuple = cue.events
        self.warnings: tuple = cue.warnings
        self.loop_steps = 0
        self.cued = 0

    def __iter__(self) -> Iterator[tuple[slice, CueResult]]:
        n = len(self.cue.demand)
        for a in range(0, n, self.block):
            b = min(n, a + self.block)
            rows = np.arange(a, b) if self.rows is None else self.rows[(self.rows >= a) & (self.rows < b)]
            if self.rows is not None and (self.rows.size == 0 or a > self.rows[-1]):
                break
            part = at_rows(self.cue, rows)
            self.cued += b - a
            yield slice(a, b), part
