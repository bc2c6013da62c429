"""The limits a motion is held against: one definition for the audit, the envelope and the reports.

A :class:`Limit` is a checked quantity's name, its unit, the value its
magnitude is held against and the range of the signed quantity the limit
allows; its :meth:`~Limit.utilisation` is the checked value over the limit,
so 1.0 is at the limit and above 1 is a violation.

- stroke: the excursion ``|L - mid|`` against ``half stroke - margin``, m;
  bounds ``[min_length + margin, max_length - margin]`` of the leg length;
- speed: ``|dL/dt|`` against ``max_speed``, m/s; bounds +-max_speed;
- force: ``|F_a|`` against ``max_force``, N; bounds +-max_force;
- singularity: Eq 15's condition number against ``max_condition``;
- joint angles (when the platform file sets them), deg.
"""

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ConfigError

#: The limits checked, in report order. "stroke", "speed", "force" and
#: "singularity" are always present; the joint angles only when the platform
#: file sets them.
LIMIT_NAMES = ("stroke", "speed", "force", "singularity", "base_joint_angle", "platform_joint_angle")

#: Unit of each limit's values, for reports.
LIMIT_UNITS = {
    "stroke": "m",
    "speed": "m/s",
    "force": "N",
    "singularity": "",
    "base_joint_angle": "deg",
    "platform_joint_angle": "deg",
}

#: The limits of the actuator alone (the envelope's, in this order).
ACTUATOR_LIMITS = ("stroke", "speed", "force")

_A = TypeVar("_A", float, NDArray[np.float64])


@dataclass(frozen=True)
class Limit:
    """One limit: what a checked quantity is held against.

    Attributes
    ----------
    name : str
        One of :data:`LIMIT_NAMES`.
    value : float
        What the checked magnitude is held against, > 0: the stroke
        excursion's ``half_stroke - stroke_margin`` (m), ``max_speed``
        (m/s), ``max_force`` (N), the largest condition number, the largest
        joint angle (deg).
    bounds : tuple of (float, float)
        The range of the signed quantity the reports plot that the limit
        allows: leg length (m), leg speed (m/s), leg force (N); ``(0,
        value)`` for the condition number and the joint angles.
    unit : str
        The unit of ``value`` and ``bounds`` (:data:`LIMIT_UNITS`).
    """

    name: str
    value: float
    bounds: tuple[float, float]
    unit: str = ""

    def __post_init__(self) -> None:
        if self.name not in LIMIT_UNITS:
            raise ConfigError(f"unknown limit {self.name!r}: expected one of {', '.join(LIMIT_NAMES)}")
        value = float(self.value)
        if not value > 0:
            raise ConfigError(f"the {self.name} limit must be > 0, got {value!r}")
        lo, hi = (float(b) for b in self.bounds)
        if not lo <= hi:
            raise ConfigError(f"the {self.name} limit's bounds are empty: {lo!r} > {hi!r}")
        object.__setattr__(self, "value", value)
        object.__setattr__(self, "bounds", (lo, hi))
        object.__setattr__(self, "unit", self.unit or LIMIT_UNITS[self.name])

    def utilisation(self, checked: _A) -> _A:
        """``checked / value``: 1 at the limit, above 1 exceeded (same shape)."""
        return checked / self.value


# What the limits read of a platform (auditor.platform.config's frozen types, which this layer cannot
# import), read-only as those types' fields are.
class _Actuator(Protocol):
    @property
    def min_length(self) -> float: ...
    @property
    def max_length(self) -> float: ...
    @property
    def max_speed(self) -> float: ...
    @property
    def max_force(self) -> float: ...
    @property
    def half_stroke(self) -> float: ...


class _AuditLimits(Protocol):
    @property
    def stroke_margin(self) -> float: ...
    @property
    def base_joint_max_deg(self) -> float | None: ...
    @property
    def platform_joint_max_deg(self) -> float | None: ...


class _Platform(Protocol):
    @property
    def actuator(self) -> _Actuator: ...

    @property
    def limits(self) -> _AuditLimits: ...


def actuator_limits(platform: _Platform) -> dict[str, Limit]:
    """The stroke, speed and force limits of a platform's actuators.

    Parameters
    ----------
    platform : Platform
        Its ``actuator`` and ``limits.stroke_margin`` are read.

    Returns
    -------
    dict
        Name -> :class:`Limit`, in the order of :data:`ACTUATOR_LIMITS`.
    """
    a, margin = platform.actuator, platform.limits.stroke_margin
    return {
        "stroke": Limit("stroke", a.half_stroke - margin, (a.min_length + margin, a.max_length - margin)),
        "speed": Limit("speed", a.max_speed, (-a.max_speed, a.max_speed)),
        "force": Limit("force", a.max_force, (-a.max_force, a.max_force)),
    }


def platform_limits(platform: _Platform, max_condition: float) -> dict[str, Limit]:
    """Every limit the audit checks on a platform, in report order.

    Parameters
    ----------
    platform : Platform
    max_condition : float
        The largest acceptable condition number of Eq 15's matrix (the
        platform file's ``limits.max_condition``, or the audit's default
        from the pose at home).

    Returns
    -------
    dict
        Name -> :class:`Limit`: stroke, speed, force, singularity, and the
        joint angles the platform file limits.
    """
    out = actuator_limits(platform)
    out["singularity"] = Limit("singularity", max_condition, (0.0, max_condition))
    lim = platform.limits
    for name, deg in (
        ("base_joint_angle", lim.base_joint_max_deg),
        ("platform_joint_angle", lim.platform_joint_max_deg),
    ):
        if deg is not None:
            out[name] = Limit(name, deg, (0.0, deg))
    return out


def utilisations(values: Mapping[str, NDArray], limits: Mapping[str, Limit]) -> dict[str, NDArray]:
    """Each checked quantity over its limit (same shapes)."""
    return {k: limits[k].utilisation(v) for k, v in values.items()}
