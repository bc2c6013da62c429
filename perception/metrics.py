"""Fidelity of a cue: the perceived vehicle against the perceived platform.

Per channel (roll, pitch, yaw rate in rad/s; fx, fy, fz specific force in
m/s^2), with ``v`` the perceived vehicle, ``p`` the perceived platform,
``e = v - p`` the perceived error and ``thr`` the channel's threshold:

- ``rms_error``: ``sqrt(mean(e^2))``; ``peak_error``: ``max |e|``;
  ``rms_error_thr``: ``rms_error / thr``;
- ``correlation``: Pearson's of ``v`` and ``p``; None where either is
  constant (its standard deviation under :data:`CONSTANT_FRACTION` of the
  threshold: no cue at all);
- ``error_above_thr_pct``: % of samples with ``|e| > thr``;
- the cue counts judge each motion's *cue*, its perceived signal less what
  the same model perceives at rest (``rest``: zero on the rates and on fx,
  fy; ``K`` times -9.80665 m/s^2 on fz, the otolith's DC gain times
  gravity). On fz the perceived signal itself never drops below the
  threshold (gravity), so without this every sample would count as a cue.
  With ``cv = v - rest`` and ``cp = p - rest``:

  - ``false_cue_pct``: % of samples with ``|cp| > thr`` and either
    ``|cv| <= thr`` or ``cv cp < 0`` (felt on the platform, not in flight,
    or the wrong way);
  - ``missing_cue_pct``: % of samples with ``|cv| > thr`` and ``|cp| <= thr``;
  - ``cues_felt_pct``: of the samples with ``|cv| > thr``, the % with
    ``|cp| > thr`` and ``cv cp > 0``; None when the flight has no cue on
    that channel.

Over the six: ``total_thr``, the mean of the six ``rms_error_thr``, and
``cues_felt_pct``, the felt samples of all channels over their cue samples.
"""

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.validate import check_array
from perception.models import CHANNELS

#: A signal whose standard deviation is under this fraction of its channel's
#: threshold is constant (correlation None): a billionth of what is felt.
CONSTANT_FRACTION = 1e-9


@dataclass(frozen=True)
class ChannelFidelity:
    """The fidelity of one channel; units are the channel's (rad/s or m/s^2), SI.

    See the module docstring for each definition.

    Attributes
    ----------
    rms_error : float
        ``sqrt(mean(e^2))`` of the perceived error ``e = v - p``, the channel's unit.
    threshold : float
        The channel's perception threshold ``thr``, the channel's unit.
    rms_error_thr : float
        ``rms_error / thr`` (dimensionless).
    peak_error : float
        ``max |e|``, the channel's unit.
    correlation : float or None
        Pearson's correlation of ``v`` and ``p``; None where either is
        constant (no cue at all).
    error_above_thr_pct : float
        Samples with ``|e| > thr``, %.
    false_cue_pct : float
        Samples whose cue is felt on the platform but not in flight, or the
        wrong way, %.
    missing_cue_pct : float
        Samples whose cue is felt in flight but not on the platform, %.
    cues_felt_pct : float or None
        Of the samples with a cue in flight, those felt on the platform the
        same way, %; None when the flight has no cue on the channel.
    """

    rms_error: float
    threshold: float
    rms_error_thr: float
    peak_error: float
    correlation: float | None
    error_above_thr_pct: float
    false_cue_pct: float
    missing_cue_pct: float
    cues_felt_pct: float | None


@dataclass(frozen=True)
class Fidelity:
    """The fidelity of a cue over a flight.

    Attributes
    ----------
    channels : tuple of (str, ChannelFidelity)
        In :data:`perception.models.CHANNELS` order.
    total_thr : float
        Mean of the six ``rms_error_thr`` (dimensionless).
    cues_felt_pct : float or None
        Felt cue samples over cue samples, all six channels together, %;
        None when the flight has no cue on any channel.
    """

    channels: tuple
    total_thr: float
    cues_felt_pct: float | None

    def channel(self, name: str) -> ChannelFidelity:
        """One channel's fidelity by name (``"pitch_rate"``, ``"fz"``...)."""
        return dict(self.channels)[name]

    def to_dict(self) -> dict:
        """Plain dict: ``channels`` (name -> its numbers), ``total_thr``, ``cues_felt_pct``."""
        return {
            "channels": {name: asdict(c) for name, c in self.channels},
            "total_thr": self.total_thr,
            "cues_felt_pct": self.cues_felt_pct,
        }


def _pct(mask: NDArray) -> NDArray:
    return 100.0 * np.count_nonzero(mask, axis=1) / mask.shape[1]


def _correlation(v: NDArray, p: NDArray, thr: NDArray) -> list:
    """Pearson's r per channel of (6, n) signals; None where either is constant."""
    dv, dp = v - v.mean(axis=1, keepdims=True), p - p.mean(axis=1, keepdims=True)
    sv, sp = np.sqrt(np.mean(dv * dv, axis=1)), np.sqrt(np.mean(dp * dp, axis=1))
    cov = np.mean(dv * dp, axis=1)
    constant = (sv < CONSTANT_FRACTION * thr) | (sp < CONSTANT_FRACTION * thr)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.clip(cov / (sv * sp), -1.0, 1.0)
    return [None if c else float(x) for c, x in zip(constant.tolist(), r.tolist())]


def fidelity(perceived_vehicle: ArrayLike, perceived_platform: ArrayLike, thresholds, rest=(0.0,) * 6) -> Fidelity:
    """The fidelity metrics of a cue.

    Parameters
    ----------
    perceived_vehicle, perceived_platform : array_like, shape (n, 6)
        The perceived signals in :data:`CHANNELS` order (rad/s, m/s^2).
    thresholds : array_like, shape (6,)
        Perception thresholds, same units (``ThresholdParams.si``).
    rest : array_like, shape (6,)
        What the model perceives at rest, same units (see the module
        docstring; :func:`perception.score` passes the otolith's DC gain
        times gravity on fz).

    Returns
    -------
    Fidelity
        Each channel's :class:`ChannelFidelity`, and the six together
        (``total_thr``, ``cues_felt_pct``).
    """
    v = check_array(perceived_vehicle, "perceived_vehicle", (None, 6))
    p = check_array(perceived_platform, "perceived_platform", (v.shape[0], 6))
    thr = check_array(thresholds, "thresholds", (6,))
    base = check_array(rest, "rest", (6,))
    if v.shape[0] == 0:
        raise ValueError("fidelity of an empty series")
    # channels first: every reduction below runs along contiguous memory
    v, p = np.ascontiguousarray(v.T), np.ascontiguousarray(p.T)
    t, b = thr[:, None], base[:, None]
    e = v - p
    rms = np.sqrt(np.mean(e * e, axis=1))
    peak = np.max(np.abs(e), axis=1)
    cv, cp = v - b, p - b
    v_cue, p_cue = np.abs(cv) > t, np.abs(cp) > t
    product = cv * cp
    felt = v_cue & p_cue & (product > 0)
    n_cue, n_felt = np.count_nonzero(v_cue, axis=1), np.count_nonzero(felt, axis=1)
    corr = _correlation(v, p, thr)
    above, false, missing = _pct(np.abs(e) > t), _pct(p_cue & (~v_cue | (product < 0))), _pct(v_cue & ~p_cue)
    channels = tuple(
        (
            name,
            ChannelFidelity(
                rms_error=float(rms[i]),
                threshold=float(thr[i]),
                rms_error_thr=float(rms[i] / thr[i]),
                peak_error=float(peak[i]),
                correlation=corr[i],
                error_above_thr_pct=float(above[i]),
                false_cue_pct=float(false[i]),
                missing_cue_pct=float(missing[i]),
                cues_felt_pct=float(100.0 * n_felt[i] / n_cue[i]) if n_cue[i] else None,
            ),
        )
        for i, name in enumerate(CHANNELS)
    )
    total = float(np.mean(rms / thr))
    all_cue = int(n_cue.sum())
    return Fidelity(channels, total, float(100.0 * n_felt.sum() / all_cue) if all_cue else None)
