"""The tilt limiter's sequential recursions, compiled (numba): loaded only where they repay numba's import.

:func:`cueing._fast.tilt_drive` and :func:`cueing._fast.tilt_stretch` call these. The washout takes
them for a command that breaks a limit often (:data:`cueing.tilt.COMPILED_FROM_VIOLATIONS`) or in a
process that has loaded numba already. Their references, the same steps in numpy and Python, are
:func:`cueing.tilt.drive_reference` and :func:`cueing.tilt.stretch_reference`, which
tests/test_cueing_tilt.py holds them to bit for bit. ``cache=True`` and ``nogil=True``; ``prange`` is
not used (not measured to pay back its compile time).
"""

import numba
from numpy.typing import NDArray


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
