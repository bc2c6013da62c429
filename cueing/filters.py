"""Continuous washout filters, discretised once, applied the scipy way.

Every linear channel of the washout is a continuous transfer function
``b(s) / a(s)`` built from cut-offs in Hz and damping ratios. Each is
discretised once with the bilinear (Tustin) transform and kept as ``sos``
(:mod:`auditor.core.filter_design`: scipy.signal's design steps in numpy, so a check
need not import scipy.signal); :func:`apply` runs it over time-first data
with the compiled ``sosfilt`` of :mod:`auditor.core.sosfilter` (scipy's recursion,
bit for bit).

Why the bilinear transform: applied to a chain ``H(s)``, ``H(s)/s``,
``H(s)/s^2`` it is the trapezoidal rule, so the discrete position, velocity
and acceleration outputs of one channel satisfy
``p[k+1] - p[k] = dt/2 (v[k] + v[k+1])`` exactly (to round-off): the demand's
derivatives come from the filter, not from differencing positions. Its one
price is frequency warping: the discrete response at ``f`` equals the
continuous one at ``fs/pi tan(pi f / fs)``, 0.13 % high at ``fs/50``.

The transfer functions (``w = 2 pi f``, ``z`` damping):

- second-order high-pass ``s^2 / (s^2 + 2 z w s + w^2)``
- first-order high-pass ``s / (s + w)``
- second-order low-pass ``w^2 / (s^2 + 2 z w s + w^2)``
- translational third-order high-pass, the product of a second-order
  high-pass and the first-order "return-to-zero" stage ``s / (s + w_b)``.
"""

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal, overload

import numpy as np
from numpy.typing import NDArray

from auditor.core import filter_design as design
from auditor.core.errors import FilterDesignError
from auditor.core.sosfilter import sosfilt
from cueing.carry import Carry
from cueing.layout import Layout

#: Smallest distance of a discrete pole from z = 1. A pole closer than this
#: (a cut-off below about 1.6e-7 of the sample rate: 0.16 Hz at 1 GHz)
#: cannot be represented in second-order sections in double precision, and
#: the steady-state start (``sosfilt_zi``) is a singular solve.
MIN_POLE_GAP = 1e-6


@dataclass(frozen=True)
class ContinuousFilter:
    """A continuous transfer function ``b(s) / a(s)``.

    Attributes
    ----------
    b, a : tuple of float
        Numerator and denominator coefficients, highest power of ``s``
        first (scipy's ``freqs`` convention), ``deg b <= deg a``.
    name : str
        What it is, for messages ("second-order high-pass 0.16 Hz").
    """

    b: tuple
    a: tuple
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        b = np.trim_zeros(np.atleast_1d(np.asarray(self.b, dtype=float)), "f")
        a = np.trim_zeros(np.atleast_1d(np.asarray(self.a, dtype=float)), "f")
        if b.size == 0:
            b = np.zeros(1)
        if b.size > a.size:
            raise ValueError("improper transfer function: deg b > deg a")
        object.__setattr__(self, "b", tuple(b))
        object.__setattr__(self, "a", tuple(a))

    def times(self, other: "ContinuousFilter") -> "ContinuousFilter":
        """Series connection ``self(s) * other(s)``."""
        name = " x ".join(n for n in (self.name, other.name) if n)
        return ContinuousFilter(tuple(np.polymul(self.b, other.b)), tuple(np.polymul(self.a, other.a)), name)

    def integrated(self, times: int = 1) -> "ContinuousFilter":
        """``self(s) / s**times``, with common factors of ``s`` cancelled.

        Raises
        ------
        ValueError
            If the result would be improper or have a pole at ``s = 0``
            (the numerator lacks ``times`` factors of ``s``).
        """
        return _integrated(self, times)

    def freqs(self, f_hz: NDArray) -> NDArray:
        """Complex frequency response at ``f_hz`` (Hz), via scipy.signal.freqs."""
        from scipy import signal  # 1-4 s to import; only the frequency-response tools need it

        return signal.freqs(self.b, self.a, worN=2 * np.pi * np.asarray(f_hz, dtype=float))[1]

    def dc_gain(self) -> float:
        """``H(0)``."""
        return float(self.b[-1] / self.a[-1])

    def sos(self, fs: float) -> NDArray:
        """Bilinear-transform discretisation as second-order sections.

        Parameters
        ----------
        fs : float
            Sample rate, Hz.

        Returns
        -------
        sos : ndarray, shape (m, 6)

        Raises
        ------
        FilterDesignError
            The rate is not a positive finite number, or the filter cannot
            be discretised at it (a cut-off too small a fraction of the
            rate); the message names the filter and the rate.
        """
        fs = float(fs)
        what = self.name or "washout filter"
        if not (np.isfinite(fs) and fs > 0):
            raise FilterDesignError(f"cannot design the {what} at a sample rate of {fs:g} Hz")
        try:
            return _bilinear_sos(self.b, self.a, fs).copy()  # scipy's sosfilt wants it writable
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
            raise FilterDesignError(
                f"cannot design the {what} at a sample rate of {fs:.6g} Hz ({e}): "
                "resample the series to a lower rate, or raise the cut-off"
            ) from None


# The designs below are cached: every run of the washout (several in one
# audit's scale search) builds the same transfer functions and initial
# states, which costs more than filtering a short flight. Every cached
# value is immutable or copied before use.


@lru_cache(maxsize=512)
def _integrated(f: ContinuousFilter, times: int) -> ContinuousFilter:
    b = np.asarray(f.b)
    for _ in range(times):
        if b[-1] != 0.0 or b.size == 1:
            raise ValueError("integrating this filter leaves a pole at s = 0")
        b = b[:-1]
    return ContinuousFilter(tuple(b), f.a, f"{f.name} / s^{times}" if f.name else "")


@lru_cache(maxsize=256)
def _bilinear_sos(b: tuple, a: tuple, fs: float) -> NDArray:
    """Tustin discretisation as sos; cached, since every run of the washout
    (several in one audit's scale search) designs the same filters, and the
    design costs more than filtering a short flight."""
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        z, p, k = design.tf2zpk(b, a)
        zd, pd, kd = design.bilinear_zpk(z, p, k, fs)
    if pd.size:
        gap = float(np.min(np.abs(1.0 - pd)))
        if not gap >= MIN_POLE_GAP:
            slowest = float(np.min(np.abs(p))) / (2 * np.pi)
            raise ValueError(
                f"its slowest pole, {slowest:.3g} Hz, is {slowest / fs:.2g} of the rate, "
                f"below the {MIN_POLE_GAP / (2 * np.pi):.2g} that double precision can hold"
            )
    sos = design.zpk2sos(zd, pd, kd)
    if not np.all(np.isfinite(sos)):
        raise ValueError("the design is not finite")
    return sos


def _omega(cutoff_hz: float) -> float:
    return 2.0 * np.pi * float(cutoff_hz)


def identity() -> ContinuousFilter:
    """``H(s) = 1``: a pass-through (a cut-off of 0 Hz in a high-pass)."""
    return ContinuousFilter((1.0,), (1.0,))


@lru_cache(maxsize=512)
def highpass1(cutoff_hz: float) -> ContinuousFilter:
    """First-order high-pass ``s / (s + w)``; ``cutoff_hz = 0`` gives 1."""
    if cutoff_hz == 0:
        return identity()
    return ContinuousFilter((1.0, 0.0), (1.0, _omega(cutoff_hz)), f"first-order high-pass {cutoff_hz:g} Hz")


@lru_cache(maxsize=512)
def highpass2(cutoff_hz: float, damping: float) -> ContinuousFilter:
    """Second-order high-pass ``s^2 / (s^2 + 2 z w s + w^2)``; 0 Hz gives 1."""
    if cutoff_hz == 0:
        return identity()
    w = _omega(cutoff_hz)
    name = f"second-order high-pass {cutoff_hz:g} Hz (damping {damping:g})"
    return ContinuousFilter((1.0, 0.0, 0.0), (1.0, 2.0 * damping * w, w * w), name)


@lru_cache(maxsize=512)
def lowpass2(cutoff_hz: float, damping: float) -> ContinuousFilter:
    """Second-order low-pass ``w^2 / (s^2 + 2 z w s + w^2)``, unit DC gain."""
    w = _omega(cutoff_hz)
    name = f"second-order low-pass {cutoff_hz:g} Hz (damping {damping:g})"
    return ContinuousFilter((w * w,), (1.0, 2.0 * damping * w, w * w), name)


@lru_cache(maxsize=512)
def highpass3(cutoff_hz: float, damping: float, return_cutoff_hz: float) -> ContinuousFilter:
    """Translational high-pass: ``highpass2(cutoff, damping) * highpass1(return)``.

    The first-order stage makes the doubly integrated output return to zero
    after a sustained input: position ``= s a / ((s^2 + 2 z w s + w^2)(s + w_b))``
    has zero DC gain, so a step in acceleration leaves no permanent offset.
    """
    return highpass2(cutoff_hz, damping).times(highpass1(return_cutoff_hz))


@lru_cache(maxsize=512)
def _unit_step_zi(sos_bytes: bytes, sections: int) -> NDArray:
    """``sosfilt_zi`` of a design given as its bytes (read-only, cached)."""
    zi = design.sosfilt_zi(np.frombuffer(sos_bytes, dtype=float).reshape(sections, 6))
    zi.flags.writeable = False
    return zi


def apply(
    sos: NDArray, x: NDArray, *, steady: bool, layout: Layout | None = None, carry: Carry | None = None, key: str = ""
) -> NDArray:
    """Filter time-first data along axis 0.

    Parameters
    ----------
    sos : ndarray, shape (m, 6)
    x : ndarray, shape (n,) or (n, k)
        Input samples.
    steady : bool
        True: start in the steady state for a constant input equal to
        ``x[0]`` (``sosfilt_zi``, no start-up transient). False: start at
        rest, as if the input were zero before the first sample.
    layout : cueing.layout.Layout, optional
        The flight's segments: each is filtered as a flight of its own,
        restarted (steady or at rest) at its first sample. All segments go
        through a few ``sosfilt`` calls, as columns of a 2-D array
        (:attr:`~cueing.layout.Layout.buckets`); each column is the same
        arithmetic as filtering that segment alone.
    carry : cueing.carry.Carry, optional
        ``x`` continues a series this filter has filtered before: start from
        the final states kept in ``carry.states[key]`` (if there are none,
        start as ``steady`` says), and keep this call's final states there.
        The pieces together are the same arithmetic as the whole series,
        bit for bit. Not with a ``layout`` of several segments.
    key : str
        This filter's name in ``carry.states``.

    Returns
    -------
    y : ndarray, same shape as ``x``
    """
    x = np.asarray(x, dtype=float)
    if layout is not None and not layout.single:
        if carry is not None:
            raise ValueError("a filter state is carried within one segment only")
        return _apply_segments(sos, x, steady, layout)
    if carry is None:
        return _start(sos, x, steady, final=False)
    zi = carry.states.get(key)
    y, carry.states[key] = _start(sos, x, steady, final=True) if zi is None else sosfilt(sos, x, zi, final=True)
    return y


@overload
def _start(sos: NDArray, x: NDArray, steady: bool, final: Literal[False]) -> NDArray: ...
@overload
def _start(sos: NDArray, x: NDArray, steady: bool, final: Literal[True]) -> tuple[NDArray, NDArray]: ...


def _start(sos: NDArray, x: NDArray, steady: bool, final: bool) -> NDArray | tuple[NDArray, NDArray]:
    """``sosfilt`` started at rest or in the steady state of ``x[0]`` (:func:`apply`)."""
    if not steady or x.shape[0] == 0:
        return sosfilt(sos, x, final=final)
    sos = np.asarray(sos, dtype=float)
    try:
        zi = _unit_step_zi(sos.tobytes(), sos.shape[0])  # (m, 2), for a unit step
    except np.linalg.LinAlgError:  # sos() refuses such designs; this is the safety net
        raise FilterDesignError(
            "a washout filter cannot start in its steady state at this sample rate (a pole at z = 1): "
            "resample the series to a lower rate, or raise the cut-off"
        ) from None
    zi = zi.reshape(zi.shape + (1,) * (x.ndim - 1)) * x[0]
    return sosfilt(sos, x, zi, final=final)


def _apply_segments(sos: NDArray, x: NDArray, steady: bool, layout: Layout) -> NDArray:
    n = x.shape[0]
    flat = x.reshape(n, -1)
    out = np.empty_like(flat)
    k = flat.shape[1]
    for gather, src, dst in layout.buckets:
        length, cols = gather.shape
        stack = flat[gather].reshape(length, cols * k)  # column j * k + i: segment j, input column i
        y = apply(sos, stack, steady=steady)
        out[dst] = y.reshape(length * cols, k)[src]
    return out.reshape(x.shape)


def apply_per_column(
    sos_list: Sequence[NDArray],
    x: NDArray,
    *,
    steady: bool,
    layout: Layout | None = None,
    carry: Carry | None = None,
    key: str = "",
) -> NDArray:
    """Filter column ``i`` of ``x`` by ``sos_list[i]``, as :func:`apply` does.

    Columns with the same design are filtered in one call (the usual case:
    the same cut-off on every axis), which gives the same numbers as one
    call per column and costs a third of it on a short segment.

    Parameters
    ----------
    sos_list : sequence of ndarray, shape (m, 6)
        One design per column.
    x : ndarray, shape (n, k)
    steady, layout, carry
        As for :func:`apply`.
    key : str
        The filters' name in ``carry.states`` (each group of columns keeps
        its states under ``key`` and its columns).

    Returns
    -------
    y : ndarray, shape (n, k)
    """
    x = np.asarray(x, dtype=float)
    groups: dict = {}
    for i, sos in enumerate(sos_list):
        groups.setdefault((sos.shape, sos.tobytes()), []).append(i)
    if len(groups) == 1 and x.ndim == 2 and x.shape[1] == len(sos_list):
        # one design for every column: filter x itself, with no gather and scatter of its columns
        (cols,) = groups.values()
        return apply(sos_list[0], x, steady=steady, layout=layout, carry=carry, key=f"{key}{cols}")
    out = np.empty_like(x)
    for cols in groups.values():
        sos = sos_list[cols[0]]
        out[:, cols] = apply(sos, x[:, cols], steady=steady, layout=layout, carry=carry, key=f"{key}{cols}")
    return out
