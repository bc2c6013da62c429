"""Flight logs in, one FlightSeries out.

:func:`read_flight` reads a MAVLink telemetry log (.tlog), an ArduPilot
DataFlash log (.bin), a PX4 ULog (.ulg) or a CSV in the ``auditor export``
format, chooses a source for each quantity, cleans the vehicle clock and
resamples onto one uniform time base (50 Hz by default,
:data:`auditor.logs.streams.DEFAULT_RATE_HZ`). :func:`inspect_log` says what
a log holds without building the series. See ``docs/logs.md``.
"""

from auditor.core.series import FlightSeries
from auditor.logs.csvio import read_csv, write_csv
from auditor.logs.flight import read_flight
from auditor.logs.inspection import LogInspection, inspect_log
from auditor.logs.sniff import detect_format
from auditor.logs.streams import DEFAULT_RATE_HZ, MIN_FAITHFUL_RATE_HZ

__all__ = [
    "DEFAULT_RATE_HZ",
    "MIN_FAITHFUL_RATE_HZ",
    "FlightSeries",
    "LogInspection",
    "detect_format",
    "inspect_log",
    "read_csv",
    "read_flight",
    "write_csv",
]
