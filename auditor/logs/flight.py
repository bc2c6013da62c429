"""Any flight log in, one FlightSeries out: the format is sniffed, then its reader runs."""

import os
from pathlib import Path

from auditor.core.errors import LogFormatError
from auditor.core.series import FlightSeries
from auditor.logs.csvio import read_csv
from auditor.logs.dataflash import read_dataflash_series
from auditor.logs.sniff import detect_format
from auditor.logs.tlog_reader import read_tlog_series
from auditor.logs.ulog import read_ulog_series


def read_flight(
    path: str | os.PathLike[str],
    *,
    system: int | None = None,
    component: int | None = None,
    rate_hz: float | None = None,
) -> FlightSeries:
    """Read a flight log into a FlightSeries on a uniform time base.

    Parameters
    ----------
    path : str or Path
        A .tlog, .bin/.BIN, .ulg or .csv file (the content decides, the
        extension only breaks ties).
    system, component : int, optional
        MAVLink system / component to read from a tlog (default: the
        autopilot named by HEARTBEAT). Ignored for other formats.
    rate_hz : float, optional
        Output rate, Hz. Default 50 Hz; a CSV that is already uniform keeps
        its own rate unless one is given.

    Returns
    -------
    FlightSeries
        ``t_s`` (s from the start), ``rpy`` (rad, ZYX, body w.r.t. NED; yaw
        unwrapped), ``omega_body`` (rad/s, body), ``f_body`` (m/s^2, body,
        specific force a - g), with ``sources``, ``warnings``,
        ``native_rate_hz``, ``faithful`` and ``clock``.

    Raises
    ------
    LogFormatError
        When the file is not a log, holds nothing usable, or lacks attitude,
        rates or specific force. The message names the file and the problem.
    """
    p = Path(path)
    fmt = detect_format(p)
    if fmt == "csv":
        try:
            return read_csv(p, rate_hz=rate_hz)
        except UnicodeDecodeError as e:
            raise LogFormatError(f"{p.name}: taken for a flight CSV, but it is not UTF-8 text ({e.reason})") from None
    if fmt == "tlog":
        return read_tlog_series(p, system=system, component=component, rate_hz=rate_hz)
    if fmt == "dataflash":
        return read_dataflash_series(p, rate_hz=rate_hz)
    if fmt == "ulog":
        return read_ulog_series(p, rate_hz=rate_hz)
    raise LogFormatError(f"{p.name}: unknown log format")  # pragma: no cover
