"""What an audit finds: per-limit summaries, violation intervals, the verdict.

A failing verdict is data, not an exception: :class:`AuditResult` carries
everything the reports show, and :meth:`AuditResult.to_dict` is exactly the
JSON report (schema ``auditor.report/1``).
"""

import functools
import importlib.util
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.errors import AuditorError, ShapeError
from auditor.core.limits import LIMIT_NAMES, LIMIT_UNITS, Limit
from auditor.core.validate import check_times, frozen

if TYPE_CHECKING:
    from perception import Fidelity, PerceptionParams

__all__ = [
    "LIMIT_NAMES",
    "LIMIT_UNITS",
    "SCHEMA",
    "OLDER_REPORT_DEFAULTS",
    "AuditFidelity",
    "AuditInfo",
    "AuditResult",
    "AuditSeries",
    "Channel",
    "LimitName",
    "LimitSummary",
    "Record",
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

    @classmethod
    def from_dict(cls, name: str, d: Mapping) -> "LimitSummary":
        """The summary of limit ``name`` from its report record (:meth:`to_dict`).

        A null ``worst`` or ``limit`` is unbounded (inf). The report does not
        hold the limit's bounds (the plotted lines): they are (-inf, inf).

        Raises
        ------
        ShapeError
            If the record's ``utilisation`` is not ``worst / limit``.
        """
        spec = Limit(name, _unbounded(d["limit"]), (-math.inf, math.inf), d["unit"])
        out = cls(spec, _unbounded(d["worst"]), d["leg"], d["t"], _optional(d, "leg_length", "limits.*."))
        _agrees(d["utilisation"], out.utilisation, f"limits.{name}.utilisation", "worst / limit")
        return out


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
        The limit exceeded.
    leg : int or None
        1-based (None for singularity).
    t_start, t_end : float
        First and last violating sample, s.
    t_peak, peak : float
        Time and value of the largest excess in the interval.
    limit_value : float
        What ``peak`` is held against, in the limit's unit (inf: unbounded).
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

    @classmethod
    def from_dict(cls, d: Mapping) -> "Violation":
        """A violation from its report record (:meth:`to_dict`); a null ``peak`` or ``limit_value`` is
        unbounded (inf).

        Raises
        ------
        ShapeError
            If the record's ``utilisation`` is not ``peak / limit_value``.
        """
        out = cls(
            d["limit"], d["leg"], d["t_start"], d["t_end"], d["t_peak"], _unbounded(d["peak"]),
            _unbounded(d["limit_value"]), d["channel"], dict(d["channel_shares"]),
        )  # fmt: skip
        _agrees(d["utilisation"], out.utilisation, "violations[].utilisation", "peak / limit_value")
        return out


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
    ``overall`` apart. ``status`` is None only for a result read back from a
    report written before it was added (:meth:`from_dict`), which does not say.

    Attributes
    ----------
    overall : float or None
        The scale of every cue gain, in (0, 1]; None when none passes or
        none was searched.
    translational, rotational : float or None
        The same, one channel scaled alone, the other at full scale.
    evaluations : int
        Runs of the pipeline the search took.
    notes : tuple of str
        What the search found (why a scale is None).
    status : ScaleStatus or None
        Which case ``overall`` is (None: a report that does not say).
    """

    overall: float | None
    translational: float | None = None
    rotational: float | None = None
    evaluations: int = 0
    notes: tuple = ()
    status: ScaleStatus | None = ScaleStatus.FOUND

    def __post_init__(self) -> None:
        if self.status is not None:
            object.__setattr__(self, "status", _member(ScaleStatus, self.status, "SuggestedScale.status"))
        object.__setattr__(self, "notes", tuple(self.notes))

    @classmethod
    def from_dict(cls, d: Mapping) -> "SuggestedScale":
        """The suggested scale from the report's ``suggested_scale`` record (:meth:`to_dict`)."""
        return cls(d["overall"], d["translational"], d["rotational"], d["evaluations"], tuple(d["notes"]),
                   _optional(d, "status", "suggested_scale."))  # fmt: skip

    def to_dict(self) -> dict:
        return {
            **({"status": self.status.value} if self.status is not None else {}),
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


def _read_only(a: ArrayLike, name: str) -> NDArray:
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
    optimal : perception.Fidelity or None
        ``check --with-optimal``: the optimal cueing's fidelity on the same
        flight, platform, scale and perception set (the reference, "best
        found"); None when not asked for.
    optimal_solver : dict or None
        How that optimal cue was solved (:meth:`auditor.audit.optimal.OptimalInfo.to_dict`).
    """

    params: "PerceptionParams"
    head_point: NDArray
    fidelity: "Fidelity"
    at_suggested: "Fidelity | None" = None
    suggested_scale: float | None = None
    perceived_vehicle: NDArray | None = None
    perceived_platform: NDArray | None = None
    optimal: "Fidelity | None" = None
    optimal_solver: dict | None = None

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
        ``at_suggested`` (with its ``scale``, or null) and, with
        ``--with-optimal``, ``optimal`` (its ``solver`` record beside the
        same keys)."""
        at = None
        if self.at_suggested is not None:
            at = {"scale": self.suggested_scale, **self.at_suggested.to_dict()}
        out = {
            "perception": self.params.to_dict(),
            "head_point": [float(x) for x in self.head_point],
            **self.fidelity.to_dict(),
            "at_suggested": at,
        }
        if self.optimal is not None:
            out["optimal"] = {**self.optimal.to_dict(), "solver": dict(self.optimal_solver or {})}
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> "AuditFidelity":
        """The fidelity from the report's ``fidelity`` record (:meth:`to_dict`); no perceived series (a
        report holds none).

        Raises
        ------
        ConfigError
            If ``perception`` is not a perception set (:func:`perception.params_from_dict`).
        """
        from perception.params import params_from_dict  # the model's types, only for a report read back

        params = params_from_dict(dict(d["perception"]), "the report's fidelity.perception")
        at, opt = d["at_suggested"], d.get("optimal")
        return cls(params, d["head_point"], _fidelity_of(d), None if at is None else _fidelity_of(at),
                   None if at is None else at["scale"],
                   optimal=None if opt is None else _fidelity_of(opt),
                   optimal_solver=None if opt is None else dict(opt["solver"]))  # fmt: skip


def _fidelity_of(d: Mapping) -> "Fidelity":
    """A :class:`perception.Fidelity` from its report record: ``channels``, ``total_thr``, ``cues_felt_pct``."""
    from perception.metrics import ChannelFidelity, Fidelity

    channels = tuple((k, ChannelFidelity(**c)) for k, c in d["channels"].items())
    return Fidelity(channels, d["total_thr"], d["cues_felt_pct"])


@dataclass(frozen=True)
class Record:
    """One thing an audit used, as its report records it: the log, the platform or the cueing.

    Attributes
    ----------
    name : str or None
        The record's ``name`` (a log's file name, a platform's or a cueing's
        name); None when it has none.
    source : str or None
        Where it came from (a file, "embedded default", a preset); None when
        the record does not say (a log's record: its file is its name).
    details : dict
        Every other key of the record, JSON-ready, in order: a log's
        ``sources``, ``sha256`` and ``sample_rate_hz``; the platform's
        ``platform show --json`` keys (``actuator``, ``base_joints``, ...);
        the cueing's ``mode``.
    """

    name: str | None = None
    source: str | None = None
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for key in ("name", "source"):
            v = getattr(self, key)
            if v is not None and not isinstance(v, str):
                raise ShapeError(f"expected a string or None, got {type(v).__name__}, for `Record.{key}`")
        clash = [k for k in self.details if k in ("name", "source")]
        if clash:
            raise ShapeError(f"`Record.details` holds {clash[0]!r}, a field of its own")
        object.__setattr__(self, "details", dict(self.details))

    def to_dict(self) -> dict:
        """The report's record: ``name`` and ``source`` (where set), then the details."""
        head = {k: v for k, v in (("name", self.name), ("source", self.source)) if v is not None}
        return {**head, **self.details}

    @classmethod
    def from_dict(cls, d: Mapping) -> "Record":
        """The record of a report's ``log``, ``platform`` or ``cueing`` object."""
        return cls(d.get("name"), d.get("source"), {k: v for k, v in d.items() if k not in ("name", "source")})


#: The report keys :class:`AuditInfo` writes, in report order.
INFO_KEYS = ("log", "platform", "cueing", "auditor_version")


@dataclass(frozen=True)
class AuditInfo:
    """What an audit used: the report's ``log``, ``platform``, ``cueing`` and
    ``auditor_version`` (docs/reports.md). It writes those keys only, so it
    cannot overwrite another key of the report (a plain dict could, before).

    Attributes
    ----------
    log, platform, cueing : Record or None
        None when the result does not record it (a result made in Python).
    auditor_version : str or None
        The version that audited.
    """

    log: Record | None = None
    platform: Record | None = None
    cueing: Record | None = None
    auditor_version: str | None = None

    def __post_init__(self) -> None:
        for key in INFO_KEYS[:3]:
            v = getattr(self, key)
            if isinstance(v, Mapping):
                object.__setattr__(self, key, Record.from_dict(v))
            elif v is not None and not isinstance(v, Record):
                raise ShapeError(f"expected a Record, a mapping or None, got {type(v).__name__}, for `info.{key}`")
        version = self.auditor_version
        if version is not None and not isinstance(version, str):
            raise ShapeError(f"expected a string, got {type(version).__name__}, for `info.auditor_version`")

    @property
    def actuator(self) -> Mapping[str, Any]:
        """The platform's ``actuator`` record (``min_length``, ``max_length``, ``max_speed``, ``max_force``,
        ...: ``platform show --json``); empty when the result does not record it."""
        act = self.platform.details.get("actuator") if self.platform is not None else None
        return act if isinstance(act, Mapping) else {}

    def to_dict(self) -> dict:
        """The report's keys of it, those that are set, in :data:`INFO_KEYS` order."""
        out: dict = {}
        for key in INFO_KEYS:
            v = getattr(self, key)
            if v is not None:
                out[key] = v.to_dict() if isinstance(v, Record) else v
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> "AuditInfo":
        """From a mapping of :data:`INFO_KEYS` (a report, or a producer's record of what it used).

        Raises
        ------
        ShapeError
            For any other key: it would overwrite the report's own.
        """
        other = [k for k in d if k not in INFO_KEYS]
        if other:
            raise ShapeError(f"expected only {', '.join(INFO_KEYS)} in `info`, got {other[0]!r}")
        return cls(*(d.get(k) for k in INFO_KEYS))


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
        The dynamics model, ``"paper"`` or ``"exact"``.
    scale : float
        The cue scale this run used.
    limits : dict
        Limit name -> :class:`LimitSummary`.
    violations : tuple of Violation
        Every interval where one limit is exceeded on one leg, in time order.
    suggested_scale : SuggestedScale
        The largest cue scales that pass.
    warnings : tuple of str
        What makes the audit less trustworthy (low rates, clock jumps, ...).
    info : AuditInfo
        The log, platform and cueing this audit used, and the auditor's
        version (a mapping of those keys is accepted and converted; any other
        key raises :class:`~auditor.core.errors.ShapeError`).
    events : tuple of dict
        Cueing events (limiter active, tilt-rate or tilt-angle limit).
    t_s : ndarray, shape (n,)
        The time of each sample audited, s (empty for a result read back
        from a report: :attr:`report_span`).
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
    report_span : (int, float) or None
        ``(samples, duration_s)`` of a result read back from its JSON report
        (:meth:`from_dict`), which holds no sample times: ``t_s`` is then
        empty and the series too. None for an audit's own result.
    """

    verdict: Verdict
    model: str
    scale: float
    limits: Mapping[str, LimitSummary]
    violations: tuple
    suggested_scale: SuggestedScale
    warnings: tuple
    info: AuditInfo
    events: tuple
    t_s: NDArray[np.float64]
    series: AuditSeries = field(default_factory=AuditSeries)
    gaps: tuple = ()
    not_faithful: tuple = ()
    gap_causes: tuple = ()
    boots: tuple = ()
    fidelity: AuditFidelity | None = None
    report_span: tuple[int, float] | None = None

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
        if isinstance(self.info, Mapping):
            object.__setattr__(self, "info", AuditInfo.from_dict(self.info))
        elif not isinstance(self.info, AuditInfo):
            raise ShapeError(f"expected an AuditInfo or a mapping, got {type(self.info).__name__}, for `info`")
        t = check_times(self.t_s, "t_s")
        if self.report_span is not None:
            object.__setattr__(self, "report_span", _checked_span(self.report_span, t.shape[0]))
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
    def from_report(self) -> bool:
        """Whether the result was read back from a JSON report (:meth:`from_dict`): no series, no times."""
        return self.report_span is not None

    @property
    def samples(self) -> int:
        if self.report_span is not None:
            return self.report_span[0]
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        if self.report_span is not None:
            return self.report_span[1]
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
            **self.info.to_dict(),
        }

    @classmethod
    def from_dict(cls, report: Mapping) -> "AuditResult":
        """The result of a JSON report (:meth:`to_dict`, ``auditor.report/1``), for the renderers.

        The report is validated by the schema first (``reports/schema/report-1.schema.json``), then
        each part is constructed and checked as an audit's own is. A key written after a report was
        saved gets its default of :data:`OLDER_REPORT_DEFAULTS`; keys the schema does not name are
        left out. The result holds no series and no sample times (:attr:`from_report`).
        ``AuditResult.from_dict(r.to_dict()).to_dict() == r.to_dict()``.

        Raises
        ------
        ShapeError
            A report the schema refuses (the message names the first place), or parts that
            disagree (a verdict against its violations, a utilisation that is not worst / limit,
            ``faithful`` against ``not_faithful``).
        ConfigError
            A limit or a perception set that cannot be (a limit of 0).
        """
        check_report(report)
        not_faithful = tuple(_optional(report, "not_faithful"))
        if "faithful" in report and report["faithful"] != (not not_faithful):
            raise ShapeError(f"`faithful` is {report['faithful']}, but `not_faithful` is {list(not_faithful)}")
        gaps = _optional(report, "gaps")
        fidelity = _optional(report, "fidelity")
        return cls(
            verdict=report["verdict"],
            model=report["model"],
            scale=report["scale"],
            limits={k: LimitSummary.from_dict(k, v) for k, v in report["limits"].items()},
            violations=tuple(Violation.from_dict(v) for v in report["violations"]),
            suggested_scale=SuggestedScale.from_dict(report["suggested_scale"]),
            warnings=tuple(report["warnings"]),
            info=AuditInfo(*(_optional(report, k) for k in INFO_KEYS)),
            events=tuple(dict(e) for e in report["events"]),
            t_s=np.empty(0),
            gaps=tuple((g["t_start"], g["t_end"]) for g in gaps),
            not_faithful=not_faithful,
            gap_causes=tuple({k: v for k, v in g.items() if k not in ("t_start", "t_end", "duration_s")} for g in gaps),
            boots=tuple(dict(b) for b in _optional(report, "boots")),
            fidelity=None if fidelity is None else AuditFidelity.from_dict(fidelity),
            report_span=(report["samples"], report["duration_s"]),
        )


#: What :meth:`AuditResult.from_dict` reads for a key a report lacks (``"limits.*.leg_length"``: a
#: key of every limit's record): the keys added to ``auditor.report/1`` after it was first written,
#: and those a report holds only when it has them. ``faithful`` is not here: it is read from
#: ``not_faithful`` (and checked against it when present). An event's ``held`` and a gap's
#: ``cause`` and ``quantities`` stay absent (those records are kept as they are).
OLDER_REPORT_DEFAULTS: Mapping[str, Any] = {
    "not_faithful": (),  # before it: faithful, as the renderers showed such a report
    "gaps": (),  # written only when the log has some
    "boots": (),  # written only when the flight says
    "fidelity": None,  # not scored
    "log": None,
    "platform": None,
    "cueing": None,
    "auditor_version": None,
    "suggested_scale.status": None,  # unknown: a null overall's notes say why
    "limits.*.leg_length": None,
}


def _checked_span(span: tuple[int, float], n_times: int) -> tuple[int, float]:
    """``AuditResult.report_span``: ``(samples, duration_s)``, both >= 0, and no times beside it."""
    n, duration = span
    if n_times or not (type(n) is int and n >= 0 and math.isfinite(duration) and duration >= 0):
        raise ShapeError(f"expected (samples >= 0, duration_s >= 0) and no t_s, got {span!r}, for `report_span`")
    return n, float(duration)


def _optional(d: Mapping, key: str, where: str = "") -> Any:
    """``d[key]``, or its default in :data:`OLDER_REPORT_DEFAULTS` (``where`` is the record's place)."""
    return d[key] if key in d else OLDER_REPORT_DEFAULTS[where + key]


@functools.cache
def _report_validator() -> Any:
    """The ``jsonschema`` validator of ``auditor.report/1``. The schema is package data of ``reports``
    (beside the other outputs' schemas), found without importing that package, which sits above this one."""
    import jsonschema  # type: ignore[import-untyped]

    spec = importlib.util.find_spec("reports")
    if spec is None or not spec.submodule_search_locations:
        raise AuditorError("the report schema is not installed: the `reports` package is missing")
    path = Path(next(iter(spec.submodule_search_locations))) / "schema" / "report-1.schema.json"
    schema = json.loads(path.read_text(encoding="utf-8"))
    return jsonschema.Draft202012Validator(_inlined(schema, schema.get("$defs", {})))


def _inlined(x: Any, defs: Mapping) -> Any:
    """The schema with each ``{"$ref": "#/$defs/name"}`` replaced by its definition (the report schema's
    refs are local and not recursive): the same schema, validated twice as fast as by resolving each
    ref for each of a long flight's thousands of violations and events."""
    if isinstance(x, list):
        return [_inlined(v, defs) for v in x]
    if not isinstance(x, dict):
        return x
    rest = {k: _inlined(v, defs) for k, v in x.items() if k not in ("$ref", "$defs")}
    if "$ref" not in x:
        return rest
    target = _inlined(defs[x["$ref"].removeprefix("#/$defs/")], defs)
    return {"allOf": [target], **rest} if rest else target


def check_report(report: object) -> None:
    """Raise :class:`ShapeError` unless ``report`` is an ``auditor.report/1`` report (its JSON Schema).

    The message is one line: the first error jsonschema finds most relevant and the place of it
    (``violations[3].limit``), its value cut to 80 characters.
    """
    import jsonschema

    if not isinstance(report, Mapping):
        raise ShapeError(f"expected an {SCHEMA} report (a JSON object), got {type(report).__name__}")
    error = jsonschema.exceptions.best_match(_report_validator().iter_errors(report))
    if error is None:
        return
    where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path).lstrip(".")
    value = repr(error.instance)
    value = value if len(value) <= 80 else value[:77] + "..."
    what = error.message if len(error.message) <= 160 else f"{error.validator} failed on {value}"
    raise ShapeError(f"not an {SCHEMA} report: {what}" + (f", at `{where}`" if where else ""))


def _unbounded(x: float | None) -> float:
    """A report's number, a null being unbounded (inf)."""
    return math.inf if x is None else float(x)


def _agrees(stored: float | None, computed: float, where: str, what: str) -> None:
    """Raise :class:`ShapeError` unless a report's ``stored`` value is ``computed`` as the report writes it."""
    want = _num(computed)
    same = stored is None and want is None
    if stored is not None and want is not None:
        same = math.isclose(float(stored), want, rel_tol=1e-12, abs_tol=0.0)
    if not same:
        raise ShapeError(f"`{where}` is {stored!r}, not {what} = {want!r}")


def _num(x: float) -> float | None:
    """JSON has no infinity: an unbounded value is written as null."""
    x = float(x)
    return x if math.isfinite(x) else None
