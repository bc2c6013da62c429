"""What an audit finds: per-limit summaries, violation intervals, the verdict.

A failing verdict is data, not an exception: :class:`AuditResult` carries
everything the reports show, and :meth:`AuditResult.to_dict` is exactly the
JSON report (schema ``auditor.report/1``).
"""

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from enum import StrEnum
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ShapeError
from auditor.core.limits import LIMIT_NAMES, LIMIT_UNITS, Limit
from auditor.core.validate import check_times, frozen

if TYPE_CHECKING:
    from perception import Fidelity, PerceptionParams

__all__ = [
    "LIMIT_NAMES",
    "LIMIT_UNITS",
    "SCHEMA",
    "AuditFidelity",
    "AuditResult",
    "AuditSeries",
    "Channel",
    "LimitName",
    "LimitSummary",
    "ScaleStatus",
    "SuggestedScale",
    "Verdict",
    "Violation",
]

SCHEMA = "auditor.report/1"

_E = TypeVar("_E", bound=StrEnum)


class Verdict(StrEnum):
    """The outcome of an audit; its value is the JSON report's ``verdict``."""

    PASS = "pass"
    FAIL = "fail"


class LimitName(StrEnum):
    """A limit's name, :attr:`Violation.limit`; its value is the JSON report's
    ``limit`` (:data:`~auditor.core.limits.LIMIT_NAMES`, in report order)."""

    STROKE = "stroke"
    SPEED = "speed"
    FORCE = "force"
    SINGULARITY = "singularity"
    BASE_JOINT_ANGLE = "base_joint_angle"
    PLATFORM_JOINT_ANGLE = "platform_joint_angle"


class Channel(StrEnum):
    """A cue channel of the classical washout (docs/cueing.md), the one a
    violation is blamed on: :attr:`Violation.channel`, the keys of its
    ``channel_shares``; its value is the JSON report's ``channel``."""

    TRANSLATION = "translation"
    TILT = "tilt"
    ROTATION = "rotation"


class ScaleStatus(StrEnum):
    """:attr:`SuggestedScale.status`; its value is the JSON report's
    ``suggested_scale.status``.

    FOUND: ``overall`` is a scale (1 when the cue passes at full scale);
    NOT_SEARCHED: the search was not run (``--no-suggest``); FAILS_AT_HOME: no
    scale can pass, since the platform exceeds a limit at home with no motion;
    NONE_ABOVE_FLOOR: none passes down to the lowest scale searched.
    """

    FOUND = "found"
    NOT_SEARCHED = "not_searched"
    FAILS_AT_HOME = "fails_at_home"
    NONE_ABOVE_FLOOR = "none_above_floor"


def _member(kind: type[_E], value: str, name: str) -> _E:
    """``kind(value)``, or a :class:`ShapeError` (a ValueError) naming the field and the values allowed."""
    if type(value) is kind:  # the producers' case, and a violation is made twice (attribution)
        return value
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in kind)
        raise ShapeError(f"expected one of {allowed}, got {value!r}, for `{name}`") from None


@dataclass(frozen=True)
class LimitSummary:
    """The worst case of one limit over the whole flight.

    Attributes
    ----------
    spec : Limit
        The limit (:class:`~auditor.core.limits.Limit`): its name, unit,
        value and bounds.
    worst : float
        The largest checked value: stroke, the excursion |L - mid-stroke|
        (m); speed |dL/dt| (m/s); force |F_a| (N); singularity, Eq 15's
        condition number; joint angles in deg. ``inf`` for a force at a
        singular pose.
    leg : int or None
        1-based leg of the worst case (None for singularity).
    t : float
        Time of the worst case, s.
    leg_length : float or None
        Stroke only: the leg's length at the worst case, m (mid-stroke plus
        or minus ``worst``: which end it went to). None when not known.
    """

    spec: Limit
    worst: float
    leg: int | None
    t: float
    leg_length: float | None = None

    @property
    def name(self) -> str:
        """One of :data:`LIMIT_NAMES`."""
        return self.spec.name

    @property
    def limit(self) -> float:
        """The value it is held against (stroke: half the stroke less the margin)."""
        return self.spec.value

    @property
    def utilisation(self) -> float:
        """worst / limit; above 1 the limit is exceeded."""
        return self.spec.utilisation(self.worst)

    def to_dict(self) -> dict:
        return {
            "worst": _num(self.worst),
            "limit": _num(self.limit),
            "utilisation": _num(self.utilisation),
            "leg": self.leg,
            "t": self.t,
            "unit": self.spec.unit,
            **({"leg_length": self.leg_length} if self.leg_length is not None else {}),
        }


@dataclass(frozen=True)
class Violation:
    """One interval where one limit is exceeded on one leg.

    Checked when made: ``limit``, ``channel`` and the keys of
    ``channel_shares`` may be given as their strings and are converted; any
    other value raises :class:`~auditor.core.errors.ShapeError` (a
    ValueError) naming the field and the values allowed.

    Attributes
    ----------
    limit : LimitName
    leg : int or None
        1-based (None for singularity).
    t_start, t_end : float
        First and last violating sample, s.
    t_peak, peak : float
        Time and value of the largest excess in the interval.
    limit_value : float
    channel : Channel or None
        The cue channel that drives it (translation, tilt, rotation), None
        when no channel can be blamed (e.g. the limit fails at home).
    channel_shares : dict of Channel to float
        Fraction of the excursion each channel accounts for (see
        :mod:`auditor.audit.attribution`).
    """

    limit: LimitName
    leg: int | None
    t_start: float
    t_end: float
    t_peak: float
    peak: float
    limit_value: float
    channel: Channel | None = None
    channel_shares: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "limit", _member(LimitName, self.limit, "Violation.limit"))
        if self.channel is not None:
            set_(self, "channel", _member(Channel, self.channel, "Violation.channel"))
        shares = self.channel_shares
        if not all(type(k) is Channel for k in shares):
            shares = {_member(Channel, k, "Violation.channel_shares"): v for k, v in shares.items()}
            set_(self, "channel_shares", shares)

    @property
    def utilisation(self) -> float:
        return self.peak / self.limit_value

    def to_dict(self) -> dict:
        """The report's record of it; the enums as their plain strings."""
        return {
            "limit": self.limit.value,
            "leg": self.leg,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "t_peak": self.t_peak,
            "peak": _num(self.peak),
            "limit_value": _num(self.limit_value),
            "utilisation": _num(self.utilisation),
            "channel": None if self.channel is None else self.channel.value,
            "channel_shares": {k.value: v for k, v in self.channel_shares.items()},
        }


#: What :attr:`SuggestedScale.status` can be, as strings (:class:`ScaleStatus`).
SCALE_STATUSES = tuple(s.value for s in ScaleStatus)


@dataclass(frozen=True)
class SuggestedScale:
    """The largest cue scales in (0, 1] at which the check passes.

    ``overall`` multiplies every cue gain (pass it to ``--scale``);
    ``translational`` only the specific-force gains and ``rotational`` only
    the body-rate (and attitude) gains, the other channel at full scale. Any
    may be None; ``notes`` says why, and ``status``, a :class:`ScaleStatus`
    (its string is accepted and converted, any other value raises
    :class:`~auditor.core.errors.ShapeError`), tells the cases of a None
    ``overall`` apart.
    """

    overall: float | None
    translational: float | None = None
    rotational: float | None = None
    evaluations: int = 0
    notes: tuple = ()
    status: ScaleStatus = ScaleStatus.FOUND

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", _member(ScaleStatus, self.status, "SuggestedScale.status"))

    def to_dict(self) -> dict:
        return {
            "status": self.status.value,
            "overall": self.overall,
            "translational": self.translational,
            "rotational": self.rotational,
            "evaluations": self.evaluations,
            "notes": list(self.notes),
        }


#: Per-leg series of :class:`AuditSeries`, (n, 6); the others are (n,) or (n, 3).
_LEG_SERIES = ("leg_length", "leg_speed", "leg_force")
_VECTOR_SERIES = ("rpy", "omega_body", "f_body", "p_base", "rpy_platform")


@dataclass(frozen=True, eq=False)
class AuditSeries:
    """The per-sample series behind an audit's plots and recording.

    Every field is None when the audit did not keep it (``series=False``
    keeps none); arrays are read-only, one row per sample of
    :attr:`AuditResult.t_s`.

    Attributes
    ----------
    leg_length, leg_speed, leg_force : ndarray, shape (n, 6), optional
        m, m/s, N per leg.
    condition : ndarray, shape (n,), optional
        Eq 15's condition number, exact.
    utilisation : Mapping of str to ndarray
        Limit name -> checked value over its limit, (n, 6) per leg or (n,)
        (singularity), in report order; empty when not kept.
    rpy, omega_body, f_body : ndarray, shape (n, 3), optional
        The flight input: attitude (rad), body rates (rad/s), specific force
        (m/s^2, body frame).
    p_base, rpy_platform : ndarray, shape (n, 3), optional
        The platform output: position of P in B (m) and attitude (rad).
    platform_joints_base : ndarray, shape (n, 6, 3), optional
        The platform joints in B, m. The audit does not keep them (144 B a
        sample): :func:`reports.recording.platform_joints_base` computes them
        from the pose for the samples it shows.
    """

    leg_length: NDArray | None = None
    leg_speed: NDArray | None = None
    leg_force: NDArray | None = None
    condition: NDArray | None = None
    utilisation: Mapping[str, NDArray] = field(default_factory=dict)
    rpy: NDArray | None = None
    omega_body: NDArray | None = None
    f_body: NDArray | None = None
    p_base: NDArray | None = None
    rpy_platform: NDArray | None = None
    platform_joints_base: NDArray | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "utilisation":
                bad = [k for k in v if k not in LIMIT_UNITS]
                if bad:
                    raise ShapeError(f"expected utilisation series of limits among {', '.join(LIMIT_NAMES)}, got {bad}")
                order = [k for k in LIMIT_NAMES if k in v]
                object.__setattr__(self, "utilisation", {k: _read_only(v[k], f"utilisation[{k}]") for k in order})
            elif v is not None:
                object.__setattr__(self, f.name, _read_only(v, f.name))

    def arrays(self) -> dict[str, NDArray]:
        """Name -> array of every kept series but the utilisations."""
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.name != "utilisation" and getattr(self, f.name) is not None
        }

    def __bool__(self) -> bool:
        """Whether any series is kept."""
        return bool(self.utilisation) or bool(self.arrays())

    def check_length(self, n: int) -> None:
        """Raise :class:`ShapeError` unless every series has ``n`` rows of its documented shape."""
        shapes: dict[str, tuple[int, ...]] = {**dict.fromkeys(_LEG_SERIES, (6,)), **dict.fromkeys(_VECTOR_SERIES, (3,))}
        shapes |= {"condition": (), "platform_joints_base": (6, 3)}
        got = [(name, v, shapes[name]) for name, v in self.arrays().items()]
        got += [
            (f"utilisation[{k}]", v, v.shape[1:] if v.shape[1:] in ((), (6,)) else (6,))
            for k, v in self.utilisation.items()
        ]
        for name, v, tail in got:
            if v.shape != (n, *tail):
                want = ", ".join(["n", *map(str, tail)])
                raise ShapeError(
                    f"expected an array of shape ({want}) with n = {n}, got shape {v.shape}, for `series.{name}`"
                )


def _read_only(a, name: str) -> NDArray:
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiub":
        raise ShapeError(f"expected a numeric array, got dtype {arr.dtype}, for `series.{name}`")
    return arr if not arr.flags.writeable else frozen(arr)


@dataclass(frozen=True, eq=False)
class AuditFidelity:
    """The fidelity of an audit's cue, and of the cue at the suggested scale
    (made by :mod:`auditor.audit.fidelity`; the perception types are not
    imported here, so the reports that read a result do not load the model).

    Attributes
    ----------
    params : perception.PerceptionParams
        The perception set scored with.
    head_point : ndarray, shape (3,)
        Where the pilot's head is, in P, m.
    fidelity : perception.Fidelity
        At the scale audited.
    at_suggested : perception.Fidelity or None
        At :attr:`suggested_scale`; None when the audit has no suggested
        scale (not searched, or none passes).
    suggested_scale : float or None
        The scale :attr:`at_suggested` was scored at.
    perceived_vehicle, perceived_platform : ndarray, shape (n, 6), optional
        The perceived signals at the scale audited, in
        :data:`perception.CHANNELS` order (rad/s, m/s^2); kept only when the
        audit keeps its series (the plots show them).
    """

    params: "PerceptionParams"
    head_point: NDArray
    fidelity: "Fidelity"
    at_suggested: "Fidelity | None" = None
    suggested_scale: float | None = None
    perceived_vehicle: NDArray | None = None
    perceived_platform: NDArray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "head_point", frozen(np.array(self.head_point, dtype=float)))
        for name in ("perceived_vehicle", "perceived_platform"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _read_only(v, name))

    @property
    def thresholds(self) -> tuple:
        """The six thresholds, channel order, SI (rad/s, m/s^2)."""
        return tuple(self.params.thresholds.si)

    def to_dict(self) -> dict:
        """The report's ``fidelity`` key (docs/reports.md): ``perception``,
        ``head_point``, ``channels``, ``total_thr``, ``cues_felt_pct``,
        ``at_suggested`` (with its ``scale``, or null)."""
        at = None
        if self.at_suggested is not None:
            at = {"scale": self.suggested_scale, **self.at_suggested.to_dict()}
        return {
            "perception": self.params.to_dict(),
            "head_point": [float(x) for x in self.head_point],
            **self.fidelity.to_dict(),
            "at_suggested": at,
        }


@dataclass(frozen=True, eq=False)
class AuditResult:
    """Everything an audit found, plus the series behind it (for plots).

    Validated when made: the verdict is a :class:`Verdict` that agrees with
    the violations (FAIL exactly when there are some), the limits are
    :class:`LimitSummary`, the times strictly increase and every series has
    one row per sample; arrays are read-only and sequences tuples.

    Attributes
    ----------
    verdict : Verdict
        PASS or FAIL (``"pass"``/``"fail"`` are accepted and converted).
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
    series : AuditSeries
        The per-sample series for reports and recordings (its fields None
        when the audit was asked for none: ``series=False``; reports
        without plots read none).
    gaps : tuple of (float, float)
        Gaps in the log between two segments (:attr:`FlightSeries.gaps`):
        the last sample time before each and the first after it, s. No
        samples lie inside one, so nothing there is audited; the cue restarts
        from rest after each (:mod:`cueing.segments`).
    not_faithful : tuple of str
        Why the audit may not have seen the flight, in short phrases (a
        source below 10 Hz, gaps, under 10 s of data:
        :mod:`auditor.audit.faithfulness`); empty when it is faithful.
    gap_causes : tuple of dict
        Per gap, why it is there (``cause``, ``quantities``: the
        ``FlightSeries.clock.gap_causes`` of the log readers, as dicts); empty when
        the flight does not say.
    boots : tuple of dict
        The vehicle's boots (``FlightSeries.clock.boots`` as dicts: ``boot``,
        ``t_start_s``, ``t_end_s``, ``placed_by``, ``evidence``); empty when
        the flight does not say.
    fidelity : AuditFidelity or None
        What the pilot would still feel of the flight's motion on the
        platform (:mod:`auditor.audit.fidelity`), at the scale audited and at
        the suggested scale; None when not scored.
    """

    verdict: Verdict
    model: str
    scale: float
    limits: Mapping[str, LimitSummary]
    violations: tuple
    suggested_scale: SuggestedScale
    warnings: tuple
    info: Mapping
    events: tuple
    t_s: NDArray[np.float64]
    series: AuditSeries = field(default_factory=AuditSeries)
    gaps: tuple = ()
    not_faithful: tuple = ()
    gap_causes: tuple = ()
    boots: tuple = ()
    fidelity: AuditFidelity | None = None

    def __post_init__(self) -> None:
        try:
            verdict = Verdict(self.verdict)
        except ValueError:
            raise ShapeError(f"expected a verdict 'pass' or 'fail', got {self.verdict!r}") from None
        violations = tuple(self.violations)
        if (verdict is Verdict.FAIL) != bool(violations):
            raise ShapeError(f"the verdict {verdict.value!r} contradicts {len(violations)} violations")
        bad = [k for k, v in self.limits.items() if not isinstance(v, LimitSummary) or v.name != k]
        if bad:
            raise ShapeError(f"expected a LimitSummary of the same name for each limit, got {bad}")
        if self.fidelity is not None and not isinstance(self.fidelity, AuditFidelity):
            raise ShapeError(f"expected an AuditFidelity or None, got {type(self.fidelity).__name__}, for `fidelity`")
        if not isinstance(self.series, AuditSeries):
            raise ShapeError(f"expected an AuditSeries, got {type(self.series).__name__}, for `series`")
        t = check_times(self.t_s, "t_s")
        self.series.check_length(t.shape[0])
        for name in ("perceived_vehicle", "perceived_platform"):
            v = getattr(self.fidelity, name, None)
            if v is not None and v.shape != (t.shape[0], 6):
                raise ShapeError(
                    f"expected an array of shape (n, 6) with n = {t.shape[0]}, got shape {v.shape}, "
                    f"for `fidelity.{name}`"
                )
        set_ = object.__setattr__
        set_(self, "verdict", verdict)
        set_(self, "scale", float(self.scale))
        set_(self, "limits", dict(self.limits))
        set_(self, "info", dict(self.info))
        set_(self, "t_s", t if not t.flags.writeable else frozen(t))
        for name in ("violations", "warnings", "events", "gaps", "not_faithful", "gap_causes", "boots"):
            set_(self, name, tuple(getattr(self, name)))

    @property
    def passed(self) -> bool:
        return self.verdict is Verdict.PASS

    @property
    def faithful(self) -> bool:
        """Whether the audit saw the flight (no reason in :attr:`not_faithful`)."""
        return not self.not_faithful

    @property
    def samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.samples else 0.0

    def gap_dicts(self) -> list:
        """The gaps as JSON records: ``t_start``, ``t_end`` and ``duration_s``, s, and their ``cause`` and
        ``quantities`` where the flight says."""
        causes = self.gap_causes if len(self.gap_causes) == len(self.gaps) else [{}] * len(self.gaps)
        return [{"t_start": a, "t_end": b, "duration_s": b - a, **dict(c)} for (a, b), c in zip(self.gaps, causes)]

    def to_dict(self) -> dict:
        """The JSON report (schema ``auditor.report/1``); ``gaps`` only when
        the log has some, ``fidelity`` when the cue was scored."""
        return {
            "schema": SCHEMA,
            "verdict": self.verdict.value,
            "model": self.model,
            "scale": self.scale,
            "samples": self.samples,
            "duration_s": self.duration_s,
            **({"gaps": self.gap_dicts()} if self.gaps else {}),
            **({"boots": [dict(b) for b in self.boots]} if self.boots else {}),
            "faithful": self.faithful,
            "not_faithful": list(self.not_faithful),
            "limits": {k: v.to_dict() for k, v in self.limits.items()},
            "violations": [v.to_dict() for v in self.violations],
            "suggested_scale": self.suggested_scale.to_dict(),
            "warnings": list(self.warnings),
            "events": list(self.events),
            **({"fidelity": self.fidelity.to_dict()} if self.fidelity is not None else {}),
            **self.info,
        }


def _num(x: float):
    """JSON has no infinity: an unbounded value is written as null."""
    x = float(x)
    return x if np.isfinite(x) else None
