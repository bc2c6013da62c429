"""The optimal cue's feedthrough: the vehicle's specific force above the knot grid's band, passed as it is.

The optimal cue's motion is a spline on knots ``knot_s`` apart (:mod:`auditor.audit.optimal`), which holds
nothing above about ``1 / (2 knot_s)``. Vibration above that band is felt (a flight's perceived specific
force often carries a threshold or more of it) and a washout's high-pass passes it through. So the optimal
cue splits the vehicle's specific force in two, with the whole flight known:

- the part above ``feedthrough_hz`` (a zero-phase split, :func:`split`), which P reproduces as a
  translation of its own: ``R u`` in B, with ``u`` (in P) the part twice integrated, so the specific force
  it adds at every point of P, in P, is the part itself (to the small terms of P's rotation on ``u``);
- the rest, which the window QPs target on their grid.

The split is complementary (the two parts sum to the vehicle's specific force) and zero-phase: an FFT band
mask with a raised-cosine edge from ``feedthrough_hz`` to twice it, falling off again from 0.3 to 0.4 of
the sample rate (:data:`TOP`). Its integrals are the spectral ones of the same band, so the translation's
position, velocity and acceleration are consistent. Each segment's translation is faded in and out over
half a period of ``feedthrough_hz`` at its ends (a quintic smoothstep, its derivatives by the product
rule), so the platform starts and ends each segment at rest where the spline puts it.
"""

import math

import numpy as np
from numpy.typing import NDArray

from auditor.core import frames

__all__ = ["EDGE", "TOP", "in_base", "split", "translation"]

#: The band's edge: the mask rises from 0 at ``feedthrough_hz`` to 1 at this many times it.
EDGE = 2.0
#: The band's top, as fractions of the sample rate: the mask falls from 1 to 0 between them (a raised
#: cosine). Near the log's Nyquist frequency its samples say least about the motion (what lies above it
#: folds down there), and a spline through the samples, as replay resamples them for another frame rate,
#: misplaces it most: passed whole, that part alone took the sample's replay at 60 Hz to 1.08 of the speed
#: limit.
TOP = (0.3, 0.4)


def _mask(freqs: NDArray, lo_hz: float, fs: float) -> NDArray:
    """The band mask on ``freqs`` (Hz): 0 below ``lo_hz``, a raised cosine up to ``EDGE lo_hz``, then 1,
    and down again by a raised cosine between the :data:`TOP` fractions of the sample rate ``fs``."""
    hi = EDGE * lo_hz
    x = np.clip((freqs - lo_hz) / (hi - lo_hz), 0.0, 1.0)
    top = np.clip((freqs - TOP[0] * fs) / ((TOP[1] - TOP[0]) * fs), 0.0, 1.0)
    return (0.5 - 0.5 * np.cos(np.pi * x)) * (0.5 + 0.5 * np.cos(np.pi * top))


def split(x: NDArray, fs: float, lo_hz: float) -> NDArray:
    """The part of ``x`` (n, k), sampled at ``fs`` Hz, above ``lo_hz`` (and below :data:`TOP` of ``fs``),
    twice integrated, once integrated, and as it is: (3, n, k), each the zero-phase band of :func:`_mask`
    (its integrals spectral, so each row is the derivative of the one before).

    The series is mirrored at both ends before the transform (``2 fs / lo_hz`` samples), so the FFT's
    wrap-around joins it to itself smoothly; the Nyquist bin is dropped (its derivative is not real).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if n < 2:
        return np.zeros((3, *x.shape))
    m = min(n - 1, math.ceil(2.0 * fs / lo_hz))
    padded = np.pad(x, ((m, m), (0, 0)), mode="reflect")
    size = padded.shape[0]
    spectrum = np.fft.rfft(padded, axis=0)
    freqs = np.fft.rfftfreq(size, 1.0 / fs)
    w = _mask(freqs, lo_hz, fs)
    if size % 2 == 0:
        w[-1] = 0.0
    jw = 2j * np.pi * freqs
    inv = np.divide(1.0, jw, out=np.zeros_like(jw), where=w > 0)
    out = np.empty((3, n, x.shape[1]))
    for i, factor in enumerate((w * inv * inv, w * inv, w)):
        out[i] = np.fft.irfft(spectrum * factor[:, None], n=size, axis=0)[m : m + n]
    return out


def translation(t: NDArray, f: NDArray, fs: float, lo_hz: float) -> NDArray:
    """One segment's feedthrough in P: ``u`` (m), its rate and its acceleration, (n, 9).

    Parameters
    ----------
    t : ndarray, shape (n,)
        The segment's sample times, s, uniform at ``fs``.
    f : ndarray, shape (n, 3)
        The vehicle's specific force at the cueing reference point, body frame, m/s^2 (scaled).
    fs : float
        Sample rate, Hz.
    lo_hz : float
        The band's lower edge, Hz (> 0).

    Returns
    -------
    ndarray, shape (n, 9)
        ``u``, ``du/dt``, ``d2u/dt2`` (x, y, z each, P coordinates): the band of ``f`` above ``lo_hz``
        (:func:`split`) faded in and out over ``0.5 / lo_hz`` at the segment's ends
        (a quintic smoothstep: the motion starts and ends at rest, with no acceleration). All zero for a segment
        shorter than twice the fade.
    """
    n = t.shape[0]
    fade = 0.5 / lo_hz
    out = np.zeros((n, 9))
    if n < 2 or t[-1] - t[0] < 2.0 * fade:
        return out
    u, ud, udd = split(f, fs, lo_hz)
    s = np.minimum(t - t[0], t[-1] - t)  # distance to the nearer end
    sign = np.where(t - t[0] <= t[-1] - t, 1.0, -1.0)  # ds/dt
    # the quintic smoothstep of the distance: its value, rate and acceleration all vanish at the ends
    x = np.minimum(s / fade, 1.0)
    w = (x**3 * (10.0 - 15.0 * x + 6.0 * x * x))[:, None]
    wd = (30.0 * x * x * (1.0 - x) ** 2 * sign / fade)[:, None]
    wdd = (60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / fade**2)[:, None]
    out[:, 0:3] = w * u
    out[:, 3:6] = w * ud + wd * u
    out[:, 6:9] = w * udd + 2.0 * wd * ud + wdd * u
    return out


def in_base(u: NDArray, rpy: NDArray, rpy_rate: NDArray, rpy_acc: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """The feedthrough ``u`` (n, 9; :func:`translation`) as P's own translation in B, ``R u``, with its
    exact derivatives for P's attitude ``rpy`` (rad, ZYX of P in B) and its derivatives:

    ``d(R u)/dt = R (w x u + u')`` and ``d2(R u)/dt2 = R (a x u + w x (w x u) + 2 w x u' + u'')``, with
    ``w`` and ``a`` P's angular velocity and acceleration in P (the derivative of ``R`` is ``R [w]x``).

    Returns
    -------
    p, v, a : ndarray, shape (n, 3)
        Added to P's position, velocity and acceleration in B (m, m/s, m/s^2).
    """
    trig = frames.euler_trig(rpy)
    w = frames.body_rates_from_euler_rates(trig, rpy_rate)
    alpha = frames.body_accelerations_from_euler(trig, rpy_rate, rpy_acc)
    x, xd, xdd = u[:, 0:3], u[:, 3:6], u[:, 6:9]
    wx = np.cross(w, x)
    vel = wx + xd
    acc = np.cross(alpha, x) + np.cross(w, wx) + 2.0 * np.cross(w, xd) + xdd
    p, v, a = frames.rotate(trig, x, vel, acc)
    return p, v, a
