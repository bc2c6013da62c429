"""The cueing's speed machinery: chunked pointwise work, and the recursions that cannot be vectorised.

The washout's per-sample rotations (``R(beta) f`` on a whole flight) are
elementwise; on a long flight their temporaries fall out of cache. Chunks of
a few thousand samples stay in cache, and numpy releases the GIL inside each
operation, so two threads keep two cores busy. The reference of
:func:`rotated` is the plain call on the whole arrays
(:func:`auditor.core.frames.rotate`), which the tests hold it to.

The recursions that cannot be vectorised (each sample needs the previous
state): the tilt limiter's clamped steps and their hand-overs to the linear
response (:func:`tilt_drive`, :func:`tilt_stretch`) are numba kernels in
:mod:`cueing._compiled`, loaded on first use (numba's import and set-up cost
about 0.6 s, more than a short flight's whole washout, whose few clamped
steps :func:`cueing.tilt.limited_lowpass2` runs with their references
instead). The free response's recurrence (:func:`recurrence2`) is one
second-order section with no input (:func:`auditor.core.sosfilter.sosfilt`).
Each is bit for bit its reference in :mod:`cueing.tilt` and
``scipy.signal.lfilter`` (tests/test_cueing_tilt.py).
"""

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

from auditor.core.frames import rotate
from auditor.core.sosfilter import sosfilt

#: Samples per chunk: a few (16384, 3) float64 temporaries (384 KiB each).
CHUNK = 16384


def rotated(rpy: NDArray, v: NDArray, chunk: int = CHUNK) -> NDArray:
    """``R(rpy) v`` per sample (body to reference axes, Eq 2), chunk by chunk.

    Parameters
    ----------
    rpy : ndarray, shape (n, 3)
        ZYX Euler angles, rad.
    v : ndarray, shape (n, 3)
        Vectors in body axes.

    Returns
    -------
    ndarray, shape (n, 3), C-contiguous
        The vectors in reference axes; equal to ``rotate(rpy, v)[0]``.
    """
    n = rpy.shape[0]
    out = np.empty((n, 3))
    slices = [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)]

    def fill(sl: slice) -> None:
        out[sl] = rotate(rpy[sl], v[sl])[0]

    if len(slices) <= 1:
        for sl in slices:
            fill(sl)
        return out
    with ThreadPoolExecutor(min(len(slices), os.cpu_count() or 1)) as pool:
        list(pool.map(fill, slices))
    return out


# -- the tilt limiter's recursions --


def tilt_stretch(
    u: NDArray,
    x: NDArray,
    xd: NDArray,
    ra: NDArray,
    aa: NDArray,
    start: int,
    last: int,
    M: NDArray,
    N: NDArray,
    h: float,
    r: float,
    amax: float,
    quiet: int,
) -> int:
    """The clamped trapezoid steps of the tilt low-pass, in place.

    From the state ``(x[start], xd[start])`` steps
    ``(x, xd)[k] = M (x, xd)[k-1] + N (u[k-1] + u[k])``, clamps the rate to
    ``r`` (re-integrating the angle by the trapezoid of the clamped rate)
    and the angle to ``amax`` (rate zero there), writing samples
    ``start+1 ..`` of ``x``, ``xd`` and the clamp flags ``ra``, ``aa``, until
    ``quiet`` consecutive steps needed no clamp or index ``last`` is written.

    Parameters
    ----------
    u : ndarray, shape (n,)
        Tilt-angle command, rad.
    x, xd : ndarray, shape (n,)
        Angle (rad) and rate (rad/s); written in place.
    ra, aa : ndarray of bool, shape (n,)
        Rate and angle clamp flags; written in place.
    start, last : int
        The state to start from, and the last index the stretch may write.
    M, N : ndarray, shape (2, 2) and (2,)
        The step (:func:`cueing.tilt.trapezoid_matrices`).
    h : float
        Sample interval, s.
    r, amax : float
        Rate (rad/s) and angle (rad) limits, ``inf`` for none.
    quiet : int
        Calm steps after which the stretch ends.

    Returns
    -------
    int
        Samples written.
    """
    from cueing._compiled import _tilt_stretch  # numba (0.6 s): imported on first use

    mn = np.array([M[0, 0], M[0, 1], M[1, 0], M[1, 1], N[0], N[1]], dtype=np.float64)
    return int(_tilt_stretch(u, x, xd, ra, aa, start, last, mn, 0.5 * h, float(r), float(amax), quiet))


def recurrence2(y0: float, y1: float, a1: float, a2: float, length: int) -> NDArray:
    """``y[m] = -a1 y[m-1] - a2 y[m-2]`` for ``m = 2 .. length + 1``, from ``y0, y1``.

    The arithmetic of ``scipy.signal.lfilter([1], [1, a1, a2], zeros(length),
    zi=lfiltic([1], [1, a1, a2], y=[y1, y0]))[0]`` (equal bit for bit).

    Returns
    -------
    ndarray, shape (length,)
        ``y[2], ..., y[length + 1]``.
    """
    # one section 0 0 0 | 1 a1 a2 with no input, started from lfiltic's state for (y1, y0)
    sos = np.array([[0.0, 0.0, 0.0, 1.0, float(a1), float(a2)]])
    zi = np.array([[-(a1 * y1 + a2 * y0), -(a2 * y1)]], dtype=np.float64)
    return sosfilt(sos, np.zeros(max(int(length), 0)), zi)


def tilt_drive(
    ue: NDArray,
    x: NDArray,
    xd: NDArray,
    x_lin: NDArray,
    xd_lin: NDArray,
    ra: NDArray,
    aa: NDArray,
    viol_idx: NDArray,
    seg_start: NDArray,
    seg_stop: NDArray,
    powers: NDArray,
    M: NDArray,
    N: NDArray,
    h: float,
    r: float,
    amax: float,
    quiet: int,
) -> int:
    """The limited stretches of the tilt low-pass and their linear continuations, in place.

    Compiled :func:`cueing.tilt.drive_reference` (same arguments, same
    result, bit for bit): from each sample where the linear response
    ``x_lin, xd_lin`` breaks a limit, the clamped steps
    (:func:`tilt_stretch`), then the linear response plus the free response
    ``powers[j] @ e0`` of the state error ``e0`` they leave, until that
    decays (``len(powers)`` samples) or would break a limit again.

    Returns
    -------
    int
        Samples computed by the clamped steps.
    """
    from cueing._compiled import _tilt_drive  # numba (0.6 s): imported on first use (cueing.tilt._driver)

    mn = np.array([M[0, 0], M[0, 1], M[1, 0], M[1, 1], N[0], N[1]], dtype=np.float64)
    args = (np.ascontiguousarray(viol_idx, dtype=np.int64), np.ascontiguousarray(seg_start, dtype=np.int64))
    stops = np.ascontiguousarray(seg_stop, dtype=np.int64)
    p = np.ascontiguousarray(powers, dtype=np.float64)
    return int(
        _tilt_drive(ue, x, xd, x_lin, xd_lin, ra, aa, *args, stops, p, mn, 0.5 * h, float(r), float(amax), quiet)
    )
