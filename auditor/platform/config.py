"""The platform description: geometry, payload, actuators, from TOML.

A platform file has the tables ``[joints]``, ``[home]``, ``[payload]`` and
``[actuator]``, the optional ``[limits]`` and ``[replay]`` (the per-axis
clamps ``auditor replay`` applies and the heave zero of a base that commands
heave), and the top-level keys ``name``, ``gravity`` and ``head_point``
(where the pilot's head is, m in P, for the fidelity; default the payload CG); the embedded
default (``table1.toml`` beside this module, the paper's Table 1) documents
every key. Values are SI unless the key ends in a unit (``_deg``).

Every type here checks itself on construction (``__post_init__``), from a file
or from code (``dataclasses.replace``): an impossible value raises
:class:`~auditor.core.errors.ConfigError` naming it by its file key
(``actuator.min_length``), so a file and a constructor give the same line. The
TOML reader only turns a file into keyword arguments: it refuses unknown and
missing keys, converts the file's units and forms (degrees to radians, the
symmetric joint form to coordinates, ``height`` to ``z``) and calls the
constructors.
"""

import math
import os
import tomllib
from dataclasses import MISSING, dataclass, field, fields
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.demand import PlatformDemand
from auditor.core.errors import ConfigError
from auditor.core.frames import point_in_base
from auditor.core.validate import check_number, frozen
from auditor.platform.kinematics import LegKinematics, inverse_kinematics, structure_matrices

DEFAULT_NAME = "table1.toml"

#: Largest magnitude of a value, by quantity. Far above any real platform
#: (a full-flight simulator's base is a few metres across and carries about
#: 15 t), and far below where the arithmetic overflows: a value beyond is a
#: typo or hostile, and is refused naming its key.
LENGTH_M = 100.0
ANGLE_DEG = 360.0
MASS_KG = 1e6
INERTIA_KG_M2 = 1e9
SPEED_M_S = 1e3
FORCE_N = 1e9
GRAVITY_M_S2 = 1e3
ABSURD = 1e12
#: The largest heave zero a platform file may set, m (the 6DOF2000E's is 0 or -0.2286).
HEAVE_ZERO_M = 1.0
#: The largest condition number of Eq 15's matrix at home: above, the home pose is singular.
SINGULAR_CONDITION = 1e8
#: The home values of the platforms made last (:meth:`Platform._home_values`), by their
#: joints, home pose and CG (the bytes of the read-only arrays); the oldest is dropped first.
_HOME: dict[tuple[bytes, ...], tuple] = {}
_HOME_SIZE = 64


def _number(
    value: object,
    name: str,
    *,
    minimum: float | None = None,
    strict: bool = False,
    maximum: float | None = None,
    bound: float = ABSURD,
) -> float:
    """:func:`~auditor.core.validate.check_number` with this module's wording ("beyond any real platform")."""
    return check_number(
        value, name, minimum=minimum, strict=strict, maximum=maximum, bound=bound, beyond="any real platform"
    )


def _array(value: object, name: str, what: str) -> NDArray:
    """``np.array(value, float)`` refusing booleans, strings and integers beyond any float."""
    if isinstance(value, bool) or (isinstance(value, np.ndarray) and value.dtype == bool):
        raise ConfigError(f"`{name}` must be {what}")
    try:
        with np.errstate(over="ignore"):
            return np.array(value, dtype=float)
    except OverflowError:
        raise ConfigError(f"`{name}` holds an integer beyond any float; expected {what}") from None
    except (TypeError, ValueError):
        raise ConfigError(f"`{name}` must be {what}") from None


def _vector(value: object, name: str, shape: tuple, bound: float) -> NDArray:
    """``value`` as a read-only float array of ``shape``, finite, every ``|x| <= bound``."""
    a = _array(value, name, f"numbers of shape {shape}")
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ConfigError(f"`{name}` must be finite numbers of shape {shape}, got shape {a.shape}")
    if np.abs(a).max(initial=0.0) > bound:
        raise ConfigError(f"`{name}` holds {np.abs(a).max():g}, beyond any real platform (|value| <= {bound:g})")
    return frozen(a)


def _set(obj: object, **values: object) -> None:
    """Set the fields of a frozen dataclass (in ``__post_init__``, to the checked values)."""
    for k, v in values.items():
        object.__setattr__(obj, k, v)


def _refrozen(obj: object, state: dict) -> None:
    """Restore a pickled state (e.g. in a batch worker) with its arrays read-only again."""
    _set(obj, **{k: frozen(v) if isinstance(v, np.ndarray) else v for k, v in state.items()})


@dataclass(frozen=True)
class Actuator:
    """One linear actuator (all six are identical), SI units.

    Attributes
    ----------
    min_length, max_length : float
        Joint-to-joint length fully retracted and fully extended, m
        (``0 < min_length < max_length``).
    max_speed : float
        Largest |dL/dt|, m/s (> 0).
    max_force : float
        Largest |actuator force|, N, in both directions (> 0).
    m1, d1 : float
        Upper part (rod): mass in kg; its CoM's distance below the platform
        joint in m, so its distance from the base joint is ``l1 = L - d1``.
    m2, l2 : float
        Lower part (cylinder): mass in kg; its CoM's distance from the base
        joint in m.
    I1c, I2c : float
        Transverse moments of inertia of the parts about their own CoMs,
        kg m^2 (no axial inertia). These six are >= 0.

    Raises
    ------
    ConfigError
        On construction, for a value that is not a finite number in its range,
        naming it as the file does (``actuator.max_speed``).
    """

    #: The platform file's table, which the messages name (``actuator.m1``).
    TABLE: ClassVar[str] = "actuator"
    #: Each field's largest magnitude and whether it must be > 0 (else >= 0), in the file's order.
    BOUNDS: ClassVar[dict[str, tuple[float, bool]]] = {
        "min_length": (LENGTH_M, True),
        "max_length": (LENGTH_M, True),
        "max_speed": (SPEED_M_S, True),
        "max_force": (FORCE_N, True),
        "m1": (MASS_KG, False),
        "m2": (MASS_KG, False),
        "d1": (LENGTH_M, False),
        "l2": (LENGTH_M, False),
        "I1c": (INERTIA_KG_M2, False),
        "I2c": (INERTIA_KG_M2, False),
    }

    min_length: float
    max_length: float
    max_speed: float
    max_force: float
    m1: float
    m2: float
    d1: float
    l2: float
    I1c: float
    I2c: float

    def __post_init__(self) -> None:
        checked = {
            k: _number(getattr(self, k), f"{self.TABLE}.{k}", minimum=0.0, strict=strict, bound=bound)
            for k, (bound, strict) in self.BOUNDS.items()
        }
        if checked["min_length"] >= checked["max_length"]:
            raise ConfigError(
                f"`actuator.min_length` ({checked['min_length']}) must be below "
                f"`actuator.max_length` ({checked['max_length']})"
            )
        _set(self, **checked)

    @property
    def mid_length(self) -> float:
        """Mid-stroke length, m."""
        return 0.5 * (self.min_length + self.max_length)

    @property
    def half_stroke(self) -> float:
        """Half the stroke, m."""
        return 0.5 * (self.max_length - self.min_length)


@dataclass(frozen=True)
class AuditLimits:
    """Limits the audit checks besides the actuator's stroke, speed and force.

    Attributes
    ----------
    stroke_margin : float
        Length kept clear at each end of the stroke, m (>= 0): the usable range is
        ``[min_length + margin, max_length - margin]``. That it leaves some
        stroke is checked by the :class:`Platform`, which knows the actuator.
    max_condition : float or None
        Largest acceptable condition number of Eq 15's matrix (> 1); above it the
        pose counts as near-singular. None: 10 times its value at home.
    base_joint_max_deg, platform_joint_max_deg : float or None
        Largest angle between a leg and its joint's axis (the base normal,
        pointing up, or the platform normal, pointing down), deg, in (0, 180].
        None: not checked.

    Raises
    ------
    ConfigError
        On construction, naming the value as the file does (``limits.max_condition``).
    """

    TABLE: ClassVar[str] = "limits"

    stroke_margin: float = 0.0
    max_condition: float | None = None
    base_joint_max_deg: float | None = None
    platform_joint_max_deg: float | None = None

    def __post_init__(self) -> None:
        t = self.TABLE
        checked: dict[str, float | None] = {
            "stroke_margin": _number(self.stroke_margin, f"{t}.stroke_margin", minimum=0.0, bound=LENGTH_M)
        }
        for k, lo, hi in (("max_condition", 1.0, ABSURD), ("base_joint_max_deg", 0.0, 180.0),
                          ("platform_joint_max_deg", 0.0, 180.0)):  # fmt: skip
            v = getattr(self, k)
            checked[k] = None if v is None else _number(v, f"{t}.{k}", minimum=lo, strict=True, bound=hi)
        _set(self, **checked)


@dataclass(frozen=True, eq=False)
class Payload:
    """Platform plus load as one rigid body.

    Attributes
    ----------
    mass : float
        kg (> 0).
    inertia : ndarray, shape (3, 3)
        About the CG, in P axes, kg m^2: symmetric, a rigid body's (positive
        principal moments, each no larger than the sum of the other two). Given
        as 3 values, the principal moments (a diagonal matrix).
    cg : ndarray, shape (3,)
        The CG in P, m.

    Raises
    ------
    ConfigError
        On construction, naming the value as the file does (``payload.inertia``).
    """

    TABLE: ClassVar[str] = "payload"

    mass: float
    inertia: NDArray[np.float64]
    cg: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = self.TABLE
        _set(
            self,
            mass=_number(self.mass, f"{t}.mass", minimum=0.0, strict=True, bound=MASS_KG),
            inertia=_inertia(self.inertia, f"{t}.inertia"),
            cg=_vector(self.cg, f"{t}.cg", (3,), LENGTH_M),
        )

    def __setstate__(self, state: dict) -> None:
        """Unpickled (e.g. in a batch worker), the arrays are read-only again."""
        _refrozen(self, state)


def _inertia(value: object, name: str) -> NDArray:
    """A rigid body's inertia tensor, kg m^2: 3 principal values or a symmetric 3x3 matrix."""
    raw = _array(value, name, "3 principal values or a 3x3 matrix")
    if raw.shape == (3,):
        inertia = np.diag(raw)
    elif raw.shape == (3, 3):
        inertia = raw
    else:
        raise ConfigError(f"`{name}` must be 3 principal values or a 3x3 matrix, got shape {raw.shape}")
    if not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12):
        raise ConfigError(f"`{name}` must be finite and symmetric")
    if np.abs(inertia).max() > INERTIA_KG_M2:
        raise ConfigError(
            f"`{name}` holds {np.abs(inertia).max():g} kg m^2, beyond any real platform (|value| <= {INERTIA_KG_M2:g})"
        )
    ev = np.linalg.eigvalsh(inertia)
    tol = 1e-12 * max(ev.max(), 1e-300)
    if ev.min() <= 0 or ev[0] + ev[1] < ev[2] - tol:
        raise ConfigError(
            f"`{name}` is not a rigid body's inertia: principal moments {ev.tolist()} "
            "must be positive and each no larger than the sum of the other two"
        )
    return frozen(inertia)


@dataclass(frozen=True, eq=False)
class Platform:
    """A Stewart platform: joints, home pose, payload and actuators.

    Attributes
    ----------
    base_joints : ndarray, shape (6, 3)
        Base joints b_i in B, m, six distinct points. Row i is leg i+1.
    platform_joints : ndarray, shape (6, 3)
        Platform joints r_i in P, m, six distinct points.
    home : ndarray, shape (6,)
        Home pose (x, y, z, roll, pitch, yaw) of P in B, m and rad; z < 0
        (the platform sits above the base).
    payload : Payload
        The moving body the legs carry: mass, inertia and CG in P.
    actuator : Actuator
        The six identical legs' geometry, masses and limits.
    limits : AuditLimits
        Stroke margin, singularity bound and joint-angle limits.
    gravity : float
        Magnitude, m/s^2 (>= 0); gravity in B is (0, 0, +gravity).
    name : str
        Its name, as the file's ``name`` gives it (may be empty).
    source : str
        The file it came from, or "embedded default".
    replay_clamp : ndarray, shape (6,), optional
        ``[replay]``: the largest offset from home ``auditor replay`` may send
        on each axis (x, y, z in m; roll, pitch, yaw in rad), each > 0; None: none set.
    replay_heave_zero_m : float
        ``[replay] heave_zero_m``: the heave (m, up positive) a base that
        commands heave (moog6dof) takes for the home pose; 0 by default.
    head_point : ndarray, shape (3,), optional
        ``head_point``: the pilot's head in P, m, where the audit's fidelity
        takes the platform's specific force; None: the payload CG (the
        cueing point).

    Raises
    ------
    ConfigError
        On construction, for an impossible field (named as the file names it,
        e.g. ``joints.base``, ``home.z``), a stroke margin that leaves no stroke,
        a home pose outside the usable stroke, or a singular home pose.

    Notes
    -----
    The arrays are read-only, also after pickling (batch and serve workers
    get platforms pickled). :meth:`replace_unchecked` builds a platform the
    whole-platform checks would refuse, for model experiments.
    """

    base_joints: NDArray[np.float64]
    platform_joints: NDArray[np.float64]
    home: NDArray[np.float64]
    payload: Payload
    actuator: Actuator
    gravity: float = 9.80665
    name: str = ""
    source: str = field(default="", compare=False)
    limits: AuditLimits = field(default_factory=AuditLimits)
    replay_clamp: NDArray[np.float64] | None = field(default=None, compare=False)
    replay_heave_zero_m: float = field(default=0.0, compare=False)
    head_point: NDArray[np.float64] | None = field(default=None, compare=False)

    #: The sub-objects, each checked by its own constructor.
    PARTS: ClassVar[tuple[tuple[str, type], ...]] = (
        ("payload", Payload),
        ("actuator", Actuator),
        ("limits", AuditLimits),
    )

    def __post_init__(self) -> None:
        self._check_fields()
        self._check_whole()

    def _check_fields(self) -> None:
        """Each field on its own; the sub-objects were checked when they were made."""
        for k, cls in self.PARTS:
            v = getattr(self, k)
            if not isinstance(v, cls):
                article = "an" if cls.__name__[0] in "AEIOU" else "a"
                raise ConfigError(f"`{k}` must be {article} {cls.__name__}, got {type(v).__name__}")
        for k in ("name", "source"):
            if not isinstance(getattr(self, k), str):
                raise ConfigError(f"`{k}` must be a string, got {getattr(self, k)!r}")
        base = _vector(self.base_joints, "joints.base", (6, 3), LENGTH_M)
        plat = _vector(self.platform_joints, "joints.platform", (6, 3), LENGTH_M)
        _check_distinct(base, "base")
        _check_distinct(plat, "platform")
        head = self.head_point
        _set(
            self,
            base_joints=base,
            platform_joints=plat,
            home=_home_pose(self.home),
            gravity=_number(self.gravity, "gravity", minimum=0.0, bound=GRAVITY_M_S2),
            replay_clamp=None if self.replay_clamp is None else _replay_clamp(self.replay_clamp),
            replay_heave_zero_m=_number(self.replay_heave_zero_m, "replay.heave_zero_m", bound=HEAVE_ZERO_M),
            head_point=None if head is None else _vector(head, "head_point", (3,), LENGTH_M),
        )

    def _check_whole(self) -> None:
        """What needs several fields: a usable stroke; at home, every leg inside it and no singularity."""
        a, m = self.actuator, self.limits.stroke_margin
        if 2 * m >= a.max_length - a.min_length:
            raise ConfigError(f"`limits.stroke_margin` ({m} m) leaves no usable stroke")
        self._home_values()
        L = self.home_kinematics.length[0]
        bad = np.flatnonzero((a.min_length + m > L) | (a.max_length - m < L))
        if bad.size:
            i = bad[0]
            raise ConfigError(
                f"[home] leg {i + 1} is {L[i]:.4f} m long at home, outside the usable stroke "
                f"[{a.min_length + m:g}, {a.max_length - m:g}] m (`actuator.min_length`/`max_length`"
                + (", `limits.stroke_margin`)" if m else ")")
            )
        cond = self.home_condition
        if not np.isfinite(cond) or cond > SINGULAR_CONDITION:
            raise ConfigError(
                f"[joints] the home pose is singular (condition number {cond:.3g} of Eq 15's matrix): "
                "the legs cannot hold the platform in every direction"
            )

    def _home_values(self) -> None:
        """Fill the home caches (:attr:`home_kinematics`, :attr:`home_structure`,
        :attr:`home_singular_values`), from :data:`_HOME` when a platform of the same joints,
        home pose and CG was made before: ``dataclasses.replace`` of any other field, as the tests
        and the tools do often, then costs the fields' checks only, not a model run."""
        key = (self.base_joints.tobytes(), self.platform_joints.tobytes(), self.home.tobytes(),
               self.payload.cg.tobytes())  # fmt: skip
        known = _HOME.get(key)
        if known is None:
            known = _HOME[key] = (self.home_kinematics, self.home_structure, self.home_singular_values)
            if len(_HOME) > _HOME_SIZE:
                _HOME.pop(next(iter(_HOME)))
        # what the cached properties would store: the same (read-only) values
        vars(self).update(zip(("home_kinematics", "home_structure", "home_singular_values"), known))

    def __getstate__(self) -> dict:
        """Pickled, the fields only: what is cached is made again where it is needed."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def __setstate__(self, state: dict) -> None:
        """Unpickled (e.g. in a batch worker), the arrays are read-only again."""
        _refrozen(self, state)

    def replace_unchecked(self, **changes: Any) -> "Platform":
        """This platform with ``changes``, each field checked but not the whole platform.

        For model experiments on a platform no file may describe (a singular
        home pose, legs outside the stroke at home); the audit and every command
        take only platforms checked whole by the constructor.

        Raises
        ------
        ConfigError
            For an impossible field, as the constructor.
        TypeError
            For a name that is not a field.
        """
        names = [f.name for f in fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise TypeError(f"Platform has no field {unknown[0]!r}")
        out = object.__new__(Platform)
        _set(out, **{k: changes.get(k, getattr(self, k)) for k in names})
        out._check_fields()
        return out

    @cached_property
    def unloaded(self) -> "Platform":
        """This platform with a payload of no mass (its inertia and CG kept).

        What the legs alone ask of the actuators: ``F0`` of the payload
        capacity's ``F = F0 + m F1`` (Eq 17). No file describes a massless
        payload, so that one payload is made without its check.
        """
        empty = object.__new__(Payload)
        _set(empty, mass=0.0, inertia=self.payload.inertia, cg=self.payload.cg)
        return self.replace_unchecked(payload=empty)

    @cached_property
    def home_demand(self) -> PlatformDemand:
        """The platform at rest at its home pose: one sample at t = 0 s."""
        return PlatformDemand.static([0.0], self.home[:3], self.home[3:])

    @cached_property
    def home_kinematics(self) -> LegKinematics:
        """:func:`~auditor.platform.kinematics.inverse_kinematics` of :attr:`home_demand`."""
        return inverse_kinematics(self, self.home_demand)

    @cached_property
    def home_structure(self) -> NDArray[np.float64]:
        """Eq 15's matrix at home, shape (6, 6) (moment arms about the CG, m)."""
        return frozen(structure_matrices(self, self.home_kinematics)[0][0])

    @cached_property
    def home_singular_values(self) -> tuple[float, float]:
        """Largest and smallest singular values of :attr:`home_structure`."""
        sv = np.linalg.svd(self.home_structure, compute_uv=False)
        return float(sv[0]), float(sv[-1])

    @property
    def home_condition(self) -> float:
        """Eq 15's 2-norm condition number at home (``inf`` if singular)."""
        s_max, s_min = self.home_singular_values
        return s_max / s_min if s_min > 0 else float("inf")

    @property
    def max_condition(self) -> tuple[float, str]:
        """The singularity limit the audit applies, and where it comes from: the file's
        ``limits.max_condition``, else 10 times Eq 15's condition number at home."""
        if self.limits.max_condition:
            return float(self.limits.max_condition), "limits.max_condition of the platform file"
        home = self.home_condition
        return 10.0 * home, f"10 x the condition number at home, {home:.4g}; set limits.max_condition to change it"

    def point_at_home(self, c_platform: ArrayLike) -> NDArray[np.float64]:
        """Where a point of P (e.g. the payload CG, m) is in B at the home pose, m."""
        return point_in_base(self.home, c_platform)

    @property
    def g_base(self) -> NDArray[np.float64]:
        """Gravity vector in B, m/s^2, shape (3,)."""
        return np.array([0.0, 0.0, self.gravity])

    def to_dict(self) -> dict:
        """The resolved platform as plain JSON-ready data (SI units).

        The keys are the ``platform show --json`` contract (README).
        """
        a = self.actuator
        h = self.home
        return {
            "name": self.name,
            "source": self.source,
            "base_joints": self.base_joints.tolist(),
            "platform_joints": self.platform_joints.tolist(),
            "home": dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), map(float, h))),
            "payload": {
                "mass": self.payload.mass,
                "inertia": self.payload.inertia.tolist(),
                "cg": self.payload.cg.tolist(),
            },
            "actuator": {f.name: getattr(a, f.name) for f in fields(Actuator)},
            "limits": {f.name: getattr(self.limits, f.name) for f in fields(AuditLimits)},
            # what the audit applies where the file leaves a limit unset (null above)
            "applied": {"max_condition": self.max_condition[0], "max_condition_source": self.max_condition[1]},
            "gravity": self.gravity,
        } | _optional_dict(self.replay_clamp, self.replay_heave_zero_m, self.head_point)


def _optional_dict(clamp: NDArray | None, heave_zero_m: float, head_point: NDArray | None) -> dict:
    """The optional keys of :meth:`Platform.to_dict`: ``replay``, absent when the file set nothing in
    ``[replay]``, and ``head_point``, absent when the file does not set it."""
    out: dict = {}
    if clamp is not None:
        out = {"max_offset_m": [float(x) for x in clamp[:3]], "max_offset_rad": [float(x) for x in clamp[3:]]}
    if heave_zero_m != 0.0:
        out["heave_zero_m"] = float(heave_zero_m)
    head = {} if head_point is None else {"head_point": [float(x) for x in head_point]}
    return ({"replay": out} if out else {}) | head


_POSE_AXES = ("x", "y", "z")
_POSE_ANGLES = ("roll", "pitch", "yaw")


def _home_pose(value: object) -> NDArray:
    """The home pose, (x, y, z) in m and (roll, pitch, yaw) in rad; named by its file keys
    (``home.z``, ``home.roll_deg``: an angle's bound is said in degrees, as the file gives it)."""
    pose = _vector(value, "home", (6,), ABSURD)
    for i, k in enumerate(_POSE_AXES):
        _number(float(pose[i]), f"home.{k}", bound=LENGTH_M)
    limit = math.radians(ANGLE_DEG) * (1 + 1e-12)
    for k, angle in zip(_POSE_ANGLES, pose[3:]):
        if abs(angle) > limit:
            raise ConfigError(
                f"`home.{k}_deg` = {math.degrees(angle):g} is beyond any real platform (|value| <= {ANGLE_DEG:g})"
            )
    if pose[2] >= 0:
        raise ConfigError(
            "`home.z` must be negative (the platform sits above the base, z is down; "
            f"`home.height` is -z), got {float(pose[2])}"
        )
    return pose


def _replay_clamp(value: object) -> NDArray:
    """``[replay]``'s clamp: ``max_offset_m`` (x, y, z) then ``max_offset_rad`` (roll, pitch, yaw), each > 0."""
    both = "`replay.max_offset_m` and `replay.max_offset_rad`"
    c = _array(value, "replay", "6 numbers")
    if c.shape != (6,) or not np.all(np.isfinite(c)):
        raise ConfigError(f"{both} must be 3 finite numbers each, got {c.size} in all")
    for half, name, bound in ((c[:3], "replay.max_offset_m", LENGTH_M), (c[3:], "replay.max_offset_rad", np.pi)):
        if np.abs(half).max() > bound:
            raise ConfigError(f"`{name}` holds {np.abs(half).max():g}, beyond any real platform (|value| <= {bound:g})")
    if np.any(c <= 0):
        raise ConfigError(f"{both} must be > 0 on every axis")
    return frozen(c)


def _check_distinct(joints: NDArray, name: str) -> None:
    d = np.linalg.norm(joints[:, None] - joints[None], axis=-1) + np.eye(len(joints))
    if d.min() < 1e-6:
        i, k = np.unravel_index(np.argmin(d), d.shape)
        raise ConfigError(f"[joints] {name} joints of legs {i + 1} and {k + 1} coincide")


def symmetric_joints(
    base_radius: float,
    base_azimuths_deg: ArrayLike,
    base_pair_deg: float,
    plat_radius: float,
    plat_azimuths_deg: ArrayLike,
    plat_pair_deg: float,
) -> tuple[NDArray, NDArray]:
    """Joint coordinates of a platform with three joint pairs per circle.

    A pair centred on azimuth ``a`` has its joints at ``a -+ pair/2``
    (azimuth from +x towards +y, in the z = 0 plane of B or P). Legs are
    ordered by base-joint azimuth starting at the first pair's ``+pair/2``
    joint; each base joint is joined to the platform joint nearest it in
    azimuth, which must give six distinct platform joints.

    Returns
    -------
    base_joints, platform_joints : ndarray, shape (6, 3)
        In B and in P respectively, m.
    """

    def ring(centres: ArrayLike, pair: float) -> NDArray:
        return np.deg2rad(np.concatenate([np.asarray(centres) + s * pair / 2 for s in (+1, -1)]))

    az_b = ring(base_azimuths_deg, base_pair_deg)
    start = az_b[0]
    az_b = start + np.sort(np.mod(az_b - start, 2 * np.pi))
    az_p = ring(plat_azimuths_deg, plat_pair_deg)
    _check_distinct(np.stack([np.cos(az_b), np.sin(az_b), 0 * az_b], axis=1), "base")
    _check_distinct(np.stack([np.cos(az_p), np.sin(az_p), 0 * az_p], axis=1), "platform")
    gap = np.abs(np.angle(np.exp(1j * (az_b[:, None] - az_p[None, :]))))
    match = np.argmin(gap, axis=1)
    if len(set(match.tolist())) != 6:
        raise ConfigError(
            "[joints] the symmetric form does not pair each base joint with its own platform "
            "joint (check the pair azimuths: platform pairs usually sit between base pairs)"
        )
    az_p = az_p[match]

    def xyz(radius: float, az: NDArray) -> NDArray:
        return np.stack([radius * np.cos(az), radius * np.sin(az), np.zeros(6)], axis=1)

    return xyz(base_radius, az_b), xyz(plat_radius, az_p)


# --- reading TOML: a file into the constructors' keyword arguments ------------

_TOP_KEYS = {"name", "gravity", "head_point", "joints", "home", "payload", "actuator", "limits", "replay"}
_SYMMETRIC_KEYS = {
    "base_radius",
    "base_pair_azimuths_deg",
    "base_pair_angle_deg",
    "platform_radius",
    "platform_pair_azimuths_deg",
    "platform_pair_angle_deg",
}
_EXPLICIT_KEYS = {"base", "platform"}
_HOME_KEYS = {"x", "y", "z", "height", "roll_deg", "pitch_deg", "yaw_deg"}
_REPLAY_KEYS = {"max_offset_m", "max_offset_rad", "heave_zero_m"}


def load_platform(path: str | os.PathLike[str] | None = None) -> Platform:
    """Read a platform file, or the embedded Table 1 default.

    Parameters
    ----------
    path : str or Path, optional
        A TOML platform file. ``None`` gives the embedded default.

    Returns
    -------
    platform : Platform
        The platform the file describes, checked on construction; its
        ``source`` is the path, or "embedded default".

    Raises
    ------
    ConfigError
        For a file that is not TOML, unknown keys, missing keys or impossible
        values; the message names the file and the key.
    """
    if path is None:
        text = resources.files("auditor.platform").joinpath(DEFAULT_NAME).read_text()
        source = "embedded default"
    else:
        path = Path(path)
        source = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ConfigError(f"{source}: not a TOML platform file (not UTF-8 text)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{source}: not a valid TOML file ({e})") from None
    try:
        return platform_from_dict(data, source=source)
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None


def platform_from_dict(data: dict, source: str = "") -> Platform:
    """Build a :class:`Platform` from a parsed TOML mapping (the constructors check the values).

    Raises
    ------
    ConfigError
        Unknown or missing keys and tables, and whatever the constructors refuse, naming the key.
    """
    _no_unknown(data, _TOP_KEYS, "")
    for table in ("joints", "home", "payload", "actuator"):
        if not isinstance(data.get(table), dict):
            raise ConfigError(f"missing table [{table}]")
    kwargs: dict[str, Any] = {k: data[k] for k in ("name", "gravity", "head_point") if k in data}
    kwargs["base_joints"], kwargs["platform_joints"] = _joints(data["joints"])
    kwargs["home"] = _home(data["home"])
    kwargs["payload"] = Payload(**_table(data, Payload))
    kwargs["actuator"] = Actuator(**_table(data, Actuator))
    if "limits" in data:
        kwargs["limits"] = AuditLimits(**_table(data, AuditLimits))
    if "replay" in data:
        kwargs.update(_replay(data["replay"]))
    return Platform(source=source, **kwargs)


def _table(data: dict, cls: Any) -> dict:
    """The table ``[cls.TABLE]`` as the keyword arguments of ``cls``: a table, no unknown keys, every
    field without a default present."""
    name = cls.TABLE
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise ConfigError(f"`{name}` must be a table")
    fs = fields(cls)
    _no_unknown(t, {f.name for f in fs}, name)
    for f in fs:
        if f.name not in t and f.default is MISSING and f.default_factory is MISSING:
            raise ConfigError(f"missing key `{name}.{f.name}`")
    return t


def _replay(t: object) -> dict:
    """``[replay]``: the clamps ``max_offset_m`` (x, y, z) and ``max_offset_rad`` (roll, pitch, yaw),
    both or neither, joined into ``replay_clamp``; ``heave_zero_m`` as ``replay_heave_zero_m``."""
    if not isinstance(t, dict):
        raise ConfigError("`replay` must be a table")
    _no_unknown(t, _REPLAY_KEYS, "replay")
    out = {"replay_heave_zero_m": t["heave_zero_m"]} if "heave_zero_m" in t else {}
    if "max_offset_m" not in t and "max_offset_rad" not in t:
        return out
    halves = []
    for key in ("max_offset_m", "max_offset_rad"):
        if key not in t:
            raise ConfigError(f"missing key `replay.{key}`")
        half = _array(t[key], f"replay.{key}", "3 numbers")
        if half.shape != (3,):
            raise ConfigError(f"`replay.{key}` must be finite numbers of shape (3,), got shape {half.shape}")
        halves.append(half)
    return out | {"replay_clamp": np.concatenate(halves)}


def _no_unknown(table: dict, allowed: set, prefix: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        where = f" in [{prefix}]" if prefix else ""
        raise ConfigError(f"unknown key `{unknown[0]}`{where}; expected one of: {', '.join(sorted(allowed))}")


def _read(table: dict, key: str, prefix: str, default: float | None = None, **limits: Any) -> float:
    """``table[key]`` (or ``default``) as a finite number (see :func:`_number`); names ``prefix.key``."""
    full = f"{prefix}.{key}"
    if key not in table:
        if default is None:
            raise ConfigError(f"missing key `{full}`")
        return float(default)
    return _number(table[key], full, **limits)


def _read_vector(table: dict, key: str, prefix: str, shape: tuple, bound: float) -> NDArray:
    full = f"{prefix}.{key}"
    if key not in table:
        raise ConfigError(f"missing key `{full}`")
    return _vector(table[key], full, shape, bound)


def _joints(t: dict) -> tuple:
    """``[joints]``: the explicit form as given, or the symmetric form turned into coordinates."""
    keys = set(t)
    if keys & _EXPLICIT_KEYS and keys & _SYMMETRIC_KEYS:
        raise ConfigError("[joints] mixes the explicit form (base, platform) with the symmetric form")
    if keys & _EXPLICIT_KEYS:
        _no_unknown(t, _EXPLICIT_KEYS, "joints")
        for k in ("base", "platform"):
            if k not in t:
                raise ConfigError(f"missing key `joints.{k}`")
        return t["base"], t["platform"]
    _no_unknown(t, _SYMMETRIC_KEYS, "joints")
    return symmetric_joints(
        _read(t, "base_radius", "joints", minimum=0.0, strict=True, bound=LENGTH_M),
        _read_vector(t, "base_pair_azimuths_deg", "joints", (3,), ANGLE_DEG),
        _read(t, "base_pair_angle_deg", "joints", minimum=0.0, bound=ANGLE_DEG),
        _read(t, "platform_radius", "joints", minimum=0.0, strict=True, bound=LENGTH_M),
        _read_vector(t, "platform_pair_azimuths_deg", "joints", (3,), ANGLE_DEG),
        _read(t, "platform_pair_angle_deg", "joints", minimum=0.0, bound=ANGLE_DEG),
    )


def _home(t: dict) -> NDArray:
    """``[home]`` as the pose array: ``height`` is ``-z``, the angles turn from deg to rad (the
    constructor checks the values)."""
    _no_unknown(t, _HOME_KEYS, "home")
    if "z" in t and "height" in t:
        raise ConfigError("[home] give either `z` or `height` (= -z), not both")
    z = -_read(t, "height", "home") if "height" in t else _read(t, "z", "home")
    x, y = (_read(t, k, "home", default=0.0) for k in ("x", "y"))
    angles = [math.radians(_read(t, f"{k}_deg", "home", default=0.0)) for k in _POSE_ANGLES]
    return np.array([x, y, z, *angles])
