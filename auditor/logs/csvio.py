"""The flight-series CSV of ``auditor export`` (a contract other tools rely on; docs/logs.md).

Columns ``t,roll,pitch,yaw,p,q,r,fx,fy,fz``: time in s from the start,
attitude in rad (ZYX, body w.r.t. NED), body rates in rad/s, specific force
in m/s^2 (body frame), one header line, comma-separated, no index column.
"""

import os
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import LogFormatError
from auditor.core.series import Clock, FlightSeries
from auditor.logs.sanity import (
    Dropped,
    implausible_counts,
    implausible_warnings,
    plausible_records,
    plausible_unwrapped,
)
from auditor.logs.streams import Stream, assemble_series

COLUMNS = ("t", "roll", "pitch", "yaw", "p", "q", "r", "fx", "fy", "fz")

#: Rows formatted per call when writing (a few MB of text at a time).
CSV_ROWS = 16384

MIN_ROWS = 3
"""Fewer rows than this are not a flight (the cueing needs three samples)."""

MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 10_000.0
"""The median time step of a CSV must lie within 1 / MAX_RATE_HZ .. 1 / MIN_RATE_HZ s: outside it, t is not
in seconds (ms, us) or the file is not a flight (a step of 1e-9 s)."""


def write_csv(series: FlightSeries, path: str | os.PathLike[str]) -> Path:
    """Write a FlightSeries in the export format.

    Values are written with 12 significant digits (1e-12 relative; far
    below any sensor's resolution).

    Parameters
    ----------
    series : FlightSeries
        The flight: time (s), attitude (rad), body rates (rad/s) and
        specific force (m/s^2, body frame).
    path : str or Path
        The CSV file to write (overwritten if it exists).

    Returns
    -------
    Path
        The file written.
    """
    p = Path(path)
    table = np.column_stack((series.t_s, series.rpy, series.omega_body, series.f_body))
    row = ",".join(["%.12g"] * len(COLUMNS)) + "\n"
    with open(p, "w", encoding="latin1", newline="") as fh:
        fh.write(",".join(COLUMNS) + "\n")
        # the text of numpy.savetxt(fmt="%.12g"), formatted CSV_ROWS rows per call
        # instead of one Python call per row (4x faster on an hour of flight)
        for lo in range(0, table.shape[0], CSV_ROWS):
            block = table[lo : lo + CSV_ROWS]
            fh.write((row * block.shape[0]) % tuple(block.ravel().tolist()))
    return p


def _read_table(p: Path) -> tuple[list[str], NDArray[np.float64]]:
    """The header (column names) and the rows of a flight CSV, checked for shape.

    Comment lines (``#``) and blank lines before the header are skipped.
    """
    with open(p, encoding="utf-8-sig") as fh:
        header_line = next((ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")), "")
        if not header_line:
            raise LogFormatError(f"{p.name}: empty CSV")
        header = [h.strip() for h in header_line.split(",")]
        dup = sorted({h for h in header if header.count(h) > 1})
        if dup:
            raise LogFormatError(f"{p.name}: CSV has column(s) {', '.join(dup)} more than once")
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise LogFormatError(f"{p.name}: CSV lacks column(s) {', '.join(missing)}; expected {','.join(COLUMNS)}")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "input contained no data": said below, in one line
                table = np.loadtxt(fh, delimiter=",", comments="#", ndmin=2, dtype=np.float64)
        except ValueError as e:
            raise LogFormatError(f"{p.name}: not a numeric CSV ({e})") from None
    if table.size == 0:
        raise LogFormatError(f"{p.name}: CSV has a header but no rows")
    if table.shape[1] != len(header):
        raise LogFormatError(f"{p.name}: expected rows of {len(header)} values, got {table.shape[1]}")
    if table.shape[0] < MIN_ROWS:
        raise LogFormatError(f"{p.name}: CSV holds {table.shape[0]} row(s); at least {MIN_ROWS} are needed")
    return header, table


def _screen(p: Path, table: NDArray[np.float64], header: list[str]) -> tuple[NDArray[np.float64], Dropped]:
    """``table`` without the rows that hold a value no sensor can produce (:mod:`auditor.logs.sanity`).

    A row is dropped whole, for every quantity: roll and pitch beyond
    ``PLAUSIBLE["angle"]``, a yaw (continuous, unwrapped) beyond what the
    rate limit allows over the file's span, rates, specific force, and a
    ``t`` that is not finite.
    """
    i = {h: k for k, h in enumerate(header)}
    t = table[:, i["t"]]
    finite_t = np.isfinite(t)
    span = float(np.ptp(t[finite_t])) if finite_t.any() else 0.0
    good = finite_t & plausible_records(
        [(table[:, [i["roll"], i["pitch"]]], "angle"), (table[:, [i["p"], i["q"], i["r"]]], "rate"),
         (table[:, [i["fx"], i["fy"], i["fz"]]], "force")],
        table.shape[0],
    ) & plausible_unwrapped(table[:, i["yaw"]], span)  # fmt: skip
    n_bad = int(np.count_nonzero(~good))
    if table.shape[0] - n_bad < MIN_ROWS:
        raise LogFormatError(
            f"{p.name}: {n_bad} of {table.shape[0]} CSV row(s) hold values no sensor can produce (not finite, or "
            f"beyond any sensor's range); at least {MIN_ROWS} sound rows are needed"
        )
    return (table[good] if n_bad else table), Dropped("CSV", n_bad, table.shape[0], "row")


def read_csv(path: str | os.PathLike[str], *, rate_hz: float | None = None) -> FlightSeries:
    """Read a CSV in the export format into a FlightSeries.

    Columns are found by name (order free, extra columns ignored; a name
    given twice is refused). A CSV is a table, not a vehicle clock: rows out
    of time order are sorted by ``t`` with a warning, and rows with a
    repeated time are dropped with a warning. Rows holding a value no sensor
    can produce are dropped first, counted (``clock.implausible``) and
    warned of (:func:`_screen`), so the file reads as it would without them
    (a uniform CSV that loses a row is resampled). A CSV on a uniform time base is
    kept as it is unless ``rate_hz`` is given; otherwise it is resampled
    (default 50 Hz), and gaps split it into segments as for any log.

    Parameters
    ----------
    path : str or Path
        A CSV in the export format (:func:`write_csv`'s columns, ``t`` in s).
    rate_hz : float, optional
        Resample to this rate, Hz; default: a uniform file as it is, any
        other at 50 Hz.

    Returns
    -------
    FlightSeries
        On the file's (or the resampled) time base, with ``sources`` naming
        the file's columns.

    Raises
    ------
    LogFormatError
        When a column is missing or duplicated, a value is not a number,
        fewer than :data:`MIN_ROWS` rows remain, or the time step is outside
        :data:`MIN_RATE_HZ` .. :data:`MAX_RATE_HZ` (t not in s).
    """
    p = Path(path)
    header, table = _read_table(p)
    table, dropped = _screen(p, table, header)
    by_q = dict.fromkeys(("attitude", "rates", "specific_force"), dropped)
    col = {h: table[:, i] for i, h in enumerate(header)}
    t = col["t"]
    warns = implausible_warnings(by_q)
    d = np.diff(t)
    if np.any(d < 0):
        order = np.argsort(t, kind="stable")
        warns.append(
            f"{int(np.count_nonzero(d < 0))} row(s) out of time order: rows sorted by t (a CSV carries no clock "
            "to tell late rows from a reset)"
        )
        table = table[order]
        col = {h: table[:, i] for i, h in enumerate(header)}
        t = col["t"]
        d = np.diff(t)
    pos = d[d > 0]
    step = float(np.median(pos)) if pos.size else 0.0
    if not pos.size or not np.isfinite(step) or not MIN_RATE_HZ <= 1 / step <= MAX_RATE_HZ:
        raise LogFormatError(
            f"{p.name}: time step {step:g} s is outside {1 / MAX_RATE_HZ:g} .. {1 / MIN_RATE_HZ:g} s "
            f"({MIN_RATE_HZ:g} Hz to {MAX_RATE_HZ:g} Hz); column t must be in seconds"
        )
    rpy = np.column_stack([col[c] for c in ("roll", "pitch", "yaw")])
    w = np.column_stack([col[c] for c in ("p", "q", "r")])
    f = np.column_stack([col[c] for c in ("fx", "fy", "fz")])
    uniform = np.all(d > 0) and np.ptp(d) <= 1e-6 * np.mean(d)
    if uniform and rate_hz is None:
        # already on one uniform time base: no clock cleaning, so no wraps, boots or gap causes to report
        return FlightSeries(
            t_s=t - t[0], rpy=rpy, omega_body=w, f_body=f, name=p.name, warnings=tuple(warns),
            sources={q: f"CSV columns {c}" for q, c in (("attitude", "roll,pitch,yaw"), ("rates", "p,q,r"),
                                                          ("specific_force", "fx,fy,fz"), ("time", "t"))},
            native_rate_hz={q: float(1 / np.mean(d)) for q in ("attitude", "rates", "specific_force")},
            clock=Clock(field="t", t0_s=float(t[0]), implausible=implausible_counts(by_q)),
        )  # fmt: skip
    streams = {
        "attitude": Stream(t, rpy, "CSV columns roll,pitch,yaw (rad)", clock_field="t"),
        "rates": Stream(t, w, "CSV columns p,q,r (rad/s)", clock_field="t"),
        "specific_force": Stream(t, f, "CSV columns fx,fy,fz (m/s^2)", clock_field="t"),
    }
    return assemble_series(streams, name=p.name, rate_hz=rate_hz, warnings=warns, implausible=implausible_counts(by_q))
