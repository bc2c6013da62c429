"""Runs of True in a boolean mask over samples, and values over each run.

Shared by the cue events (:mod:`cueing.limiters`) and the violation
intervals (:mod:`auditor.audit.limits`); everything is vectorised over the
runs, so a flight with thousands of them costs a few numpy calls.
"""

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def intervals(mask: NDArray, breaks: Sequence[int] | NDArray | None = None) -> NDArray:
    """Runs of True in a boolean mask as ``(start, stop)`` index pairs.

    Parameters
    ----------
    mask : ndarray of bool, shape (n,)
    breaks : array_like of int, optional
        Indices where a run must end and a new one begin even if the mask
        stays True (the first sample after a gap in the data), so no run
        spans one.

    Returns
    -------
    runs : ndarray of int, shape (m, 2)
        ``mask[start:stop]`` is all True, maximal (between breaks).
    """
    mask = np.asarray(mask, dtype=bool)
    m = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    if breaks is not None and len(breaks):
        b = np.asarray(breaks, dtype=np.int64)
        b = b[(b > 0) & (b < mask.shape[0])]
        cut = b[mask[b - 1] & mask[b]]
        if cut.size:
            # a stop and a start at each cut: sorted, they pair up again
            edges = np.sort(np.concatenate([edges, np.repeat(cut, 2)]))
    return edges.reshape(-1, 2)


def run_maxima(a: NDArray, runs: NDArray) -> NDArray:
    """The largest value of ``a[start:stop]`` for each run of :func:`intervals`.

    One ``reduceat`` over the run boundaries: the even slots reduce the
    runs, the odd ones the gaps between them (discarded); a zero appended to
    ``a`` lets the last run end at the end of the data.
    """
    return np.maximum.reduceat(np.append(a, 0.0), runs.ravel())[::2]
