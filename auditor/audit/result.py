"""What an audit finds: per-limit summaries, violation intervals, the verdict.

A failing verdict is data, not an exception: :class:`AuditResult` carries
everything the reports show, and :meth:`AuditResult.to_dict` is exactly the
JSON report (schema ``auditor.report/1``).
"""

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

SCHEMA = "auditor.report/1"

#: The limits checked, in report order. "stroke", "speed" and "force" are
#: always present; the joint angles only when the platform file sets them.
LIMIT_NAMES = ("stroke", "speed", "force", "singularity", "base_joint_angle", "platform_joint_angle")

#: Units of each limit's values, for reports.
LIMIT_UNITS = {
    "stroke": "m",
    "speed": "m/s",
    "force": "N",
    "singularity": "",
    "base_joint_angle": "deg",
    "platform_joint_angle": "deg",
}


@dataclass(frozen=True)
class LimitSummary:
    """The worst case of one limit over the whole flight.

    Attributes
    ----------
    name : str
        One of :data:`LIMIT_NAMES`.
    worst : float
        The largest value: stroke, the excursion |L - mid-stroke| (m);
        speed |dL/dt| (m/s); force |F_a| (N); singularity, Eq 15's condition
        number; joint angles in deg. ``inf`` for a force at a singular pose.
    limit : float
        The value it is held against (stroke: half the stroke less the margin).
    utilisation : float
        worst / limit; above 1 the limit is exceeded.
    leg : int or None
        1-based leg of the worst case (None for singularity).
    t : float
        Time of the worst case, s.
    """

    name: str
    worst: float
    limit: float
    utilisation: float
    leg: int | None
    t: float

    def to_dict(self) -> dict:
        return {
            "worst": _num(self.worst),
            "limit": _num(self.limit),
            "utilisation": _num(self.utilisation),
            "leg": self.leg,
            "t": self.t,
            "unit": LIMIT_UNITS[self.name],
        }


@dataclass(frozen=True)
class Violation:
    """One interval where one limit is exceeded on one leg.

    Attributes
    ----------
    limit : str
    leg : int or None
        1-based (None for singularity).
    t_start, t_end : float
        First and last violating sample, s.
    t_peak, peak : float
        Time and value of the largest excess in the interval.
    limit_value : float
    channel : str or None
        The cue channel that drives it ("translation", "tilt", "rotation"),
        None when no channel can be blamed (e.g. the limit fails at home).
    channel_shares : dict
        Channel -> fraction of the excursion it accounts for (see
        :mod:`auditor.audit.attribution`).
    """

    limit: str
    leg: int | None
    t_start: float
    t_end: float
    t_peak: float
    peak: float
    limit_value: float
    channel: str | None = None
    channel_shares: dict = field(default_factory=dict)

    @property
    def utilisation(self) -> float:
        return self.peak / self.limit_value

    def to_dict(self) -> dict:
        return {
            "limit": self.limit,
            "leg": self.leg,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "t_peak": self.t_peak,
            "peak": _num(self.peak),
            "limit_value": _num(self.limit_value),
            "utilisation": _num(self.utilisation),
            "channel": self.channel,
            "channel_shares": self.channel_shares,
        }


@dataclass(frozen=True)
class SuggestedScale:
    """The largest cue scales in (0, 1] at which the check passes.

    ``overall`` multiplies every cue gain (pass it to ``--scale``);
    ``translational`` only the specific-force gains and ``rotational`` only
    the body-rate (and attitude) gains, the other channel at full scale. Any
    may be None; ``notes`` says why.
    """

    overall: float | None
    translational: float | None = None
    rotational: float | None = None
    evaluations: int = 0
    notes: tuple = ()

    def to_dict(self) -> dict:
        return {
            "overall": self.overall,
            "translational": self.translational,
            "rotational": self.rotational,
            "evaluations": self.evaluations,
            "notes": list(self.notes),
        }


@dataclass(frozen=True, eq=False)
class AuditResult:
    """Everything an audit found, plus the series behind it (for plots).

    Attributes
    ----------
    verdict : str
        "pass" or "fail".
    model : str
    scale : float
        The cue scale this run used.
    limits : dict
        Limit name -> :class:`LimitSummary`.
    violations : tuple of Violation
    suggested_scale : SuggestedScale
    warnings : tuple of str
    info : dict
        The log, platform and cueing this audit used (JSON-ready).
    events : tuple of dict
        Cueing events (limiter active, tilt-rate or tilt-angle limit).
    t_s : ndarray, shape (n,)
    series : dict
        Name -> array over time, for reports and recordings: "leg_length",
        "leg_speed", "leg_force" (n, 6); "condition" (n,); per limit
        "utilisation_<name>" ((n, 6) or (n,)); the flight input "rpy",
        "omega_body", "f_body" (n, 3) and the platform output "p_base",
        "rpy_platform" (n, 3); "platform_joints_base" (n, 6, 3), the platform
        joints in B, m (the base joints are ``info["platform"]["base_joints"]``).
    gaps : tuple of (float, float)
        Gaps in the log between two segments (:attr:`FlightSeries.gaps`):
        the last sample time before each and the first after it, s. No
        samples lie inside one, so nothing there is audited; the cue restarts
        from rest after each (:mod:`cueing.segments`).
    """

    verdict: str
    model: str
    scale: float
    limits: dict
    violations: tuple
    suggested_scale: SuggestedScale
    warnings: tuple
    info: dict
    events: tuple
    t_s: NDArray[np.float64]
    series: dict
    gaps: tuple = ()

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    @property
    def samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.samples else 0.0

    def gap_dicts(self) -> list:
        """The gaps as JSON records: ``t_start``, ``t_end`` and ``duration_s``, s."""
        return [{"t_start": a, "t_end": b, "duration_s": b - a} for a, b in self.gaps]

    def to_dict(self) -> dict:
        """The JSON report (schema ``auditor.report/1``); ``gaps`` only when
        the log has some."""
        return {
            "schema": SCHEMA,
            "verdict": self.verdict,
            "model": self.model,
            "scale": self.scale,
            "samples": self.samples,
            "duration_s": self.duration_s,
            **({"gaps": self.gap_dicts()} if self.gaps else {}),
            "limits": {k: v.to_dict() for k, v in self.limits.items()},
            "violations": [v.to_dict() for v in self.violations],
            "suggested_scale": self.suggested_scale.to_dict(),
            "warnings": list(self.warnings),
            "events": list(self.events),
            **self.info,
        }


def _num(x: float):
    """JSON has no infinity: an unbounded value is written as null."""
    x = float(x)
    return x if np.isfinite(x) else None
