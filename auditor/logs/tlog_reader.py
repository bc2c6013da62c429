"""read_flight for MAVLink telemetry logs (.tlog)."""

from pathlib import Path

from auditor.errors import LogFormatError
from auditor.logs.series import FlightSeries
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
        When the file is empty or holds no valid MAVLink frame.
    """
    frames = read_tlog_frames(path)
    if len(frames) == 0:
        raise LogFormatError(
            f"{Path(path).name}: no valid MAVLink frame in {frames.data.shape[0]} bytes "
            "(not a telemetry log, or damaged throughout)"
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
