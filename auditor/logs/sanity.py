"""Samples whose values no sensor can produce: the mark of a damaged record.

DataFlash and ULog records carry no checksum, so a flipped byte in a float
gives a NaN (a signalling one warns when cast), an infinity or 1e30 deg of
roll, and the record still parses. Such rows are dropped from a stream and
counted, as the tlog reader drops a frame whose CRC fails.
"""

import numpy as np

#: Largest magnitude a sound sample of each kind of value can have (SI units):
#: attitude angles (rad; yaw may be 0..360 deg, a few turns are allowed for
#: unwrapped logs), body rates (rad/s; gyros saturate near 35), specific force
#: (m/s^2; high-g accelerometers read up to 200 g) and quaternion components.
PLAUSIBLE = {"angle": 8 * np.pi, "rate": 100.0, "force": 2000.0, "quaternion": 1.5}


def plausible_rows(values: np.ndarray, kind: str) -> np.ndarray:
    """Which rows of ``values`` (shape (n, k)) are finite and within ``PLAUSIBLE[kind]``."""
    with np.errstate(invalid="ignore"):
        return np.all(np.isfinite(values) & (np.abs(values) <= PLAUSIBLE[kind]), axis=1)


def as_float64(a: np.ndarray) -> np.ndarray:
    """``a`` as float64, without the warning a signalling NaN raises on the cast."""
    with np.errstate(invalid="ignore", over="ignore"):
        return a.astype(np.float64)
