"""Frequency responses of the washout's linear channels.

Reference: each channel's continuous transfer function, evaluated by
``scipy.signal.freqs``. The bilinear transform maps the continuous response
at the warped frequency ``fa = fs/pi tan(pi f/fs)`` exactly onto the
discrete response at ``f``, so the discrete filters are checked against
``freqs`` at ``fa`` to round-off, and against ``freqs`` at ``f`` to the
warping error ``(pi f/fs)^2 / 3`` (relative, to first order).
"""

import numpy as np
import pytest
from scipy import signal

from auditor.core.series import FlightSeries
from cueing import filters, load_cueing, params_from_dict, washout
from cueing.classical import rotational_filter, translational_filters

FS = 50.0
F = np.geomspace(0.01, 5.0, 40)  # Hz, up to fs/10
G = 9.80665


def warped(f, fs=FS):
    return fs / np.pi * np.tan(np.pi * f / fs)


def discrete(sos, f, fs=FS):
    return signal.sosfreqz(sos, worN=f, fs=fs)[1]


def all_channel_filters():
    p = load_cueing()
    out = {}
    for i in range(3):
        for name, tf in zip(("p", "v", "a"), translational_filters(p, i)):
            out[f"translation_{i}_{name}"] = tf
        out[f"rotation_{i}_rate"] = rotational_filter(p, i)
        out[f"rotation_{i}_angle"] = rotational_filter(p, i).integrated(1)
    first = params_from_dict({"rotation": {"order": 1}})
    out["rotation_order1"] = rotational_filter(first, 0)
    out["tilt"] = filters.lowpass2(p.tilt.lp_cutoff_hz, p.tilt.lp_damping)
    return out


@pytest.mark.parametrize("name,tf", sorted(all_channel_filters().items()))
def test_discrete_response_is_bilinear_of_continuous(name, tf):
    H = discrete(tf.sos(FS), F)
    np.testing.assert_allclose(H, tf.freqs(warped(F)), rtol=1e-9, atol=1e-12)
    # against the unwarped continuous response: warping error only
    # (3 % of magnitude+phase error allowed at fs/10, a few 1e-4 below 1 Hz)
    low = F < 1.0
    np.testing.assert_allclose(H[low], tf.freqs(F[low]), rtol=3e-3, atol=1e-9)


def test_transfer_functions_are_the_specified_forms():
    """HP3 = s^2/(s^2+2zws+w^2) * s/(s+wb); position = HP3/s^2."""
    w, z, wb = 2 * np.pi * 0.4, 0.7, 2 * np.pi * 0.04
    hp3 = filters.highpass3(0.4, 0.7, 0.04)
    s = 2j * np.pi * F
    np.testing.assert_allclose(hp3.freqs(F), s**2 / (s**2 + 2 * z * w * s + w**2) * s / (s + wb), rtol=1e-12)
    np.testing.assert_allclose(hp3.integrated(2).freqs(F), hp3.freqs(F) / s**2, rtol=1e-12)
    assert hp3.integrated(2).dc_gain() == 0.0  # no permanent offset
    lp = filters.lowpass2(0.8, 1.0)
    assert lp.dc_gain() == pytest.approx(1.0)
    with pytest.raises(ValueError):
        filters.highpass1(0.1).integrated(2)  # would leave a pole at 0


def _fit(t, y, f):
    """H from y = Im(H e^{iwt}) = Re(H) sin(wt) + Im(H) cos(wt) (least squares)."""
    X = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(X, y, rcond=None)[0]
    return a + 1j * b


def _flight(t, f_dev=None, omega=None):
    n = t.size
    f = np.tile([0.0, 0.0, -G], (n, 1))
    if f_dev is not None:
        f = f + f_dev
    w = np.zeros((n, 3)) if omega is None else omega
    return FlightSeries(t, np.zeros((n, 3)), w, f)


@pytest.mark.parametrize("freq", [0.05, 0.2, 0.8, 2.0])
def test_sine_sweep_through_washout_matches_channel_transfer_functions(freq):
    """End to end: a sinusoidal cue through washout() equals K * H(j w).

    - surge: tilt off, no rotation, so R_sim = I and the base acceleration
      is K_x f_x; the reference point's x is K_x HP3/s^2 f_x.
    - roll: vehicle level, so Eq 9 is the identity and roll = K_p HP/s p.
    - tilt: pitch = LP2(asin(K_x f_x / g)); with f_x = 1e-3 m/s^2 the asin is
      linear to 1e-8.
    After 150 s all transients (slowest pole 0.25 rad/s) are below 1e-12.
    """
    t = np.arange(0.0, 180.0, 1.0 / FS)
    tail = t > 150.0
    u = np.sin(2 * np.pi * freq * t)
    p = params_from_dict({"tilt": {"enabled": False}})
    K = p.scale.specific_force[0]
    dev = np.zeros((t.size, 3))
    dev[:, 0] = 0.1 * u
    res = washout(_flight(t, f_dev=dev), p)
    H = translational_filters(p, 0)[0].freqs(warped(np.array([freq])))[0]
    got = _fit(t[tail], res.translation[tail, 0], freq) / (0.1 * K)
    np.testing.assert_allclose(got, H, rtol=1e-6)

    w = np.zeros((t.size, 3))
    w[:, 0] = 0.1 * u
    res = washout(_flight(t, omega=w), p)
    Kp = p.scale.body_rate[0]
    H = rotational_filter(p, 0).integrated(1).freqs(warped(np.array([freq])))[0]
    got = _fit(t[tail], res.rotation[tail, 0], freq) / (0.1 * Kp)
    np.testing.assert_allclose(got, H, rtol=1e-6)

    p = load_cueing()
    dev[:, 0] = 1e-3 * u
    res = washout(_flight(t, f_dev=dev), p)
    lp = filters.lowpass2(p.tilt.lp_cutoff_hz, p.tilt.lp_damping)
    H = lp.freqs(warped(np.array([freq])))[0]
    got = _fit(t[tail], res.tilt[tail, 1], freq) / (1e-3 * K / G)
    np.testing.assert_allclose(got, H, rtol=1e-6)
