"""The vestibular transfer functions of a perception set, continuous and discrete.

Each channel's model is built from its factored form (zeros, poles, gain),
never from an expanded polynomial typed by hand::

    canal    tau_L tau_a s^2 / ((1 + tau_L s)(1 + tau_S s)(1 + tau_a s))
             zeros 0, 0; poles -1/tau_L, -1/tau_a (, -1/tau_S); gain tau_L tau_a / prod(poles' tau)
    otolith  K (1 + tau_a s) / ((1 + tau_L s)(1 + tau_S s))
             zero -1/tau_a; poles -1/tau_L, -1/tau_S; gain K tau_a / (tau_L tau_S)

(``1 + tau s = tau (s + 1/tau)``; a canal ``tau_S`` of 0 drops its pole.)
The discrete filters are the bilinear transform at the filter rate
(:func:`discrete`), as second-order sections.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.core import filter_design
from perception.params import PerceptionParams

#: The six channels, in the order every array here uses.
CHANNELS = ("roll_rate", "pitch_rate", "yaw_rate", "fx", "fy", "fz")


@dataclass(frozen=True)
class Zpk:
    """A continuous transfer function ``k prod(s - z) / prod(s - p)`` (s in rad/s).

    Attributes
    ----------
    zeros, poles : tuple of float
        Real roots, rad/s.
    gain : float
    """

    zeros: tuple
    poles: tuple
    gain: float

    def response(self, w_rad_s: NDArray) -> NDArray:
        """Complex response at ``s = j w`` (``scipy.signal.freqs_zpk``)."""
        from scipy import signal  # 1.5 s to import: only filtering and responses need it

        return signal.freqs_zpk(self.zeros, self.poles, self.gain, worN=np.asarray(w_rad_s, dtype=float))[1]

    def dc_gain(self) -> float:
        """``H(0)`` (0 when a zero sits at the origin)."""
        return float(self.gain * np.prod(-np.asarray(self.zeros)) / np.prod(-np.asarray(self.poles)))


def canal(tau_l_s: float, tau_a_s: float, tau_s_s: float = 0.0) -> Zpk:
    """The semicircular-canal model of one axis (time constants in s)."""
    taus = [t for t in (tau_l_s, tau_a_s, tau_s_s) if t > 0]
    return Zpk((0.0, 0.0), tuple(-1.0 / t for t in taus), tau_l_s * tau_a_s / float(np.prod(taus)))


def otolith(gain: float, tau_a_s: float, tau_l_s: float, tau_s_s: float) -> Zpk:
    """The otolith model of one axis (K dimensionless, time constants in s)."""
    return Zpk((-1.0 / tau_a_s,), (-1.0 / tau_l_s, -1.0 / tau_s_s), gain * tau_a_s / (tau_l_s * tau_s_s))


def channel_models(params: PerceptionParams) -> tuple[Zpk, ...]:
    """The six continuous models, in :data:`CHANNELS` order.

    Parameters
    ----------
    params : PerceptionParams
        Its canal (roll, pitch, yaw rate) and otolith (fx, fy, fz) sections.

    Returns
    -------
    tuple of Zpk
        Three canal models (input rad/s) and three otolith models (input
        m/s^2), s in rad/s.
    """
    c, o = params.canal, params.otolith
    rates = tuple(canal(c.tau_l_s[i], c.tau_a_s[i], c.tau_s_s[i]) for i in range(3))
    forces = tuple(otolith(o.gain[i], o.tau_a_s[i], o.tau_l_s[i], o.tau_s_s[i]) for i in range(3))
    return rates + forces


def discrete(model: Zpk, fs_hz: float) -> NDArray:
    """Bilinear-transform discretisation at ``fs_hz`` as second-order sections, shape (m, 6)."""
    z, p, k = filter_design.bilinear_zpk(
        np.asarray(model.zeros, dtype=float), np.asarray(model.poles, dtype=float), float(model.gain), fs_hz
    )
    return filter_design.zpk2sos(z, p, k)
