"""What the pilot still feels: an audit's cue scored by the perception model.

The glue between the audit and :mod:`perception` (docs/perception.md). The
vehicle's six channels (body rates, and the specific force moved to the
cueing reference point ``reference.offset_body_m``, as the cueing moves it)
do not depend on the cue scale; the platform's (the angular velocity of P
in P, and the specific force at the head point in P) come from each cue
block's :class:`~auditor.core.demand.PlatformDemand`, so the reported run
needs no extra cue. Both are on the series' clock; the filters restart at
each segment (:func:`perception.score`).

The head point is the platform file's ``head_point`` (m, in P), else the
cueing point, the payload CG.
"""

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

import perception
import perception.filtering
import perception.metrics
from auditor.audit.result import AuditFidelity
from auditor.core.chunks import Rows
from auditor.core.demand import PlatformDemand
from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import Platform
from cueing import CueingParams
from cueing.result import sample_rate

#: The recorder stage the fidelity is timed as (``check --profile``).
STAGE = "fidelity (perception model)"

__all__ = [
    "STAGE",
    "AuditFidelity",
    "Perceived",
    "channel_fidelity",
    "head_point",
    "platform_input",
    "platform_part",
    "score",
    "vehicle_columns",
    "vehicle_input",
]


def head_point(platform: Platform) -> NDArray:
    """The head point in P, m: the platform file's ``head_point``, else the payload CG (the cueing point)."""
    h = getattr(platform, "head_point", None)
    return np.array(platform.payload.cg if h is None else h, dtype=float)


def vehicle_input(flight: FlightSeries, cueing: CueingParams) -> NDArray:
    """The vehicle's six channels, (n, 6): body rates (rad/s) and the specific
    force at the cueing reference point (m/s^2), body frame."""
    offset = np.asarray(cueing.reference.offset_body_m, dtype=float)
    fs = sample_rate(flight) if np.any(offset) else None
    return perception.vehicle_channels(
        flight.omega_body, flight.f_body, offset, fs_hz=fs, segments=tuple(flight.segments)
    )


def platform_part(demand: PlatformDemand, head_platform_m: NDArray) -> NDArray:
    """The platform's six channels for one block's demand, (m, 6): the angular
    velocity of P in P (rad/s) and the specific force at the head point in P (m/s^2)."""
    return perception.platform_channels(demand.rpy, demand.rpy_rate, demand.rpy_acc, demand.a_base, head_platform_m)


def platform_input(
    demands: Iterable[tuple[slice, PlatformDemand]], n: int, head_platform_m: NDArray, recorder: Recorder
) -> NDArray:
    """The platform's six channels, (n, 6), joined from the demand of each cue block (timed as
    :data:`STAGE`; making each demand is the cue's time)."""
    rows = Rows(n)
    for sl, demand in demands:
        with recorder.stage(STAGE):
            rows.put(platform_part(demand, head_platform_m), sl)
    return rows.result()


def vehicle_columns(flight: FlightSeries, cueing: CueingParams) -> tuple[NDArray, NDArray]:
    """The vehicle's channels as two (n, 3) arrays, rates and specific force at the reference point:
    views of the flight's own arrays when the offset is zero (no copy of a long flight), else
    :func:`vehicle_input`'s halves."""
    if not np.any(cueing.reference.offset_body_m):
        return flight.omega_body, flight.f_body
    v = vehicle_input(flight, cueing)
    return v[:, :3], v[:, 3:]


@dataclass(frozen=True)
class Perceived:
    """What :func:`score` found: the fidelity and, when kept, both motions as perceived, (n, 6)."""

    fidelity: perception.Fidelity
    vehicle: NDArray | None = None
    platform: NDArray | None = None


def score(
    flight: FlightSeries,
    vehicle: tuple[NDArray, NDArray],
    platform: NDArray,
    params: perception.PerceptionParams,
    *,
    keep: bool = False,
    felt_vehicle: NDArray | None = None,
) -> Perceived:
    """:func:`perception.score`'s numbers, one channel at a time so a long flight's memory stays bounded.

    Each channel of both motions goes through its filter (:func:`perception.perceive`, on the flight's
    clock, restarting at each segment) and is reduced to its metrics by :func:`channel_fidelity` in
    chunks of :data:`CHUNK` samples; only one channel's perceived signals (16 B a sample) live at a time,
    where the whole-flight route holds about 450 B a sample in its metrics.

    Parameters
    ----------
    vehicle : (ndarray, ndarray), shape (n, 3) each
        :func:`vehicle_columns`: rates (rad/s), specific force (m/s^2).
    platform : ndarray, shape (n, 6)
        :func:`platform_input`.
    keep : bool
        Keep both perceived motions, (n, 6) each (the plots show them).
    felt_vehicle : ndarray, shape (n, 6), optional
        The vehicle as perceived (a kept :attr:`Perceived.vehicle`), which no cue scale changes: not
        filtered again.
    """
    models = perception.channel_models(params)
    thr, rest = np.asarray(params.thresholds.si, dtype=float), perception.rest_perceived(params)
    t, segs = flight.t_s, tuple(flight.segments)
    n = t.shape[0]
    kept_v, kept_p = (np.empty((n, 6)), np.empty((n, 6))) if keep else (None, None)
    on = perception.filtering.grid(t, segs)  # the time base and segments, read once for all twelve filters
    found = []
    for j, model in enumerate(models):
        if felt_vehicle is not None:
            v = felt_vehicle[:, j]
        else:
            col = vehicle[0][:, j] if j < 3 else vehicle[1][:, j - 3]
            v = perception.perceive(t, col[:, None], (model,), on=on)[:, 0]
        p = perception.perceive(t, platform[:, j : j + 1], (model,), on=on)[:, 0]
        found.append(channel_fidelity(v, p, float(thr[j]), float(rest[j])))
        if kept_v is not None and kept_p is not None:
            kept_v[:, j], kept_p[:, j] = v, p
        del v, p
    rms_thr = [c.rms_error_thr for c, _, _ in found]
    cues, felt = sum(c for _, c, _ in found), sum(f for _, _, f in found)
    fid = perception.Fidelity(
        tuple((name, c) for name, (c, _, _) in zip(perception.CHANNELS, found)),
        float(np.mean(rms_thr)),
        float(100.0 * felt / cues) if cues else None,
    )
    return Perceived(fid, kept_v, kept_p)


#: Samples per chunk of :func:`channel_fidelity`'s sums (its temporaries: a few MB, whatever the flight).
CHUNK = 1 << 16


def channel_fidelity(v: NDArray, p: NDArray, thr: float, rest: float) -> tuple[perception.ChannelFidelity, int, int]:
    """One channel's metrics (docs/perception.md; :mod:`perception.metrics`'s definitions), summed over
    chunks of samples: ``(ChannelFidelity, cue samples, felt cue samples)``.

    With ``e = v - p``, ``cv = v - rest``, ``cp = p - rest`` (rest: what the model perceives at rest),
    per sample: a vehicle cue ``|cv| > thr``, a platform cue ``|cp| > thr``, felt: both and ``cv cp > 0``,
    false: a platform cue and no vehicle cue or ``cv cp < 0``, missing: a vehicle cue and no platform cue;
    Pearson's correlation from the centred sums (None where either standard deviation is under
    ``perception.metrics.CONSTANT_FRACTION`` of the threshold).
    """
    n = v.shape[0]
    if n == 0:
        raise ValueError("fidelity of an empty series")
    mv, mp = float(np.mean(v)), float(np.mean(p))
    se = svv = spp = svp = 0.0
    peak = 0.0
    above = false = missing = cues = felt = 0
    for a in range(0, n, CHUNK):
        vc, pc = v[a : a + CHUNK], p[a : a + CHUNK]
        e = vc - pc
        se += float(e @ e)
        ae = np.abs(e)
        peak = max(peak, float(ae.max()))
        above += int(np.count_nonzero(ae > thr))
        cv, cp = vc - rest, pc - rest
        v_cue, p_cue = np.abs(cv) > thr, np.abs(cp) > thr
        product = cv * cp
        cues += int(np.count_nonzero(v_cue))
        felt += int(np.count_nonzero(v_cue & p_cue & (product > 0)))
        false += int(np.count_nonzero(p_cue & (~v_cue | (product < 0))))
        missing += int(np.count_nonzero(v_cue & ~p_cue))
        dv, dp = vc - mv, pc - mp
        svv, spp, svp = svv + float(dv @ dv), spp + float(dp @ dp), svp + float(dv @ dp)
    rms = float(np.sqrt(se / n))
    sv, sp = np.sqrt(svv / n), np.sqrt(spp / n)
    constant = sv < perception.metrics.CONSTANT_FRACTION * thr or sp < perception.metrics.CONSTANT_FRACTION * thr
    corr = None if constant else float(np.clip((svp / n) / (sv * sp), -1.0, 1.0))
    c = perception.ChannelFidelity(
        rms_error=rms,
        threshold=thr,
        rms_error_thr=rms / thr,
        peak_error=peak,
        correlation=corr,
        error_above_thr_pct=100.0 * above / n,
        false_cue_pct=100.0 * false / n,
        missing_cue_pct=100.0 * missing / n,
        cues_felt_pct=100.0 * felt / cues if cues else None,
    )
    return c, cues, felt
