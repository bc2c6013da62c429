"""Perception parameter sets: frozen dataclasses read from TOML.

A set is the vestibular model both motions are filtered through
(docs/perception.md): the semicircular-canal model on each angular rate,
the otolith model on each specific-force axis, and the perception threshold
of each of the six channels. Units are in the keys (``_s``, ``_deg_s``,
``_m_s2``); the code works in SI (use :attr:`ThresholdParams.rate` for rad/s).

Every value is a table ``{ value = ..., source = "...", read = "..." }``:
the number (or ``[roll, pitch, yaw]`` / ``[x, y, z]``, a single number
meaning every axis), the publication it comes from, and where it was read.
A user's file may give a bare number instead; the shipped sets in
``perception/sets`` never do. Unlike a cueing file, a perception file gives
every value (no value is taken silently from elsewhere); only the canal's
short time constant ``tau_s_s`` may be left out, which means the
second-order canal (no third pole).
"""

import dataclasses
import math
import os
from dataclasses import dataclass, field

from auditor.core.errors import ConfigError
from auditor.core.tomlfiles import read_named_toml, shipped
from auditor.core.validate import check_number

#: The shipped set used when none is named.
DEFAULT_SET = "bruschetta-benson"

#: Largest time constant, s. A pole at ``1 / tau`` closer to zero than this
#: cannot be discretised reliably at a kHz rate, and no model uses one.
MAX_TIME_CONSTANT_S = 1000.0
#: Largest otolith gain and thresholds: beyond, a typo, not a model.
MAX_GAIN = 100.0
MAX_RATE_THRESHOLD_DEG_S = 180.0
MAX_FORCE_THRESHOLD_M_S2 = 100.0


@dataclass(frozen=True)
class Cited:
    """Where a value comes from.

    Attributes
    ----------
    source : str
        The publication (or the code's own attribution of it).
    read : str
        Where the value was read: a table, an abstract, or a line of code.
    """

    source: str = ""
    read: str = ""


@dataclass(frozen=True)
class CanalParams:
    """Semicircular canal: angular velocity to perceived angular velocity.

    ``H(s) = tau_L tau_a s^2 / ((1 + tau_L s)(1 + tau_S s)(1 + tau_a s))``,
    unit gain mid-band, zero at DC (a sustained rotation is no longer felt).
    ``tau_S = 0`` is the second-order form (no third pole).

    Attributes
    ----------
    tau_l_s, tau_a_s, tau_s_s : tuple of 3 float
        Long, adaptation and short time constants for roll, pitch, yaw, s.
    cited : dict of str to Cited
        Per key given in the file.
    """

    tau_l_s: tuple
    tau_a_s: tuple
    tau_s_s: tuple = (0.0, 0.0, 0.0)
    cited: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class OtolithParams:
    """Otolith: specific force to perceived specific force.

    ``H(s) = K (1 + tau_a s) / ((1 + tau_L s)(1 + tau_S s))``, DC gain K.

    Attributes
    ----------
    gain : tuple of 3 float
        K per axis x, y, z (dimensionless).
    tau_a_s, tau_l_s, tau_s_s : tuple of 3 float
        Lead, long and short time constants per axis x, y, z, s.
    cited : dict of str to Cited
    """

    gain: tuple
    tau_a_s: tuple
    tau_l_s: tuple
    tau_s_s: tuple
    cited: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class ThresholdParams:
    """Perception thresholds of the six channels.

    Attributes
    ----------
    rate_deg_s : tuple of 3 float
        Roll, pitch, yaw rate, deg/s.
    specific_force_m_s2 : tuple of 3 float
        Specific force along x, y, z, m/s^2.
    cited : dict of str to Cited
    """

    rate_deg_s: tuple
    specific_force_m_s2: tuple
    cited: dict = field(default_factory=dict, compare=False)

    @property
    def rate(self) -> tuple:
        """Rate thresholds, rad/s."""
        return tuple(math.radians(v) for v in self.rate_deg_s)

    @property
    def si(self) -> tuple:
        """The six thresholds in channel order (roll, pitch, yaw rate in rad/s; x, y, z in m/s^2)."""
        return self.rate + tuple(self.specific_force_m_s2)


@dataclass(frozen=True)
class PerceptionParams:
    """A perception set; see each section's class for units.

    Attributes
    ----------
    name, notes : str
        What the set is, and what a reader should know about its sources.
    canal : CanalParams
        ``[canal]``: the semicircular canals' time constants, s.
    otolith : OtolithParams
        ``[otolith]``: the otoliths' gain and time constants, s.
    thresholds : ThresholdParams
        ``[thresholds]``: what is felt, deg/s and m/s^2.
    """

    name: str
    canal: CanalParams
    otolith: OtolithParams
    thresholds: ThresholdParams
    notes: str = ""

    def to_dict(self) -> dict:
        """Plain nested dict with the TOML file's keys and units; each value
        ``{"value", "source", "read"}`` (empty strings where the file gave a
        bare number)."""
        out: dict = {"name": self.name, "notes": self.notes}
        for section in ("canal", "otolith", "thresholds"):
            obj = getattr(self, section)
            table = {}
            for f in dataclasses.fields(obj):
                if f.name == "cited":
                    continue
                c = obj.cited.get(f.name, Cited())
                table[f.name] = {"value": list(getattr(obj, f.name)), "source": c.source, "read": c.read}
            out[section] = table
        return out


# --- reading ---------------------------------------------------------------

#: Each section: its dataclass, and each key's (minimum, strict, maximum, required).
_SCHEMA: dict[str, tuple[type, dict[str, tuple[float, bool, float, bool]]]] = {
    "canal": (
        CanalParams,
        {
            "tau_l_s": (0.0, True, MAX_TIME_CONSTANT_S, True),
            "tau_a_s": (0.0, True, MAX_TIME_CONSTANT_S, True),
            "tau_s_s": (0.0, False, MAX_TIME_CONSTANT_S, False),
        },
    ),
    "otolith": (
        OtolithParams,
        {
            "gain": (0.0, True, MAX_GAIN, True),
            "tau_a_s": (0.0, True, MAX_TIME_CONSTANT_S, True),
            "tau_l_s": (0.0, True, MAX_TIME_CONSTANT_S, True),
            "tau_s_s": (0.0, True, MAX_TIME_CONSTANT_S, True),
        },
    ),
    "thresholds": (
        ThresholdParams,
        {
            "rate_deg_s": (0.0, True, MAX_RATE_THRESHOLD_DEG_S, True),
            "specific_force_m_s2": (0.0, True, MAX_FORCE_THRESHOLD_M_S2, True),
        },
    ),
}
_TOP = ("name", "notes")


def _axes(value, key: str, minimum: float, strict: bool, maximum: float) -> tuple:
    """A 3-tuple of floats from a number or a list of three numbers, each within the bounds."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value] * 3
    if not isinstance(value, list) or len(value) != 3:
        raise ConfigError(f"expected a number or a list of 3 numbers, got {value!r}, for `{key}`")
    return tuple(check_number(v, key, minimum=minimum, strict=strict, maximum=maximum) for v in value)


def _cited_value(raw, key: str) -> tuple[object, Cited]:
    """Split ``{value, source, read}`` (or a bare value) into the value and its citation."""
    if not isinstance(raw, dict):
        return raw, Cited()
    unknown = sorted(set(raw) - {"value", "source", "read"})
    if unknown:
        raise ConfigError(f"unknown key `{key}.{unknown[0]}` (known: value, source, read)")
    if "value" not in raw:
        raise ConfigError(f"missing `{key}.value`")
    for k in ("source", "read"):
        if not isinstance(raw.get(k, ""), str):
            raise ConfigError(f"expected a string, got {raw[k]!r}, for `{key}.{k}`")
    return raw["value"], Cited(raw.get("source", ""), raw.get("read", ""))


def _section(name: str, table, where: str):
    cls, fields = _SCHEMA[name]
    if not isinstance(table, dict):
        raise ConfigError(f"expected a table [{name}], got {table!r}, for `{name}` in {where}")
    values: dict = {}
    cited = {}
    for key, raw in table.items():
        dotted = f"{name}.{key}"
        if key not in fields:
            raise ConfigError(f"unknown key `{dotted}` in {where} (known in [{name}]: {', '.join(fields)})")
        minimum, strict, maximum, _ = fields[key]
        try:
            value, cited[key] = _cited_value(raw, dotted)
            values[key] = _axes(value, dotted, minimum, strict, maximum)
        except ConfigError as e:
            raise ConfigError(f"{e} in {where}") from None
    missing = [k for k, spec in fields.items() if spec[3] and k not in values]
    if missing:
        raise ConfigError(f"missing `{name}.{missing[0]}` in {where} (a perception file gives every value)")
    return cls(**values, cited=cited)


def params_from_dict(data: dict, where: str = "perception file") -> PerceptionParams:
    """Build :class:`PerceptionParams` from a parsed TOML table.

    Parameters
    ----------
    data : dict
        The file's tables: ``name``, ``notes``, ``[canal]``, ``[otolith]``,
        ``[thresholds]``; each value a number, a list of three (roll, pitch,
        yaw or x, y, z) or ``{value, source, read}``.
    where : str
        What the data came from, for the messages (a path or a set's name).

    Returns
    -------
    PerceptionParams
        The set, each value checked against its bounds, with its citations.

    Raises
    ------
    ConfigError
        Naming the dotted key and ``where``: an unknown or missing key, a
        value that is not a positive finite number within its bound.
    """
    known = set(_TOP) | set(_SCHEMA)
    for key in data:
        if key not in known:
            raise ConfigError(f"unknown key `{key}` in {where} (known: {', '.join(sorted(known))})")
    top = {}
    for key in _TOP:
        if key in data:
            if not isinstance(data[key], str):
                raise ConfigError(f"expected a string, got {data[key]!r}, for `{key}` in {where}")
            top[key] = data[key]
    for name in _SCHEMA:
        if name not in data:
            raise ConfigError(f"missing table [{name}] in {where} (a perception file gives every value)")
    sections = {name: _section(name, data[name], where) for name in _SCHEMA}
    return PerceptionParams(name=top.get("name", where), notes=top.get("notes", ""), **sections)


def perception_sets() -> list[str]:
    """Names of the sets shipped in ``perception/sets`` (file stems).

    Returns
    -------
    list of str
        Sorted; each a name :func:`load_perception` takes.
    """
    return shipped("perception", "sets")


def load_perception(name_or_path: str | os.PathLike[str] | None = None) -> PerceptionParams:
    """A perception set: the default, a shipped set by name, or a TOML file.

    Parameters
    ----------
    name_or_path : str or Path, optional
        None: :data:`DEFAULT_SET`. The name of a shipped set (see
        :func:`perception_sets`), or a path to a TOML file.

    Returns
    -------
    PerceptionParams
        The set, its values checked (:func:`params_from_dict`).

    Raises
    ------
    ConfigError
        Bad TOML, unknown or missing keys, impossible values (the message
        names the key), or neither a file nor a set of that name.
    """
    if name_or_path is None:
        name_or_path = DEFAULT_SET
    try:
        data, where = read_named_toml(
            name_or_path, "perception", "sets", "perception", "set", "sets", label="perception set"
        )
    except FileNotFoundError:
        raise ConfigError(f"{name_or_path}: no such perception file") from None
    except IsADirectoryError:
        raise ConfigError(f"{name_or_path}: a folder, not a perception file") from None
    return params_from_dict(data, where)
