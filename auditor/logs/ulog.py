"""PX4 ULog (.ulg) through pyulog, which already parses each topic into numpy columns.

Sources (multi-instance 0 of each topic), in order of preference; a later one
is used only when it has more than 1.2 times the samples of the earlier one
(the rule of every format, docs/logs.md: a PX4 SITL log that holds
vehicle_acceleration at 20 Hz and sensor_combined at 250 Hz gets the 250 Hz):

- attitude: vehicle_attitude ``q[0..3]`` (Hamilton w, x, y, z, body FRD -> NED);
- body rates: vehicle_angular_velocity ``xyz[0..2]`` (rad/s, bias-corrected
  and filtered), then vehicle_attitude ``rollspeed, pitchspeed, yawspeed`` (old
  PX4), then sensor_combined ``gyro_rad[0..2]``;
- specific force: vehicle_acceleration ``xyz[0..2]`` (m/s^2, FRD), then
  sensor_combined ``accelerometer_m_s2[0..2]``;
- time: each topic's ``timestamp`` (us; since boot on hardware, near the
  Unix epoch in SITL lockstep: both are one clock for every topic).
"""

import contextlib
import io
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import LogFormatError
from auditor.core.series import FlightSeries
from auditor.logs.sanity import (
    Dropped,
    as_float64,
    implausible_counts,
    implausible_refusal,
    implausible_warnings,
    plausible_records,
)
from auditor.logs.sniff import require_regular
from auditor.logs.streams import Stream, assemble_series, pick, rpy_from_quaternions

if TYPE_CHECKING:  # the name only: pyulog costs 0.4 s of start-up, imported where a .ulg is read
    from pyulog import ULog

TOPICS = ["vehicle_attitude", "vehicle_angular_velocity", "vehicle_acceleration", "sensor_combined"]

#: Distinct kinds of pyulog message turned into warnings (the rest are counted).
MAX_PYULOG_NOTES = 5


class _ReadTracker(io.RawIOBase):
    """A file for pyulog that remembers its last two reads, to tell a cut file from a clean end.

    pyulog reads each message as a 3-byte header then its payload and stops
    silently at a short read; the last read says whether the file ended
    between two messages or inside one.
    """

    def __init__(self, fh: BinaryIO) -> None:
        self._fh = fh
        self.pos = 0
        self.last: tuple[int, int | None, int] | None = None  # (offset, wanted, got) of the last read
        self.cut: int | None = None  # offset of the record the file ends inside, once seen

    def read(self, n: int = -1) -> bytes:
        b = self._fh.read(n)
        at, got = self.pos, len(b)
        if n is not None and 0 <= got < n and self.cut is None:
            header_before = self.last is not None and self.last[1:] == (3, 3) and self.last[0] + 3 == at
            if got or header_before:  # a header without its payload, or a part of either
                self.cut = at - 3 if header_before else at
        self.last = (at, n, got)
        self.pos += got
        return b

    def seek(self, offset: int, whence: int = 0) -> int:
        self.pos = self._fh.seek(offset, whence)
        return self.pos

    def tell(self) -> int:
        return self.pos

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def close(self) -> None:  # pyulog closes its handle; the caller owns this one
        pass


def _pyulog_notes(text: str) -> list[str]:
    """pyulog's printed messages, grouped by kind (digits ignored), as warnings."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    kinds: dict = {}
    for ln in lines:
        kinds.setdefault(re.sub(r"\d+", "#", ln), []).append(ln)
    out = []
    for i, group in enumerate(kinds.values()):
        if i == MAX_PYULOG_NOTES:
            out.append(f"pyulog: {len(kinds) - i} other kind(s) of message")
            break
        times = f" ({len(group)} times)" if len(group) > 1 else ""
        out.append(f"pyulog: {group[0]}{times}")
    return out


def open_ulog(path: str | os.PathLike[str], topics: Sequence[str] | None = TOPICS) -> "ULog":
    """Parse a ULog with pyulog (only ``topics``; None for all).

    What pyulog prints on damage is captured (so ``inspect --json`` stays
    JSON) and kept, with a note when the file ends inside a record, for
    :func:`damage_warnings`.

    Raises
    ------
    LogFormatError
        When pyulog cannot parse the file, or the file ends before any data.
    """
    from pyulog import ULog  # here, not at the top: 0.4 s of start-up (measured), only for a .ulg

    p = Path(path)
    out = io.StringIO()
    with open(p, "rb") as fh:
        st = os.fstat(fh.fileno())
        require_regular(p, st)
        tracker = _ReadTracker(fh)
        try:
            with contextlib.redirect_stdout(out):
                ulog = ULog(tracker, topics, disable_str_exceptions=True)
        except Exception as e:  # pyulog raises bare Exception / struct.error / IndexError on damage
            if st.st_size < 16 or (tracker.cut is not None and "short" in str(e).lower()):
                raise LogFormatError(f"{p.name}: truncated ULog: the file ends after {st.st_size} bytes") from None
            raise LogFormatError(f"{p.name}: not a readable ULog ({type(e).__name__}: {e})") from None
    notes = _pyulog_notes(out.getvalue())
    cut = tracker.cut
    if cut is not None:
        if not ulog.data_list:
            raise LogFormatError(
                f"{p.name}: truncated ULog: the file ends after {st.st_size} bytes, inside a record before any data"
            )
        notes.append(
            f"the file ends inside a record (truncated, or that record's size is damaged): the last "
            f"{st.st_size - cut} of {st.st_size} bytes were not read"
        )
    ulog._auditor_notes = notes
    return ulog


def _topic(ulog: "ULog", name: str) -> dict[str, NDArray] | None:
    for d in ulog.data_list:
        if d.name == name and d.multi_id == 0:
            return d.data
    return None


#: What the flight reads of each topic: field groups, each with its unit and kind of value
#: (:data:`auditor.logs.sanity.PLAUSIBLE`).
_Q = (("q[0]", "q[1]", "q[2]", "q[3]"), "quaternion w,x,y,z", "quaternion")
_ATT_RATES = (("rollspeed", "pitchspeed", "yawspeed"), "rad/s", "rate")
_XYZ = ("xyz[0]", "xyz[1]", "xyz[2]")
_AV, _ACC = (_XYZ, "rad/s", "rate"), (_XYZ, "m/s^2", "force")
_SC_GYRO = (("gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"), "rad/s", "rate")
_SC_ACC = (("accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]"), "m/s^2", "force")
READS = {
    "vehicle_attitude": (_Q, _ATT_RATES),
    "vehicle_angular_velocity": (_AV,),
    "vehicle_acceleration": (_ACC,),
    "sensor_combined": (_SC_GYRO, _SC_ACC),
}


def _records(ulog: "ULog", topic: str) -> tuple[NDArray, dict[tuple, NDArray], Dropped] | None:
    """``(t_s, {fields: values}, Dropped)`` of a topic's sound samples (instance 0), or None.

    A sample is dropped whole when any value the flight reads from it is
    implausible (:func:`auditor.logs.sanity.plausible_records`): a
    sensor_combined sample with a damaged accelerometer is lost to the body
    rates too.
    """
    d = _topic(ulog, topic)
    if d is None or d["timestamp"].shape[0] < 2:
        return None
    groups = [g for g in READS[topic] if all(f in d for f in g[0])]
    if not groups:
        return None
    values = {g[0]: np.column_stack([as_float64(d[f]) for f in g[0]]) for g in groups}
    t = d["timestamp"].astype(np.float64) * 1e-6
    good = plausible_records([(values[g[0]], g[2]) for g in groups], t.shape[0])
    n_bad = int(np.count_nonzero(~good))
    if n_bad:
        t = t[good]
        values = {k: v[good] for k, v in values.items()}
    return t, values, Dropped(topic, n_bad, good.shape[0])


def _stream(
    recs: dict, topic: str, group: tuple, convert: Callable[[NDArray], NDArray] | None = None
) -> tuple[tuple[Stream, Dropped], int] | None:
    """``((Stream, Dropped), samples)`` of one field group of a topic, for :func:`pick`; None without it."""
    r = recs[topic]
    if r is None or group[0] not in r[1] or r[0].shape[0] < 2:
        return None
    t, values, dropped = r
    fields, what, _ = group
    v = values[fields] if convert is None else convert(values[fields])
    s = Stream(t, v, f"{topic}.{','.join(fields)} ({what})", None, f"{topic}.timestamp")
    return (s, dropped), t.shape[0]


def ulog_streams(ulog: "ULog", name: str, dropped: dict | None = None) -> dict:
    """The attitude, rate and specific-force streams of a parsed ULog.

    Each quantity's sources are taken in the order of the module docstring;
    a later one is used only when it has more than 1.2 times the samples of
    the earlier one (:func:`auditor.logs.streams.pick`, as for every format).

    Parameters
    ----------
    dropped : dict, optional
        Receives ``{quantity: auditor.logs.sanity.Dropped}``: the samples of
        each chosen topic dropped as physically implausible.

    Raises
    ------
    LogFormatError
        When a quantity has no source.
    """
    recs = {topic: _records(ulog, topic) for topic in READS}
    att = [s for s in [_stream(recs, "vehicle_attitude", _Q, rpy_from_quaternions)] if s]
    rates = [_stream(recs, "vehicle_angular_velocity", _AV), _stream(recs, "vehicle_attitude", _ATT_RATES),
             _stream(recs, "sensor_combined", _SC_GYRO)]  # fmt: skip
    force = [_stream(recs, "vehicle_acceleration", _ACC), _stream(recs, "sensor_combined", _SC_ACC)]
    out = {}
    sources = {"attitude": ("vehicle_attitude",),
               "rates": ("vehicle_angular_velocity", "vehicle_attitude", "sensor_combined"),
               "specific_force": ("vehicle_acceleration", "sensor_combined")}  # fmt: skip
    for q, what, c in (("attitude", "vehicle_attitude", att), ("rates", "body rates", rates),
                       ("specific_force", "specific force", force)):  # fmt: skip
        if not any(c):
            lost = [r[2] for tp in sources[q] if (r := recs[tp]) is not None and r[2].dropped]
            raise LogFormatError(f"{name}: no {what} in the log" + implausible_refusal(lost))
        c = [s for s in c if s]
        out[q], d = pick(c)
        if dropped is not None:
            dropped[q] = d
    return out


def damage_warnings(ulog: "ULog") -> list[str]:
    """pyulog's own notes on damage: what it printed, a cut end, the logger's dropouts."""
    out = list(getattr(ulog, "_auditor_notes", []))
    if getattr(ulog, "file_corruption", False) or getattr(ulog, "_file_corrupt", False):
        out.append(
            "pyulog found corrupt data in the file; records up to and after the damage were kept where it could resync"
        )
    dropouts = getattr(ulog, "dropouts", [])
    if dropouts:
        total = sum(d.duration for d in dropouts)
        out.append(f"the logger dropped data {len(dropouts)} time(s), {total} ms in all")
    return out


def read_ulog_series(path: str | os.PathLike[str], *, rate_hz: float | None = None) -> FlightSeries:
    """The FlightSeries of a ULog (see :func:`auditor.logs.read_flight`)."""
    p = Path(path)
    ulog = open_ulog(p)
    dropped: dict = {}
    streams = ulog_streams(ulog, p.name, dropped)
    warns = damage_warnings(ulog) + implausible_warnings(dropped)
    return assemble_series(
        streams, name=p.name, rate_hz=rate_hz, warnings=warns, implausible=implausible_counts(dropped)
    )
