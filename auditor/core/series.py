"""The flight series: what the pipeline takes from a flight log, and its original clock."""

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ShapeError
from auditor.core.validate import check_array, check_times, frozen

MIN_FAITHFUL_RATE_HZ = 10.0
"""Below this source rate an audit is not faithful: motion above half the
rate (5 Hz at 10 Hz), which drives actuator speed and force, is absent."""

PLACED_BY = ("log start", "receive clock", "one interval after the previous boot")
"""How a boot's offset was found (:attr:`Boot.placed_by`)."""

BOOT_SIGNS = ("lag jump", "step back", "boot time below the time since the log's start")
"""What can say a new boot starts (:attr:`BootEvidence.signs`)."""

GAP_CAUSES = ("reboot", "no_samples")
"""Why a gap between segments is there (:attr:`GapCause.cause`)."""


def _count(value: object, name: str) -> int:
    """``value`` as an int >= 0 (a numpy integer too; not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ShapeError(f"expected a count (an integer >= 0), got {value!r}, for `{name}`")
    return int(value)


def _real(value: object, name: str, *, minimum: float | None = None) -> float:
    """``value`` as a finite float (at least ``minimum``; not a bool)."""
    ok = not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)
    f = float(value) if ok else math.nan  # type: ignore[arg-type]
    if not math.isfinite(f) or (minimum is not None and f < minimum):
        low = f" >= {minimum:g}" if minimum is not None else ""
        raise ShapeError(f"expected a finite number{low}, got {value!r}, for `{name}`")
    return f


def _real_or_none(value: object, name: str) -> float | None:
    return None if value is None else _real(value, name)


def _text(value: object, name: str, choices: tuple[str, ...] | None = None) -> str:
    """``value`` as a str (one of ``choices`` when given)."""
    if not isinstance(value, str) or (choices is not None and value not in choices):
        want = "one of " + ", ".join(repr(c) for c in choices) if choices else "a string"
        raise ShapeError(f"expected {want}, got {value!r}, for `{name}`")
    return value


def _items(value: object, name: str) -> tuple:
    """``value`` (a list or tuple) as a tuple."""
    if not isinstance(value, list | tuple):
        raise ShapeError(f"expected a list or tuple, got {type(value).__name__}, for `{name}`")
    return tuple(value)


def _each(value: object, name: str, check: Callable[[Any, str], Any]) -> tuple:
    """The items of the list or tuple ``value``, each passed through ``check(item, "name[i]")``."""
    return tuple(check(x, f"{name}[{i}]") for i, x in enumerate(_items(value, name)))


def _of(value: object, cls: type, name: str) -> Any:
    if not isinstance(value, cls):
        raise ShapeError(f"expected a {cls.__name__}, got {type(value).__name__}, for `{name}`")
    return value


def _frozen_map(value: object, name: str, check: Callable[[Any, str], Any]) -> MappingProxyType:
    """A read-only copy of the mapping ``value``: str keys, values passed through ``check(v, name)``."""
    if not isinstance(value, Mapping):
        raise ShapeError(f"expected a mapping, got {type(value).__name__}, for `{name}`")
    out = {}
    for k, v in value.items():
        out[_text(k, f"{name} key")] = check(v, f"{name}[{k!r}]")
    return MappingProxyType(out)


class Gap(NamedTuple):
    """A gap between two segments, in series time.

    Parameters
    ----------
    t_start_s : float
        The last sample before it, s of ``t_s``.
    length_s : float
        How long it is, to the first sample after it, s.
    """

    t_start_s: float
    length_s: float


class QuantityGap(NamedTuple):
    """A gap in one quantity's samples, in series time, and whether it was bridged.

    Parameters
    ----------
    quantity : str
        ``"attitude"``, ``"rates"`` or ``"specific_force"``.
    t_start_s : float
        Where it starts, s of ``t_s``.
    length_s : float
        How long it is, s.
    bridged : bool
        True: bridged by linear interpolation; False: too long, the series
        is split there.
    """

    quantity: str
    t_start_s: float
    length_s: float
    bridged: bool


@dataclass(frozen=True)
class BootEvidence:
    """What says a boot starts where it does.

    Attributes
    ----------
    signs : tuple of str
        Of :data:`BOOT_SIGNS`; empty for the first boot.
    step_s : float or None
        The vehicle clock's step from the previous boot's latest time to
        this boot's first, s (negative: a step back); None for the first boot.
    lag_jump_s : float or None
        The rise of receive minus vehicle time at the boot's start, s; None
        without a receive clock (and for the first boot).
    """

    signs: tuple[str, ...] = ()
    step_s: float | None = None
    lag_jump_s: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "signs", _each(self.signs, "evidence.signs", lambda x, k: _text(x, k, BOOT_SIGNS)))
        object.__setattr__(self, "step_s", _real_or_none(self.step_s, "evidence.step_s"))
        object.__setattr__(self, "lag_jump_s", _real_or_none(self.lag_jump_s, "evidence.lag_jump_s"))

    def to_dict(self) -> dict:
        """``signs`` (a list), ``step_s``, ``lag_jump_s``: the report's ``evidence``."""
        return {"signs": list(self.signs), "step_s": self.step_s, "lag_jump_s": self.lag_jump_s}


@dataclass(frozen=True)
class Boot:
    """One boot of the vehicle, as the series holds it.

    Attributes
    ----------
    boot : int
        1 for the boot the log starts in, then 2, 3, ... (as the warnings
        number them).
    t_start_s, t_end_s : float or None
        Its first and last sample in the series, s of ``t_s``; None when none
        of its samples is in the series.
    placed_by : str
        How its offset on the series' clock was found, one of
        :data:`PLACED_BY`.
    evidence : BootEvidence or None
        What says it starts there; None when no stream has the boot (its
        report ``evidence`` is then ``{}``).
    """

    boot: int
    t_start_s: float | None = None
    t_end_s: float | None = None
    placed_by: str = "log start"
    evidence: BootEvidence | None = field(default_factory=BootEvidence)

    def __post_init__(self) -> None:
        if _count(self.boot, "boot.boot") < 1:
            raise ShapeError(f"expected a boot number >= 1, got {self.boot!r}, for `boot.boot`")
        object.__setattr__(self, "boot", int(self.boot))
        object.__setattr__(self, "t_start_s", _real_or_none(self.t_start_s, "boot.t_start_s"))
        object.__setattr__(self, "t_end_s", _real_or_none(self.t_end_s, "boot.t_end_s"))
        _text(self.placed_by, "boot.placed_by", PLACED_BY)
        if self.evidence is not None:
            _of(self.evidence, BootEvidence, "boot.evidence")

    def to_dict(self) -> dict:
        """``boot``, ``t_start_s``, ``t_end_s``, ``placed_by``, ``evidence``: one of the report's ``boots``."""
        ev = self.evidence.to_dict() if self.evidence is not None else {}
        return {"boot": self.boot, "t_start_s": self.t_start_s, "t_end_s": self.t_end_s,
                "placed_by": self.placed_by, "evidence": ev}  # fmt: skip


@dataclass(frozen=True)
class GapCause:
    """Why a gap between segments is there.

    Attributes
    ----------
    cause : str
        ``"reboot"`` (a new boot starts after it) or ``"no_samples"`` (the
        link or the logging stopped).
    quantities : tuple of str
        The quantities without a sample in it, in the order ``attitude``,
        ``rates``, ``specific_force``.
    """

    cause: str
    quantities: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _text(self.cause, "gap_cause.cause", GAP_CAUSES)
        object.__setattr__(self, "quantities", _each(self.quantities, "gap_cause.quantities", _text))

    def to_dict(self) -> dict:
        """``cause`` and ``quantities`` (a list): what a report's gap carries."""
        return {"cause": self.cause, "quantities": list(self.quantities)}


@dataclass(frozen=True)
class Clock:
    """The log's original clock, and what cleaning it found.

    The counts are of the vehicle clock before resampling. ``None`` in an
    optional field means the reader does not report it (a CSV already on a
    uniform time base goes through no clock cleaning); :meth:`to_dict`
    leaves it out.

    Attributes
    ----------
    field : str
        The clock field the series' time comes from, e.g.
        ``"ATTITUDE.time_boot_ms"``, ``"ATT.TimeUS"``, ``"t"`` (CSV); ``""``
        for a series made in code.
    t0_s : float
        The vehicle-clock time at ``t_s = 0``, s.
    resets : int
        Resets of the vehicle clock (reboots), counted once for the vehicle,
        not per quantity.
    steps_back, duplicates, stale, outliers : int
        Samples whose stamp stepped back, repeated the previous one, came
        late from before the current time (stale) or far ahead of their
        neighbours (outliers, dropped), counted once per clock.
    wraps : int or None
        Wraps of a counter clock (``time_boot_ms``, uint32 ms) undone.
    gaps : int
        Gaps of any quantity, bridged or not: ``len(quantity_gaps)``.
    gap_list : tuple of Gap
        The gaps between segments, ``(t_start_s, length_s)`` in series time,
        s: one per segment after the first.
    gap_causes : tuple of GapCause or None
        The cause of each gap of ``gap_list``.
    quantity_gaps : tuple of QuantityGap
        Every gap of every quantity: ``(quantity, t_start_s, length_s,
        bridged)``, s of series time.
    boot_offsets_s : tuple of float
        The offset added to each boot's vehicle time to put it on the first
        boot's, s: ``resets + 1`` of them, the first 0.
    boots : tuple of Boot or None
        The vehicle's boots, in order (``resets + 1``).
    implausible : mapping of str to int, or None
        Quantity -> samples dropped as physically implausible (read-only).
    """

    field: str = ""
    t0_s: float = 0.0
    resets: int = 0
    steps_back: int = 0
    duplicates: int = 0
    stale: int = 0
    outliers: int = 0
    wraps: int | None = None
    gaps: int = 0
    gap_list: tuple[Gap, ...] = ()
    gap_causes: tuple[GapCause, ...] | None = None
    quantity_gaps: tuple[QuantityGap, ...] = ()
    boot_offsets_s: tuple[float, ...] = (0.0,)
    boots: tuple[Boot, ...] | None = None
    implausible: Mapping[str, int] | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "field", _text(self.field, "clock.field"))
        put(self, "t0_s", _real(self.t0_s, "clock.t0_s"))
        for name in ("resets", "steps_back", "duplicates", "stale", "outliers", "gaps"):
            put(self, name, _count(getattr(self, name), f"clock.{name}"))
        if self.wraps is not None:
            put(self, "wraps", _count(self.wraps, "clock.wraps"))
        put(self, "gap_list", _each(self.gap_list, "clock.gap_list", _gap))
        put(self, "quantity_gaps", _each(self.quantity_gaps, "clock.quantity_gaps", _quantity_gap))
        put(self, "boot_offsets_s", _each(self.boot_offsets_s, "clock.boot_offsets_s", _real))
        if self.gap_causes is not None:
            put(self, "gap_causes", _each(self.gap_causes, "clock.gap_causes", lambda c, k: _of(c, GapCause, k)))
        if self.boots is not None:
            put(self, "boots", _each(self.boots, "clock.boots", lambda b, k: _of(b, Boot, k)))
        if self.implausible is not None:
            put(self, "implausible", _frozen_map(self.implausible, "clock.implausible", _count))
        self._check_counts()

    def _check_counts(self) -> None:
        """The fields that count the same things agree."""
        if self.gaps != len(self.quantity_gaps):
            raise ShapeError(f"expected gaps = {len(self.quantity_gaps)} (one per quantity gap), got {self.gaps}, "
                             "for `clock.gaps`")  # fmt: skip
        if len(self.boot_offsets_s) != self.resets + 1:
            raise ShapeError(f"expected {self.resets + 1} offsets (resets + 1), got {len(self.boot_offsets_s)}, "
                             "for `clock.boot_offsets_s`")  # fmt: skip
        if self.boots is not None and [b.boot for b in self.boots] != list(range(1, self.resets + 2)):
            raise ShapeError(f"expected boots 1 to {self.resets + 1} (resets + 1) in order, got "
                             f"{[b.boot for b in self.boots]}, for `clock.boots`")  # fmt: skip
        if self.gap_causes is not None and len(self.gap_causes) != len(self.gap_list):
            raise ShapeError(f"expected {len(self.gap_list)} causes (one per gap of gap_list), got "
                             f"{len(self.gap_causes)}, for `clock.gap_causes`")  # fmt: skip

    def to_dict(self) -> dict:
        """The clock as plain data: the ``clock`` of ``inspect --json``.

        Returns
        -------
        dict
            The fields by name, in field order, an optional field left out
            when None; ``gap_list`` and ``quantity_gaps`` as lists of tuples,
            the boots and causes as dicts (:meth:`Boot.to_dict`,
            :meth:`GapCause.to_dict`), ``implausible`` as a dict.
        """
        out: dict = {"field": self.field, "t0_s": self.t0_s, "resets": self.resets, "steps_back": self.steps_back,
                     "duplicates": self.duplicates, "stale": self.stale, "outliers": self.outliers}  # fmt: skip
        if self.wraps is not None:
            out["wraps"] = self.wraps
        out["gaps"] = self.gaps
        out["gap_list"] = [tuple(g) for g in self.gap_list]
        if self.gap_causes is not None:
            out["gap_causes"] = [c.to_dict() for c in self.gap_causes]
        out["quantity_gaps"] = [tuple(g) for g in self.quantity_gaps]
        out["boot_offsets_s"] = list(self.boot_offsets_s)
        if self.boots is not None:
            out["boots"] = [b.to_dict() for b in self.boots]
        if self.implausible is not None:
            out["implausible"] = dict(self.implausible)
        return out

    def __getstate__(self) -> dict:
        """Pickled (e.g. for a batch worker), the read-only map travels as a dict."""
        state = dict(self.__dict__)
        if self.implausible is not None:
            state["implausible"] = dict(self.implausible)
        return state

    def __setstate__(self, state: dict) -> None:
        """Unpickled, the map is read-only again."""
        for name, value in state.items():
            frozen_map = name == "implausible" and value is not None
            object.__setattr__(self, name, MappingProxyType(value) if frozen_map else value)


def _gap(g: object, name: str) -> Gap:
    t, length = _pair(g, name, 2)
    return Gap(_real(t, f"{name}.t_start_s"), _real(length, f"{name}.length_s", minimum=0.0))


def _quantity_gap(g: object, name: str) -> QuantityGap:
    q, t, length, bridged = _pair(g, name, 4)
    if not isinstance(bridged, bool | np.bool_):
        raise ShapeError(f"expected True or False, got {bridged!r}, for `{name}.bridged`")
    return QuantityGap(_text(q, f"{name}.quantity"), _real(t, f"{name}.t_start_s"),
                       _real(length, f"{name}.length_s", minimum=0.0), bool(bridged))  # fmt: skip


def _pair(g: object, name: str, n: int) -> tuple:
    items = _items(g, name)
    if len(items) != n:
        raise ShapeError(f"expected {n} values, got {len(items)}, for `{name}`")
    return items


@dataclass(frozen=True)
class FlightSeries:
    """Attitude, body rates and specific force on one uniform time base.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Time in s from the start of the log, uniform and strictly increasing.
    rpy : ndarray, shape (n, 3)
        Roll, pitch, yaw of the body w.r.t. local NED (ZYX), rad.
    omega_body : ndarray, shape (n, 3)
        Body angular rates (p, q, r), rad/s, body frame.
    f_body : ndarray, shape (n, 3)
        Specific force a - g, m/s^2, body frame (at rest, level:
        (0, 0, -9.80665)).
    sources : mapping of str to str
        Quantity name ("attitude", "rates", "specific_force", "time") ->
        a description of where it came from (message and fields); read-only.
    warnings : tuple of str
        Everything the reader noticed that a user must know.
    name : str
        Where the series came from (file name), for reports.
    native_rate_hz : mapping of str to float
        Quantity name -> median sample rate of its source in the log, Hz,
        before resampling; read-only.
    faithful : bool
        False when a source is too slow (below
        :data:`MIN_FAITHFUL_RATE_HZ`) or has long gaps, or the vehicle rebooted,
        so motion the platform would have to follow is missing from the log;
        ``warnings`` says which and why.
    clock : Clock
        The log's original clock and what cleaning it found (:class:`Clock`;
        the readers fill what their format has, see
        :func:`auditor.logs.streams.assemble_series`); ``Clock()`` for a
        series made in code.
    segments : tuple of (int, int)
        Half-open sample ranges ``(start, stop)`` that cover ``0..n`` in
        order. Within a segment ``t_s`` is uniform; between two segments
        lies a gap in the log too long to bridge, where ``t_s`` jumps by the
        gap's real length and no samples exist. Default: one segment.
    """

    t_s: NDArray[np.float64]
    rpy: NDArray[np.float64]
    omega_body: NDArray[np.float64]
    f_body: NDArray[np.float64]
    sources: Mapping[str, str] = field(default_factory=dict)
    warnings: tuple = ()
    name: str = ""
    native_rate_hz: Mapping[str, float] = field(default_factory=dict)
    faithful: bool = True
    clock: Clock = field(default_factory=Clock)
    segments: tuple = ()

    def __post_init__(self) -> None:
        t = check_times(self.t_s)
        n = t.shape[0]
        object.__setattr__(self, "t_s", frozen(t))
        for name in _ARRAYS[1:]:
            object.__setattr__(self, name, frozen(check_array(getattr(self, name), name, (n, 3))))
        object.__setattr__(self, "warnings", tuple(self.warnings))
        object.__setattr__(self, "segments", check_segments(self.segments, n))
        object.__setattr__(self, "sources", _frozen_map(self.sources, "sources", _text))
        rates = _frozen_map(self.native_rate_hz, "native_rate_hz", lambda v, k: _real(v, k, minimum=0.0))
        object.__setattr__(self, "native_rate_hz", rates)
        _of(self.clock, Clock, "clock")

    def __getstate__(self) -> dict:
        """Pickled (e.g. for a batch worker), the read-only maps travel as dicts."""
        return {**self.__dict__, "sources": dict(self.sources), "native_rate_hz": dict(self.native_rate_hz)}

    def __setstate__(self, state: dict) -> None:
        """Unpickled, the arrays and the maps are read-only again."""
        for name, value in state.items():
            if name in _ARRAYS:
                value = frozen(value)
            elif name in ("sources", "native_rate_hz"):
                value = MappingProxyType(value)
            object.__setattr__(self, name, value)

    @property
    def gaps(self) -> tuple:
        """The gaps between segments, as ``(t_last_s, t_next_s)`` pairs of ``t_s``.

        ``t_last_s`` is the last sample before the gap, ``t_next_s`` the
        first after it.
        """
        return tuple((float(self.t_s[a - 1]), float(self.t_s[a])) for a, _ in self.segments[1:])

    def __len__(self) -> int:
        return self.t_s.shape[0]


_ARRAYS = ("t_s", "rpy", "omega_body", "f_body")


def check_segments(segments: Iterable[tuple[int, int]], n: int) -> tuple:
    """Validate half-open ``(start, stop)`` ranges that tile ``0..n``.

    An empty ``segments`` means one segment, ``((0, n),)``.

    Raises
    ------
    ShapeError
        When the ranges are empty, overlap, leave samples out or run past n.
    """
    if not segments:
        return ((0, n),)
    out = tuple((int(a), int(b)) for a, b in segments)
    ok = out[0][0] == 0 and out[-1][1] == n and all(a < b for a, b in out)
    ok = ok and all(b == a2 for (_, b), (a2, _) in zip(out[:-1], out[1:]))
    if not ok:
        raise ShapeError(f"expected (start, stop) ranges that tile 0..{n} in order, got {out}, for `segments`")
    return out
