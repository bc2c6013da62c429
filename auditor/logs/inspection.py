"""What a log holds: the result behind ``auditor inspect``."""

import contextlib
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from auditor.core.errors import LogFormatError
from auditor.logs import dataflash, tlog_reader, ulog
from auditor.logs.flight import read_flight
from auditor.logs.mavlink_dialect import layouts
from auditor.logs.sniff import detect_format
from auditor.logs.streams import clean_clock, median_rate_hz
from auditor.logs.tlog import decode as decode_tlog
from auditor.logs.tlog_series import CLOCK_FIELDS, choose_vehicle, vehicles


@dataclass(frozen=True)
class LogInspection:
    """A plain summary of one log (``auditor inspect``; ``to_dict`` for ``--json``).

    Attributes
    ----------
    path, format : str
        File and its format (``tlog``, ``dataflash``, ``ulog``, ``csv``).
    size_bytes : int
        The file's size, bytes.
    duration_s : float
        Span of the flight series (or of the log's clock when no series
        could be built), s.
    vehicles : list of dict
        ``system``, ``component``, ``frames``, ``type``, ``autopilot``,
        ``chosen`` (tlog only).
    messages : list of dict
        ``name``, ``count``, ``rate_hz`` (median, on the vehicle clock where
        the message has one; None from fewer than :data:`MIN_RATE_MESSAGES`
        messages or without usable timestamps), and for tlogs ``system`` /
        ``component``.
    sources : dict
        Quantity -> source chosen (as in FlightSeries.sources).
    native_rate_hz : dict
        Quantity -> rate of its source, Hz.
    faithful : bool or None
        Whether the series supports a faithful audit (None: no series).
    gaps : list of dict
        ``quantity``, ``t_s`` (start, in series time), ``length_s``,
        ``bridged`` (False: too long, the series is split there).
    clock : dict
        ``FlightSeries.clock`` as :meth:`~auditor.core.series.Clock.to_dict`
        gives it: clock field, resets of the vehicle (counted once, not per
        quantity), steps back, duplicates, stale samples, outliers (once per
        clock), gaps, ``gap_list``, the boots and causes of the gaps.
    skipped_bytes, skipped_regions : int
        Bytes outside any valid record, and in how many runs.
    warnings : list of str
        What the reader and the series had to say: damage skipped, sources
        dropped, gaps, one line each.
    error : str or None
        Why no flight series can be built from this log, if it cannot.
    """

    path: str
    format: str
    size_bytes: int
    duration_s: float
    vehicles: list = field(default_factory=list)
    messages: list = field(default_factory=list)
    sources: dict = field(default_factory=dict)
    native_rate_hz: dict = field(default_factory=dict)
    faithful: bool | None = None
    gaps: list = field(default_factory=list)
    clock: dict = field(default_factory=dict)
    skipped_bytes: int = 0
    skipped_regions: int = 0
    warnings: list = field(default_factory=list)
    error: str | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict (``schema`` key ``auditor.inspect/1``)."""
        return {"schema": "auditor.inspect/1", **asdict(self)}

    def format_text(self) -> str:
        """The human-readable report ``auditor inspect`` prints."""
        lines = [f"{Path(self.path).name}: {self.format}, {self.size_bytes} bytes, {self.duration_s:.1f} s"]
        if self.skipped_bytes:
            lines.append(f"skipped: {self.skipped_bytes} bytes in {self.skipped_regions} place(s)")
        lines += self._vehicle_lines() + self._message_lines() + self._source_lines() + self._clock_lines()
        if self.faithful is not None:
            lines.append(f"faithful audit: {'yes' if self.faithful else 'no'}")
        lines += [f"warning: {w}" for w in self.warnings]
        if self.error:
            lines.append(f"error: {self.error}")
        return "\n".join(lines)

    def _vehicle_lines(self) -> list[str]:
        if not self.vehicles:
            return []
        lines = ["vehicles:"]
        for v in self.vehicles:
            mark = "*" if v.get("chosen") else " "
            ident = f"{v['type']} / {v['autopilot']}" if v["type"] else "no HEARTBEAT"
            lines.append(f" {mark} {v['system']:>3}/{v['component']:<3} {v['frames']:>8} frames  {ident}")
        return lines

    def _message_lines(self) -> list[str]:
        lines = ["messages:"]
        width = max([28, *(len(str(m["name"])) for m in self.messages)])
        for m in self.messages:
            who = f"{m['system']:>3}/{m['component']:<3} " if "system" in m else ""
            rate = m.get("rate_hz")
            shown = f"{rate:8.2f} Hz" if rate is not None else "     n/a"
            lines.append(f"   {who}{m['name']:<{width}} {m['count']:>8}  {shown}")
        if any(m.get("rate_hz") is None for m in self.messages):
            lines.append(f"   (n/a: fewer than {MIN_RATE_MESSAGES} messages, or no usable timestamps)")
        return lines

    def _source_lines(self) -> list[str]:
        if not self.sources:
            return []
        lines = ["sources:"]
        for k, v in self.sources.items():
            rate = self.native_rate_hz.get(k)
            lines.append(f"   {k:<15} {v}" + (f"  [{rate:g} Hz]" if rate is not None else ""))
        return lines

    def _clock_lines(self) -> list[str]:
        lines = []
        if self.clock:
            c = self.clock
            lines.append(
                f"clock: {c.get('field', '')}: {c.get('resets', 0)} reset(s), {c.get('steps_back', 0)} step(s) back, "
                f"{c.get('duplicates', 0)} duplicate(s), {c.get('stale', 0)} stale, {c.get('outliers', 0)} outlier(s), "
                f"{len(self.gaps)} gap(s), {len(c.get('gap_list', []))} not bridged"
            )
        for g in self.gaps[:20]:
            how = "bridged" if g.get("bridged", True) else "series split"
            lines.append(f"   gap in {g['quantity']}: {g['length_s']:.3f} s at t = {g['t_s']:.3f} s ({how})")
        if len(self.gaps) > 20:
            lines.append(f"   ... and {len(self.gaps) - 20} more")
        for (t, length), c in zip(self.clock.get("gap_list", []), self.clock.get("gap_causes", [])):
            missing = ", ".join(c.get("quantities") or ["?"])
            why = "a reboot" if c.get("cause") == "reboot" else f"no samples of {missing}"
            lines.append(f"   series split at t = {t:.3f} s for {length:.3f} s: {why}")
        lines += boot_lines(self.clock.get("boots", []))
        return lines


def boot_lines(boots: list) -> list[str]:
    """The boots as ``inspect`` prints them, each with what placed it (empty for a single boot)."""
    if len(boots) < 2:
        return []
    lines = [f"boots: {len(boots)} (each reboot makes the audit not faithful)"]
    for b in boots:
        span = (f"from t = {b['t_start_s']:.3f} s to {b['t_end_s']:.3f} s" if b.get("t_start_s") is not None
                else "no sample in the series")  # fmt: skip
        ev = b.get("evidence") or {}
        signs = []
        for sign in ev.get("signs", []):
            if sign == "lag jump" and ev.get("lag_jump_s") is not None:
                signs.append(f"lag jump {ev['lag_jump_s']:.3g} s")
            elif sign == "step back" and ev.get("step_s") is not None:
                signs.append(f"step back {-ev['step_s']:.3g} s")
            else:
                signs.append(sign)
        if not signs and ev.get("step_s") is not None:
            signs.append(f"vehicle clock step {ev['step_s']:+.3g} s")
        why = f"; signs: {', '.join(signs)}" if signs else ""
        how = {"log start": "the log's start", "receive clock": "placed by the receive clock"}.get(
            b.get("placed_by"), f"placed {b.get('placed_by')} (the pause is unknown)")  # fmt: skip
        lines.append(f"   boot {b['boot']}: {span}, {how}{why}")
    return lines


MIN_RATE_MESSAGES = 10
"""A message's rate is given from this many messages: from three (a STATUSTEXT burst) it
says nothing about the stream."""


def _rate(t: np.ndarray) -> float | None:
    """The median rate of a message on its clock, Hz; None where it means nothing (fewer than
    :data:`MIN_RATE_MESSAGES` messages, constant or unusable timestamps)."""
    if t.shape[0] < MIN_RATE_MESSAGES:
        return None
    try:
        c = clean_clock(t)
    except LogFormatError:  # a clock that steps back throughout has no rate to speak of
        return None
    rate = median_rate_hz(c.t_s[c.keep])
    return round(rate, 3) if rate > 0 else None


def _tlog_inventory(path: str | os.PathLike[str], system: int | None, component: int | None) -> dict:
    frames = tlog_reader.open_tlog(path)
    chosen = None
    with contextlib.suppress(LogFormatError):  # no autopilot to choose: list the vehicles anyway
        chosen = choose_vehicle(frames, system, component)[:2]
    vs = [
        {"system": v.system, "component": v.component, "frames": v.frames, "type": v.mav_type,
         "autopilot": v.autopilot, "chosen": (v.system, v.component) == chosen}
        for v in vehicles(frames)
    ]  # fmt: skip
    key = (frames.sysid.astype(np.int64) << 32) | (frames.compid.astype(np.int64) << 24) | frames.msgid
    u, first, counts = np.unique(key, return_index=True, return_counts=True)
    lay = layouts()
    msgs = []
    for k, _, c in zip(u.tolist(), first.tolist(), counts.tolist()):
        sysid, compid, msgid = k >> 32, (k >> 24) & 0xFF, k & 0xFFFFFF
        sel = key == k
        m = lay[msgid]
        clock = next((f for f in CLOCK_FIELDS if f in m.fieldnames), None)
        if clock:
            cols = decode_tlog(frames, m.name, sel)
            t = cols[clock].astype(np.float64) * (1e-3 if clock == "time_boot_ms" else 1e-6)
        else:
            t = frames.stamp_us[sel].astype(np.float64) * 1e-6
        msgs.append({"system": sysid, "component": compid, "name": m.name, "count": c, "rate_hz": _rate(t)})
    span = float(frames.stamp_us.max() - frames.stamp_us.min()) * 1e-6 if len(frames) else 0.0
    return dict(vehicles=vs, messages=msgs, skipped_bytes=frames.skipped_bytes, skipped_regions=frames.skipped_regions,
                warnings=tlog_reader.damage_warnings(frames), span=span)  # fmt: skip


def _dataflash_inventory(path: str | os.PathLike[str]) -> dict:
    log = dataflash.read_dataflash(path)
    msgs = []
    u, counts = np.unique(log.type, return_counts=True)
    span = 0.0
    for typ, c in zip(u.tolist(), counts.tolist()):
        f = log.formats[typ]
        cols = dataflash.decode(log, f.name)
        t = None
        if "TimeUS" in cols:
            t = cols["TimeUS"].astype(np.float64) * 1e-6
        elif "TimeMS" in cols:
            t = cols["TimeMS"].astype(np.float64) * 1e-3
        if "I" in cols and t is not None:
            for inst in np.unique(cols["I"]).tolist():
                m = cols["I"] == inst
                msgs.append({"name": f"{f.name}[{inst}]", "count": int(m.sum()), "rate_hz": _rate(t[m])})
        else:
            msgs.append({"name": f.name, "count": c, "rate_hz": _rate(t) if t is not None else None})
        if t is not None and t.shape[0] > 1:
            span = max(span, float(np.ptp(t)))
    return dict(vehicles=[], messages=msgs, skipped_bytes=log.skipped_bytes,
                skipped_regions=log.skipped_regions, warnings=dataflash.damage_warnings(log), span=span)  # fmt: skip


def _ulog_inventory(path: str | os.PathLike[str]) -> dict:
    log = ulog.open_ulog(path, None)
    msgs = []
    for d in sorted(log.data_list, key=lambda d: (d.name, d.multi_id)):
        t = d.data["timestamp"].astype(np.float64) * 1e-6
        msgs.append({"name": f"{d.name}[{d.multi_id}]", "count": int(t.shape[0]), "rate_hz": _rate(t)})
    span = float(log.last_timestamp - log.start_timestamp) * 1e-6
    return dict(vehicles=[], messages=msgs, skipped_bytes=0, skipped_regions=0,
                warnings=ulog.damage_warnings(log), span=span)  # fmt: skip


def inspect_log(
    path: str | os.PathLike[str],
    *,
    system: int | None = None,
    component: int | None = None,
    rate_hz: float | None = None,
) -> LogInspection:
    """Summarise a log: vehicles, message counts and rates, sources, damage.

    Parameters
    ----------
    path : str or Path
        A .tlog, .bin/.BIN, .ulg or .csv file (the content decides).
    system, component : int, optional
        As for :func:`auditor.logs.read_flight` (tlog only).
    rate_hz : float, optional
        Rate of the series the sources are checked with (default 50 Hz).

    Returns
    -------
    LogInspection
        ``error`` says why no flight series can be built, when it cannot.

    Raises
    ------
    LogFormatError
        Only when the file holds nothing readable at all (empty, not a log).
    """
    p = Path(path)
    fmt = detect_format(p)
    if fmt == "tlog":
        inv = _tlog_inventory(p, system, component)
    elif fmt == "dataflash":
        inv = _dataflash_inventory(p)
    elif fmt == "ulog":
        inv = _ulog_inventory(p)
    else:
        inv = dict(vehicles=[], messages=[], skipped_bytes=0, skipped_regions=0, warnings=[], span=0.0)
    error, series = None, None
    try:
        series = read_flight(p, system=system, component=component, rate_hz=rate_hz)
    except LogFormatError as e:
        error = str(e)
    warns = list(inv["warnings"])
    if series is None:
        return LogInspection(
            path=str(p), format=fmt, size_bytes=p.stat().st_size, duration_s=inv["span"],
            vehicles=inv["vehicles"], messages=inv["messages"],
            skipped_bytes=inv["skipped_bytes"], skipped_regions=inv["skipped_regions"],
            warnings=warns, error=error,
        )  # fmt: skip
    if fmt == "csv":
        inv["messages"] = [{"name": "rows", "count": len(series), "rate_hz": series.native_rate_hz["attitude"]}]
    gaps = [{"quantity": q, "t_s": t, "length_s": length, "bridged": bridged}
            for q, t, length, bridged in series.clock.quantity_gaps]  # fmt: skip
    warns += [w for w in series.warnings if w not in warns]
    return LogInspection(
        path=str(p), format=fmt, size_bytes=p.stat().st_size,
        duration_s=float(series.t_s[-1]) if len(series) else inv["span"],
        vehicles=inv["vehicles"], messages=inv["messages"], gaps=gaps,
        skipped_bytes=inv["skipped_bytes"], skipped_regions=inv["skipped_regions"],
        warnings=warns, error=error, sources=dict(series.sources), native_rate_hz=dict(series.native_rate_hz),
        faithful=series.faithful, clock=series.clock.to_dict(),
    )  # fmt: skip
