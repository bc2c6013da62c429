"""A cueing on the full pipeline: the verdict, worst utilisation and fidelity ``tune`` reports.

Every number here comes from :func:`auditor.audit.audit` itself (the
verdict, the limits, the suggested scale, ``result.fidelity``), never from
the search's cheap evaluation.
"""

from dataclasses import dataclass

from auditor.audit import AuditResult, audit
from auditor.core.series import FlightSeries
from auditor.platform import Platform
from cueing import CueingParams
from perception import PerceptionParams

__all__ = ["FlightCheck", "at_scale", "at_suggested"]


@dataclass(frozen=True)
class FlightCheck:
    """One cueing on one flight, at one scale.

    Attributes
    ----------
    scale : float or None
        The cue scale audited; None when no scale passes (at the suggested
        scale), and then every other number is None too.
    passed : bool
        Every limit holds at that scale.
    worst_utilisation : float or None
        The largest utilisation of any limit and leg (1 is the limit).
    total_thr : float or None
        The fidelity's mean of the six ``rms_error / threshold``.
    cues_felt_pct : float or None
        The % of the flight's cue samples felt on the platform, same sign.
    """

    scale: float | None
    passed: bool
    worst_utilisation: float | None
    total_thr: float | None
    cues_felt_pct: float | None


def _worst(result: AuditResult) -> float:
    return max((s.utilisation for s in result.limits.values()), default=0.0)


def at_scale(
    flight: FlightSeries, platform: Platform, params: CueingParams, perception: PerceptionParams, scale: float = 1.0
) -> FlightCheck:
    """The full audit of ``params`` at ``scale`` (no suggested-scale search).

    Parameters
    ----------
    flight : FlightSeries
        The flight to audit.
    platform : Platform
        The platform it is audited on.
    params : CueingParams
        The cueing under test.
    perception : PerceptionParams
        The perception set the fidelity is scored with.
    scale : float
        The cue scale to audit at (1: full scale).

    Returns
    -------
    FlightCheck
        The verdict, worst utilisation and fidelity at ``scale``.
    """
    r = audit(flight, platform, params, scale=scale, suggest=False, series=False, perception=perception)
    fid = r.fidelity.fidelity if r.fidelity is not None else None
    return FlightCheck(
        float(scale),
        r.passed,
        _worst(r),
        None if fid is None else float(fid.total_thr),
        None if fid is None else fid.cues_felt_pct,
    )


def at_suggested(
    flight: FlightSeries, platform: Platform, params: CueingParams, perception: PerceptionParams
) -> FlightCheck:
    """``params`` at its suggested scale: the audit's search finds the scale,
    then the audit at that scale gives its worst utilisation and fidelity.

    Parameters
    ----------
    flight : FlightSeries
        The flight to audit.
    platform : Platform
        The platform it is audited on.
    params : CueingParams
        The cueing under test.
    perception : PerceptionParams
        The perception set the fidelity is scored with.

    Returns
    -------
    FlightCheck
        As :func:`at_scale` gives it at the suggested scale; every number None
        when no scale passes.
    """
    r = audit(flight, platform, params, suggest=True, series=False, perception=perception)
    k = r.suggested_scale.overall
    if k is None:
        return FlightCheck(None, False, None, None, None)
    return at_scale(flight, platform, params, perception, float(k))
