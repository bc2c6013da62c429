"""Records found by a vectorised walk: overlaps, the greedy choice, coverage.

The tlog and DataFlash readers both find candidate records all at once
(byte offsets ``[start, end)``, sorted by start) and then need the same
three things: which candidates overlap an earlier one, which of
overlapping candidates a walk in file order would keep, and how many
bytes and regions the kept records leave uncovered.
"""

import numpy as np
from numpy.typing import NDArray


def overlaps_earlier(starts: NDArray[np.int64], ends: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Whether each record starts before some earlier record ends.

    Parameters
    ----------
    starts, ends : ndarray of int, shape (n,)
        Byte offsets, ``starts`` sorted ascending.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    if starts.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    prev_end = np.concatenate(([0], np.maximum.accumulate(ends)[:-1]))
    return starts < prev_end


def greedy_records(starts: NDArray[np.integer], ends: NDArray[np.integer]) -> NDArray[np.bool_]:
    """Keep, in file order, each record that starts at or after the end of the last kept one.

    The records kept are the orbit of the first under ``nxt`` (the first
    record starting at or after a record's end); it is found by doubling the
    jump ``nxt`` about log2(n) times, so a file of overlapping chance
    headers costs O(n log n) in numpy, not n Python steps.

    Parameters
    ----------
    starts, ends : ndarray of int, shape (n,)
        Byte offsets, ``starts`` sorted ascending, ``ends > starts``.

    Returns
    -------
    ndarray of bool, shape (n,)
        The records the walk keeps (the first always, when there is one).
    """
    n = starts.shape[0]
    keep = np.zeros(n, dtype=bool)
    if n == 0:
        return keep
    jump = np.append(np.searchsorted(starts, ends, side="left"), n)  # record -> next kept after it; n: none
    orbit = np.zeros(1, dtype=np.int64)  # after k rounds: the first 2**k records of the orbit of 0
    while jump[0] != n:  # jump[0] is the 2**k-th record of the orbit; n: the orbit is complete
        orbit = np.concatenate((orbit, jump[orbit]))
        jump = jump[jump]
    keep[orbit[orbit < n]] = True
    return keep


def coverage(starts: NDArray[np.int64], ends: NDArray[np.int64], size: int) -> tuple[int, int]:
    """Bytes covered by non-overlapping records, and the regions of a file they leave uncovered.

    Parameters
    ----------
    starts, ends : ndarray of int, shape (n,)
        Records' byte offsets, sorted, not overlapping.
    size : int
        The file's size, bytes.

    Returns
    -------
    covered : int
        Bytes inside records.
    regions : int
        Maximal runs of bytes outside every record (before the first,
        between two, after the last; one for a non-empty file without any).
    """
    covered = int(np.sum(ends - starts))
    if starts.shape[0] == 0:
        return covered, int(size > 0)
    between = int(np.count_nonzero(starts[1:] > ends[:-1]))
    return covered, int(starts[0] > 0) + between + int(ends[-1] < size)
