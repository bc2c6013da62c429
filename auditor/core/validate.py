"""Validators that return the validated array (pytransform3d style).

Messages read "expected X, got Y, for `name`", so the caller learns which
variable was wrong without a traceback.
"""

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.errors import ConfigError, ShapeError


def check_array(x: ArrayLike, name: str, shape: tuple) -> NDArray[np.float64]:
    """Return ``x`` as a finite float64 array of the given shape.

    Parameters
    ----------
    x : array_like
        The value to check.
    name : str
        Variable name used in the error message.
    shape : tuple
        Expected shape; ``None`` entries match any length (e.g. ``(None, 3)``).

    Raises
    ------
    ShapeError
        If the shape does not match or a value is NaN or infinite.
    """
    a = np.asarray(x, dtype=np.float64)
    ok = a.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, a.shape))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"expected an array of shape {want}, got shape {a.shape}, for `{name}`")
    if not np.all(np.isfinite(a)):
        raise ShapeError(f"expected finite values, got NaN or infinity, for `{name}`")
    return a


def frozen(a: NDArray) -> NDArray:
    """Return a read-only view of ``a`` (dataclass fields stay frozen)."""
    v = a.view()
    v.flags.writeable = False
    return v


def check_times(t: ArrayLike, name: str = "t_s") -> NDArray[np.float64]:
    """Return ``t`` as a finite, strictly increasing (n,) float64 array."""
    t = check_array(t, name, (None,))
    if t.shape[0] and np.any(np.diff(t) <= 0):
        raise ShapeError(f"expected strictly increasing times, got a step back or a repeat, for `{name}`")
    return t


def uniform_rate(t_s: NDArray, segment_starts: ArrayLike = (), name: str = "t_s") -> float:
    """The uniform sample rate of ``t_s`` (s) within its segments, Hz.

    ``segment_starts`` are the first samples of the segments after the first
    (after each gap): the steps across a gap are not sample intervals and are
    left out; every other step must be the same (to 1e-6 relative).

    Raises
    ------
    ShapeError
        No segment of 2 or more samples, or uneven steps within the segments.
    """
    dt = np.delete(np.diff(t_s), np.asarray(segment_starts, dtype=np.int64) - 1)
    if dt.size == 0:
        raise ShapeError(f"expected a segment of at least 2 samples, got single samples between gaps, for `{name}`")
    h = float(np.mean(dt))
    if np.max(np.abs(dt - h)) > 1e-6 * h + 1e-9:
        raise ShapeError(f"expected a uniform time base (resample first), got uneven steps, for `{name}`")
    return 1.0 / h


def check_number(
    value: object,
    name: str,
    *,
    minimum: float | None = None,
    strict: bool = False,
    maximum: float | None = None,
    bound: float = 1e12,
    beyond: str = "any sane value",
) -> float:
    """Return ``value`` as a finite float within the given limits.

    The one validator of a configured number (platform and cueing files,
    options): booleans, strings and integers beyond any float are refused.

    Parameters
    ----------
    value : object
        The value read (e.g. from TOML).
    name : str
        The key or option, named in the message (e.g. ``payload.mass``).
    minimum : float, optional
        Smallest allowed value (excluded when ``strict``).
    maximum : float, optional
        Largest allowed value.
    bound : float
        Largest allowed magnitude: a value beyond is a typo or hostile.
    beyond : str
        What a value above ``bound`` is beyond, for the message.

    Raises
    ------
    ConfigError
        Naming ``name``: "`name` must be a finite number, got ...",
        "`name` = v is beyond ...", "`name` must be > m, got v".
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"`{name}` must be a finite number, got {value!r}")
    try:
        f = float(value)
    except OverflowError:  # an integer beyond any float
        f = math.inf
    if not math.isfinite(f):
        raise ConfigError(f"`{name}` must be a finite number, got {value!r}")
    if abs(f) > bound:
        raise ConfigError(f"`{name}` = {f:g} is beyond {beyond} (|value| <= {bound:g})")
    if minimum is not None and (f <= minimum if strict else f < minimum):
        raise ConfigError(f"`{name}` must be {'>' if strict else '>='} {minimum:g}, got {f:g}")
    if maximum is not None and f > maximum:
        raise ConfigError(f"`{name}` must be <= {maximum:g}, got {f:g}")
    return f
