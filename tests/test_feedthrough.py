"""The optimal cue's feedthrough: the band above the knot grid, passed to the platform as it is."""

import dataclasses

import numpy as np
import pytest
from test_optimal import worst_utilisation

import perception
from auditor.audit import audit, optimal
from auditor.audit import feedthrough as ft
from auditor.audit.optimal import optimal_cue
from auditor.core import frames
from auditor.core.series import FlightSeries
from auditor.platform import load_platform
from cueing import load_cueing

G = 9.80665


def test_the_split_passes_the_band_stops_below_it_and_integrates_exactly():
    """Sines at 8 Hz (above the band's edge, 2.5-5 Hz), 1 Hz (below it), 3.75 Hz (the raised cosine's
    middle: half passed), 17.5 Hz (the middle of its top, 15-20 Hz at 50 Hz: half passed) and 21 Hz
    (above it), in whole periods of a 30 s series at 50 Hz, away from its ends: the band is ``x``, 0,
    ``x / 2``, ``x / 2`` and 0 to 1e-3 of the amplitude, in phase (zero-phase), and its integrals are the
    closed forms, ``-cos(w t) / w`` and ``-sin(w t) / w^2`` for ``sin(w t)``."""
    fs = 50.0
    t = np.arange(0.0, 30.0, 1.0 / fs)
    inner = slice(250, -250)
    for hz, passed in ((8.0, 1.0), (1.0, 0.0), (3.75, 0.5), (17.5, 0.5), (21.0, 0.0)):
        w = 2 * np.pi * hz
        x = np.sin(w * t)[:, None]
        u, ud, udd = ft.split(x, fs, 2.5)
        assert np.max(np.abs(udd[inner, 0] - passed * x[inner, 0])) < 1e-3
        assert np.max(np.abs(ud[inner, 0] + passed * np.cos(w * t[inner]) / w)) < 1e-3 / w
        assert np.max(np.abs(u[inner, 0] + passed * np.sin(w * t[inner]) / w**2)) < 1e-3 / w**2


def test_the_translation_starts_and_ends_at_rest_and_is_its_own_derivative():
    """Faded in and out, the feedthrough is zero with its rate and acceleration at both ends of the
    segment, and each of its columns is the derivative of the one before (central differences at
    1 kHz, whose own error at 8 Hz is ``(w h)^2 / 6``, 4e-4)."""
    fs = 1000.0
    t = np.arange(0.0, 6.0, 1.0 / fs)
    rng = np.random.default_rng(1)
    f = np.sin(2 * np.pi * 8.0 * t)[:, None] * rng.normal(size=3) + np.array([0.0, 0.0, -G])
    u = ft.translation(t, f, fs, 2.5)
    assert np.all(u[0] == 0.0) and np.max(np.abs(u[-1])) < 1e-12
    for k in range(6):
        d = np.gradient(u[:, k], 1.0 / fs)
        assert np.max(np.abs(d[1:-1] - u[1:-1, k + 3])) < 2e-3 * np.max(np.abs(u[:, k + 3]))
    short = ft.translation(t[:350], f[:350], fs, 2.5)  # 0.35 s: shorter than its two fades
    assert not short.any()


def test_in_base_is_the_translation_and_its_exact_derivatives_on_a_turning_platform():
    """``R(t) u(t)`` for a platform that rolls, pitches and yaws, differenced at 2 kHz, is the position
    ``in_base`` gives, and its first and second differences are the velocity and acceleration it gives
    (the rotation's terms included); the platform's specific force in P gains ``u''`` plus those
    terms, which are what the turning adds (computed here from the cross products directly)."""
    fs = 2000.0
    t = np.arange(0.0, 2.0, 1.0 / fs)
    n = t.size
    amp, om, ph = np.array([0.2, 0.15, 0.3]), np.array([1.3, 0.9, 0.7]), np.array([0.0, 0.4, 0.0])
    rpy = amp * np.sin(om * t[:, None] + ph)
    rate = amp * om * np.cos(om * t[:, None] + ph)
    acc = -amp * om**2 * np.sin(om * t[:, None] + ph)
    w = 2 * np.pi * 3.0
    s, c, s2, c2 = np.sin(w * t), np.cos(w * t), np.sin(2 * w * t), np.cos(2 * w * t)
    x = np.stack([s, 0.5 * c, 0.2 * s2], axis=1) * 1e-3
    xd = np.stack([w * c, -0.5 * w * s, 0.4 * w * c2], axis=1) * 1e-3
    xdd = np.stack([-(w**2) * s, -0.5 * w**2 * c, -0.8 * w**2 * s2], axis=1) * 1e-3
    u = np.concatenate([x, xd, xdd], axis=1)
    p, v, a = ft.in_base(u, rpy, rate, acc)
    (direct,) = frames.rotate(rpy, x)
    assert np.allclose(p, direct, atol=1e-15)
    inner = slice(10, -10)
    dv = np.gradient(p, 1.0 / fs, axis=0)
    da = np.gradient(v, 1.0 / fs, axis=0)
    assert np.max(np.abs(dv - v)[inner]) < 1e-4 * np.max(np.abs(v))
    assert np.max(np.abs(da - a)[inner]) < 1e-3 * np.max(np.abs(a))
    head = np.array([0.1, -0.05, -0.3])
    zero = np.zeros((n, 3))
    without = perception.platform_channels(rpy, rate, acc, zero, head)
    with_ = perception.platform_channels(rpy, rate, acc, a, head)
    om = frames.body_rates_from_euler_rates(rpy, rate)
    al = frames.body_accelerations_from_euler(rpy, rate, acc)
    expected = xdd + np.cross(al, x) + np.cross(om, np.cross(om, x)) + 2 * np.cross(om, xd)
    assert np.allclose(with_[:, 3:] - without[:, 3:], expected, atol=1e-12)
    assert np.all(with_[:, :3] == without[:, :3])


def vibrating_flight(amp, seconds=12.0, fs=50.0, hz=8.0):
    """Level flight with a vibration of ``amp`` m/s^2 at ``hz`` along x and half of it along z, building
    up over its first 2 s (so the feedthrough's fade-in, where the band is not passed, holds little of
    it): what the knot grid (0.1 s) cannot hold and the feedthrough passes."""
    t = np.arange(0.0, seconds, 1.0 / fs)
    n = t.size
    f = np.zeros((n, 3))
    vib = np.sin(2 * np.pi * hz * t) * (0.5 - 0.5 * np.cos(np.pi * np.minimum(t / 2.0, 1.0)))
    f[:, 0] = amp * vib
    f[:, 2] = -G + 0.5 * amp * vib
    return FlightSeries(t, np.zeros((n, 3)), np.zeros((n, 3)), f)


def _cueing(**optimal_settings):
    params = load_cueing("optimal")
    return dataclasses.replace(params, optimal=dataclasses.replace(params.optimal, **optimal_settings))


def test_the_feedthrough_cues_the_vibration_the_grid_cannot_hold():
    """On a vibrating flight, the cue with the feedthrough has a fraction of the fx and fz errors of the
    cue without (which holds none of the 8 Hz), passes the audit, and reports a gain of 1 (the
    vibration takes a small share of the legs' margin); without, ``beyond_grid_thr`` is the vibration's,
    with, what is left of it."""
    flight, pf = vibrating_flight(0.2), load_platform()
    on = audit(flight, pf, _cueing(), series=False)
    off = audit(flight, pf, _cueing(feedthrough_hz=0.0), series=False)
    assert on.passed and off.passed
    ch_on, ch_off = dict(on.fidelity.fidelity.channels), dict(off.fidelity.fidelity.channels)
    assert ch_off["fx"].rms_error_thr > 1.0  # felt: the grid holds none of it
    for c in ("fx", "fz"):
        assert ch_on[c].rms_error_thr < 0.15 * ch_off[c].rms_error_thr, (ch_on[c], ch_off[c])
    info_on = on.info.cueing.details["optimal"]
    info_off = off.info.cueing.details["optimal"]
    assert info_on["feedthrough_hz"] == 2.5 and info_on["feedthrough_gain"] == 1.0
    assert info_off["feedthrough_hz"] == 0.0 and "feedthrough_gain" not in info_off
    assert info_on["beyond_grid_thr"][3] < 0.15 * info_off["beyond_grid_thr"][3]


def test_a_vibration_beyond_the_rig_is_passed_in_part_and_the_cue_holds_every_limit():
    """A vibration whose speed alone is several times the legs' speed limit: the feedthrough's gain is
    what leaves it :data:`FEED_SHARE` of the margin at home (by the model's Jacobian there, the most any
    leg row takes, computed here from the translation itself), and the demand holds every limit on the
    full model."""
    flight, pf = vibrating_flight(6.0, seconds=6.0), load_platform()
    params = _cueing()
    cue = optimal_cue(flight, pf, params)
    gain = cue.info.feedthrough_gain
    assert gain is not None and 0.0 < gain < 0.5
    assert worst_utilisation(pf, cue.result.demand) <= 1.0
    felt = perception.load_perception()
    prob = optimal._problem(pf, "paper", np.asarray(pf.payload.cg), params.optimal, felt, np.ones(6))
    target = optimal._target(flight, params, 1.0)
    u = ft.translation(flight.t_s, target[:, 3:6], 50.0, 2.5)
    _, D = optimal._linearised(prob, np.zeros((1, 18)))
    legs = D[0, :18][:, optimal._TRANSLATION] / prob.bounds[:, None]
    worst = np.max(np.abs(u @ legs.T))  # home is level: B and P share their axes
    assert gain == pytest.approx(optimal.FEED_SHARE * params.optimal.margin / worst, rel=1e-9)


def test_a_vibration_from_the_first_sample_is_not_chased():
    """A vibration at full strength from the first sample: the solve's target starts in the steady state
    of that sample, as the fidelity's perception does, not of the first knot's mean (over half a cell,
    0.11 m/s^2 of fx here), which it once took as felt for ever before the flight and chased with 64 mm
    of surge and a third of a degree of pitch. The solved motion now stays within a few millimetres."""
    t = np.arange(0.0, 12.0, 1.0 / 50.0)
    n = t.size
    f = np.zeros((n, 3))
    vib = np.sin(2 * np.pi * 8.0 * t)
    f[:, 0], f[:, 2] = 0.2 * vib, -G + 0.1 * vib
    pf = load_platform()
    cue = optimal_cue(FlightSeries(t, np.zeros((n, 3)), np.zeros((n, 3)), f), pf, _cueing())
    home = np.asarray(pf.home)
    assert np.max(np.abs(cue.result.demand.p_base - home[:3])) < 3e-3
    assert np.degrees(np.max(np.abs(cue.result.demand.rpy - home[3:]))) < 0.05
