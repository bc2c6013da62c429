"""Cueing parameters: frozen dataclasses read from TOML.

Defaults live as dataclass field defaults (no global dict). A TOML file
overrides any subset. Every class checks itself on construction
(``__post_init__``), from a file or from code (``dataclasses.replace``): wrong
types and impossible values raise :class:`~auditor.core.errors.ConfigError`
naming the dotted key (``tilt.angle_limit_deg``), so a file and a constructor
give the same line; the reader (:func:`params_from_dict`) only refuses unknown
keys and tables and calls the constructors. Units are in the
key names (``_hz``, ``_deg``, ``_deg_s``, ``_m_s2``, ``_m``); inside the code
everything is SI (use the properties, e.g. ``TiltParams.rate_limit``).

Per-axis values are ``[x, y, z]`` for translations and specific force, and
``[roll, pitch, yaw]`` (or ``[p, q, r]`` for body rates) for rotations; a
single number in the file means the same value on every axis.

The defaults are this project's tuning for a small HITL platform carrying a
multirotor flight controller (the embedded platform: about 0.3 m of stroke,
home heave 0.45 m, slow actuators): the payload gets the onset of each cue and
little displacement. They are a starting point, not a published tuning; the
presets in ``cueing/presets`` are.
"""

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, TypeVar

from auditor.core.errors import ConfigError
from auditor.core.tomlfiles import read_named_toml, shipped
from auditor.core.validate import check_number

MODES = ("classical", "attitude_replay", "optimal")

#: Why the washout refuses ``mode = "optimal"``: that cue is solved with the platform's model, a layer
#: above the cueing (:mod:`auditor.audit.optimal`).
OPTIMAL_NEEDS_MODEL = (
    'mode "optimal" is solved with the platform model: use auditor.audit.optimal.optimal_cue (the commands do)'
)

#: The QP solvers the optimal cueing can use (docs/optimal.md).
SOLVERS = ("daqp", "osqp")

_T = TypeVar("_T")

#: No cueing value is larger than this in any unit the file uses (Hz, deg,
#: deg/s, m/s^2, m, gains): beyond it arithmetic only overflows.
ABSURD = 1e6

#: Largest ``--scale``: the limiters saturate long before; beyond, only overflow.
MAX_SCALE = 1000.0


def _axes(
    value: object, key: str, *, minimum: float | None = None, strict: bool = False, maximum: float | None = None
) -> tuple:
    """A 3-tuple of floats from a number or a list of three numbers."""
    if isinstance(value, bool):
        raise ConfigError(f"expected a number or a list of 3 numbers, got {value!r}, for `{key}`")
    if isinstance(value, int | float):
        value = [value] * 3
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ConfigError(f"expected a number or a list of 3 numbers, got {value!r}, for `{key}`")
    return tuple(_number(v, key, minimum=minimum, strict=strict, maximum=maximum) for v in value)


def _number(
    value: object, key: str, *, minimum: float | None = None, strict: bool = False, maximum: float | None = None
) -> float:
    """A finite number of sane size (``|x| <= ABSURD``) within the given limits."""
    return check_number(value, key, minimum=minimum, strict=strict, maximum=maximum, bound=ABSURD)


_POSITIVE: dict[str, object] = {"minimum": 0.0, "strict": True}
_NONNEG: dict[str, object] = {"minimum": 0.0}


def _fraction(value: object, key: str) -> float:
    v = _number(value, key, minimum=0.0, strict=True)
    if v >= 1.0:
        raise ConfigError(f"expected a value in (0, 1), got {v:g}, for `{key}`")
    return v


def _angle(value: object, key: str) -> float:
    v = _number(value, key, minimum=0.0, strict=True)
    if v >= 90.0:
        raise ConfigError(f"expected an angle in (0, 90) deg, got {v:g}, for `{key}`")
    return v


def _angles(value: object, key: str) -> tuple:
    vs = _axes(value, key, minimum=0.0, strict=True)
    if max(vs) >= 90.0:
        raise ConfigError(f"expected angles in (0, 90) deg, got {list(vs)}, for `{key}`")
    return vs


def _bool(value: object, key: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"expected true or false, got {value!r}, for `{key}`")
    return value


def _solver(value: object, key: str) -> str:
    if value not in SOLVERS:
        raise ConfigError(f"expected one of {', '.join(SOLVERS)}, got {value!r}, for `{key}`")
    return str(value)


#: How the optimal cue weighs the six channels' perceived errors (:class:`OptimalParams`).
WEIGHTINGS = ("metric", "thresholds")


def _weighting(value: object, key: str) -> str:
    if value not in WEIGHTINGS:
        raise ConfigError(f"expected one of {', '.join(WEIGHTINGS)}, got {value!r}, for `{key}`")
    return str(value)


def _order(value: object, key: str) -> int:
    if isinstance(value, bool) or value not in (1, 2):
        raise ConfigError(f"expected 1 or 2, got {value!r}, for `{key}`")
    return int(value)


#: The converter of each kind of value in a section's ``FIELDS``: ``(value, key, **opts) -> value``.
_CONVERTERS: dict[str, Callable[..., object]] = {
    "axes": _axes,
    "number": _number,
    "fraction": _fraction,
    "angle": _angle,
    "angles": _angles,
    "bool": _bool,
    "order": _order,
    "solver": _solver,
    "weighting": _weighting,
}


def _valid(cls: type[_T], values: dict) -> _T:
    """An instance of ``cls`` from values known to be valid, not checked again."""
    out = cls.__new__(cls)
    for k, v in values.items():
        object.__setattr__(out, k, v)
    return out


def _checked(obj: Any) -> None:
    """Check and normalise (numbers to floats, one number to three axes) every field of a section,
    as ``obj.FIELDS`` says, naming each ``TABLE.key``."""
    for key, (kind, opts) in obj.FIELDS.items():
        object.__setattr__(obj, key, _CONVERTERS[kind](getattr(obj, key), f"{obj.TABLE}.{key}", **opts))


@dataclass(frozen=True)
class ReferenceParams:
    """Where the cue is taken on the vehicle.

    Attributes
    ----------
    offset_body_m : tuple of 3 float
        Cueing reference point relative to the IMU, vehicle body frame
        (x forward, y right, z down), m. The specific force is moved there
        (``f + alpha x r + omega x (omega x r)``); body rates are the same at
        every point of a rigid body. Default (0, 0, 0): the flight controller
        sits at the payload CG, the platform's rotation point.
    """

    offset_body_m: tuple = (0.0, 0.0, 0.0)

    #: The TOML table, which the messages name (``reference.key``).
    TABLE: ClassVar[str] = "reference"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {"offset_body_m": ("axes", {})}

    def __post_init__(self) -> None:
        _checked(self)


@dataclass(frozen=True)
class ScaleParams:
    """Per-channel cue gains (dimensionless); ``--scale K`` multiplies all.

    Attributes
    ----------
    specific_force : tuple of 3 float
        Gains on the specific-force deviation from 1 g (body x, y, z). The
        1-g part itself is not scaled: gravity is not a motion cue.
    body_rate : tuple of 3 float
        Gains on the body rates (p, q, r).
    attitude : tuple of 3 float
        Gains on roll, pitch and yaw in ``attitude_replay`` mode.
    """

    specific_force: tuple = (0.5, 0.5, 0.5)
    body_rate: tuple = (0.5, 0.5, 0.5)
    attitude: tuple = (0.5, 0.5, 0.5)

    #: The TOML table, which the messages name (``scale.key``).
    TABLE: ClassVar[str] = "scale"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        k: ("axes", _NONNEG) for k in ("specific_force", "body_rate", "attitude")
    }

    def __post_init__(self) -> None:
        _checked(self)


@dataclass(frozen=True)
class LimitParams:
    """Smooth limiters on the scaled cues.

    The limiter is the identity up to ``linear_fraction * limit`` and bends
    smoothly (tanh, continuous slope and curvature) towards ``limit`` above,
    which it never reaches.

    Attributes
    ----------
    specific_force_m_s2 : tuple of 3 float
        Limit on the scaled specific-force deviation, body x, y, z, m/s^2.
    body_rate_deg_s : tuple of 3 float
        Limit on the scaled body rates p, q, r, deg/s.
    linear_fraction : float
        Fraction of the limit below which the limiter is exactly linear, in
        (0, 1).
    """

    specific_force_m_s2: tuple = (4.0, 4.0, 4.0)
    body_rate_deg_s: tuple = (60.0, 60.0, 60.0)
    linear_fraction: float = 0.5

    #: The TOML table, which the messages name (``limits.key``).
    TABLE: ClassVar[str] = "limits"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        "specific_force_m_s2": ("axes", _POSITIVE),
        "body_rate_deg_s": ("axes", _POSITIVE),
        "linear_fraction": ("fraction", {}),
    }

    def __post_init__(self) -> None:
        _checked(self)


@dataclass(frozen=True)
class TranslationParams:
    """Translational channel: third-order high-pass per base axis x, y, z.

    ``s^2 / (s^2 + 2 z w s + w^2) * s / (s + w_b)``, then integrated twice.

    Attributes
    ----------
    hp_cutoff_hz : tuple of 3 float
        Natural frequency ``w / 2 pi`` of the second-order stage, Hz (> 0).
    hp_damping : tuple of 3 float
        Its damping ratio (> 0).
    return_cutoff_hz : tuple of 3 float
        Break frequency ``w_b / 2 pi`` of the first-order return-to-zero
        stage, Hz (> 0: a sustained acceleration must leave no offset).
    """

    hp_cutoff_hz: tuple = (0.4, 0.4, 0.4)
    hp_damping: tuple = (1.0, 1.0, 1.0)
    return_cutoff_hz: tuple = (0.04, 0.04, 0.04)

    #: The TOML table, which the messages name (``translation.key``).
    TABLE: ClassVar[str] = "translation"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        k: ("axes", _POSITIVE) for k in ("hp_cutoff_hz", "hp_damping", "return_cutoff_hz")
    }

    def __post_init__(self) -> None:
        _checked(self)


@dataclass(frozen=True)
class TiltParams:
    """Tilt coordination: low-passed specific force sustained by gravity.

    Attributes
    ----------
    enabled : bool
        False turns tilt coordination off (classical mode only).
    lp_cutoff_hz : float
        Natural frequency of the second-order low-pass, Hz.
    lp_damping : float
        Its damping ratio.
    rate_limit_deg_s : float
        Tilt-rate limit, deg/s (kept below the vestibular threshold, about
        3 deg/s, so the tilt is felt as acceleration, not rotation).
    angle_limit_deg : float
        Tilt-angle limit, deg (< 90).
    """

    enabled: bool = True
    lp_cutoff_hz: float = 0.8
    lp_damping: float = 1.0
    rate_limit_deg_s: float = 3.0
    angle_limit_deg: float = 10.0

    #: The TOML table, which the messages name (``tilt.key``).
    TABLE: ClassVar[str] = "tilt"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        "enabled": ("bool", {}),
        "lp_cutoff_hz": ("number", _POSITIVE),
        "lp_damping": ("number", _POSITIVE),
        "rate_limit_deg_s": ("number", _POSITIVE),
        "angle_limit_deg": ("angle", {}),
    }

    def __post_init__(self) -> None:
        _checked(self)

    @property
    def rate_limit(self) -> float:
        """Tilt-rate limit, rad/s."""
        return math.radians(self.rate_limit_deg_s)

    @property
    def angle_limit(self) -> float:
        """Tilt-angle limit, rad."""
        return math.radians(self.angle_limit_deg)


@dataclass(frozen=True)
class RotationParams:
    """Rotational channel: high-passed Euler rates, integrated to angles.

    Attributes
    ----------
    order : int
        1 (``s / (s + w)``) or 2 (``s^2 / (s^2 + 2 z w s + w^2)``).
    hp_cutoff_hz : tuple of 3 float
        Cut-off per Euler axis (roll, pitch, yaw), Hz (> 0: the angle must
        wash out).
    hp_damping : tuple of 3 float
        Damping ratios, used when ``order = 2``.
    """

    order: int = 2
    hp_cutoff_hz: tuple = (0.16, 0.16, 0.16)
    hp_damping: tuple = (1.0, 1.0, 1.0)

    #: The TOML table, which the messages name (``rotation.key``).
    TABLE: ClassVar[str] = "rotation"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        "order": ("order", {}),
        "hp_cutoff_hz": ("axes", _POSITIVE),
        "hp_damping": ("axes", _POSITIVE),
    }

    def __post_init__(self) -> None:
        _checked(self)


@dataclass(frozen=True)
class ReplayParams:
    """Attitude-replay mode: the platform follows the scaled attitude.

    Attributes
    ----------
    hp_cutoff_hz : tuple of 3 float
        High-pass on roll, pitch, yaw, Hz; 0 passes the axis through
        (the platform holds it). Yaw is high-passed by default: a heading
        change is unbounded and a platform holds only a few degrees.
    hp_order : int
        1 or 2.
    hp_damping : tuple of 3 float
        Damping ratios for ``hp_order = 2``.
    angle_limit_deg : tuple of 3 float
        Smooth limit on each replayed angle, deg (< 90).
    """

    hp_cutoff_hz: tuple = (0.0, 0.0, 0.05)
    hp_order: int = 1
    hp_damping: tuple = (1.0, 1.0, 1.0)
    angle_limit_deg: tuple = (15.0, 15.0, 15.0)

    #: The TOML table, which the messages name (``replay.key``).
    TABLE: ClassVar[str] = "replay"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        "hp_cutoff_hz": ("axes", _NONNEG),
        "hp_order": ("order", {}),
        "hp_damping": ("axes", _POSITIVE),
        "angle_limit_deg": ("angles", {}),
    }

    def __post_init__(self) -> None:
        _checked(self)


@dataclass(frozen=True)
class OptimalParams:
    """Optimal cueing (``mode = "optimal"``): a receding-horizon QP over the flight (docs/optimal.md).

    Attributes
    ----------
    horizon_s : float
        Preview of each solve, s: the future of the flight it sees.
    resolve_s : float
        Re-solve interval, s: each solve keeps this much of its solution (a whole number of knots).
    knot_s : float
        Step of the coarse grid the motion is solved on, s (piecewise-constant jerk per step).
    margin : float
        Fraction of each leg limit (stroke excursion, speed, force) the solve may use, in (0, 1): the
        room left for the linearisation's error, checked afterwards by the full model.
    max_tilt_deg : float
        Bound on P's roll and pitch from home, deg, in (0, 90): keeps the solve away from the near
        singular poses where the legs' forces grow faster than their linearisation says (the full
        model's singularity check has no row in the QP).
    max_yaw_deg : float
        Bound on P's yaw from home, deg, in (0, 180): a sustained yaw rate otherwise turns the platform
        on towards the poses where its legs cross (an aggressive flight's cue reached 110 deg, where the
        forces grew a hundredfold between one linearisation and the next).
    position_weight : float
        Weight of P's displacement from home, per m^2 per knot (the perceived error costs 1 per
        threshold^2 per knot and channel).
    angle_weight : float
        Weight of P's Euler angles from home, per rad^2 per knot.
    velocity_weight : float
        Weight of P's velocity (m/s and rad/s), per (unit/s)^2 per knot.
    jerk_weight : float
        Weight of the jerk (m/s^3, rad/s^3), per (unit/s^3)^2 per knot: keeps the problem well posed.
    solver : str
        The QP solver: ``"daqp"`` (dual active set; the default) or ``"osqp"``
        (ADMM).
    tolerance : float
        daqp's primal tolerance, or osqp's absolute and relative tolerance.
    weighting : str
        How the channels' squared perceived errors are weighed: ``"metric"`` (the default) as the
        fidelity's ``total_thr``, the mean of the six channels' RMS errors over their thresholds, weighs
        them: a first, coarser solve (knots twice as long) gives each channel's RMS error, and the cue is
        solved with each channel's squared error over its threshold weighed by the mean of those RMS
        errors over its own (so that a channel the rig follows closely is not traded away for one it
        cannot follow); ``"thresholds"``: one solve, every channel's squared error over its threshold
        weighed alike.
    feedthrough_hz : float
        The vehicle's specific force above this frequency, Hz (a zero-phase split, rising to all of it at
        twice this), is passed to the platform as a translation of its own beside the solved motion
        (:mod:`auditor.audit.feedthrough`): vibration the knot grid cannot hold. 0 turns it off; above the
        flight's Nyquist frequency nothing is passed.
    """

    horizon_s: float = 3.0
    resolve_s: float = 0.5
    knot_s: float = 0.1
    margin: float = 0.95
    max_tilt_deg: float = 30.0
    max_yaw_deg: float = 60.0
    position_weight: float = 1.0
    angle_weight: float = 1.0
    velocity_weight: float = 0.1
    jerk_weight: float = 1e-6
    solver: str = "daqp"
    tolerance: float = 1e-5
    weighting: str = "metric"
    feedthrough_hz: float = 2.5

    #: The TOML table, which the messages name (``optimal.key``).
    TABLE: ClassVar[str] = "optimal"
    #: Each field's kind (a converter of :data:`_CONVERTERS`) and its options.
    FIELDS: ClassVar[dict[str, tuple[str, dict]]] = {
        "horizon_s": ("number", _POSITIVE),
        "resolve_s": ("number", _POSITIVE),
        "knot_s": ("number", _POSITIVE),
        "margin": ("fraction", {}),
        "max_tilt_deg": ("angle", {}),
        "max_yaw_deg": ("number", {"minimum": 0.0, "strict": True, "maximum": 180.0}),
        "position_weight": ("number", _NONNEG),
        "angle_weight": ("number", _NONNEG),
        "velocity_weight": ("number", _NONNEG),
        "jerk_weight": ("number", _POSITIVE),
        "solver": ("solver", {}),
        "tolerance": ("number", {"minimum": 0.0, "strict": True, "maximum": 0.1}),
        "weighting": ("weighting", {}),
        "feedthrough_hz": ("number", _NONNEG),
    }

    def __post_init__(self) -> None:
        _checked(self)
        k = self.knot_s
        if self.resolve_s > self.horizon_s:
            raise ConfigError(
                f"expected a re-solve interval within the horizon {self.horizon_s:g} s, got {self.resolve_s:g}, "
                "for `optimal.resolve_s`"
            )
        for key in ("resolve_s", "horizon_s"):
            steps = getattr(self, key) / k
            if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
                raise ConfigError(
                    f"expected a whole number of knots of {k:g} s, got {getattr(self, key):g}, for `optimal.{key}`"
                )
        if round(self.horizon_s / k) < 4:
            raise ConfigError(
                f"expected at least 4 knots in the horizon, got {self.horizon_s / k:.0f}, for `optimal.horizon_s`"
            )
        if round(self.horizon_s / k) > 400:
            raise ConfigError(
                f"expected at most 400 knots in the horizon, got {self.horizon_s / k:.0f}, for `optimal.horizon_s`"
            )

    @property
    def knots(self) -> int:
        """Knot steps in the horizon."""
        return int(round(self.horizon_s / self.knot_s))

    @property
    def kept(self) -> int:
        """Knot steps each solve keeps."""
        return int(round(self.resolve_s / self.knot_s))


@dataclass(frozen=True)
class CueingParams:
    """All cueing parameters; see each section's class for units.

    Attributes
    ----------
    mode : str
        ``"classical"`` (Reid & Nahon washout), ``"attitude_replay"`` or ``"optimal"`` (a
        receding-horizon optimal control of the perceived error, made with the platform model:
        :mod:`auditor.audit.optimal`).
    name, source, notes : str
        Name of the tuning, the publication its values come from, and
        which value comes from where.
    reference : ReferenceParams
        ``[reference]``: the cueing reference point, body frame.
    scale : ScaleParams
        ``[scale]``: the gains on specific force, body rates and attitude.
    limits : LimitParams
        ``[limits]``: the smooth limiters' bounds and their linear part.
    translation : TranslationParams
        ``[translation]``: the translational high-passes, per axis of B.
    tilt : TiltParams
        ``[tilt]``: tilt coordination (on or off), its low-pass and its rate
        and angle limits.
    rotation : RotationParams
        ``[rotation]``: the rotational high-passes, per Euler axis.
    replay : ReplayParams
        ``[replay]``: attitude replay's high-passes and angle limits.
    optimal : OptimalParams
        ``[optimal]``: the optimal cueing's horizon, weights, margin on the
        limits and solver.

    Raises
    ------
    ConfigError
        On construction of it or of a section, for a value out of its range,
        naming the dotted key (``translation.hp_cutoff_hz``).
    """

    mode: str = "classical"
    name: str = "auditor default (small HITL platform)"
    source: str = "auditor's own tuning for the embedded platform; not a published tuning"
    notes: str = ""
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    scale: ScaleParams = field(default_factory=ScaleParams)
    limits: LimitParams = field(default_factory=LimitParams)
    translation: TranslationParams = field(default_factory=TranslationParams)
    tilt: TiltParams = field(default_factory=TiltParams)
    rotation: RotationParams = field(default_factory=RotationParams)
    replay: ReplayParams = field(default_factory=ReplayParams)
    optimal: OptimalParams = field(default_factory=OptimalParams)

    #: The sections, each a table of the file checked by its own class.
    SECTIONS: ClassVar[dict[str, type]] = {
        "reference": ReferenceParams,
        "scale": ScaleParams,
        "limits": LimitParams,
        "translation": TranslationParams,
        "tilt": TiltParams,
        "rotation": RotationParams,
        "replay": ReplayParams,
        "optimal": OptimalParams,
    }
    #: The top-level keys, strings.
    TEXT: ClassVar[tuple[str, ...]] = ("mode", "name", "source", "notes")

    def __post_init__(self) -> None:
        """The strings and the mode; each section was checked when it was made (so a
        ``dataclasses.replace`` of one section checks only that one)."""
        for key in self.TEXT:
            value = getattr(self, key)
            if not isinstance(value, str):
                raise ConfigError(f"expected a string, got {value!r}, for `{key}`")
        if self.mode not in MODES:
            raise ConfigError(f"expected one of {', '.join(MODES)}, got {self.mode!r}, for `mode`")
        for name, cls in self.SECTIONS.items():
            value = getattr(self, name)
            if not isinstance(value, cls):
                raise ConfigError(f"expected a {cls.__name__}, got {type(value).__name__}, for `{name}`")

    def scaled(self, k_translation: float, k_rotation: float | None = None) -> "CueingParams":
        """The same tuning with its cue gains multiplied: the one way to scale a cue.

        Parameters
        ----------
        k_translation : float
            Multiplies the specific-force (translational and tilt) gains; with
            no ``k_rotation``, every gain (``--scale``, > 0).
        k_rotation : float, optional
            Multiplies the body-rate and attitude (rotational) gains. Given,
            each factor may be 0 (that channel off), as the audit's
            per-channel scale search needs.
        """
        if k_rotation is None:
            k_translation = k_rotation = _number(k_translation, "--scale", minimum=0.0, strict=True, maximum=MAX_SCALE)
        else:
            k_translation = _number(k_translation, "k_translation", minimum=0.0, maximum=MAX_SCALE)
            k_rotation = _number(k_rotation, "k_rotation", minimum=0.0, maximum=MAX_SCALE)
        s = self.scale
        gains = {
            "specific_force": tuple(k_translation * g for g in s.specific_force),
            "body_rate": tuple(k_rotation * g for g in s.body_rate),
            "attitude": tuple(k_rotation * g for g in s.attitude),
        }
        # Checked gains times a checked factor: finite and >= 0, only the size is left to check
        # (this runs on every trial of the scale search, so the rest is not checked again).
        if max(max(v) for v in gains.values()) > ABSURD:
            ScaleParams(**gains)  # raises, naming the gain
        return _valid(
            CueingParams, {f.name: getattr(self, f.name) for f in fields(self)} | {"scale": _valid(ScaleParams, gains)}
        )

    def to_dict(self) -> dict:
        """Plain nested dict with the TOML file's keys and units."""
        return dataclasses.asdict(self)


# --- reading ---------------------------------------------------------------


def params_from_dict(data: dict, where: str = "cueing file") -> CueingParams:
    """Build :class:`CueingParams` from a parsed TOML table (the constructors check the values).

    Missing keys keep their defaults; unknown keys are errors.

    Parameters
    ----------
    data : dict
        The file's top-level keys (``mode``, ``name``, ``source``, ``notes``)
        and section tables (:attr:`CueingParams.SECTIONS`).
    where : str
        What the data came from, for the messages (a path or a preset's name).

    Returns
    -------
    CueingParams
        Every section made by its own checked constructor.

    Raises
    ------
    ConfigError
        Naming the dotted key and ``where``.
    """
    sections = CueingParams.SECTIONS
    known = set(CueingParams.TEXT) | set(sections)
    for key in data:
        if key not in known:
            raise ConfigError(f"unknown key `{key}` in {where} (known: {', '.join(sorted(known))})")
    for name, cls in sections.items():
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise ConfigError(f"expected a table [{name}], got {table!r}, for `{name}` in {where}")
        keys = [f.name for f in fields(cls)]
        for key in table:
            if key not in keys:
                raise ConfigError(f"unknown key `{name}.{key}` in {where} (known in [{name}]: {', '.join(keys)})")
    try:
        made = {name: cls(**data.get(name, {})) for name, cls in sections.items()}
        return CueingParams(**{k: data[k] for k in CueingParams.TEXT if k in data}, **made)
    except ConfigError as e:
        raise ConfigError(f"{e} in {where}") from None


def presets() -> list[str]:
    """Names of the presets shipped in ``cueing/presets`` (file stems).

    Returns
    -------
    list of str
        Sorted; each a name :func:`load_cueing` takes.
    """
    return shipped("cueing", "presets")


def load_cueing(path: str | os.PathLike[str] | None = None) -> CueingParams:
    """The cueing parameters: defaults, a TOML file, or a preset.

    Parameters
    ----------
    path : str or Path, optional
        None: the defaults. A path to a TOML file, or the name of a preset
        (see :func:`presets`, e.g. ``"reid-nahon-1986"``).

    Returns
    -------
    CueingParams
        The defaults, or the file's or preset's values over them, checked.

    Raises
    ------
    ConfigError
        Bad TOML, unknown keys or impossible values (the message names the
        key), or neither a file nor a preset of that name.
    FileNotFoundError
        Never for a bare preset name; for a path that does not exist.
    """
    if path is None:
        return CueingParams()
    data, where = read_named_toml(path, "cueing", "presets", "cueing", "preset", "presets")
    return params_from_dict(data, where)
