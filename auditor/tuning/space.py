"""The washout parameters ``auditor tune`` chooses, as a bounded vector.

A :class:`Knob` is one number of a :class:`~cueing.params.CueingParams`
(a section, a key, and an axis for the per-axis keys) with its bounds in
the file's unit. Cut-offs are searched on a log scale (a decade matters
as much at 0.05 Hz as at 1 Hz), and so are the gains (from 0.001, a
channel all but off, to 1); damping and the tilt limits linearly. The search
vector holds each knob's value in its search scale: ``log10`` of the value
for a log knob, the value itself otherwise.

The knobs: the cue gains (specific force x, y, z; body rates p, q, r), the
translational high-pass (cut-off and damping per axis), the rotational
high-pass (cut-off per axis, and damping per axis when the start's order
is 2), and the tilt coordination (low-pass cut-off and damping, rate and
angle limits; only when the start has tilt on). The tilt-rate limit is
bounded above by the perception set's smaller roll and pitch thresholds,
so the tilt that sustains a specific force is not felt as a rotation.
Everything else (the reference point, the limiters, the return-to-zero
stage, the filter orders, the mode) stays the start's.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ConfigError
from cueing import CueingParams

__all__ = ["Knob", "clip_to_bounds", "knobs", "params_at", "vector_of"]

#: Bounds of each kind of knob, in the file's unit.
#: Gains are searched on a log scale too: the passing ones of a small platform
#: are a few hundredths, and a linear range would spend the search near 1.
GAIN = (1e-3, 1.0)
HP_CUTOFF_HZ = (0.02, 2.0)
DAMPING = (0.4, 2.0)
TILT_LP_CUTOFF_HZ = (0.05, 2.0)
TILT_ANGLE_DEG = (1.0, 30.0)
#: The lowest tilt-rate limit searched, deg/s.
TILT_RATE_MIN_DEG_S = 0.1

_AXES = ("x", "y", "z")
_ROT = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class Knob:
    """One tuned number of the cueing.

    Attributes
    ----------
    section, key : str
        Where it sits in the cueing file (``translation``, ``hp_cutoff_hz``).
    axis : int or None
        The axis of a per-axis key (0, 1, 2), None for a scalar key.
    low, high : float
        Bounds, in the key's unit (``_hz``: Hz, ``_deg_s``: deg/s, ...).
    log : bool
        Searched as ``log10`` of the value.
    label : str
        The dotted key with its axis, for tables (``translation.hp_cutoff_hz.x``).
    """

    section: str
    key: str
    axis: int | None
    low: float
    high: float
    log: bool = False
    label: str = ""

    @property
    def bounds(self) -> tuple[float, float]:
        """Bounds in the search scale."""
        return (math.log10(self.low), math.log10(self.high)) if self.log else (self.low, self.high)

    def encode(self, value: float) -> float:
        """A value (file unit) in the search scale, clipped into the bounds."""
        v = min(max(float(value), self.low), self.high)
        return math.log10(v) if self.log else v

    def decode(self, u: float) -> float:
        """A search-scale number back to the file's unit, within the bounds."""
        lo, hi = self.bounds
        u = min(max(float(u), lo), hi)
        return min(max(10.0**u if self.log else u, self.low), self.high)


def _per_axis(section: str, key: str, names: tuple, low: float, high: float, log: bool = False) -> list[Knob]:
    return [Knob(section, key, i, low, high, log, f"{section}.{key}.{n}") for i, n in enumerate(names)]


def knobs(start: CueingParams, rotation_threshold_deg_s: float) -> tuple[Knob, ...]:
    """The knobs tuned from ``start``.

    Parameters
    ----------
    start : CueingParams
        A classical washout.
    rotation_threshold_deg_s : float
        The perception set's smaller roll and pitch rate threshold, deg/s:
        the tilt-rate limit's upper bound.

    Raises
    ------
    ConfigError
        ``start`` is not a classical washout, or the threshold is not above
        the lowest tilt rate searched.

    Returns
    -------
    tuple of Knob
        The scale gains, the translational and rotational high-passes, and
        with tilt coordination its cut-off, damping, rate limit (at most
        ``rotation_threshold_deg_s``) and angle limit; per axis where the
        key is.
    """
    if start.mode != "classical":
        raise ConfigError(f"tune tunes the classical washout; the start cueing's mode is {start.mode!r}")
    if not rotation_threshold_deg_s > TILT_RATE_MIN_DEG_S:
        raise ConfigError(
            f"the perception set's roll and pitch thresholds ({rotation_threshold_deg_s:g} deg/s) leave no tilt rate "
            f"above {TILT_RATE_MIN_DEG_S:g} deg/s"
        )
    out = [
        *_per_axis("scale", "specific_force", _AXES, *GAIN, log=True),
        *_per_axis("scale", "body_rate", _ROT, *GAIN, log=True),
        *_per_axis("translation", "hp_cutoff_hz", _AXES, *HP_CUTOFF_HZ, log=True),
        *_per_axis("translation", "hp_damping", _AXES, *DAMPING),
        *_per_axis("rotation", "hp_cutoff_hz", _ROT, *HP_CUTOFF_HZ, log=True),
    ]
    if start.rotation.order == 2:
        out += _per_axis("rotation", "hp_damping", _ROT, *DAMPING)
    if start.tilt.enabled:
        out += [
            Knob("tilt", "lp_cutoff_hz", None, *TILT_LP_CUTOFF_HZ, log=True, label="tilt.lp_cutoff_hz"),
            Knob("tilt", "lp_damping", None, *DAMPING, label="tilt.lp_damping"),
            Knob(
                "tilt",
                "rate_limit_deg_s",
                None,
                TILT_RATE_MIN_DEG_S,
                rotation_threshold_deg_s,
                label="tilt.rate_limit_deg_s",
            ),  # fmt: skip
            Knob("tilt", "angle_limit_deg", None, *TILT_ANGLE_DEG, label="tilt.angle_limit_deg"),
        ]
    return tuple(out)


def _get(params: CueingParams, k: Knob) -> float:
    v = getattr(getattr(params, k.section), k.key)
    return float(v if k.axis is None else v[k.axis])


def vector_of(params: CueingParams, ks: tuple[Knob, ...]) -> NDArray:
    """The search vector of ``params``, each value clipped into its knob's bounds."""
    return np.array([k.encode(_get(params, k)) for k in ks])


def params_at(x: NDArray, start: CueingParams, ks: tuple[Knob, ...]) -> CueingParams:
    """The cueing of search vector ``x``: ``start`` with each knob's value set."""
    sections: dict[str, dict] = {}
    for k, u in zip(ks, np.asarray(x, dtype=float), strict=True):
        table = sections.setdefault(k.section, {})
        v = k.decode(u)
        if k.axis is None:
            table[k.key] = v
        else:
            old = table.get(k.key, getattr(getattr(start, k.section), k.key))
            table[k.key] = tuple(v if i == k.axis else old[i] for i in range(3))
    return dataclasses.replace(
        start, **{s: dataclasses.replace(getattr(start, s), **table) for s, table in sections.items()}
    )


def clip_to_bounds(params: CueingParams, ks: tuple[Knob, ...]) -> CueingParams:
    """``params`` with every tuned value moved into its knob's bounds."""
    return params_at(vector_of(params, ks), params, ks)
