"""read_flight for MAVLink telemetry logs (.tlog)."""

from pathlib import Path

from auditor.core.errors import LogFormatError
from auditor.core.series import FlightSeries
from auditor.logs.streams import assemble_series
from auditor.logs.tlog import TlogFrames, read_tlog_frames
from auditor.logs.tlog_series import choose_vehicle, tlog_streams


def damage_warnings(frames: TlogFrames) -> list[str]:
    """What the walk skipped, in words (empty for a clean log)."""
    out = []
    if frames.skipped_bytes:
        out.append(
            f"skipped {frames.skipped_bytes} of {frames.data.shape[0]} bytes in {frames.skipped_regions} place(s) "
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


def open_tlog(path) -> TlogFrames:
    """Read a tlog's frames; fail when there are none.

    Raises
    ------
    LogFormatError
        When the file is empty, holds no valid MAVLink frame, or only
        isolated ones: CRC-valid frames of which none is chained to another
        record (or to the file's start or end) are chance matches, about one
        per 65536 candidate bytes of random data, not a log.
    """
    frames = read_tlog_frames(path)
    size = frames.data.shape[0]
    dense = (
        f"; {frames.unchecked_candidates} chance frame start(s) in runs of 0xFD/0xFE bytes were not checked"
        if frames.unchecked_candidates
        else ""
    )
    if len(frames) == 0:
        raise LogFormatError(
            f"{Path(path).name}: no valid MAVLink frame in {size} bytes (not a telemetry log, or damaged throughout"
            f"{dense})"
        )
    if frames.chained == 0:
        raise LogFormatError(
            f"{Path(path).name}: holds no MAVLink telemetry log: {len(frames)} CRC-valid frame(s) in {size} bytes, "
            f"none of them chained to another record (chance matches in random or damaged data{dense})"
        )
    return frames


def read_tlog_series(path, *, system=None, component=None, rate_hz=None) -> FlightSeries:
    """The FlightSeries of one vehicle of a tlog (see :func:`auditor.logs.read_flight`)."""
    frames = open_tlog(path)
    sysid, compid, why = choose_vehicle(frames, system, component)
    streams = tlog_streams(frames, sysid, compid)
    warns = damage_warnings(frames)
    return assemble_series(
        streams,
        name=frames.name,
        rate_hz=rate_hz,
        warnings=warns,
        extra_sources={"vehicle": f"system {sysid} component {compid} ({why})"},
    )
