"""read_flight for MAVLink telemetry logs (.tlog)."""

import os

from auditor.core.errors import LogFormatError
from auditor.core.memory import release_freed
from auditor.core.series import FlightSeries
from auditor.logs.sanity import implausible_counts, implausible_warnings
from auditor.logs.streams import assemble_series
from auditor.logs.tlog import ScanStats, TlogFrames, read_tlog_columns, read_tlog_frames
from auditor.logs.tlog_series import FIELDS, choose_source, source_streams


def damage_warnings(frames: TlogFrames | ScanStats) -> list[str]:
    """What the walk skipped, in words (empty for a clean log)."""
    out = []
    if frames.skipped_bytes:
        out.append(
            f"skipped {frames.skipped_bytes} of {frames.size} bytes in {frames.skipped_regions} place(s) "
            f"that hold no valid MAVLink record ({frames.bad_crc} frame(s) failed their CRC); "
            f"{len(frames)} valid frames were read"
        )
    if frames.unchecked_candidates:
        out.append(
            f"{frames.unchecked_candidates} chance frame start(s) were not CRC-checked: their bytes are too dense "
            "with 0xFD/0xFE markers to be telemetry (counted in the skipped bytes)"
        )
    if frames.unknown_frames:
        ids = ", ".join(f"{k} (x{v})" for k, v in sorted(frames.unknown_ids.items()))
        out.append(
            f"{frames.unknown_frames} frame(s) with ids pymavlink's dialect does not define were not decoded: {ids}"
        )
    return out


def open_tlog(path: str | os.PathLike[str]) -> TlogFrames:
    """Read a tlog's frames; fail when there are none (:func:`check_walk`)."""
    frames = read_tlog_frames(path)
    check_walk(frames)
    return frames


def check_walk(frames: TlogFrames | ScanStats) -> None:
    """Fail unless a walk over a tlog found a log.

    Raises
    ------
    LogFormatError
        When the file holds no valid MAVLink frame, or only isolated ones:
        CRC-valid frames of which none is chained to another record (or to
        the file's start or end) are chance matches, about one per 65536
        candidate bytes of random data, not a log.
    """
    size = frames.size
    dense = (
        f"; {frames.unchecked_candidates} chance frame start(s) in runs of 0xFD/0xFE bytes were not checked"
        if frames.unchecked_candidates
        else ""
    )
    if len(frames) == 0:
        raise LogFormatError(
            f"{frames.name}: no valid MAVLink frame in {size} bytes (not a telemetry log, or damaged throughout{dense})"
        )
    if frames.chained == 0:
        raise LogFormatError(
            f"{frames.name}: holds no MAVLink telemetry log: {len(frames)} CRC-valid frame(s) in {size} bytes, "
            f"none of them chained to another record (chance matches in random or damaged data{dense})"
        )


def read_tlog_series(
    path: str | os.PathLike[str],
    *,
    system: int | None = None,
    component: int | None = None,
    rate_hz: float | None = None,
) -> FlightSeries:
    """The FlightSeries of one vehicle of a tlog (see :func:`auditor.logs.read_flight`).

    Only the columns the flight reads are decoded (:data:`FIELDS`), and a
    large file is read in windows (:func:`~auditor.logs.tlog.read_tlog_columns`).
    """
    stats, cols = read_tlog_columns(path, FIELDS)
    release_freed()  # the windows' parts and temporaries: holes the series' arrays could not use
    check_walk(stats)
    sysid, compid, why = choose_source(stats, cols, system, component)
    dropped: dict = {}
    streams = source_streams(cols, stats.name, sysid, compid, dropped)
    del cols
    release_freed()
    series = assemble_series(
        streams,
        name=stats.name,
        rate_hz=rate_hz,
        warnings=damage_warnings(stats) + implausible_warnings(dropped),
        extra_sources={"vehicle": f"system {sysid} component {compid} ({why})"},
        implausible=implausible_counts(dropped),
    )
    return series
