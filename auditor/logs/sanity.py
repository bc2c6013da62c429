"""Samples whose values no sensor can produce: one rule for every format.

A DataFlash or ULog record carries no checksum, so a flipped byte in a float
gives a NaN (a signalling one warns when cast), an infinity or 1e30 deg of
roll, and the record still parses. A tlog frame passes its CRC whatever the
vehicle put in it, and a CSV is any text. Every reader therefore screens each
record (a tlog message, a DataFlash record, a ULog topic sample, a CSV row)
with :func:`plausible_records` before it builds a stream, over every value the
flight reads from that record: when one of them is not finite or beyond
:data:`PLAUSIBLE`, the whole record is dropped, for every quantity it
carries (ATTITUDE's roll and its roll rate go together). What was dropped is
counted per quantity (:func:`implausible_counts`, kept as ``FlightSeries.clock
.implausible``) and said in one warning (:func:`implausible_warnings`). A dropped
record leaves a hole like a lost frame: bridged when short, a gap that makes
the audit not faithful when longer than the bridge limit.
"""

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Largest magnitude a sound sample of each kind of value can have (SI units):
#: attitude angles (rad; yaw may be 0..360 deg, a few turns are allowed for
#: unwrapped logs), body rates (rad/s; gyros saturate near 35), specific force
#: (m/s^2; high-g accelerometers read up to 200 g) and quaternion components.
PLAUSIBLE = {"angle": 8 * np.pi, "rate": 100.0, "force": 2000.0, "quaternion": 1.5}

#: A quaternion (w, x, y, z) whose norm is below this is no rotation (all zeros, say).
MIN_QUATERNION_NORM = 0.5

#: The quantities of a flight series, as a warning names them.
QUANTITY_NAMES = {"attitude": "attitude", "rates": "body rates", "specific_force": "specific force"}

LIMITS_TEXT = (
    f"{PLAUSIBLE['angle'] / np.pi:g} pi rad, {PLAUSIBLE['rate']:g} rad/s, {PLAUSIBLE['force']:g} m/s^2, "
    f"{PLAUSIBLE['quaternion']:g} for a quaternion component"
)


def plausible_rows(values: np.ndarray, kind: str) -> np.ndarray:
    """Which rows of ``values`` (shape (n, k)) are finite and within ``PLAUSIBLE[kind]``."""
    return plausible_records([(values, kind)], np.asarray(values).shape[0])


def plausible_records(columns: Iterable[tuple], n: int) -> NDArray[np.bool_]:
    """Which of ``n`` records hold only values a sensor can produce.

    Parameters
    ----------
    columns : iterable of (values, kind) or (values, kind, scale)
        ``values`` an array of shape (n,) or (n, k), or a list of (n,)
        arrays (the columns of one block); times ``scale`` (default 1) they
        are in SI units (rad, rad/s, m/s^2, or quaternion components).
        ``kind`` is a key of :data:`PLAUSIBLE`. A ``"quaternion"`` block of 4
        columns must also have a norm of at least
        :data:`MIN_QUATERNION_NORM`. Columns are converted one at a time, so
        the temporaries are one column long.
    n : int
        Number of records.

    Returns
    -------
    ndarray of bool, shape (n,)
        True where every value given is finite and within its limit.
    """
    good = np.ones(n, dtype=bool)
    with np.errstate(invalid="ignore", over="ignore"):
        for values, kind, *scale in columns:
            f = float(scale[0]) if scale else 1.0
            if isinstance(values, np.ndarray):
                block = [values] if values.ndim == 1 else [values[:, j] for j in range(values.shape[1])]
            else:
                block = list(values)
            sq = np.zeros(n) if kind == "quaternion" and len(block) == 4 else None
            for col in block:
                x = as_float64(col) * f if f != 1.0 else as_float64(col)
                good &= np.abs(x) <= PLAUSIBLE[kind]  # False for NaN and +-inf
                if sq is not None:
                    sq += x * x
            if sq is not None:
                good &= sq >= MIN_QUATERNION_NORM**2
    return good


def plausible_unwrapped(angle: np.ndarray, span_s: float) -> NDArray[np.bool_]:
    """Which samples of a continuous (unwrapped) angle, rad, over ``span_s`` s, a vehicle can reach.

    An unwrapped yaw grows by whole turns and has no bound of its own; what
    bounds it is the rate: no sample lies further than ``PLAUSIBLE["angle"] +
    PLAUSIBLE["rate"] * span_s`` from the median of the finite samples (which
    a real flight's path passes through, so no sound sample is dropped).
    """
    a = as_float64(angle)
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.isfinite(a)
        if not finite.any():
            return finite
        ref = float(np.median(a[finite]))
        return np.abs(a - ref) <= PLAUSIBLE["angle"] + PLAUSIBLE["rate"] * max(float(span_s), 0.0)


def as_float64(a: np.ndarray) -> np.ndarray:
    """``a`` as float64, without the warning a signalling NaN raises on the cast."""
    with np.errstate(invalid="ignore", over="ignore"):
        return np.asarray(a).astype(np.float64, copy=False)


@dataclass(frozen=True)
class Dropped:
    """Records of one source dropped as physically implausible.

    Attributes
    ----------
    source : str
        The message, record or topic (``"ATTITUDE"``, ``"IMU"``, ``"vehicle_attitude"``, ``"CSV"``).
    dropped, read : int
        Records dropped, and records read from that source.
    what : str
        What one record is called (``"message"``, ``"record"``, ``"row"``).
    """

    source: str
    dropped: int
    read: int
    what: str = "record"


def implausible_counts(dropped: dict[str, Dropped]) -> dict[str, int]:
    """Samples dropped per quantity (every quantity, 0 when none), from ``{quantity: Dropped}``."""
    return {q: (dropped[q].dropped if q in dropped else 0) for q in QUANTITY_NAMES}


def implausible_warnings(dropped: dict[str, Dropped]) -> list[str]:
    """The one warning (empty list when nothing was dropped) for ``{quantity: Dropped}`` of the chosen sources.

    Quantities read from the same source are named together: a dropped
    ATTITUDE message is one sample of attitude and one of body rates.
    """
    by_source: dict[Dropped, list[str]] = {}
    for q in QUANTITY_NAMES:
        d = dropped.get(q)
        if d is not None and d.dropped:
            by_source.setdefault(d, []).append(QUANTITY_NAMES[q])
    if not by_source:
        return []
    parts = [
        f"{_n(d.dropped, 'sample')} of {_and(qs)} ({d.dropped} of {_n(d.read, d.source + ' ' + d.what)})"
        for d, qs in by_source.items()
    ]
    return [
        f"dropped as physically implausible (a value not finite or beyond any sensor's range: {LIMITS_TEXT}): "
        + "; ".join(parts)
    ]


def implausible_refusal(lost: list[Dropped]) -> str:
    """The end of a refusal for a quantity left without a source: which sources lost records to the screening."""
    if not lost:
        return ""
    parts = ", ".join(f"{d.dropped} of {_n(d.read, d.source + ' ' + d.what)}" for d in lost)
    return f" (dropped as physically implausible, a value not finite or beyond any sensor's range: {parts})"


def _n(n: int, thing: str) -> str:
    return f"{n} {thing}" + ("" if n == 1 else "s")


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
