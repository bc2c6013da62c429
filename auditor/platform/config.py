"""The platform description: geometry, payload, actuators, from TOML.

A platform file has the tables ``[joints]``, ``[home]``, ``[payload]`` and
``[actuator]``, the optional ``[limits]`` and ``[replay]`` (the per-axis
clamps ``auditor replay`` applies and the heave zero of a base that commands
heave), and the top-level keys ``name``, ``gravity`` and ``head_point``
(where the pilot's head is, m in P, for the fidelity; default the payload CG); the embedded
default (``table1.toml`` beside this module, the paper's Table 1) documents
every key. Values are SI unless the key ends in a unit (``_deg``). Unknown
keys and impossible values raise :class:`~auditor.core.errors.ConfigError`
naming the key.
"""

import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from auditor.core.demand import PlatformDemand
from auditor.core.errors import ConfigError
from auditor.core.frames import point_in_base
from auditor.core.validate import check_number, frozen
from auditor.platform.kinematics import LegKinematics, inverse_kinematics, structure_matrices

DEFAULT_NAME = "table1.toml"


@dataclass(frozen=True)
class Actuator:
    """One linear actuator (all six are identical), SI units.

    Attributes
    ----------
    min_length, max_length : float
        Joint-to-joint length fully retracted and fully extended, m.
    max_speed : float
        Largest |dL/dt|, m/s.
    max_force : float
        Largest |actuator force|, N, in both directions.
    m1, d1 : float
        Upper part (rod): mass in kg; its CoM's distance below the platform
        joint in m, so its distance from the base joint is ``l1 = L - d1``.
    m2, l2 : float
        Lower part (cylinder): mass in kg; its CoM's distance from the base
        joint in m.
    I1c, I2c : float
        Transverse moments of inertia of the parts about their own CoMs,
        kg m^2 (no axial inertia).
    """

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
        Length kept clear at each end of the stroke, m: the usable range is
        ``[min_length + margin, max_length - margin]``.
    max_condition : float or None
        Largest acceptable condition number of Eq 15's matrix; above it the
        pose counts as near-singular. None: 10 times its value at home.
    base_joint_max_deg, platform_joint_max_deg : float or None
        Largest angle between a leg and its joint's axis (the base normal,
        pointing up, or the platform normal, pointing down), deg. None: not
        checked.
    """

    stroke_margin: float = 0.0
    max_condition: float | None = None
    base_joint_max_deg: float | None = None
    platform_joint_max_deg: float | None = None


@dataclass(frozen=True, eq=False)
class Payload:
    """Platform plus load as one rigid body.

    Attributes
    ----------
    mass : float
        kg.
    inertia : ndarray, shape (3, 3)
        About the CG, in P axes, kg m^2.
    cg : ndarray, shape (3,)
        The CG in P, m.
    """

    mass: float
    inertia: NDArray[np.float64]
    cg: NDArray[np.float64]

    def __post_init__(self):
        object.__setattr__(self, "inertia", frozen(np.array(self.inertia, dtype=float)))
        object.__setattr__(self, "cg", frozen(np.array(self.cg, dtype=float)))


@dataclass(frozen=True, eq=False)
class Platform:
    """A Stewart platform: joints, home pose, payload and actuators.

    Attributes
    ----------
    base_joints : ndarray, shape (6, 3)
        Base joints b_i in B, m. Row i is leg i+1.
    platform_joints : ndarray, shape (6, 3)
        Platform joints r_i in P, m.
    home : ndarray, shape (6,)
        Home pose (x, y, z, roll, pitch, yaw) of P in B, m and rad.
    payload : Payload
    actuator : Actuator
    limits : AuditLimits
        Stroke margin, singularity bound and joint-angle limits.
    gravity : float
        Magnitude, m/s^2; gravity in B is (0, 0, +gravity).
    name : str
    source : str
        The file it came from, or "embedded default".
    replay_clamp : ndarray, shape (6,), optional
        ``[replay]``: the largest offset from home ``auditor replay`` may send
        on each axis (x, y, z in m; roll, pitch, yaw in rad); None: none set.
    replay_heave_zero_m : float
        ``[replay] heave_zero_m``: the heave (m, up positive) a base that
        commands heave (moog6dof) takes for the home pose; 0 by default.
    head_point : ndarray, shape (3,), optional
        ``head_point``: the pilot's head in P, m, where the audit's fidelity
        takes the platform's specific force; None: the payload CG (the
        cueing point).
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

    def __post_init__(self):
        for k in ("base_joints", "platform_joints", "home"):
            object.__setattr__(self, k, frozen(np.array(getattr(self, k), dtype=float)))
        if self.head_point is not None:
            object.__setattr__(self, "head_point", frozen(np.array(self.head_point, dtype=float)))
        if self.replay_clamp is not None:
            object.__setattr__(self, "replay_clamp", frozen(np.array(self.replay_clamp, dtype=float)))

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

    def point_at_home(self, c_platform) -> NDArray[np.float64]:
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
            "actuator": {k: getattr(a, k) for k in Actuator.__dataclass_fields__},
            "limits": {k: getattr(self.limits, k) for k in AuditLimits.__dataclass_fields__},
            # what the audit applies where the file leaves a limit unset (null above)
            "applied": {"max_condition": self.max_condition[0], "max_condition_source": self.max_condition[1]},
            "gravity": self.gravity,
        } | _optional_dict(self.replay_clamp, self.replay_heave_zero_m, self.head_point)


def _optional_dict(clamp, heave_zero_m: float, head_point) -> dict:
    """The optional keys of :meth:`Platform.to_dict`: ``replay``, absent when the file set nothing in
    ``[replay]``, and ``head_point``, absent when the file does not set it."""
    out: dict = {}
    if clamp is not None:
        out = {"max_offset_m": [float(x) for x in clamp[:3]], "max_offset_rad": [float(x) for x in clamp[3:]]}
    if heave_zero_m != 0.0:
        out["heave_zero_m"] = float(heave_zero_m)
    head = {} if head_point is None else {"head_point": [float(x) for x in head_point]}
    return ({"replay": out} if out else {}) | head


# --- reading TOML ------------------------------------------------------------

_TOP_KEYS = {"name", "gravity", "head_point", "joints", "home", "payload", "actuator", "limits", "replay"}
_LIMIT_KEYS = set(AuditLimits.__dataclass_fields__)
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
_PAYLOAD_KEYS = {"mass", "inertia", "cg"}
_ACTUATOR_KEYS = set(Actuator.__dataclass_fields__)


def load_platform(path=None) -> Platform:
    """Read a platform file, or the embedded Table 1 default.

    Parameters
    ----------
    path : str or Path, optional
        A TOML platform file. ``None`` gives the embedded default.

    Returns
    -------
    platform : Platform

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
    """Build and validate a :class:`Platform` from a parsed TOML mapping."""
    _no_unknown(data, _TOP_KEYS, "")
    for table in ("joints", "home", "payload", "actuator"):
        if not isinstance(data.get(table), dict):
            raise ConfigError(f"missing table [{table}]")
    gravity = _number(data, "gravity", "", default=9.80665, minimum=0.0, bound=GRAVITY_M_S2)
    base, plat = _joints(data["joints"])
    home = _home(data["home"])
    payload = _payload(data["payload"])
    actuator = _actuator(data["actuator"])
    limits = _limits(data.get("limits", {}), actuator)
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ConfigError("`name` must be a string")
    clamp, heave_zero = _replay(data["replay"]) if "replay" in data else (None, 0.0)
    head = _head_point(data)
    platform = Platform(base, plat, home, payload, actuator, gravity, name, source, limits, clamp, heave_zero, head)
    _check_home(platform)
    return platform


#: The largest heave zero a platform file may set, m (the 6DOF2000E's is 0 or -0.2286).
HEAVE_ZERO_M = 1.0


def _replay(t) -> tuple[NDArray | None, float]:
    """``[replay]``: the clamps ``max_offset_m`` (x, y, z) and ``max_offset_rad`` (roll, pitch, yaw),
    each > 0, both or neither; ``heave_zero_m`` (|v| <= :data:`HEAVE_ZERO_M`, default 0)."""
    if not isinstance(t, dict):
        raise ConfigError("`replay` must be a table")
    _no_unknown(t, {"max_offset_m", "max_offset_rad", "heave_zero_m"}, "replay")
    heave_zero = _number(t, "heave_zero_m", "replay", default=0.0, bound=HEAVE_ZERO_M)
    if "max_offset_m" not in t and "max_offset_rad" not in t:
        return None, heave_zero
    m = _vector(t, "max_offset_m", "replay", (3,), bound=LENGTH_M)
    rad = _vector(t, "max_offset_rad", "replay", (3,), bound=np.pi)
    if np.any(m <= 0) or np.any(rad <= 0):
        raise ConfigError("`replay.max_offset_m` and `replay.max_offset_rad` must be > 0 on every axis")
    return np.concatenate([m, rad]), heave_zero


def _no_unknown(table: dict, allowed: set, prefix: str):
    unknown = sorted(set(table) - allowed)
    if unknown:
        where = f" in [{prefix}]" if prefix else ""
        raise ConfigError(f"unknown key `{unknown[0]}`{where}; expected one of: {', '.join(sorted(allowed))}")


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


def _number(table, key, prefix, default=None, minimum=None, strict=False, bound=ABSURD) -> float:
    """``table[key]`` (or ``default``) as a finite number with ``|v| <= bound``
    (and ``>= minimum``, or ``>`` if strict); errors name ``prefix.key``."""
    full = f"{prefix}.{key}" if prefix else key
    if key not in table:
        if default is None:
            raise ConfigError(f"missing key `{full}`")
        return float(default)
    return check_number(table[key], full, minimum=minimum, strict=strict, bound=bound, beyond="any real platform")


def _head_point(data: dict) -> NDArray | None:
    """The optional top-level ``head_point``: three finite numbers, m in P, within a platform's size."""
    if "head_point" not in data:
        return None
    a = _array(data["head_point"], "head_point", "3 numbers (m, in the platform frame)")
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"`head_point` must be 3 finite numbers (m, in the platform frame), got shape {a.shape}")
    if np.abs(a).max() > LENGTH_M:
        raise ConfigError(
            f"`head_point` holds {np.abs(a).max():g} m, beyond any real platform (|value| <= {LENGTH_M:g})"
        )
    return a


def _vector(table, key, prefix, shape, bound=ABSURD) -> NDArray:
    full = f"{prefix}.{key}"
    if key not in table:
        raise ConfigError(f"missing key `{full}`")
    a = _array(table[key], full, f"numbers of shape {shape}")
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ConfigError(f"`{full}` must be finite numbers of shape {shape}, got shape {a.shape}")
    if np.abs(a).max(initial=0.0) > bound:
        raise ConfigError(f"`{full}` holds {np.abs(a).max():g}, beyond any real platform (|value| <= {bound:g})")
    return a


def _array(value, full, what) -> NDArray:
    """``np.array(value, float)`` refusing booleans, strings and integers beyond any float."""
    try:
        with np.errstate(over="ignore"):
            return np.array(value, dtype=float)
    except OverflowError:
        raise ConfigError(f"`{full}` holds an integer beyond any float; expected {what}") from None
    except (TypeError, ValueError):
        raise ConfigError(f"`{full}` must be {what}") from None


def _joints(t: dict) -> tuple[NDArray, NDArray]:
    keys = set(t)
    if keys & _EXPLICIT_KEYS and keys & _SYMMETRIC_KEYS:
        raise ConfigError("[joints] mixes the explicit form (base, platform) with the symmetric form")
    if keys & _EXPLICIT_KEYS:
        _no_unknown(t, _EXPLICIT_KEYS, "joints")
        base = _vector(t, "base", "joints", (6, 3), LENGTH_M)
        plat = _vector(t, "platform", "joints", (6, 3), LENGTH_M)
    else:
        _no_unknown(t, _SYMMETRIC_KEYS, "joints")
        base, plat = symmetric_joints(
            _number(t, "base_radius", "joints", minimum=0.0, strict=True, bound=LENGTH_M),
            _vector(t, "base_pair_azimuths_deg", "joints", (3,), ANGLE_DEG),
            _number(t, "base_pair_angle_deg", "joints", minimum=0.0, bound=ANGLE_DEG),
            _number(t, "platform_radius", "joints", minimum=0.0, strict=True, bound=LENGTH_M),
            _vector(t, "platform_pair_azimuths_deg", "joints", (3,), ANGLE_DEG),
            _number(t, "platform_pair_angle_deg", "joints", minimum=0.0, bound=ANGLE_DEG),
        )
    _check_distinct(base, "base")
    _check_distinct(plat, "platform")
    return base, plat


def _check_distinct(joints: NDArray, name: str):
    d = np.linalg.norm(joints[:, None] - joints[None], axis=-1) + np.eye(len(joints))
    if d.min() < 1e-6:
        i, k = np.unravel_index(np.argmin(d), d.shape)
        raise ConfigError(f"[joints] {name} joints of legs {i + 1} and {k + 1} coincide")


def symmetric_joints(
    base_radius, base_azimuths_deg, base_pair_deg, plat_radius, plat_azimuths_deg, plat_pair_deg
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

    def ring(centres, pair):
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

    def xyz(radius, az):
        return np.stack([radius * np.cos(az), radius * np.sin(az), np.zeros(6)], axis=1)

    return xyz(base_radius, az_b), xyz(plat_radius, az_p)


def _home(t: dict) -> NDArray:
    _no_unknown(t, _HOME_KEYS, "home")
    if "z" in t and "height" in t:
        raise ConfigError("[home] give either `z` or `height` (= -z), not both")
    if "height" in t:
        z = -_number(t, "height", "home", minimum=0.0, strict=True, bound=LENGTH_M)
    else:
        z = _number(t, "z", "home", bound=LENGTH_M)
    pose = [
        _number(t, "x", "home", default=0.0, bound=LENGTH_M),
        _number(t, "y", "home", default=0.0, bound=LENGTH_M),
        z,
        *(
            np.deg2rad(_number(t, k, "home", default=0.0, bound=ANGLE_DEG))
            for k in ("roll_deg", "pitch_deg", "yaw_deg")
        ),
    ]
    if z >= 0:
        raise ConfigError(f"`home.z` must be negative (the platform sits above the base, z is down), got {z}")
    return np.array(pose)


def _payload(t: dict) -> Payload:
    _no_unknown(t, _PAYLOAD_KEYS, "payload")
    mass = _number(t, "mass", "payload", minimum=0.0, strict=True, bound=MASS_KG)
    if "inertia" not in t:
        raise ConfigError("missing key `payload.inertia`")
    raw = _array(t["inertia"], "payload.inertia", "3 principal values or a 3x3 matrix")
    if raw.shape == (3,):
        inertia = np.diag(raw)
    elif raw.shape == (3, 3):
        inertia = raw
    else:
        raise ConfigError(f"`payload.inertia` must be 3 principal values or a 3x3 matrix, got shape {raw.shape}")
    if not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12):
        raise ConfigError("`payload.inertia` must be finite and symmetric")
    if np.abs(inertia).max() > INERTIA_KG_M2:
        raise ConfigError(
            f"`payload.inertia` holds {np.abs(inertia).max():g} kg m^2, beyond any real platform "
            f"(|value| <= {INERTIA_KG_M2:g})"
        )
    ev = np.linalg.eigvalsh(inertia)
    tol = 1e-12 * max(ev.max(), 1e-300)
    if ev.min() <= 0 or ev[0] + ev[1] < ev[2] - tol:
        raise ConfigError(
            f"`payload.inertia` is not a rigid body's inertia: principal moments {ev.tolist()} "
            "must be positive and each no larger than the sum of the other two"
        )
    cg = _vector(t, "cg", "payload", (3,), LENGTH_M)
    return Payload(mass, inertia, cg)


def _actuator(t: dict) -> Actuator:
    _no_unknown(t, _ACTUATOR_KEYS, "actuator")
    v = {}
    bounds = {"max_speed": SPEED_M_S, "max_force": FORCE_N, "m1": MASS_KG, "m2": MASS_KG}
    bounds |= {"I1c": INERTIA_KG_M2, "I2c": INERTIA_KG_M2}
    for k in ("min_length", "max_length", "max_speed", "max_force"):
        v[k] = _number(t, k, "actuator", minimum=0.0, strict=True, bound=bounds.get(k, LENGTH_M))
    for k in ("m1", "m2", "d1", "l2", "I1c", "I2c"):
        v[k] = _number(t, k, "actuator", minimum=0.0, bound=bounds.get(k, LENGTH_M))
    if v["min_length"] >= v["max_length"]:
        raise ConfigError(
            f"`actuator.min_length` ({v['min_length']}) must be below `actuator.max_length` ({v['max_length']})"
        )
    return Actuator(**v)


def _limits(t, actuator: Actuator) -> AuditLimits:
    if not isinstance(t, dict):
        raise ConfigError("`limits` must be a table")
    _no_unknown(t, _LIMIT_KEYS, "limits")
    margin = _number(t, "stroke_margin", "limits", default=0.0, minimum=0.0, bound=LENGTH_M)
    if 2 * margin >= actuator.max_length - actuator.min_length:
        raise ConfigError(f"`limits.stroke_margin` ({margin} m) leaves no usable stroke")
    opt = {}
    bounds: tuple[tuple[str, float, float], ...] = (("max_condition", 1.0, ABSURD), ("base_joint_max_deg", 0.0, 180.0))
    bounds += (("platform_joint_max_deg", 0.0, 180.0),)
    for k, lo, hi in bounds:
        opt[k] = _number(t, k, "limits", minimum=lo, strict=True, bound=hi) if k in t else None
    return AuditLimits(margin, **opt)


def _check_home(platform: Platform):
    """The home pose must be inside the stroke and away from a singularity."""
    L = platform.home_kinematics.length[0]
    a = platform.actuator
    m = platform.limits.stroke_margin
    bad = np.flatnonzero((a.min_length + m > L) | (a.max_length - m < L))
    if bad.size:
        i = bad[0]
        raise ConfigError(
            f"[home] leg {i + 1} is {L[i]:.4f} m long at home, outside the usable stroke "
            f"[{a.min_length + m:g}, {a.max_length - m:g}] m (`actuator.min_length`/`max_length`"
            + (", `limits.stroke_margin`)" if m else ")")
        )
    cond = platform.home_condition
    if not np.isfinite(cond) or cond > 1e8:
        raise ConfigError(
            f"[joints] the home pose is singular (condition number {cond:.3g} of Eq 15's matrix): "
            "the legs cannot hold the platform in every direction"
        )
