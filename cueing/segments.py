"""A flight with gaps: the washout runs per segment, restarted from rest.

A gap in the log (:attr:`auditor.core.series.FlightSeries.segments`) is
time with no samples, too long to bridge. Nothing is known about the
vehicle's motion across it, so the cueing invents none: each segment is
cued on its own, exactly as a flight that starts at its first sample (the
filters start in their steady state, the tilt level, the rotational angle
at home), and the demands are joined. No filter, derivative or cue event
crosses a gap.

All segments are cued in one pass, not one washout per segment: the
filters run over every segment at once (:mod:`cueing.layout`), so a log
with thousands of dropouts costs about what the same samples cost in one
piece. Each segment's part of the result equals the washout of that
segment alone to round-off: the joined run uses the flight's one sample
rate (:func:`cueing.result.sample_rate`), where a segment alone measures
its own from its own steps, which can differ in the last bit; with the
same rate the arithmetic is the same, bit for bit.

What this leaves out: a real replay would have to bring the platform from
where the first segment leaves it back to home across the gap (a park or a
ramp); that motion depends on the replay rig, not on the flight, and is not
part of the cue or of the audit.
"""

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from auditor.core.demand import PlatformDemand
from auditor.core.series import FlightSeries
from cueing.layout import Layout
from cueing.params import CueingParams
from cueing.result import CueResult, sample_rate

#: A segment with fewer samples cannot be differentiated (second-order
#: differences need 3): it is held at home, with a warning.
MIN_SEGMENT_SAMPLES = 3


def segment_of(flight: FlightSeries, start: int, stop: int, segments: tuple = ()) -> FlightSeries:
    """Samples ``start:stop`` of ``flight`` as a flight of one segment (or
    of ``segments``, indices into the rows taken).

    Times are kept (not shifted to 0), so events and reports read on the
    flight's own clock.
    """
    sl = slice(start, stop)
    return FlightSeries(
        flight.t_s[sl],
        flight.rpy[sl],
        flight.omega_body[sl],
        flight.f_body[sl],
        sources=flight.sources,
        warnings=(),
        name=flight.name,
        native_rate_hz=flight.native_rate_hz,
        faithful=flight.faithful,
        clock=flight.clock,
        segments=segments,
    )


def per_segment(
    cue_all: Callable[..., CueResult],
    mode: str,
    flight: FlightSeries,
    params: CueingParams,
    *,
    home: NDArray,
    cg_platform: NDArray,
    record_events: bool,
    fs: float | None = None,
) -> CueResult:
    """Hold the segments too short to cue at home; cue the others with ``cue_all``.

    Parameters
    ----------
    cue_all : callable
        :func:`cueing.classical.classical_washout` or
        :func:`cueing.classical.attitude_replay`; called once, with a flight
        made of every segment of :data:`MIN_SEGMENT_SAMPLES` or more samples
        (all of them cued in that one call) and the keyword arguments here.
    mode : str
        Its :attr:`CueResult.mode`, for segments held at home.
    flight : FlightSeries
        With two or more segments, all at the same rate
        (:func:`cueing.result.sample_rate` checks it).
    params, home, cg_platform, record_events, fs
        As ``cue_all`` takes them.

    Returns
    -------
    CueResult
        Over every sample of ``flight``; ``events`` from every segment, in
        time order, none spanning a gap. A segment of fewer than
        :data:`MIN_SEGMENT_SAMPLES` samples is held at home (no motion, no
        events) and ``warnings`` says so.
    """
    if fs is None:
        sample_rate(flight)  # the same rate in every segment, or a clear error
    home = np.asarray(home, dtype=float)
    layout = Layout(flight.segments, len(flight))
    short = layout.lengths < MIN_SEGMENT_SAMPLES
    if not short.any():
        return cue_all(flight, params, home=home, cg_platform=cg_platform, record_events=record_events, fs=fs)
    keep = np.flatnonzero(~short[layout.seg_id])
    t = flight.t_s
    n = t.shape[0]
    warnings = []
    # everything starts at home, at rest; the cued segments are written over it
    static = PlatformDemand.static(t, home[:3], home[3:])
    fields = ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc")
    demand = {k: np.array(getattr(static, k)) for k in fields}
    parts = {k: np.zeros((n, 3)) for k in ("translation", "tilt", "rotation")}
    events, loop_steps = (), 0
    if keep.size:
        long_len = layout.lengths[~short]
        bounds = np.concatenate([[0], np.cumsum(long_len)])
        sub = FlightSeries(
            t[keep],
            flight.rpy[keep],
            flight.omega_body[keep],
            flight.f_body[keep],
            sources=flight.sources,
            name=flight.name,
            native_rate_hz=flight.native_rate_hz,
            faithful=flight.faithful,
            clock=flight.clock,
            segments=tuple(zip(bounds[:-1].tolist(), bounds[1:].tolist())),
        )
        res = cue_all(sub, params, home=home, cg_platform=cg_platform, record_events=record_events, fs=fs)
        for k in fields:
            demand[k][keep] = getattr(res.demand, k)
        for k in parts:
            parts[k][keep] = getattr(res, k)
        events, loop_steps, warnings = res.events, res.loop_steps, list(res.warnings)
    at = ", ".join(f"{x:.3f}" for x in t[layout.starts[short][:5]].tolist()) + (", ..." if short.sum() > 5 else "")
    warnings.append(
        f"{int(short.sum())} segment(s) between gaps have fewer than {MIN_SEGMENT_SAMPLES} samples "
        f"(at t = {at} s): too short to cue, held at home"
    )
    return CueResult(
        demand=PlatformDemand(t, *(demand[k] for k in fields)),
        events=events,
        mode=mode,
        loop_steps=loop_steps,
        warnings=tuple(warnings),
        segments=flight.segments,
        **parts,
    )
