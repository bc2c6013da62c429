"""Tilt coordination's low-pass with tilt-rate and tilt-angle limits.

This is the one sequential piece of the washout (STYLE.md A.3): a
second-order low-pass whose *rate state* is clamped to the tilt-rate limit,

    theta'' = w^2 (u - theta) - 2 z w theta',   |theta'| <= r,

discretised with the trapezoidal rule (the bilinear transform of the
linear filter, so with the limits inactive it equals
``filters.lowpass2(...).sos(fs)`` run by ``sosfilt``). Clamping the rate
inside the filter, rather than rate-limiting its output afterwards, keeps
the rate continuous when the limiter lets go, so the demand's acceleration
has finite steps instead of impulses.

The loop runs only where a limit is active. Elsewhere the answer is the
vectorised linear response plus the free response of the state error left
by the last limited stretch (linear superposition), which decays to round-off
within a few time constants; the loop is re-entered only where that
continuation would break a limit. :func:`limited_lowpass2` reports how many
samples went through the loop (``loop_steps``) so the benchmark can
measure it. The loop runs compiled (:mod:`cueing._fast`) where it is long
enough to repay loading numba (:data:`COMPILED_FROM_VIOLATIONS`), or numba
is loaded already; otherwise its plain reference, the same steps in Python
(:func:`drive_reference`, :func:`stretch_reference`), runs instead. The two
agree bit for bit (tests/test_cueing_tilt.py), as the free response's
recurrence does with ``scipy.signal.lfilter``.
"""

import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from auditor.core.sosfilter import sosfilt
from cueing import _fast, filters
from cueing.carry import Carry
from cueing.layout import Layout

#: Consecutive unlimited steps after which the loop hands back to numpy.
_QUIET_STEPS = 16

#: A command whose linear response breaks a limit at this many samples or more is driven by the
#: compiled loop even in a process that has not loaded numba. Loading it costs about 0.6 s; the plain
#: reference about 1 us more per clamped step (3-7 ms a call on the 2-minute sample, whose
#: commands break a limit at a few hundred samples; 50 ms on a tilt-heavy 10-minute flight).
COMPILED_FROM_VIOLATIONS = 4096


@dataclass(frozen=True)
class _TiltState:
    """The limiter's state after a piece of a command (:func:`limited_lowpass2`'s ``carry``):
    the last command, the clamped and the linear angle and rate there, and
    the linear filters' section states."""

    u: float
    x: float
    xd: float
    x_lin: float
    xd_lin: float
    zx: NDArray
    zxd: NDArray


@dataclass(frozen=True)
class LimitedLowpass:
    """Output of :func:`limited_lowpass2` for one axis.

    Attributes
    ----------
    angle, rate, acc : ndarray, shape (n,)
        Tilt angle (rad), its rate (rad/s) and acceleration (rad/s^2).
    rate_demanded : ndarray, shape (n,)
        The rate the unlimited low-pass would have had, rad/s (the peak a
        tilt-rate event reports).
    rate_active, angle_active : ndarray of bool, shape (n,)
        Samples at which the tilt-rate or tilt-angle clamp acted.
    loop_steps : int
        Samples computed by the sequential loop.
    """

    angle: NDArray[np.float64]
    rate: NDArray[np.float64]
    acc: NDArray[np.float64]
    rate_demanded: NDArray[np.float64]
    rate_active: NDArray[np.bool_]
    angle_active: NDArray[np.bool_]
    loop_steps: int


def trapezoid_matrices(fs: float, omega: float, damping: float) -> tuple[NDArray, NDArray]:
    """Trapezoidal-rule step of the second-order low-pass.

    ``x[k+1] = M x[k] + N (u[k] + u[k+1])`` with ``x = (theta, theta')``;
    identical to the bilinear transform of ``w^2 / (s^2 + 2 z w s + w^2)``.

    Returns
    -------
    M : ndarray, shape (2, 2)
    N : ndarray, shape (2,)
    """
    h = 1.0 / fs
    A = np.array([[0.0, 1.0], [-omega * omega, -2.0 * damping * omega]])
    B = np.array([0.0, omega * omega])
    inv = np.linalg.inv(np.eye(2) - 0.5 * h * A)
    return inv @ (np.eye(2) + 0.5 * h * A), inv @ (0.5 * h * B)


def _free_response(M: NDArray, e0: NDArray, length: int) -> NDArray:
    """``M^m e0`` for ``m = 0..length-1``, shape (length, 2), vectorised.

    Each state component of ``e[m+1] = M e[m]`` obeys the scalar recurrence
    of M's characteristic polynomial (Cayley-Hamilton), which ``lfilter``
    runs from the two first values (:func:`cueing._fast.recurrence2`, the
    arithmetic of ``lfilter`` started by ``lfiltic``).
    """
    out = np.empty((length, 2))
    out[0] = e0
    if length == 1:
        return out
    out[1] = M @ e0
    if length > 2:
        a1, a2 = -np.trace(M), np.linalg.det(M)
        for c in range(2):
            out[2:, c] = _fast.recurrence2(out[0, c], out[1, c], a1, a2, length - 2)
    return out


def stretch_reference(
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
    """:func:`cueing._fast.tilt_stretch` as plain Python: the reference the
    compiled loop is held to (bit for bit) and the benchmark's "before".

    Same arguments and result; writes ``x``, ``xd``, ``ra``, ``aa`` in place.
    """
    m00, m01, m10, m11 = float(M[0, 0]), float(M[0, 1]), float(M[1, 0]), float(M[1, 1])
    n0, n1 = float(N[0]), float(N[1])
    hh = 0.5 * h
    xk, xdk = float(x[start]), float(xd[start])
    k = start
    uk = float(u[k])
    calm = 0
    while k < last and calm < quiet:
        k += 1
        u1 = float(u[k])
        s = uk + u1
        xn = m00 * xk + m01 * xdk + n0 * s
        xdn = m10 * xk + m11 * xdk + n1 * s
        rate_hit = angle_hit = False
        if xdn > r:
            xdn, rate_hit = r, True
        elif xdn < -r:
            xdn, rate_hit = -r, True
        if rate_hit:
            xn = xk + hh * (xdk + xdn)  # trapezoid of the clamped rate
        if xn > amax:
            xn, xdn, angle_hit = amax, 0.0, True
        elif xn < -amax:
            xn, xdn, angle_hit = -amax, 0.0, True
        x[k], xd[k], ra[k], aa[k] = xn, xdn, rate_hit, angle_hit
        calm = 0 if (rate_hit or angle_hit) else calm + 1
        xk, xdk, uk = xn, xdn, u1
    return k - start


def drive_reference(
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
    rate_limit: float,
    angle_limit: float,
    quiet: int,
) -> int:
    """:func:`cueing._fast.tilt_drive` in numpy and Python: the reference the
    compiled driver is held to (bit for bit) and the benchmark's "before".

    From the first violation of the linear response, runs the clamped
    steps (:func:`stretch_reference`), then continues linearly from the
    state they leave (``x_lin + M^j e0``) until that error has decayed or
    the continuation would break a limit; repeats from the next violation.
    Writes ``x``, ``xd``, ``ra``, ``aa`` in place; returns the clamped steps.
    """
    window = powers.shape[0]
    loop_steps = 0
    pos = int(viol_idx[0]) - 1  # last state the loop may start from (a segment's rest state at the earliest)
    while True:
        stop = int(seg_stop[np.searchsorted(seg_start, pos, "right") - 1])  # end of pos's segment
        m = stretch_reference(ue, x, xd, ra, aa, pos, stop - 1, M, N, h, rate_limit, angle_limit, quiet)
        loop_steps += m
        pos += m
        if pos >= stop - 1:
            end = stop  # the segment is done; the next one restarts from rest
        else:
            # linear continuation from the loop's state: x_lin + M^m e0,
            # checked over a short stretch first (re-entry is usually soon)
            e0 = np.array([x[pos] - x_lin[pos], xd[pos] - xd_lin[pos]])
            full = min(window, stop - pos)
            for length in (min(64, full), full):
                free = powers[:length, :, 0] * e0[0] + powers[:length, :, 1] * e0[1]
                cx = x_lin[pos : pos + length] + free[:, 0]
                cxd = xd_lin[pos : pos + length] + free[:, 1]
                bad = np.flatnonzero((np.abs(cxd[1:]) > rate_limit) | (np.abs(cx[1:]) > angle_limit))
                if bad.size:
                    break
            if bad.size:
                k = int(bad[0]) + 1  # samples pos..pos+k-1 are linear
                x[pos : pos + k] = cx[:k]
                xd[pos : pos + k] = cxd[:k]
                pos = pos + k - 1
                continue
            x[pos : pos + length] = cx
            xd[pos : pos + length] = cxd
            end = pos + length  # from here on the error has decayed: x is x_lin
        i = int(np.searchsorted(viol_idx, end))
        if i == viol_idx.size:
            break
        pos = int(viol_idx[i]) - 1
    return loop_steps


def _driver(violations: int) -> Callable[..., int]:
    """The compiled driver for a command that breaks a limit at ``violations`` samples, if it repays
    loading numba or numba is loaded already; else the reference (the same result, bit for bit)."""
    if violations >= COMPILED_FROM_VIOLATIONS or "numba" in sys.modules:
        return _fast.tilt_drive
    return drive_reference


@lru_cache(maxsize=64)
def _rate_of(lp: filters.ContinuousFilter) -> filters.ContinuousFilter:
    """``s * lp``: the rate output of the low-pass (cached, as the designs are)."""
    return filters.ContinuousFilter(tuple(np.polymul(lp.b, [1.0, 0.0])), lp.a)


def limited_lowpass2(
    u: NDArray,
    fs: float,
    cutoff_hz: float,
    damping: float,
    rate_limit: float,
    angle_limit: float,
    layout: Layout | None = None,
    carry: Carry | None = None,
    key: str = "tilt",
) -> LimitedLowpass:
    """Second-order low-pass with clamped rate and angle, from rest.

    Parameters
    ----------
    u : ndarray, shape (n,)
        Tilt-angle command, rad. The filter starts at rest (angle and rate
        zero, as if ``u`` were zero before the first sample), so the platform
        starts level and tilts into a sustained cue at the rate limit.
    fs : float
        Sample rate, Hz.
    cutoff_hz, damping : float
        Natural frequency (Hz) and damping ratio of the low-pass.
    rate_limit : float
        Tilt-rate limit, rad/s (``inf`` for none).
    angle_limit : float
        Hard tilt-angle clamp, rad (``inf`` for none); a backstop behind the
        smooth command limiter, active only if the filter overshoots.
    layout : cueing.layout.Layout, optional
        The flight's segments: the filter restarts from rest at the first
        sample of each, as if it were a flight of its own (one pass over
        every sample; the linear parts of all segments are filtered at once).
    carry : cueing.carry.Carry, optional
        ``u`` continues a command this limiter has run before: start from
        the state kept in ``carry.states[key]`` (from rest if there is
        none) and keep this call's final state there. The linear response
        is carried exactly; where the previous piece ended off it (clamped,
        or not yet back on it), the clamped loop restarts from the carried
        state, which agrees with the whole command's hand-over to the
        linear response to round-off.
    key : str
        This limiter's name in ``carry.states``.

    Returns
    -------
    LimitedLowpass

    Notes
    -----
    With both limits inactive the result equals ``sosfilt`` of the
    bilinear low-pass to round-off, and ``angle``, ``rate`` and ``acc``
    satisfy the trapezoidal rule exactly. While the rate is clamped the
    acceleration is zero; while the angle clamp acts, rate and acceleration
    are zero.
    """
    u = np.asarray(u, dtype=float)
    n = u.shape[0]
    w = 2.0 * np.pi * cutoff_hz
    h = 1.0 / fs
    lp = filters.lowpass2(cutoff_hz, damping)
    state = None if carry is None else carry.states.get(key)
    # Each segment gets an extra sample in front of it: its rest state
    # before its first sample (u = 0 there), or the carried last sample of
    # the piece before. ``rows`` are the real samples.
    if layout is None or layout.single:
        rows = slice(1, None)
        ue = np.concatenate([[0.0 if state is None else state.u], u])
        ext = None
        seg_start, seg_stop = np.zeros(1, dtype=np.int64), np.array([n + 1])
    else:
        if carry is not None:
            raise ValueError("the tilt state is carried within one segment only")
        shift = np.arange(layout.count)
        rows = np.arange(n) + layout.seg_id + 1
        ue = np.zeros(n + layout.count)
        ue[rows] = u
        seg_start, seg_stop = layout.starts + shift, layout.stops + shift + 1
        ext = Layout(np.stack([seg_start, seg_stop], axis=1), n + layout.count)
    zx = zxd = None
    if carry is None:
        x = filters.apply(lp.sos(fs), ue, steady=False, layout=ext)
        xd = filters.apply(_rate_of(lp).sos(fs), ue, steady=False, layout=ext)
    elif state is None:  # a first piece: from rest, keeping the linear filters' final states
        x, zx = sosfilt(lp.sos(fs), ue, final=True)
        xd, zxd = sosfilt(_rate_of(lp).sos(fs), ue, final=True)
    else:
        # the linear response continues from the carried filter states; its
        # first sample is the piece before's last, whose true state is
        # carried too
        x, xd = np.empty(n + 1), np.empty(n + 1)
        x[1:], zx = sosfilt(lp.sos(fs), u, state.zx, final=True)
        xd[1:], zxd = sosfilt(_rate_of(lp).sos(fs), u, state.zxd, final=True)
        x[0], xd[0] = state.x_lin, state.xd_lin
    ne = ue.shape[0]
    ra = np.zeros(ne, dtype=bool)
    aa = np.zeros(ne, dtype=bool)
    x_lin, xd_lin = x.copy(), xd.copy()
    viol = (np.abs(xd) > rate_limit) | (np.abs(x) > angle_limit)
    if state is not None:
        viol[0] = False  # the piece before's sample, done there
        x[0], xd[0] = state.x, state.xd
        if n and (state.x != state.x_lin or state.xd != state.xd_lin):
            viol[1] = True  # off the linear response: the loop goes on from the carried state
    viol_idx = np.flatnonzero(viol)
    loop_steps = 0
    if viol_idx.size:
        M, N = trapezoid_matrices(fs, w, damping)
        rho = float(np.max(np.abs(np.linalg.eigvals(M))))
        longest = int(np.max(seg_stop - seg_start))
        window = int(np.ceil(2.0 * np.log(1e-18) / np.log(rho))) + 8 if rho < 1.0 else longest
        window = min(window, longest)
        # powers[m] = M^m, from the free responses of the two unit states
        powers = np.stack([_free_response(M, np.eye(2)[j], window) for j in range(2)], axis=2)
        loop_steps = _driver(viol_idx.size)(
            ue,
            x,
            xd,
            x_lin,
            xd_lin,
            ra,
            aa,
            viol_idx,
            seg_start,
            seg_stop,
            powers,
            M,
            N,
            h,
            rate_limit,
            angle_limit,
            _QUIET_STEPS,
        )
    if carry is not None and n:
        assert zx is not None and zxd is not None
        carry.states[key] = _TiltState(
            float(ue[-1]), float(x[-1]), float(xd[-1]), float(x_lin[-1]), float(xd_lin[-1]), zx, zxd
        )
    acc = w * w * (ue - x) - 2.0 * damping * w * xd
    acc[ra | aa] = 0.0
    return LimitedLowpass(
        angle=x[rows],
        rate=xd[rows],
        acc=acc[rows],
        rate_demanded=xd_lin[rows],
        rate_active=ra[rows],
        angle_active=aa[rows],
        loop_steps=loop_steps,
    )
