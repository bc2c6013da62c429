"""Second-order sections along time, compiled: scipy.signal's ``sosfilt`` arithmetic bit for bit.

The filters' direct form II transposed cannot be vectorised over samples
(each needs the previous state), so it is a numba kernel (``cache=True``,
``nogil=True``); its reference is ``scipy.signal.sosfilt``, which the tests
hold it to bit for bit. Importing ``scipy.signal`` costs 1-4 s that a check
would otherwise pay for this one recursion. Used by the washout
(:mod:`cueing`) and the perception model (:mod:`perception`); the designs
that feed it are :mod:`auditor.core.filter_design`.
"""

from typing import Literal, overload

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray


@numba.njit(cache=True, nogil=True)
def _sosfilt_rows(sos: NDArray, x: NDArray, zi: NDArray) -> None:  # pragma: no cover - compiled; tested against scipy
    n, k = x.shape
    m = sos.shape[0]
    for i in range(n):
        for j in range(k):
            xc = x[i, j]
            for s in range(m):
                y = sos[s, 0] * xc + zi[s, 0, j]
                zi[s, 0, j] = sos[s, 1] * xc - sos[s, 4] * y + zi[s, 1, j]
                zi[s, 1, j] = sos[s, 2] * xc - sos[s, 5] * y
                xc = y
            x[i, j] = xc


@overload
def sosfilt(sos: ArrayLike, x: ArrayLike, zi: ArrayLike | None = None, *, final: Literal[False] = False) -> NDArray: ...
@overload
def sosfilt(
    sos: ArrayLike, x: ArrayLike, zi: ArrayLike | None = None, *, final: Literal[True]
) -> tuple[NDArray, NDArray]: ...
@overload
def sosfilt(
    sos: ArrayLike, x: ArrayLike, zi: ArrayLike | None = None, *, final: bool = False
) -> NDArray | tuple[NDArray, NDArray]: ...


def sosfilt(
    sos: ArrayLike, x: ArrayLike, zi: ArrayLike | None = None, *, final: bool = False
) -> NDArray | tuple[NDArray, NDArray]:
    """Second-order sections along axis 0, direct form II transposed.

    The same recursion, in the same order of operations, as
    ``scipy.signal.sosfilt(sos, x, axis=0, zi=zi)[0]`` (equal bit for bit),
    on time-first data without scipy's transposed copy.

    Parameters
    ----------
    sos : ndarray, shape (m, 6)
        Sections ``b0 b1 b2 1 a1 a2`` (``a0`` must be 1).
    x : ndarray, shape (n,) or (n, k)
        Input samples.
    zi : ndarray, shape (m, 2) or (m, 2, k), optional
        Initial section states (zeros: at rest).
    final : bool
        Also return the final section states, shaped as ``zi`` is for this
        ``x`` (scipy's ``zf``): filtering a series in two pieces, the
        second started from the first's final states, is the same
        arithmetic as filtering it whole, bit for bit.

    Returns
    -------
    y : ndarray, same shape as ``x``
    zf : ndarray, shape (m, 2) or (m, 2, k)
        Only with ``final``.
    """
    sos = np.ascontiguousarray(sos, dtype=np.float64)
    if sos.ndim != 2 or sos.shape[1] != 6 or not np.all(sos[:, 3] == 1.0):
        raise ValueError("sos must have shape (m, 6) with a0 = 1")
    x = np.asarray(x, dtype=np.float64)
    shape = x.shape
    y = np.array(x.reshape(shape[0], int(np.prod(shape[1:]))), order="C")  # a copy, filtered in place
    z = np.zeros((sos.shape[0], 2, y.shape[1])) if zi is None else np.array(zi, dtype=np.float64, order="C")
    z = z.reshape(sos.shape[0], 2, y.shape[1])
    _sosfilt_rows(sos, y, z)
    if final:
        return y.reshape(shape), z.reshape((sos.shape[0], 2) + shape[1:])
    return y.reshape(shape)
