"""Second-order sections along time: scipy.signal's compiled recursion, without importing scipy.signal.

The filters' direct form II transposed cannot be vectorised over samples
(each needs the previous state). scipy runs it in C (the Cython loop
``scipy.signal._sosfilt._sosfilt`` behind ``scipy.signal.sosfilt``), but
importing ``scipy.signal`` costs 0.7-4 s, more than the washout of a short
flight. :func:`sosfilt` therefore loads that one extension module by itself
(about 1 ms after scipy's package init, 0.1 s) and calls it on time-first
data, so this recursion costs a short check neither scipy.signal's import
nor numba's (0.6 s). The loop is private to scipy, so it is checked on a
known input when loaded; should a scipy release move or change it, the
public ``scipy.signal.sosfilt`` is used instead (the same numbers, a slower
start).

In a process that has loaded numba anyway (a long flight's reader or model
did), the same recursion as a numba kernel runs instead
(:mod:`auditor.core._compiled`: no transposed copies, 5-10 % faster on a
one-hour flight's channels). The tests hold both to ``scipy.signal.sosfilt``
bit for bit. Used by the washout (:mod:`cueing`) and the perception model
(:mod:`perception`); the designs that feed it are
:mod:`auditor.core.filter_design`.
"""

import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Callable
from functools import cache
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: scipy's module of the loop, and the loop's name in it.
_MODULE, _LOOP = "scipy.signal._sosfilt", "_sosfilt"

#: ``loop(sos (m, 6), x (k, n), zi (k, m, 2))``: each row of x filtered along time in place, zi left as
#: the final states; every array C-contiguous, float64 and writable.
Loop = Callable[[NDArray, NDArray, NDArray], None]


def _private_loop() -> Loop:
    """scipy's loop, loaded by itself (scipy.signal's package init is what costs the seconds)."""
    mod = sys.modules.get(_MODULE)
    if mod is None:
        import scipy  # its package init only (0.1 s), for its folder

        where = os.path.join(os.path.dirname(scipy.__file__), "signal")
        spec = importlib.machinery.PathFinder.find_spec(_LOOP, [where])
        if spec is None or spec.loader is None:
            raise ImportError(f"no {_MODULE} in this scipy")
        spec.name = _MODULE  # its own name, so a later `import scipy.signal` takes this module from sys.modules
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        sys.modules[_MODULE] = mod
    return getattr(mod, _LOOP)


def _public_loop(sos: NDArray, x: NDArray, zi: NDArray) -> None:
    """The same loop through ``scipy.signal.sosfilt`` (which imports scipy.signal)."""
    from scipy import signal

    y, zf = signal.sosfilt(sos, x, axis=-1, zi=np.moveaxis(zi, 0, 1))
    x[...] = y
    zi[...] = np.moveaxis(zf, 1, 0)


def _works(loop: Loop) -> bool:
    """Whether ``loop`` is the direct form II transposed on a known input (three samples, two sections,
    worked by hand below in the loop's order of operations)."""
    sos = np.array([[0.5, 0.25, -0.125, 1.0, -0.5, 0.25], [1.0, -1.0, 0.5, 1.0, 0.25, -0.125]])
    x = np.array([[1.0, -2.0, 4.0], [3.0, 0.0, 1.0]])
    zi = np.array([[[0.5, -1.0], [2.0, 0.25]], [[0.0, 0.0], [1.0, -1.0]]])
    want_y, want_z = x.copy(), zi.copy()
    for j in range(x.shape[0]):
        for i in range(x.shape[1]):
            v = want_y[j, i]
            for s in range(sos.shape[0]):
                b0, b1, b2, _, a1, a2 = sos[s]
                y = b0 * v + want_z[j, s, 0]
                want_z[j, s, 0] = b1 * v - a1 * y + want_z[j, s, 1]
                want_z[j, s, 1] = b2 * v - a2 * y
                v = y
            want_y[j, i] = v
    try:
        loop(sos, x, zi)
    except Exception:
        return False
    return bool(np.array_equal(x, want_y) and np.array_equal(zi, want_z))


def _kernel() -> Callable[[NDArray, NDArray, NDArray], None] | None:
    """The numba kernel (:mod:`auditor.core._compiled`, on time-first data) where numba is loaded
    already; None elsewhere, where scipy's loop runs. Both give the same bits."""
    if "numba" not in sys.modules:
        return None
    from auditor.core._compiled import sosfilt_rows  # numba is loaded: the kernel's cached code only

    return sosfilt_rows


@cache
def _loop() -> Loop:
    """scipy's private loop if it loads and does what it did (:func:`_works`), else its public path."""
    try:
        private = _private_loop()
    except Exception:
        return _public_loop
    return private if _works(private) else _public_loop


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
    ``scipy.signal.sosfilt(sos, x, axis=0, zi=zi)[0]`` (equal bit for bit:
    scipy's own loop, :func:`_loop`), on time-first data.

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
    sos = np.array(sos, dtype=np.float64, order="C")  # a writable copy: scipy's loop wants one
    if sos.ndim != 2 or sos.shape[1] != 6 or not np.all(sos[:, 3] == 1.0):
        raise ValueError("sos must have shape (m, 6) with a0 = 1")
    x = np.asarray(x, dtype=np.float64)
    shape = x.shape
    n, k, m = shape[0], int(np.prod(shape[1:])), sos.shape[0]
    z = np.zeros((m, 2, k)) if zi is None else np.asarray(zi, dtype=np.float64).reshape(m, 2, k)
    kernel = _kernel()
    if n == 0 or k == 0:  # nothing to filter: the states pass through
        y, z = np.array(x), np.array(z)
    elif kernel is not None:
        y = np.array(x.reshape(n, k), order="C")  # copies, filtered in place
        z = np.array(z, order="C")
        kernel(sos, y, z)
    else:
        rows = np.array(x.reshape(n, k).T, order="C")  # (k, n): the loop runs along each row; a copy
        states = np.moveaxis(z, 2, 0).copy(order="C")  # (k, m, 2), a copy: the caller's zi is kept
        _loop()(sos, rows, states)
        y = np.ascontiguousarray(rows.T)
        z = np.ascontiguousarray(np.moveaxis(states, 0, 2))
    if final:
        return y.reshape(shape), z.reshape((m, 2) + shape[1:])
    return y.reshape(shape)
