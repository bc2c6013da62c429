"""A flight with gaps: the washout runs per segment, restarted from rest.

A gap in the log (:attr:`auditor.logs.series.FlightSeries.segments`) is
time with no samples, too long to bridge. Nothing is known about the
vehicle's motion across it, so the cueing invents none: each segment is
cued on its own, exactly as a flight that starts at its first sample (the
filters start in their steady state, the tilt level, the rotational angle
at home), and the demands are joined. No filter, derivative or cue event
crosses a gap, and each segment's part of the joined result equals the
washout of that segment alone, bit for bit.

What this leaves out: a real replay would have to bring the platform from
where the first segment leaves it back to home across the gap (a park or a
ramp); that motion depends on the replay rig, not on the flight, and is not
part of the cue or of the audit.
"""

import numpy as np

from auditor.logs.series import FlightSeries
from auditor.platform.demand import PlatformDemand
from cueing.result import CueResult, sample_rate

#: A segment with fewer samples cannot be differentiated (second-order
#: differences need 3): it is held at home, with a warning.
MIN_SEGMENT_SAMPLES = 3


def segment_of(flight: FlightSeries, start: int, stop: int) -> FlightSeries:
    """Samples ``start:stop`` of ``flight`` as a flight of one segment.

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
    )


def per_segment(
    cue_one, mode: str, flight: FlightSeries, params, *, home, cg_platform, record_events: bool
) -> CueResult:
    """Run ``cue_one`` (a cueing mode) on each segment of ``flight`` and join.

    Parameters
    ----------
    cue_one : callable
        :func:`cueing.classical.classical_washout` or
        :func:`cueing.classical.attitude_replay`; called with a one-segment
        flight and the keyword arguments here.
    mode : str
        Its :attr:`CueResult.mode`, for segments held at home.
    flight : FlightSeries
        With two or more segments, all at the same rate
        (:func:`cueing.result.sample_rate` checks it).
    params, home, cg_platform, record_events
        As ``cue_one`` takes them.

    Returns
    -------
    CueResult
        Over every sample of ``flight``; ``events`` from every segment, in
        time order, none spanning a gap. A segment of fewer than
        :data:`MIN_SEGMENT_SAMPLES` samples is held at home (no motion, no
        events) and ``warnings`` says so.
    """
    sample_rate(flight)  # the same rate in every segment, or a clear error
    home = np.asarray(home, dtype=float)
    parts, short = [], []
    for a, b in flight.segments:
        if b - a < MIN_SEGMENT_SAMPLES:
            short.append(float(flight.t_s[a]))
            parts.append(_at_home(flight.t_s[a:b], home, mode))
            continue
        parts.append(
            cue_one(segment_of(flight, a, b), params, home=home, cg_platform=cg_platform, record_events=record_events)
        )
    warnings = []
    for w in (w for p in parts for w in p.warnings):
        if w not in warnings:
            warnings.append(w)
    if short:
        at = ", ".join(f"{t:.3f}" for t in short[:5]) + (", ..." if len(short) > 5 else "")
        warnings.append(
            f"{len(short)} segment(s) between gaps have fewer than {MIN_SEGMENT_SAMPLES} samples "
            f"(at t = {at} s): too short to cue, held at home"
        )
    return join(parts, flight.t_s, warnings, flight.segments)


def _at_home(t_s, home, mode: str) -> CueResult:
    """A segment held at the home pose: no motion, no contributions."""
    n = t_s.shape[0]
    z = np.zeros((n, 3))
    demand = PlatformDemand.static(t_s, home[:3], home[3:])
    return CueResult(demand=demand, events=(), translation=z, tilt=z, rotation=z, mode=mode)


def join(parts, t_s, warnings=(), segments=()) -> CueResult:
    """Consecutive per-segment cue results as one, over ``t_s``.

    Parameters
    ----------
    parts : sequence of CueResult
        In time order, together covering ``t_s``.
    t_s : ndarray, shape (n,)
        The flight's times.
    warnings : sequence of str
    segments : tuple of (int, int)
        Where each part lies in ``t_s``.
    """
    fields = ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc")
    demand = PlatformDemand(t_s, *(np.concatenate([getattr(p.demand, k) for p in parts]) for k in fields))
    return CueResult(
        demand=demand,
        events=tuple(e for p in parts for e in p.events),
        translation=np.concatenate([p.translation for p in parts]),
        tilt=np.concatenate([p.tilt for p in parts]),
        rotation=np.concatenate([p.rotation for p in parts]),
        mode=parts[0].mode,
        loop_steps=sum(p.loop_steps for p in parts),
        warnings=tuple(warnings),
        segments=tuple(segments),
    )
