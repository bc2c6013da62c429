"""The cueing's speed machinery: chunked pointwise work, and compiled recursions.

The washout's per-sample rotations (``R(beta) f`` on a whole flight) are
elementwise; on a long flight their temporaries fall out of cache. Chunks of
a few thousand samples stay in cache, and numpy releases the GIL inside each
operation, so two threads keep two cores busy. The reference of
:func:`rotated` is the plain call on the whole arrays
(:func:`auditor.core.frames.rotate`), which the tests hold it to.

The recursions that cannot be vectorised (each sample needs the previous
state) are numba kernels, ``cache=True`` and ``nogil=True``: the tilt
limiter's clamped steps, their hand-overs to the
linear response and the free-response recurrence (:func:`tilt_drive`,
:func:`tilt_stretch`, :func:`recurrence2`, bit for bit their references in
:mod:`cueing.tilt` and ``scipy.signal.lfilter``). Each is one pass over the
samples, 10-25 ms a call on a one-hour 50 Hz flight; ``prange`` is not
used (not measured to pay back its compile time). The filters' direct form
II transposed, shared with the perception model, is
:func:`auditor.core.sosfilter.sosfilt`.
"""

import os
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numpy.typing import NDArray

from auditor.core.frames import rotate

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


# -- compiled kernels (numba): the tilt limiter's sequential recursions --
#
# Their plain reference: the per-sample loop of the tilt clamp written out in
# Python in tests/test_cueing_tilt.py. numba costs about 0.7 s to import, so it is
# imported here only, by the washout that uses both kernels.


# _tilt_stretch and _first_above are inline="always": _tilt_drive takes their bodies into its own IR
# instead of compiling them as functions of their own (and _first_above once per literal `strict`):
# about 0.4 s less CPU of a first compilation, the same arithmetic bit for bit.
@numba.njit(cache=True, nogil=True, inline="always")
def _tilt_stretch(  # pragma: no cover - compiled
    u: NDArray,
    x: NDArray,
    xd: NDArray,
    ra: NDArray,
    aa: NDArray,
    start: int,
    last: int,
    mn: NDArray,
    hh: float,
    r: float,
    amax: float,
    quiet: int,
) -> int:
    m00, m01, m10, m11, n0, n1 = mn[0], mn[1], mn[2], mn[3], mn[4], mn[5]
    xk, xdk = x[start], xd[start]
    k = start
    uk = u[k]
    calm = 0
    while k < last and calm < quiet:
        k += 1
        u1 = u[k]
        s = uk + u1
        xn = m00 * xk + m01 * xdk + n0 * s
        xdn = m10 * xk + m11 * xdk + n1 * s
        rate_hit = False
        if xdn > r:
            xdn = r
            rate_hit = True
        elif xdn < -r:
            xdn = -r
            rate_hit = True
        if rate_hit:
            xn = xk + hh * (xdk + xdn)  # trapezoid of the clamped rate
        angle_hit = False
        if xn > amax:
            xn = amax
            xdn = 0.0
            angle_hit = True
        elif xn < -amax:
            xn = -amax
            xdn = 0.0
            angle_hit = True
        x[k] = xn
        xd[k] = xdn
        ra[k] = rate_hit
        aa[k] = angle_hit
        calm = 0 if (rate_hit or angle_hit) else calm + 1
        xk, xdk, uk = xn, xdn, u1
    return k - start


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
    mn = np.array([M[0, 0], M[0, 1], M[1, 0], M[1, 1], N[0], N[1]], dtype=np.float64)
    return int(_tilt_stretch(u, x, xd, ra, aa, start, last, mn, 0.5 * h, float(r), float(amax), quiet))


@numba.njit(cache=True, nogil=True)
def _recurrence2(y0: float, y1: float, a1: float, a2: float, out: NDArray) -> None:  # pragma: no cover - compiled
    z0 = -(a1 * y1 + a2 * y0)
    z1 = -(a2 * y1)
    for i in range(out.shape[0]):
        y = z0
        z0 = z1 - y * a1
        z1 = -(y * a2)
        out[i] = y


def recurrence2(y0: float, y1: float, a1: float, a2: float, length: int) -> NDArray:
    """``y[m] = -a1 y[m-1] - a2 y[m-2]`` for ``m = 2 .. length + 1``, from ``y0, y1``.

    The arithmetic of ``scipy.signal.lfilter([1], [1, a1, a2], zeros(length),
    zi=lfiltic([1], [1, a1, a2], y=[y1, y0]))[0]`` (equal bit for bit).

    Returns
    -------
    ndarray, shape (length,)
        ``y[2], ..., y[length + 1]``.
    """
    out = np.empty(max(int(length), 0))
    _recurrence2(float(y0), float(y1), float(a1), float(a2), out)
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _first_above(a: NDArray, v: float, strict: bool) -> int:  # pragma: no cover - compiled
    # np.searchsorted(a, v, "right" if strict else "left"); numba's own takes seconds to compile
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) // 2
        if a[mid] < v or (strict and a[mid] == v):
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, nogil=True)
def _tilt_drive(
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
    mn: NDArray,
    hh: float,
    r: float,
    amax: float,
    quiet: int,
) -> int:  # pragma: no cover - compiled
    window = powers.shape[0]
    steps = 0
    pos = viol_idx[0] - 1
    while True:
        stop = seg_stop[_first_above(seg_start, pos, True) - 1]  # end of pos's segment
        m = _tilt_stretch(ue, x, xd, ra, aa, pos, stop - 1, mn, hh, r, amax, quiet)
        steps += m
        pos += m
        if pos >= stop - 1:
            end = stop  # the segment is done; the next one restarts from rest
        else:
            # the linear continuation x_lin + M^j e0, up to where it would break a limit
            e0, e1 = x[pos] - x_lin[pos], xd[pos] - xd_lin[pos]
            full = min(window, stop - pos)
            bad = -1
            for j in range(1, full):
                cx = x_lin[pos + j] + (powers[j, 0, 0] * e0 + powers[j, 0, 1] * e1)
                cxd = xd_lin[pos + j] + (powers[j, 1, 0] * e0 + powers[j, 1, 1] * e1)
                if abs(cxd) > r or abs(cx) > amax:
                    bad = j
                    break
            length = full if bad < 0 else bad
            for j in range(length):
                x[pos + j] = x_lin[pos + j] + (powers[j, 0, 0] * e0 + powers[j, 0, 1] * e1)
                xd[pos + j] = xd_lin[pos + j] + (powers[j, 1, 0] * e0 + powers[j, 1, 1] * e1)
            if bad >= 0:
                pos = pos + bad - 1
                continue
            end = pos + length  # from here on the error has decayed: x is x_lin
        i = _first_above(viol_idx, end, False)
        if i == viol_idx.size:
            break
        pos = viol_idx[i] - 1
    return steps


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
    mn = np.array([M[0, 0], M[0, 1], M[1, 0], M[1, 1], N[0], N[1]], dtype=np.float64)
    args = (np.ascontiguousarray(viol_idx, dtype=np.int64), np.ascontiguousarray(seg_start, dtype=np.int64))
    stops = np.ascontiguousarray(seg_stop, dtype=np.int64)
    p = np.ascontiguousarray(powers, dtype=np.float64)
    return int(
        _tilt_drive(ue, x, xd, x_lin, xd_lin, ra, aa, *args, stops, p, mn, 0.5 * h, float(r), float(amax), quiet)
    )
