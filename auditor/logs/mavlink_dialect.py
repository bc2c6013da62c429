"""What the tlog reader takes from pymavlink: ids, CRC extras, layouts, units.

The dialect is pymavlink's MAVLink 2 ``ardupilotmega`` (a superset of
``common``; its definitions also decode MAVLink 1 frames, whose ids are
all below 256). Nothing about a message is copied into this project: the
numpy layout of each payload is built from the message class's
``unpacker`` struct format and ``ordered_fieldnames`` (wire order), the CRC
extra byte from ``crc_extra``, and SI conversion factors from
``fieldunits_by_name``.

Importing the dialect module directly avoids pymavlink's ``MAVLINK20``
environment switch (a global read at import time by ``mavutil``).
"""

import re
from dataclasses import dataclass
from functools import cache
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import LogFormatError

_STRUCT_TO_NUMPY = {
    "d": "<f8", "f": "<f4", "Q": "<u8", "q": "<i8", "I": "<u4", "i": "<i4",
    "H": "<u2", "h": "<i2", "B": "u1", "b": "i1", "c": "S1",
}  # fmt: skip

# pymavlink unit strings -> factor to SI. An unknown unit raises, never passes through.
G0 = 9.80665
UNIT_TO_SI = {
    "m/s/s": 1.0,
    "m/s^2": 1.0,
    "mG": G0 / 1000.0,
    "rad": 1.0,
    "rad/s": 1.0,
    "mrad/s": 1e-3,
    "deg": np.pi / 180.0,
    "cdeg": np.pi / 18000.0,
    "deg/s": np.pi / 180.0,
    "s": 1.0,
    "ms": 1e-3,
    "us": 1e-6,
}


def si_factor(unit: str, where: str) -> float:
    """Factor that converts a value in pymavlink unit ``unit`` to SI.

    Parameters
    ----------
    unit : str
        A ``fieldunits_by_name`` string, e.g. ``"mG"``.
    where : str
        ``MESSAGE.field``, for the error message.

    Raises
    ------
    LogFormatError
        If the unit is not in the table (a silent pass-through would
        give a wrong physical value).
    """
    try:
        return UNIT_TO_SI[unit]
    except KeyError:
        raise LogFormatError(f"unknown unit {unit!r} for {where}; expected one of {sorted(UNIT_TO_SI)}") from None


@dataclass(frozen=True)
class MessageLayout:
    """The wire layout of one MAVLink message type.

    Attributes
    ----------
    msgid, name : int, str
    crc_extra : int
    dtype : numpy.dtype
        Packed structured dtype of the full (untruncated) payload, fields in
        wire order, arrays as sub-arrays, char arrays as bytes.
    fieldnames : tuple of str
        Declaration order (pymavlink's ``fieldnames``).
    units : dict
        Field name -> pymavlink unit string.
    instance_field : str or None
    """

    msgid: int
    name: str
    crc_extra: int
    dtype: np.dtype
    fieldnames: tuple
    units: dict
    instance_field: str | None


def _dtype_from_struct(fmt: str, names: list[str]) -> np.dtype:
    tokens = re.findall(r"(\d*)([a-zA-Z])", fmt.lstrip("<"))
    if len(tokens) != len(names):
        raise LogFormatError(f"pymavlink format {fmt!r} does not match fields {names}")
    fields: list[tuple[str, str] | tuple[str, str, tuple[int]]] = []
    for (count, ch), name in zip(tokens, names):
        n = int(count) if count else 1
        if ch == "s":
            fields.append((name, f"S{n}"))
        elif n == 1:
            fields.append((name, _STRUCT_TO_NUMPY[ch]))
        else:
            fields.append((name, _STRUCT_TO_NUMPY[ch], (n,)))
    return np.dtype(fields)


@cache
def dialect() -> ModuleType:
    """pymavlink's MAVLink 2 ardupilotmega dialect module (imported once)."""
    from pymavlink.dialects.v20 import ardupilotmega  # here: 0.2 s of start-up (measured), only for a MAVLink log

    return ardupilotmega


@cache
def layouts() -> dict[int, MessageLayout]:
    """Every message of the dialect, by id."""
    out = {}
    for msgid, cls in dialect().mavlink_map.items():
        dt = _dtype_from_struct(cls.unpacker.format, list(cls.ordered_fieldnames))
        if dt.itemsize != cls.unpacker.size:  # pragma: no cover - guards a pymavlink change
            raise LogFormatError(f"layout of {cls.msgname} disagrees with pymavlink")
        out[msgid] = MessageLayout(
            msgid=msgid,
            name=cls.msgname,
            crc_extra=cls.crc_extra,
            dtype=dt,
            fieldnames=tuple(cls.fieldnames),
            units=dict(cls.fieldunits_by_name),
            instance_field=cls.instance_field,
        )
    return out


@cache
def id_tables() -> tuple[NDArray[np.int64], NDArray[np.uint8], NDArray[np.int64]]:
    """Sorted known ids and, aligned with them, CRC extras and payload sizes."""
    lay = layouts()
    ids = np.array(sorted(lay), dtype=np.int64)
    extra = np.array([lay[i].crc_extra for i in ids], dtype=np.uint8)
    size = np.array([lay[i].dtype.itemsize for i in ids], dtype=np.int64)
    return ids, extra, size


@cache
def ids_by_name() -> dict[str, int]:
    """Message name -> id."""
    return {v.name: k for k, v in layouts().items()}
