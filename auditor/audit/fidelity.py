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

import numpy as np
from numpy.typing import NDArray

import perception
from auditor.audit.result import AuditFidelity
from auditor.core._chunks import Rows
from auditor.core.demand import PlatformDemand
from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import Platform
from cueing import CueingParams
from cueing.result import sample_rate

#: The recorder stage the fidelity is timed as (``check --profile``).
STAGE = "fidelity (perception model)"

__all__ = ["AuditFidelity", "head_point", "perceived", "platform_input", "platform_part", "scored", "vehicle_input"]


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


def perceived(flight: FlightSeries, channels: NDArray, params: perception.PerceptionParams) -> NDArray:
    """One motion's six channels as perceived, (n, 6), on the flight's clock, the filters restarting at
    each segment (:func:`perception.perceive`). The vehicle's is perceived once and scored against the
    platform's at each scale: the same numbers as :func:`perception.score`, a third less filtering."""
    return perception.perceive(flight.t_s, channels, perception.channel_models(params), tuple(flight.segments))


def scored(vehicle: NDArray, platform: NDArray, params: perception.PerceptionParams) -> perception.Fidelity:
    """The fidelity of the perceived platform to the perceived vehicle (:func:`perception.fidelity`)."""
    return perception.fidelity(vehicle, platform, params.thresholds.si, perception.rest_perceived(params))
