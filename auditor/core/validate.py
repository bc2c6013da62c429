"""Validators that return the validated array (pytransform3d style).

Messages read "expected X, got Y, for `name`", so the caller learns which
variable was wrong without a traceback.
"""

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ShapeError


def check_array(x, name: str, shape: tuple) -> NDArray[np.float64]:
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


def check_times(t, name: str = "t_s") -> NDArray[np.float64]:
    """Return ``t`` as a finite, strictly increasing (n,) float64 array."""
    t = check_array(t, name, (None,))
    if t.shape[0] and np.any(np.diff(t) <= 0):
        raise ShapeError(f"expected strictly increasing times, got a step back or a repeat, for `{name}`")
    return t
