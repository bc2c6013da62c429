"""The perception layer: parameter sets, vestibular filters, inputs and fidelity metrics.

References used here, independent of the code under test:

- the published transfer functions written as polynomials and evaluated with
  ``scipy.signal.freqs`` (the code builds them from zeros and poles);
- the sanity values the parameter notes give for the default set at
  s = j 1 rad/s (canal |H| 0.985, +10.6 deg; otolith 0.788, +4.7 deg, DC 0.4)
  and for the second set (canal 0.98/+5.5, 0.98/+6.9, 0.99/+1.8 deg per axis;
  otolith 0.815/-27.1 deg);
- closed-form time responses (step response of the canal, steady sines);
- rigid-body kinematics done numerically with scipy's Rotation (a head point
  moved along a pose trajectory and differentiated twice).
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import signal
from scipy.spatial.transform import Rotation

import perception as P
from auditor.core.errors import ConfigError
from perception import filtering, models
from perception.params import params_from_dict

ROOT = Path(__file__).resolve().parents[1]
NOTES = ROOT.parent / "shared" / "perception.md"
G = 9.80665


def _polynomial(model_kind: str, **tau) -> tuple:
    """The published transfer function as numerator and denominator polynomials (highest power first),
    multiplied out with np.polymul from its factors: the independent route to the response."""
    if model_kind == "canal":
        b = [tau["tl"] * tau["ta"], 0.0, 0.0]
        a = np.polymul([tau["tl"], 1.0], [tau["ta"], 1.0])
        if tau.get("ts", 0.0):
            a = np.polymul(a, [tau["ts"], 1.0])
        return b, a
    b = [tau["k"] * tau["ta"], tau["k"]]
    a = np.polymul([tau["tl"], 1.0], [tau["ts"], 1.0])
    return b, a


# --- frequency response ------------------------------------------------------


def test_default_set_sanity_values_from_the_discrete_filters():
    """The default set's filters, discretised by the bilinear transform at 100 Hz, evaluated at
    1 rad/s (``sosfreqz`` at w = 1 rad/s * dt): canal |H| 0.985, +10.6 deg; otolith 0.788, +4.7 deg;
    the otolith's DC gain 0.4 (the bilinear transform keeps H(0) exactly). Continuous check:
    |H(j)| of tau_L tau_a s^2/((1+tau_L s)(1+tau_a s)) = 458.4/(5.8166 * 80.006) = 0.985."""
    params = P.load_perception()
    ms = P.channel_models(params)
    fs = 100.0
    for i in range(3):
        h = signal.sosfreqz(models.discrete(ms[i], fs), worN=[1.0 / fs])[1][0]
        assert abs(h) == pytest.approx(0.985, abs=5e-4)
        assert math.degrees(np.angle(h)) == pytest.approx(10.6, abs=0.05)
        assert signal.sosfreqz(models.discrete(ms[i], fs), worN=[0.0])[1][0] == pytest.approx(0.0, abs=1e-12)
    for i in range(3, 6):
        sos = models.discrete(ms[i], fs)
        h = signal.sosfreqz(sos, worN=[1.0 / fs])[1][0]
        assert abs(h) == pytest.approx(0.788, abs=5e-4)
        assert math.degrees(np.angle(h)) == pytest.approx(4.7, abs=0.05)
        assert abs(signal.sosfreqz(sos, worN=[0.0])[1][0]) == pytest.approx(0.4, rel=1e-12)
        assert ms[i].dc_gain() == pytest.approx(0.4, rel=1e-12)


def test_second_set_sanity_values():
    """The second set at 1 rad/s: canal (third order) 0.98/+5.5 deg roll, 0.98/+6.9 deg pitch,
    0.99/+1.8 deg yaw; the slow otolith (tau_S 0.66 s) 0.815/-27.1 deg."""
    ms = P.channel_models(P.load_perception("chalmers-benson"))
    # (gain, its last digit's half-unit as the notes round it, phase in deg)
    want = [(0.98, 5e-3, 5.5), (0.98, 5e-3, 6.9), (0.99, 5e-3, 1.8)] + [(0.815, 5e-4, -27.1)] * 3
    for m, (gain, tol, phase) in zip(ms, want):
        h = m.response([1.0])[0]
        assert abs(h) == pytest.approx(gain, abs=tol)
        assert math.degrees(np.angle(h)) == pytest.approx(phase, abs=0.05)


@pytest.mark.parametrize("name", ["bruschetta-benson", "chalmers-benson"])
def test_responses_equal_freqs_of_the_published_polynomials(name):
    """The code's zero-pole-gain models equal scipy.signal.freqs of the transfer functions written as
    polynomials (the published form), over 1e-3..1e3 rad/s; and the discrete filters at 200 Hz equal
    them at the bilinear transform's warped frequency w_c = 2 fs tan(w dt / 2)."""
    params = P.load_perception(name)
    c, o = params.canal, params.otolith
    w = np.logspace(-3, 3, 61)
    fs = 200.0
    for i, m in enumerate(P.channel_models(params)):
        if i < 3:
            b, a = _polynomial("canal", tl=c.tau_l_s[i], ta=c.tau_a_s[i], ts=c.tau_s_s[i])
        else:
            j = i - 3
            b, a = _polynomial("otolith", k=o.gain[j], ta=o.tau_a_s[j], tl=o.tau_l_s[j], ts=o.tau_s_s[j])
        ref = signal.freqs(b, a, worN=w)[1]
        np.testing.assert_allclose(m.response(w), ref, rtol=1e-10, atol=1e-14)
        wd = w[w < 0.9 * np.pi * fs]
        disc = signal.sosfreqz(models.discrete(m, fs), worN=wd / fs)[1]
        warped = signal.freqs(b, a, worN=2 * fs * np.tan(wd / fs / 2))[1]
        np.testing.assert_allclose(disc, warped, rtol=1e-7, atol=1e-8)  # round-off of poles near z = 1


@pytest.mark.parametrize("fs", [100.0, 25.0])
def test_a_long_sine_through_the_time_domain_filters(fs):
    """sin(t) for 1000 s through :func:`perceive` (at 25 Hz the inputs are interpolated onto a 100 Hz
    grid). After the start-up transient (slowest pole 80 s: e^(-900/80) ~ 1e-5), a least-squares fit
    y = A sin t + B cos t over the last 100 s gives |H| = hypot(A, B) and the phase atan2(B, A):
    0.985/+10.6 deg (canal), 0.788/+4.7 deg (otolith)."""
    t = np.arange(0.0, 1000.0, 1.0 / fs)
    x = np.repeat(np.sin(t)[:, None], 6, axis=1)
    y = P.perceive(t, x, P.channel_models(P.load_perception()))
    late = t > 900.0
    basis = np.column_stack([np.sin(t[late]), np.cos(t[late])])
    for i, (gain, phase) in enumerate([(0.985, 10.6)] * 3 + [(0.788, 4.7)] * 3):
        (a, b), *_ = np.linalg.lstsq(basis, y[late, i], rcond=None)
        assert math.hypot(a, b) == pytest.approx(gain, abs=1e-3)
        assert math.degrees(math.atan2(b, a)) == pytest.approx(phase, abs=0.1)


def test_the_canal_step_response_decays_with_its_time_constants():
    """A rate step w0 from rest: w0 (a e^(-a t) - b e^(-b t)) / (a - b), a = 1/tau_L, b = 1/tau_a
    (partial fractions of H(s) w0 / s = w0 s / ((s + a)(s + b))). At 100 Hz the bilinear filter
    follows it to 1e-3 of w0 after the first 0.1 s."""
    fs, w0 = 100.0, 0.3
    t = np.arange(0.0, 300.0, 1.0 / fs)
    x = np.zeros((t.size, 6))
    x[t >= 1.0, :3] = w0
    y = P.perceive(t, x, P.channel_models(P.load_perception()))[:, 0]
    a, b = 1 / 5.73, 1 / 80.0
    tt = t - 1.0
    ref = np.where(tt >= 0, w0 * (a * np.exp(-a * tt) - b * np.exp(-b * tt)) / (a - b), 0.0)
    assert np.max(np.abs((y - ref)[tt > 0.1])) < 1e-3 * w0
    assert np.max(np.abs(y[tt < 0])) == 0.0


# --- start, segments, linearity ---------------------------------------------------


@pytest.mark.parametrize("fs", [200.0, 40.0])
def test_a_constant_input_gives_a_constant_output_from_the_first_sample(fs):
    """The filters start in the steady state of their first input: the canal reads 0 for a held rate
    (its DC gain is 0), the otolith K f (DC gain K = 0.4) from sample 0 on."""
    t = np.arange(0.0, 20.0, 1.0 / fs)
    c = np.array([0.2, -0.1, 0.05, 1.5, -0.7, -G])
    y = P.perceive(t, np.tile(c, (t.size, 1)), P.channel_models(P.load_perception()))
    # to the round-off of the steady-state solve (poles within 1e-4 of z = 1): 1e-9 of the input
    np.testing.assert_allclose(y[:, :3], 0.0, atol=1e-9)
    np.testing.assert_allclose(y[:, 3:], np.tile(0.4 * c[3:], (t.size, 1)), rtol=1e-9)
    assert np.ptp(y, axis=0).max() < 1e-9  # the same value at every sample


def _segmented_signal(fs, lengths, seed=0):
    rng = np.random.default_rng(seed)
    t_parts, start = [], 0.0
    for n in lengths:
        t_parts.append(start + np.arange(n) / fs)
        start = t_parts[-1][-1] + 5.0  # a 5 s gap
    t = np.concatenate(t_parts)
    x = np.cumsum(rng.normal(size=(t.size, 6)), axis=0) * 0.01 + rng.normal(size=6)
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    return t, x, tuple(zip(bounds[:-1].tolist(), bounds[1:].tolist()))


@pytest.mark.parametrize("fs", [250.0, 50.0])
def test_each_segment_is_filtered_as_a_series_of_its_own(fs):
    """Segments of very different lengths (several stacking groups, one single sample) give, each, what
    the same samples give alone; across the gap nothing carries over (filtering the whole as one piece
    differs)."""
    lengths = [700, 37, 1, 2000, 300]
    t, x, seg = _segmented_signal(fs, lengths)
    ms = P.channel_models(P.load_perception("chalmers-benson"))
    y = P.perceive(t, x, ms, seg)
    for a, b in seg:
        if b - a == 1:
            alone = np.array([[0.0] * 3 + list(0.4 * x[a, 3:])])  # one sample: its steady state
        else:
            alone = P.perceive(t[a:b], x[a:b], ms)
        np.testing.assert_allclose(y[a:b], alone, rtol=1e-9, atol=1e-8)  # the steady-state solve's round-off
    whole = P.perceive(np.arange(t.size) / fs, x, ms)  # the same samples as one piece, no gaps
    assert np.max(np.abs(whole[seg[1][0] :] - y[seg[1][0] :])) > 1e-3


def test_filtering_the_difference_equals_the_difference_of_the_filtered():
    """Linear filters with a start linear in the first input: perceive(v - p) = perceive(v) - perceive(p),
    and the score's error (filtered separately) equals the filtered difference."""
    t, v, seg = _segmented_signal(80.0, [500, 120, 900], seed=1)
    _, p, _ = _segmented_signal(80.0, [500, 120, 900], seed=2)
    ms = P.channel_models(P.load_perception())
    diff = P.perceive(t, v - p, ms, seg)
    np.testing.assert_allclose(diff, P.perceive(t, v, ms, seg) - P.perceive(t, p, ms, seg), atol=1e-12)
    scored = P.score(t, v, p, P.load_perception(), seg)
    np.testing.assert_allclose(scored.vehicle - scored.platform, diff, atol=1e-12)
    rms = np.sqrt(np.mean(diff**2, axis=0))
    np.testing.assert_allclose([c.rms_error for _, c in scored.fidelity.channels], rms, rtol=1e-9)


def test_uneven_time_base_and_bad_segments_are_refused():
    t = np.array([0.0, 0.01, 0.02, 0.05, 0.06])
    ms = P.channel_models(P.load_perception())
    with pytest.raises(ValueError, match="uniform"):
        P.perceive(t, np.zeros((5, 6)), ms)
    with pytest.raises(ValueError, match="segments"):
        P.perceive(t, np.zeros((5, 6)), ms, ((0, 2), (3, 5)))
    with pytest.raises(ValueError, match="shape"):
        P.perceive(t, np.zeros((5, 5)), ms)


def test_the_filter_rate_is_at_least_100_hz_on_the_series_grid():
    assert [filtering.upsampling(f) for f in (400.0, 100.0, 50.0, 30.0, 10.0, 99.0)] == [1, 1, 2, 4, 10, 2]


# --- inputs -----------------------------------------------------------------


def test_the_platform_at_rest_and_tilted():
    """At rest f = R^T(-g_B) = (0, 0, -g). Tilted (roll phi, pitch theta, any yaw):
    R^T e_z is R's third row (-sin theta, cos theta sin phi, cos theta cos phi), so
    f = -g (-sin theta, cos theta sin phi, cos theta cos phi); the same from scipy's Rotation
    ('ZYX' = Rz Ry Rx, inverse applied to -g_B)."""
    n = 4
    rpy = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, -0.3, 1.0], [0.15, 0.25, -2.0]])
    z = np.zeros((n, 3))
    ch = P.platform_channels(rpy, z, z, z, (0.1, -0.2, -0.3))
    np.testing.assert_allclose(ch[:, :3], 0.0, atol=1e-15)
    np.testing.assert_allclose(ch[0, 3:], [0.0, 0.0, -G], atol=1e-12)
    phi, th = rpy[:, 0], rpy[:, 1]
    closed = -G * np.column_stack([-np.sin(th), np.cos(th) * np.sin(phi), np.cos(th) * np.cos(phi)])
    np.testing.assert_allclose(ch[:, 3:], closed, atol=1e-12)
    rot = Rotation.from_euler("ZYX", rpy[:, ::-1])
    np.testing.assert_allclose(ch[:, 3:], rot.inv().apply([0.0, 0.0, -G]), atol=1e-12)


def test_the_head_point_feels_the_rotation_terms():
    """Level, yawing at r with yaw acceleration alpha, head at h = (d, 0, 0) in P: the head's
    acceleration is the centripetal -r^2 d along x and the tangential alpha d along y, so
    f = (-r^2 d, alpha d, -g); a translation a_O adds itself. The rates read (0, 0, r)."""
    r, alpha, d = 0.5, 0.2, 0.4
    rpy, rate, acc = np.zeros((1, 3)), np.array([[0.0, 0.0, r]]), np.array([[0.0, 0.0, alpha]])
    ch = P.platform_channels(rpy, rate, acc, np.array([[0.3, 0.0, 0.0]]), (d, 0.0, 0.0))
    np.testing.assert_allclose(ch[0], [0.0, 0.0, r, 0.3 - r * r * d, alpha * d, -G], atol=1e-12)


def test_the_platform_channels_equal_numerical_rigid_body_kinematics():
    """A smooth pose trajectory (Euler angles and origin as sines): the head point in B is
    x_h = p_O + R h (scipy's Rotation), differentiated twice by central differences (step 1e-4 s) for
    a_head; f = R^T (a_head - g_B). The angular velocity in P comes from R^T dR/dt (skew part). The
    code gets the same from the Euler derivatives alone."""
    h = np.array([0.2, -0.1, -0.35])
    t = np.linspace(0.0, 3.0, 7)

    def euler(tt):
        return np.column_stack([0.3 * np.sin(1.1 * tt), -0.2 * np.sin(0.7 * tt + 0.4), 0.8 * np.sin(0.5 * tt)])

    def origin(tt):
        return np.column_stack([0.1 * np.sin(2.0 * tt), 0.05 * np.cos(1.3 * tt), -0.45 + 0.04 * np.sin(3 * tt)])

    def head(tt):
        return origin(tt) + Rotation.from_euler("ZYX", euler(tt)[:, ::-1]).apply(h)

    e = 1e-4
    rpy = euler(t)
    rate = (euler(t + e) - euler(t - e)) / (2 * e)
    acc = (euler(t + e) - 2 * rpy + euler(t - e)) / e**2
    a_o = (origin(t + e) - 2 * origin(t) + origin(t - e)) / e**2
    ch = P.platform_channels(rpy, rate, acc, a_o, h)
    R = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    a_head = (head(t + e) - 2 * head(t) + head(t - e)) / e**2
    f_ref = np.einsum("nji,nj->ni", R, a_head - [0.0, 0.0, G])
    dR = (
        Rotation.from_euler("ZYX", euler(t + e)[:, ::-1]).as_matrix()
        - Rotation.from_euler("ZYX", euler(t - e)[:, ::-1]).as_matrix()
    ) / (2 * e)
    W = np.einsum("nji,njk->nik", R, dR)
    w_ref = np.column_stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]])
    np.testing.assert_allclose(ch[:, :3], w_ref, atol=1e-6)
    np.testing.assert_allclose(ch[:, 3:], f_ref, atol=2e-4)


def test_the_vehicle_channels_at_the_reference_point():
    """Offset zero: the body rates and specific force themselves. Yawing at a constant r with the
    reference point d ahead of the IMU: f_ref = f + omega x (omega x r) = f + (-r^2 d, 0, 0); a
    yaw acceleration alpha adds alpha x r = (0, alpha d, 0), alpha differenced within each segment."""
    t = np.arange(0.0, 2.0, 0.01)
    w = np.column_stack([np.zeros_like(t), np.zeros_like(t), 0.5 + 0.1 * t])
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    np.testing.assert_array_equal(P.vehicle_channels(w, f), np.concatenate([w, f], axis=1))
    d = 0.3
    ch = P.vehicle_channels(w, f, (d, 0.0, 0.0), fs_hz=100.0, segments=((0, 100), (100, 200)))
    r = w[:, 2]
    np.testing.assert_allclose(ch[:, 3], -r * r * d, atol=1e-12)
    np.testing.assert_allclose(ch[:, 4], 0.1 * d, atol=1e-12)
    np.testing.assert_allclose(ch[:, 5], -G, atol=1e-12)
    # a lone sample between two gaps has no known rate of change: no tangential term there
    lone = P.vehicle_channels(w, f, (d, 0.0, 0.0), fs_hz=100.0, segments=((0, 100), (100, 101), (101, 200)))
    assert lone[100, 4] == 0.0 and lone[100, 3] == pytest.approx(-(w[100, 2] ** 2) * d)
    np.testing.assert_allclose(np.delete(lone, 100, axis=0), np.delete(ch, 100, axis=0), atol=1e-12)


def test_a_sustained_tilt_is_perceived_as_the_equivalent_acceleration():
    """The illusion tilt coordination relies on: a vehicle accelerating forward at a (f = (a, 0, -g))
    and a platform pitched nose-up by asin(a/g) (f = (g sin theta, 0, -g cos theta)) are perceived
    alike in x once the motion is held: both K a, from the first sample of a held state."""
    a = 1.0
    t = np.arange(0.0, 30.0, 0.01)
    n = t.size
    veh = P.vehicle_channels(np.zeros((n, 3)), np.tile([a, 0.0, -G], (n, 1)))
    rpy = np.tile([0.0, math.asin(a / G), 0.0], (n, 1))
    z = np.zeros((n, 3))
    plat = P.platform_channels(rpy, z, z, z, (0.0, 0.0, -0.05))
    s = P.score(t, veh, plat, P.load_perception())
    np.testing.assert_allclose(s.vehicle[:, 3], 0.4 * a, rtol=1e-12)
    np.testing.assert_allclose(s.platform[:, 3], 0.4 * a, rtol=1e-12)
    assert s.fidelity.channel("fx").rms_error < 1e-12
    assert s.fidelity.channel("fx").cues_felt_pct == 100.0  # 0.4 m/s^2 is above the 0.063 threshold


# --- metrics ------------------------------------------------------------------


def _sines(n_periods=50, per=2000):
    """Whole periods of sin, sampled uniformly (per samples a period, offset half a step). A fraction
    of time counted on these samples is within 4 / per (0.2 %) of the continuous one: each of the four
    threshold crossings of a period is placed to within one sample."""
    return np.sin(2 * np.pi * (np.arange(n_periods * per) + 0.5) / per)


def _metrics(v_col, p_col, ch=0, thr=None):
    thr = np.array([0.1, 0.1, 0.1, 0.2, 0.2, 0.2]) if thr is None else thr
    v = np.zeros((v_col.size, 6))
    p = np.zeros((v_col.size, 6))
    v[:, ch], p[:, ch] = v_col, p_col
    return P.fidelity(v, p, thr)


def test_metrics_of_a_perfect_cue():
    s = 0.3 * _sines()
    m = _metrics(s, s).channel("roll_rate")
    assert m.rms_error == 0.0 and m.peak_error == 0.0 and m.correlation == pytest.approx(1.0)
    assert m.error_above_thr_pct == 0.0 and m.false_cue_pct == 0.0 and m.missing_cue_pct == 0.0
    # |0.3 sin| > 0.1 for a fraction 1 - (2/pi) asin(1/3) of the time, and all of it is felt
    assert m.cues_felt_pct == 100.0


def test_metrics_of_a_platform_that_stays_still():
    """v a square wave of 2 thr half the time, 0 the other half; p = 0: rms = sqrt(0.5 (2 thr)^2) =
    sqrt(2) thr, peak 2 thr, correlation None (p is constant), 50 % above threshold and missed, none
    felt, no false cue."""
    thr = 0.2
    v = np.where(np.arange(1000) % 2 == 0, 2 * thr, 0.0)
    m = _metrics(v, np.zeros_like(v), ch=3).channel("fx")
    assert m.rms_error == pytest.approx(math.sqrt(2) * thr, rel=1e-12)
    assert m.rms_error_thr == pytest.approx(math.sqrt(2), rel=1e-12)
    assert m.peak_error == pytest.approx(2 * thr)
    assert m.correlation is None
    assert (m.error_above_thr_pct, m.missing_cue_pct, m.false_cue_pct, m.cues_felt_pct) == (50.0, 50.0, 0.0, 0.0)


def test_metrics_of_a_cue_the_wrong_way():
    """p = -v, v = 2 thr sin: every platform cue is false. |sin| > a holds for a fraction
    1 - (2/pi) asin(a) of whole periods: a = 1/2 (both above threshold) gives 2/3, and the error
    2 v exceeds thr where |sin| > 1/4. Correlation -1; rms of 4 thr sin = 4 thr / sqrt 2."""
    thr = 0.1
    v = 2 * thr * _sines()
    m = _metrics(v, -v).channel("roll_rate")
    frac = lambda a: 100 * (1 - 2 / math.pi * math.asin(a))  # noqa: E731
    assert m.false_cue_pct == pytest.approx(frac(0.5), abs=0.2)
    assert m.error_above_thr_pct == pytest.approx(frac(0.25), abs=0.2)
    assert m.missing_cue_pct == 0.0 and m.cues_felt_pct == 0.0
    assert m.correlation == pytest.approx(-1.0)
    assert m.rms_error == pytest.approx(4 * thr / math.sqrt(2), rel=1e-6)


def test_metrics_of_a_cue_scaled_below_threshold():
    """p = 0.4 v, v = 2 thr sin: |p| peaks at 0.8 thr, never felt; the vehicle's cues (2/3 of the
    time) are all missed; correlation 1; error 0.6 v exceeds thr where |sin| > 1/1.2."""
    thr = 0.1
    v = 2 * thr * _sines()
    m = _metrics(v, 0.4 * v).channel("roll_rate")
    frac = lambda a: 100 * (1 - 2 / math.pi * math.asin(a))  # noqa: E731
    assert m.missing_cue_pct == pytest.approx(frac(0.5), abs=0.2)
    assert m.cues_felt_pct == 0.0 and m.false_cue_pct == 0.0
    assert m.error_above_thr_pct == pytest.approx(frac(1 / 1.2), abs=0.2)
    assert m.correlation == pytest.approx(1.0)


def test_totals_over_the_six_channels():
    """total_thr is the mean of the six rms_error_thr; cues_felt_pct pools the samples of all channels:
    here roll has 2/3 of its samples as cues, all felt, pitch 2/3, none felt: 50 % over both. A channel
    without a cue reports None and adds nothing."""
    thr = np.array([0.1, 0.1, 0.1, 0.2, 0.2, 0.2])
    s = 0.2 * _sines()
    v = np.zeros((s.size, 6))
    p = np.zeros((s.size, 6))
    v[:, 0] = p[:, 0] = s
    v[:, 1] = s
    f = P.fidelity(v, p, thr)
    rms_thr = [c.rms_error_thr for _, c in f.channels]
    assert f.total_thr == pytest.approx(np.mean(rms_thr))
    assert rms_thr[1] == pytest.approx(0.2 / math.sqrt(2) / 0.1, rel=1e-6)
    assert f.cues_felt_pct == pytest.approx(50.0)
    assert f.channel("yaw_rate").cues_felt_pct is None
    d = f.to_dict()
    assert list(d["channels"]) == list(P.CHANNELS) and d["total_thr"] == f.total_thr
    assert set(d["channels"]["fz"]) == {
        "rms_error",
        "threshold",
        "rms_error_thr",
        "peak_error",
        "correlation",
        "error_above_thr_pct",
        "false_cue_pct",
        "missing_cue_pct",
        "cues_felt_pct",
    }


def test_cues_on_fz_are_judged_from_rest():
    """At rest both motions perceive K (-g) on fz, far beyond its threshold: the cue counts judge the
    departure from that. A platform at rest under a vehicle heaving by 2 thr misses every heave cue."""
    params = P.load_perception()
    t = np.arange(0.0, 60.0, 0.01)
    rest = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, -G], (t.size, 1))
    assert P.score(t, rest, rest, params).fidelity.cues_felt_pct is None
    np.testing.assert_allclose(P.rest_perceived(params), [0, 0, 0, 0, 0, -0.4 * G], atol=1e-15)
    veh = rest.copy()
    veh[:, 5] += 2.0 * np.sign(np.sin(0.5 * t))  # +-2 m/s^2 steps: perceived well above 0.154
    s = P.score(t, veh, rest, params).fidelity.channel("fz")
    assert s.cues_felt_pct == 0.0 and s.false_cue_pct == 0.0 and s.missing_cue_pct > 90.0


# --- the shipped sets --------------------------------------------------------

#: Every shipped value, as the parameter notes give it: (set, section.key) -> (values, a word of the
#: publication, a word of where it was read).
SHIPPED = {
    ("bruschetta-benson", "canal.tau_l_s"): ((5.73,) * 3, "Bruschetta", "DiM.m l.50"),
    ("bruschetta-benson", "canal.tau_a_s"): ((80.0,) * 3, "Bruschetta", "DiM.m l.50"),
    ("bruschetta-benson", "otolith.gain"): ((0.4,) * 3, "Bruschetta", "DiM.m l.51"),
    ("bruschetta-benson", "otolith.tau_a_s"): ((10.0,) * 3, "Bruschetta", "DiM.m l.51"),
    ("bruschetta-benson", "otolith.tau_l_s"): ((5.0,) * 3, "Bruschetta", "DiM.m l.51"),
    ("bruschetta-benson", "otolith.tau_s_s"): ((0.016,) * 3, "Bruschetta", "DiM.m l.51"),
    ("chalmers-benson", "canal.tau_l_s"): ((6.1, 5.3, 10.2), "Chalmers", "human_perception.py l.60, 64, 68"),
    ("chalmers-benson", "canal.tau_s_s"): ((0.1,) * 3, "Chalmers", "human_perception.py l.61, 65, 69"),
    ("chalmers-benson", "canal.tau_a_s"): ((30.0,) * 3, "Chalmers", "human_perception.py l.62, 66, 70"),
    ("chalmers-benson", "otolith.gain"): ((0.4,) * 3, "Chalmers", "human_perception.py l.75, 80, 85"),
    ("chalmers-benson", "otolith.tau_a_s"): ((13.2,) * 3, "Chalmers", "human_perception.py l.74, 79, 84"),
    ("chalmers-benson", "otolith.tau_l_s"): ((5.33,) * 3, "Chalmers", "human_perception.py l.72, 77, 82"),
    ("chalmers-benson", "otolith.tau_s_s"): ((0.66,) * 3, "Chalmers", "human_perception.py l.73, 78, 83"),
}
for _set in ("bruschetta-benson", "chalmers-benson"):
    SHIPPED[(_set, "thresholds.rate_deg_s")] = ((2.04, 2.07, 1.5), "Benson, Hutt & Brown (1989)", "PubMed 2712798")
    SHIPPED[(_set, "thresholds.specific_force_m_s2")] = (
        (0.063, 0.057, 0.154),
        "Benson, Spencer & Stott (1986)",
        "scilit",
    )

#: The values the notes mark unverified ([U]): Reid & Nahon's thresholds (deg/s, then m/s^2).
UNVERIFIED = {"thresholds.rate_deg_s": (3.0, 3.6, 2.6), "thresholds.specific_force_m_s2": (0.17, 0.17, 0.28)}


def _shipped_values():
    for name in P.perception_sets():
        d = P.load_perception(name).to_dict()
        for section in ("canal", "otolith", "thresholds"):
            for key, entry in d[section].items():
                yield name, f"{section}.{key}", entry


def test_every_shipped_value_matches_its_citation():
    assert P.perception_sets() == ["bruschetta-benson", "chalmers-benson"]
    assert P.DEFAULT_SET == "bruschetta-benson" and P.load_perception() == P.load_perception("bruschetta-benson")
    seen = set()
    for name, key, entry in _shipped_values():
        if key == "canal.tau_s_s" and not entry["source"]:
            assert entry["value"] == [0.0] * 3 and name == "bruschetta-benson"  # the second-order canal
            continue
        values, publication, where = SHIPPED[(name, key)]
        assert tuple(entry["value"]) == values, (name, key)
        assert publication in entry["source"] and where in entry["read"], (name, key)
        for text in (entry["source"], entry["read"]):
            assert "shared" not in text and "[U]" not in text
        seen.add((name, key))
    assert seen == set(SHIPPED)


def test_no_unverified_value_is_shipped():
    for _, key, entry in _shipped_values():
        for v in UNVERIFIED.get(key, ()):
            assert v not in entry["value"], (key, v)


def _note_rows():
    """The parameter notes' table rows: (value cell, where-read cell)."""
    rows = []
    for line in NOTES.read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == 6 and not set(cells[1]) <= set("-"):
            rows.append((cells[1], cells[5]))
    return rows


@pytest.mark.skipif(not NOTES.exists(), reason="the parameter notes are not beside the checkout")
def test_shipped_values_against_the_parameter_notes():
    """Each shipped number appears in the value cell of a row of the notes whose where-read cell is not
    marked [U]; none appears only in rows marked [U]."""
    number = re.compile(r"(?<![\w.])\d+(?:\.\d+)?")
    verified, unverified = set(), set()
    for value, read in _note_rows():
        nums = {float(x) for x in number.findall(value)}
        (unverified if "[U]" in read else verified).update(nums)
    assert {3.0, 3.6, 2.6, 0.17, 0.28} <= unverified  # the parser sees the [U] rows
    for name, key, entry in _shipped_values():
        if key == "canal.tau_s_s" and not entry["source"]:
            continue
        for v in entry["value"]:
            assert v in verified, (name, key, v)


# --- loader errors -----------------------------------------------------------


def _valid() -> dict:
    return {
        "name": "test",
        "canal": {"tau_l_s": 5.73, "tau_a_s": 80.0},
        "otolith": {"gain": 0.4, "tau_a_s": 10.0, "tau_l_s": 5.0, "tau_s_s": 0.016},
        "thresholds": {"rate_deg_s": [2.04, 2.07, 1.5], "specific_force_m_s2": [0.063, 0.057, 0.154]},
    }


def test_a_file_with_bare_numbers_reads_as_the_default_set():
    mine = params_from_dict(_valid())
    default = P.load_perception()
    for a, b in zip(P.channel_models(mine), P.channel_models(default)):
        assert a == b
    assert mine.thresholds.si == default.thresholds.si


@pytest.mark.parametrize(
    "edit,key",
    [
        (lambda d: d.update(canals={}), "canals"),
        (lambda d: d["canal"].update(tau_x_s=1.0), "canal.tau_x_s"),
        (lambda d: d["canal"].pop("tau_a_s"), "canal.tau_a_s"),
        (lambda d: d.pop("thresholds"), "[thresholds]"),
        (lambda d: d["canal"].update(tau_l_s=-5.73), "canal.tau_l_s"),
        (lambda d: d["otolith"].update(tau_s_s=0.0), "otolith.tau_s_s"),
        (lambda d: d["otolith"].update(gain=True), "otolith.gain"),
        (lambda d: d["otolith"].update(gain="0.4"), "otolith.gain"),
        (lambda d: d["otolith"].update(gain=float("nan")), "otolith.gain"),
        (lambda d: d["canal"].update(tau_a_s=1e9), "canal.tau_a_s"),
        (lambda d: d["thresholds"].update(rate_deg_s=[2.0, 2.0]), "thresholds.rate_deg_s"),
        (lambda d: d["thresholds"].update(rate_deg_s={"value": 2.0, "page": 3}), "thresholds.rate_deg_s.page"),
        (lambda d: d["thresholds"].update(rate_deg_s={"source": "x"}), "thresholds.rate_deg_s.value"),
        (lambda d: d["thresholds"].update(rate_deg_s={"value": 2.0, "read": 3}), "thresholds.rate_deg_s.read"),
        (lambda d: d.update(name=3), "name"),
        (lambda d: d.update(canal=[1]), "canal"),
    ],
)
def test_bad_values_are_one_line_errors_naming_the_key(edit, key):
    d = _valid()
    edit(d)
    with pytest.raises(ConfigError) as e:
        params_from_dict(d, "my.toml")
    msg = str(e.value)
    assert (key if key.startswith("[") else f"`{key}`") in msg and "my.toml" in msg and "\n" not in msg


def test_loader_errors_for_names_and_files(tmp_path):
    with pytest.raises(ConfigError, match="no perception file or set named 'bensen'.*bruschetta-benson"):
        P.load_perception("bensen")
    with pytest.raises(ConfigError, match="no such perception file"):
        P.load_perception(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[canal\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        P.load_perception(bad)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match="not UTF-8"):
        P.load_perception(binary)
    good = tmp_path / "mine.toml"
    good.write_text(
        'name = "mine"\n[canal]\ntau_l_s = 5.73\ntau_a_s = { value = 80.0, source = "Rader 2009", read = "Table 4" }\n'
        "[otolith]\ngain = 0.4\ntau_a_s = 10.0\ntau_l_s = 5.0\ntau_s_s = 0.016\n"
        "[thresholds]\nrate_deg_s = 2.0\nspecific_force_m_s2 = [0.063, 0.057, 0.154]\n"
    )
    p = P.load_perception(good)
    assert p.name == "mine" and p.thresholds.rate_deg_s == (2.0, 2.0, 2.0)
    assert p.to_dict()["canal"]["tau_a_s"] == {"value": [80.0] * 3, "source": "Rader 2009", "read": "Table 4"}


@pytest.mark.parametrize("name", ["bruschetta-benson", "chalmers-benson"])
@pytest.mark.parametrize("fs", [100.0, 250.0, 400.0])
def test_the_filters_are_scipy_signals_bit_for_bit(name, fs):
    """The filters are designed and run without scipy.signal (a check need not import it), by its own
    steps: the sections equal ``scipy.signal.zpk2sos(*bilinear_zpk(...))`` and the perceived signals
    equal ``scipy.signal.sosfilt`` started at ``sosfilt_zi`` times the first input, bit for bit."""
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(size=(1000, 2)), axis=0) * 0.01
    for model in P.channel_models(P.load_perception(name)):
        sos = models.discrete(model, fs)
        ref = signal.zpk2sos(*signal.bilinear_zpk(model.zeros, model.poles, model.gain, fs))
        assert np.array_equal(sos, ref)
        zi = signal.sosfilt_zi(ref)[:, :, None] * x[0][None, None]
        assert np.array_equal(filtering._filter_segments(sos, x, None), signal.sosfilt(ref, x, axis=0, zi=zi)[0])
