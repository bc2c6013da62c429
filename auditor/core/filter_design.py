"""The bilinear design of linear filters (the washout's, the perception model's), in numpy alone.

Designing a filter takes microseconds; importing ``scipy.signal``
to do it took 1-4 s of every ``auditor check``. These are scipy.signal's own
steps (``tf2zpk``, ``bilinear_zpk``, ``zpk2sos`` with its default
``"nearest"`` pairing, ``sosfilt_zi``; scipy is BSD-3-Clause), restricted
to what the washout and the perception model design (real coefficients,
proper transfer functions) and written with the same numpy calls in the
same order, so the sections are scipy's, bit for bit:
tests/test_cueing_kernels.py compares the two on the presets' filters at
the usual rates and on random ones, tests/test_perception.py on the
perception sets'. Nothing is cached
on disk: there is nothing to invalidate, and the in-process caches of
:mod:`cueing.filters` keep a warm process from redesigning.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Relative tolerance for a root to count as real, or two as a conjugate pair (scipy's).
_TOL = 100 * np.finfo(float).eps


def tf2zpk(b: ArrayLike, a: ArrayLike) -> tuple[NDArray, NDArray, float]:
    """Zeros, poles and gain of ``b(s) / a(s)`` (coefficients highest power first).

    Leading numerator coefficients at most 1e-14 (after dividing by
    ``a[0]``) are dropped, as scipy does.
    """
    den = np.trim_zeros(np.atleast_1d(np.asarray(a, dtype=float)), "f")
    num = np.atleast_1d(np.asarray(b, dtype=float))
    num, den = num / den[0], den / den[0]
    lead = 0
    while lead < num.size - 1 and abs(num[lead]) <= 1e-14:
        lead += 1
    num = num[lead:]
    k = float(num[0])
    num = num / num[0]
    return np.roots(num), np.roots(den), k


def bilinear_zpk(z: NDArray, p: NDArray, k: float, fs: float) -> tuple[NDArray, NDArray, float]:
    """Tustin map ``s = 2 fs (z - 1) / (z + 1)`` of zeros, poles and gain;
    zeros at infinity go to ``z = -1`` (Nyquist)."""
    degree = p.shape[0] - z.shape[0]
    if degree < 0:
        raise ValueError("improper transfer function: more zeros than poles")
    fs2 = 2.0 * fs
    z_z = (fs2 + z) / (fs2 - z)
    p_z = (fs2 + p) / (fs2 - p)
    z_z = np.concatenate((z_z, -np.ones(degree)))
    k_z = k * np.real(np.prod(fs2 - z) / np.prod(fs2 - p))
    return z_z, p_z, float(k_z)


def _cplxreal(z: NDArray) -> tuple[NDArray, NDArray]:
    """Complex roots (one of each conjugate pair, positive imaginary part)
    and real roots, each sorted as scipy's ``_cplxreal`` sorts them."""
    z = np.atleast_1d(z)
    if z.size == 0:
        return z, z
    z = z[np.lexsort((abs(z.imag), z.real))]
    real = abs(z.imag) <= _TOL * abs(z)
    zr = z[real].real
    if len(zr) == len(z):
        return np.array([]), zr
    z = z[~real]
    zp, zn = z[z.imag > 0], z[z.imag < 0]
    if len(zp) != len(zn):
        raise ValueError("a complex root has no conjugate")
    same_real = np.diff(zp.real) <= _TOL * abs(zp[:-1])
    diffs = np.diff(np.concatenate(([0], same_real, [0])))
    for start, stop in zip(np.nonzero(diffs > 0)[0], np.nonzero(diffs < 0)[0] + 1):
        for chunk in (zp[start:stop], zn[start:stop]):
            chunk[...] = chunk[np.lexsort([abs(chunk.imag)])]
    if any(abs(zp - zn.conj()) > _TOL * abs(zn)):
        raise ValueError("a complex root has no conjugate")
    return (zp + zn.conj()) / 2, zr


def _nearest(fro: NDArray, to: complex | np.number, which: str) -> int:
    """Index in ``fro`` of the root nearest ``to`` ("real", "complex" or "any")."""
    order = np.argsort(np.abs(fro - to))
    if which == "any":
        return int(order[0])
    mask = np.isreal(fro[order])
    if which == "complex":
        mask = ~mask
    return int(order[np.nonzero(mask)[0][0]])


def _section(z: Sequence[Any], p: Sequence[Any]) -> NDArray:
    """One section ``b0 b1 b2 a0 a1 a2`` with unit gain from up to two zeros and poles."""
    sos = np.zeros(6)
    b, a = np.atleast_1d(np.poly(np.asarray(z))), np.atleast_1d(np.poly(np.asarray(p)))
    sos[3 - len(b) : 3] = np.real(b)  # real already: the roots come in conjugate pairs
    sos[6 - len(a) : 6] = np.real(a)
    return sos


def _take(roots: NDArray, i: int) -> tuple[np.inexact, NDArray]:
    return roots[i], np.delete(roots, i)


def _pair(z: NDArray, p: NDArray, si: int, sos: NDArray) -> tuple[NDArray, NDArray]:
    """Section ``si`` from the pole nearest the unit circle and the zeros nearest it."""

    def worst(q: NDArray) -> int:
        return int(np.argmin(np.abs(1 - np.abs(q))))

    p1, p = _take(p, worst(p))
    if np.isreal(p1) and np.isreal(p).sum() == 0:  # the last real pole: a first-order section
        z1, z = _take(z, _nearest(z, p1, "real"))
        sos[si] = _section([z1, 0], [p1, 0])
        return z, p
    if len(p) + 1 == len(z) and not np.isreal(p1) and np.isreal(p).sum() == 1 and np.isreal(z).sum() == 1:
        z1, z = _take(z, _nearest(z, p1, "complex"))  # keep the one real zero for the real pole
        sos[si] = _section([z1, z1.conj()], [p1, p1.conj()])
        return z, p
    if np.isreal(p1):
        real = np.flatnonzero(np.isreal(p))
        p2, p = _take(p, int(real[worst(p[real])]))
    else:
        p2 = p1.conj()
    if len(z) == 0:
        sos[si] = _section([], [p1, p2])
        return z, p
    z1, z = _take(z, _nearest(z, p1, "any"))
    if not np.isreal(z1):
        sos[si] = _section([z1, z1.conj()], [p1, p2])
    elif len(z) > 0:
        z2, z = _take(z, _nearest(z, p1, "real"))
        sos[si] = _section([z1, z2], [p1, p2])
    else:
        sos[si] = _section([z1], [p1, p2])
    return z, p


def zpk2sos(z: NDArray, p: NDArray, k: float) -> NDArray:
    """Second-order sections of a discrete real filter, scipy's "nearest" pairing.

    Poles nearest the unit circle go last, each with the zeros nearest it;
    the gain goes into the first section.

    Returns
    -------
    ndarray, shape (m, 6)
    """
    if len(z) == len(p) == 0:
        return np.array([[k, 0.0, 0.0, 1.0, 0.0, 0.0]])
    p = np.concatenate((p, np.zeros(max(len(z) - len(p), 0))))
    z = np.concatenate((z, np.zeros(max(len(p) - len(z), 0))))
    n_sections = (max(len(p), len(z)) + 1) // 2
    if len(p) % 2 == 1:
        p, z = np.concatenate((p, [0.0])), np.concatenate((z, [0.0]))
    z = np.concatenate(_cplxreal(z))
    p = np.concatenate(_cplxreal(p))
    sos = np.zeros((n_sections, 6))
    for si in range(n_sections - 1, -1, -1):
        z, p = _pair(z, p, si, sos)
    sos[0][:3] *= k
    return sos


def sosfilt_zi(sos: NDArray) -> NDArray:
    """Section states of the steady response to a unit step (scipy's ``sosfilt_zi``).

    Returns
    -------
    ndarray, shape (m, 2)

    Raises
    ------
    numpy.linalg.LinAlgError
        A section has a pole at z = 1 (no steady state).
    """
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s in range(sos.shape[0]):
        b, a = sos[s, :3], sos[s, 3:]
        if a[0] != 1.0:
            b, a = b / a[0], a / a[0]
        i_minus_a = np.eye(2) - np.array([-a[1:], [1.0, 0.0]]).T  # I - companion(a).T
        zi[s] = scale * np.linalg.solve(i_minus_a, b[1:] - a[1:] * b[0])
        scale *= np.sum(sos[s, :3]) / np.sum(sos[s, 3:])
    return zi
