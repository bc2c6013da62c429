"""Sets of sample indices, held as sorted arrays of distinct integers.

:func:`unique` and :func:`union` give what ``np.unique`` and ``np.union1d``
give for integer arrays, by one sort and a comparison of neighbours. Recent
numpy (2.4.6 here) hashes the input of a plain ``np.unique`` (no index,
inverse or counts asked) instead of sorting it, and on arrays of many
distinct values that is far slower: on 1.8 million sample indices (ten hours at 50 Hz) about 2 s
against 0.03 s for the sort, on the machine of docs/performance.md. The
scale search takes such unions on every trial of a long flight.
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["union", "unique"]


def unique(x: ArrayLike) -> NDArray:
    """The distinct values of integer array ``x``, ascending (a new 1-D array)."""
    a = np.sort(np.ravel(x))
    if a.size < 2:
        return a
    keep = np.empty(a.size, dtype=bool)
    keep[0] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    return a[keep]


def union(a: ArrayLike, b: ArrayLike) -> NDArray:
    """The distinct values of integer arrays ``a`` and ``b``, ascending (``np.union1d``)."""
    return unique(np.concatenate([np.ravel(a), np.ravel(b)]))
