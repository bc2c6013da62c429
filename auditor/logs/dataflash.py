"""ArduPilot DataFlash logs (.bin): record walk, bulk decode, sources.

A DataFlash log is a sequence of records ``0xA3 0x95 <type> <payload>``
whose lengths and layouts are defined by FMT records (type 128, 89 bytes)
inside the log itself. Old logs (ArduCopter 3.2) carry ``TimeMS`` and a
separate IMU2 message; modern ones ``TimeUS`` and instance fields (``I``)
plus FMTU/UNIT/MULT metadata.

The walk has no checksum to lean on, so a candidate record (the two
header bytes and a defined type) is accepted when it chains: the next
record starts where it ends, or the previous one ends where it starts.
Overlaps between candidates (a chance header in a payload) are settled by
a walk in file order (:func:`auditor.logs.records.greedy_records`), run
only when they occur. Each type's records are then viewed through one
structured dtype built from its FMT format string; scaled formats (``c``, ``C``, ``e``, ``E``, ``L``) are
divided as pymavlink's DFReader divides them, so values match it exactly.

Sources: attitude from ATT (Roll, Pitch, Yaw, deg) then AHR2; body rates
from IMU (GyrX..Z, rad/s, instance 0) then IMU2, GYR; specific force from
IMU (AccX..Z, m/s^2) then IMU2, ACC; time from TimeUS (us) or TimeMS (ms).
"""

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from auditor.core.errors import LogFormatError
from auditor.core.series import FlightSeries
from auditor.logs.records import coverage, greedy_records, overlaps_earlier
from auditor.logs.sanity import (
    Dropped,
    as_float64,
    implausible_counts,
    implausible_refusal,
    implausible_warnings,
    plausible_records,
)
from auditor.logs.sniff import require_regular
from auditor.logs.streams import Stream, assemble_series, pick
from auditor.logs.timebase import UINT32_MS_PERIOD_S

HEAD = (0xA3, 0x95)
FMT_TYPE, FMT_LEN = 0x80, 89

# format char -> (numpy dtype, multiplier as pymavlink's FORMAT_TO_STRUCT has it)
FORMAT_CHARS = {
    "a": ("(32,)<i2", None), "b": ("i1", None), "B": ("u1", None), "g": ("<f2", None),
    "h": ("<i2", None), "H": ("<u2", None), "i": ("<i4", None), "I": ("<u4", None),
    "f": ("<f4", None), "n": ("S4", None), "N": ("S16", None), "Z": ("S64", None),
    "c": ("<i2", 0.01), "C": ("<u2", 0.01), "e": ("<i4", 0.01), "E": ("<u4", 0.01),
    "L": ("<i4", 1.0e-7), "d": ("<f8", None), "M": ("i1", None), "q": ("<i8", None),
    "Q": ("<u8", None),
}  # fmt: skip


@dataclass(frozen=True)
class DataflashFormat:
    """One FMT definition: type id, name, record length, format, columns."""

    type: int
    name: str
    length: int
    format: str
    columns: tuple

    @property
    def dtype(self) -> np.dtype:
        """Packed structured dtype of the payload (after the 3 header bytes)."""
        return np.dtype([(c, FORMAT_CHARS[f][0]) for c, f in zip(self.columns, self.format)])


@dataclass(frozen=True)
class DataflashLog:
    """The accepted records of a DataFlash log, in file order.

    Attributes
    ----------
    name : str
    data : ndarray of uint8, shape (N,)
    formats : dict
        Type id -> DataflashFormat.
    start : ndarray of int64, shape (n,)
        Offset of each record's first header byte.
    type : ndarray of int64, shape (n,)
    skipped_bytes, skipped_regions : int
        Bytes outside accepted records, and in how many runs.
    """

    name: str
    data: NDArray[np.uint8]
    formats: dict
    start: NDArray[np.int64]
    type: NDArray[np.int64]
    skipped_bytes: int = 0
    skipped_regions: int = 0
    warnings: tuple = field(default_factory=tuple)

    def __len__(self) -> int:
        return self.start.shape[0]

    def by_name(self, name: str) -> DataflashFormat | None:
        """The format called ``name``, or None."""
        for f in self.formats.values():
            if f.name == name:
                return f
        return None


def _text(b: bytes) -> str:
    return b.split(b"\0", 1)[0].decode("ascii", "replace")


#: Bytes each format character takes (0 for a character that is not one).
_CHAR_SIZE = np.zeros(256, dtype=np.int64)
for _ch, (_dt, _) in FORMAT_CHARS.items():
    _CHAR_SIZE[ord(_ch)] = np.dtype(_dt).itemsize

#: FMT candidates whose bytes are read at once (89 bytes each).
FMT_CHUNK = 1 << 16

#: FMT records of one type tried in Python after passing the vectorised checks
#: (only duplicate column names can still fail there).
FMT_TRIES_PER_TYPE = 8


def _plausible_fmt(rows: NDArray[np.uint8]) -> NDArray[np.bool_]:
    """Which FMT rows (``(n, 89)`` bytes) define a layout that can be built.

    Vectorised form of the checks :class:`DataflashFormat` makes: every
    format character (up to the first NUL of its 16 bytes) is one of
    :data:`FORMAT_CHARS`, their sizes add up to the record length minus the
    3 header bytes, and the column list (up to its first NUL, empty names
    dropped) has one name per character.
    """
    length = rows[:, 4].astype(np.int64)
    fmt, cols = rows[:, 9:25], rows[:, 25:89]
    in_fmt = np.arange(16) < _first_nul(fmt)[:, None]
    sizes = _CHAR_SIZE[fmt]
    chars_ok = ~np.any(in_fmt & (sizes == 0), axis=1)
    nchar = np.count_nonzero(in_fmt, axis=1)
    size = np.sum(sizes * in_fmt, axis=1)
    in_cols = np.arange(64) < _first_nul(cols)[:, None]
    comma = cols == ord(",")
    starts = ~comma
    starts[:, 1:] &= comma[:, :-1]  # a name starts after a comma (or at the start)
    names = np.count_nonzero(in_cols & starts, axis=1)
    return chars_ok & (size == length - 3) & (names == nchar)


def _first_nul(b: NDArray[np.uint8]) -> NDArray[np.int64]:
    """Index of the first NUL of each row, or the row's width when it has none."""
    z = b == 0
    return np.where(z.any(axis=1), z.argmax(axis=1), b.shape[1])


def _formats(data: NDArray[np.uint8]) -> tuple[dict[int, DataflashFormat], list[str], int]:
    """FMT definitions found anywhere in the file (first valid one per type).

    Returns
    -------
    formats : dict
        Type id -> DataflashFormat (FMT itself always defined).
    bad : list of str
        Names of some of the FMT records that do not parse (at most 64).
    n_bad : int
        How many do not parse.
    """
    n = data.shape[0]
    formats: dict[int, DataflashFormat] = {}
    bad: list[str] = []
    n_bad = 0
    if n >= FMT_LEN:
        c = _pair_starts(data, FMT_TYPE)
        c = c[c <= n - FMT_LEN]
        # cheap necessary conditions first, on two bytes: a record length that
        # holds the header, a first format character that is one (or none)
        first = data[c + 9]
        gate = (data[c + 4] >= 3) & ((_CHAR_SIZE[first] > 0) | (first == 0))
        n_bad += int(np.count_nonzero(~gate))
        for r in c[~gate][:64]:
            bad.append(_text(bytes(data[r + 5 : r + 9])))
        c = c[gate]
        tries = np.zeros(256, dtype=np.int64)
        windows = sliding_window_view(data, FMT_LEN)
        for lo in range(0, c.shape[0], FMT_CHUNK):  # bounded memory, whatever the count
            rows = windows[c[lo : lo + FMT_CHUNK]]
            ok = _plausible_fmt(rows)
            n_bad += int(np.count_nonzero(~ok))
            for r in rows[~ok][: max(0, 64 - len(bad))]:  # names for the warning: a few are enough
                bad.append(_text(bytes(r[5:9])))
            rows = rows[ok]
            new = ~np.isin(rows[:, 3], np.fromiter(formats, dtype=np.int64, count=len(formats)))
            for r in rows[new]:  # at most FMT_TRIES_PER_TYPE per type id: a few hundred in all
                typ, length = int(r[3]), int(r[4])
                if typ in formats or tries[typ] >= FMT_TRIES_PER_TYPE:
                    continue
                tries[typ] += 1
                name, fmt, cols = _text(bytes(r[5:9])), _text(bytes(r[9:25])), _text(bytes(r[25:89]))
                columns = tuple(x for x in cols.split(",") if x) if cols else ()
                try:
                    f = DataflashFormat(typ, name, length, fmt, columns)
                    if f.dtype.itemsize == length - 3:
                        formats[typ] = f
                        continue
                except (ValueError, TypeError):
                    pass
                n_bad += 1
                bad.append(name)
    formats.setdefault(
        FMT_TYPE, DataflashFormat(FMT_TYPE, "FMT", FMT_LEN, "BBnNZ", ("Type", "Length", "Name", "Format", "Columns"))
    )
    return formats, bad, n_bad


def _pair_starts(data: NDArray[np.uint8], typ: int | None = None) -> NDArray:
    """Offsets of every ``A3 95`` header (followed by ``typ`` if given), int32 when the file allows."""
    n = data.shape[0]
    if n < 3:
        return np.zeros(0, np.int64)
    m = (data[:-2] == HEAD[0]) & (data[1:-1] == HEAD[1])
    if typ is not None:
        m &= data[2:] == typ
    return np.flatnonzero(m).astype(np.int32 if n < 2**31 - 512 else np.int64)


def scan_dataflash(data: NDArray[np.uint8], name: str = "") -> DataflashLog:
    """Find every record of a DataFlash log's bytes.

    Parameters
    ----------
    data : ndarray of uint8, shape (N,)
    name : str
        File name, for messages.
    """
    data = np.ascontiguousarray(data, dtype=np.uint8)
    n = data.shape[0]
    formats, bad, n_bad = _formats(data)
    lengths = np.zeros(256, dtype=np.int32)
    for t, f in formats.items():
        lengths[t] = f.length
    cand = _pair_starts(data)
    L = lengths[data[cand + 2]]
    ok = (L > 0) & (cand <= n - L)
    cand, L = cand[ok], L[ok]
    end = cand + L
    is_start = np.zeros(n + 1, dtype=bool)
    is_start[cand] = True
    is_start[n] = True
    is_end = np.zeros(n + 1, dtype=bool)
    is_end[end] = True
    chained = is_start[end] | is_end[cand] | (cand == 0)
    del is_start, is_end
    cand, end = cand[chained].astype(np.int64), end[chained].astype(np.int64)
    if np.any(overlaps_earlier(cand, end)):
        keep = greedy_records(cand, end)
        cand, end = cand[keep], end[keep]
    typ = data[cand + 2].astype(np.int64)
    covered, holes = coverage(cand, end, n)
    warns: tuple[str, ...] = ()
    if n_bad:
        names = sorted({b for b in bad if b and b.isascii() and b.isprintable()})
        shown = ", ".join(names[:10]) + (", ..." if len(names) > 10 or n_bad > len(bad) else "")
        warns = (f"{n_bad} FMT record(s) that do not parse were ignored" + (f" ({shown})" if shown else ""),)
    return DataflashLog(name, data, formats, cand, typ, n - covered, holes, warns)


def decode(log: DataflashLog, name: str) -> dict[str, NDArray]:
    """Every record of one type, as columns.

    Returns
    -------
    columns : dict
        Column name -> values, scaled as pymavlink's DFReader scales them
        (``c``/``C``/``e``/``E`` divided by 100, ``L`` by 1e7, as float64);
        other numbers keep their wire type, strings are NUL-padded bytes.
        Empty dict when the log has no such type.
    """
    f = log.by_name(name)
    if f is None:
        return {}
    starts = log.start[log.type == f.type] + 3
    size = f.length - 3
    raw = sliding_window_view(log.data, size)[starts] if starts.shape[0] else np.zeros((0, size), np.uint8)
    rec = np.ascontiguousarray(raw).view(f.dtype)[:, 0]
    out = {}
    for col, ch in zip(f.columns, f.format):
        v = np.ascontiguousarray(rec[col])
        mult = FORMAT_CHARS[ch][1]
        if mult is not None:
            v = as_float64(v) / (1 / mult)
        out[col] = v
    return out


def read_dataflash(path: str | os.PathLike[str]) -> DataflashLog:
    """Read a .bin file's records.

    Raises
    ------
    LogFormatError
        When the file is empty or holds no DataFlash record.
    """
    p = Path(path)
    with open(p, "rb") as fh:
        require_regular(p, os.fstat(fh.fileno()))
        data = np.fromfile(fh, dtype=np.uint8)
    if data.shape[0] == 0:
        raise LogFormatError(f"{p.name}: empty file")
    log = scan_dataflash(data, p.name)
    if len(log) == 0 or np.all(log.type == FMT_TYPE):
        why = f"; {log.warnings[0]}" if log.warnings else ""
        raise LogFormatError(
            f"{p.name}: no DataFlash data records in {data.shape[0]} bytes (not a .bin log, or damaged throughout{why})"
        )
    return log


def _clock(cols: dict, name: str) -> tuple[NDArray | None, str]:
    if "TimeUS" in cols:
        return cols["TimeUS"].astype(np.float64) * 1e-6, f"{name}.TimeUS"
    if "TimeMS" in cols:
        return cols["TimeMS"].astype(np.float64) * 1e-3, f"{name}.TimeMS"
    return None, ""


def _instance0(cols: dict) -> dict:
    if "I" in cols and cols["I"].shape[0]:
        m = cols["I"] == np.min(cols["I"])
        return {k: v[m] for k, v in cols.items()}
    return cols


#: What the flight reads of each message: field groups, each with its scale to SI, unit and kind of value
#: (:data:`auditor.logs.sanity.PLAUSIBLE`).
_ATT = (("Roll", "Pitch", "Yaw"), np.pi / 180.0, "deg", "angle")
_GYR = (("GyrX", "GyrY", "GyrZ"), 1.0, "rad/s", "rate")
_ACC = (("AccX", "AccY", "AccZ"), 1.0, "m/s^2", "force")
READS = {"ATT": (_ATT,), "AHR2": (_ATT,), "IMU": (_GYR, _ACC), "IMU2": (_GYR, _ACC), "GYR": (_GYR,), "ACC": (_ACC,)}


@dataclass(frozen=True)
class _Records:
    """The sound records of one message (instance 0): clock (s), SI values per field group, what was dropped."""

    name: str
    t: NDArray[np.float64]
    clock: str
    values: dict
    instance: bool
    dropped: Dropped


def _records(log: DataflashLog, name: str) -> _Records | None:
    """Message ``name``'s records, without those holding a value no sensor can produce (None: no such source).

    A record is dropped whole when any value the flight reads from it is
    implausible (:func:`auditor.logs.sanity.plausible_records`): an IMU
    record with a damaged AccX is lost to the body rates too.
    """
    cols = _instance0(decode(log, name))
    groups = [g for g in READS[name] if cols and all(f in cols for f in g[0])]
    if not groups:
        return None
    t, clock = _clock(cols, name)
    if t is None or t.shape[0] < 2:
        return None
    values = {g[0]: np.column_stack([as_float64(cols[f]) for f in g[0]]) * g[1] for g in groups}
    good = plausible_records([(values[g[0]], g[3]) for g in groups], t.shape[0])
    n_bad = int(np.count_nonzero(~good))
    if n_bad:
        t = t[good]
        values = {k: v[good] for k, v in values.items()}
    return _Records(name, t, clock, values, "I" in cols, Dropped(name, n_bad, good.shape[0]))


def _stream(rec: _Records | None, group: tuple) -> tuple[tuple[Stream, Dropped], int] | None:
    """``((Stream, Dropped), samples)`` of one field group of ``rec`` for :func:`pick`, or None."""
    if rec is None or group[0] not in rec.values or rec.t.shape[0] < 2:
        return None
    fields, _, unit, _ = group
    inst = " instance 0" if rec.instance else ""
    wrap = UINT32_MS_PERIOD_S if rec.clock.endswith(".TimeMS") else None  # uint32 ms; TimeUS is uint64
    s = Stream(rec.t, rec.values[fields], f"{rec.name}{inst}.{','.join(fields)} ({unit})", None, rec.clock, wrap)
    return (s, rec.dropped), rec.t.shape[0]


def damage_warnings(log: DataflashLog) -> list[str]:
    """What the walk skipped, in words."""
    out = list(log.warnings)
    if log.skipped_bytes:
        out.append(
            f"skipped {log.skipped_bytes} of {log.data.shape[0]} bytes in {log.skipped_regions} place(s) that hold no "
            f"complete DataFlash record; {len(log)} records were read"
        )
    return out


def dataflash_streams(log: DataflashLog, dropped: dict | None = None) -> dict:
    """The attitude, rate and specific-force streams of a DataFlash log.

    Parameters
    ----------
    log : DataflashLog
    dropped : dict, optional
        Receives ``{quantity: auditor.logs.sanity.Dropped}``: the records of
        each chosen source dropped as physically implausible.

    Raises
    ------
    LogFormatError
        When a quantity has no source.
    """
    recs = {m: _records(log, m) for m in READS}
    att = [s for s in (_stream(recs[m], _ATT) for m in ("ATT", "AHR2")) if s]
    imus = ("IMU", "IMU2")
    rates = [s for s in (_stream(recs[m], _GYR) for m in imus + ("GYR",)) if s]
    force = [s for s in (_stream(recs[m], _ACC) for m in imus + ("ACC",)) if s]
    for q, c, msgs in (("attitude (ATT, AHR2)", att, ("ATT", "AHR2")),
                       ("body rates (IMU, GYR)", rates, imus + ("GYR",)),
                       ("specific force (IMU, ACC)", force, imus + ("ACC",))):  # fmt: skip
        if not c:
            lost = [r.dropped for m in msgs if (r := recs[m]) is not None and r.dropped.dropped]
            raise LogFormatError(f"{log.name}: no {q} in the log" + implausible_refusal(lost))
    out = {}
    for q, c in (("attitude", att), ("rates", rates), ("specific_force", force)):
        out[q], d = pick(c)
        if dropped is not None:
            dropped[q] = d
    return out


def read_dataflash_series(path: str | os.PathLike[str], *, rate_hz: float | None = None) -> FlightSeries:
    """The FlightSeries of a DataFlash log (see :func:`auditor.logs.read_flight`)."""
    log = read_dataflash(path)
    dropped: dict = {}
    streams = dataflash_streams(log, dropped)
    warns = damage_warnings(log) + implausible_warnings(dropped)
    return assemble_series(
        streams, name=log.name, rate_hz=rate_hz, warnings=warns, implausible=implausible_counts(dropped)
    )
