"""Washout behaviour: steady states, limits, consistency, linearity.

Frames (docs/model.md): body and base z down; at rest level the specific force
is (0, 0, -g); a body pitched nose-up by theta at rest reads f_x = g sin(theta).
"""

import dataclasses

import numpy as np
import pytest
from scipy import signal

from auditor.core.frames import matrices_from_rpy
from auditor.core.series import FlightSeries
from cueing import CueingParams, attitude_replay, filters, load_cueing, params_from_dict, washout
from cueing.classical import translational_filters

G = 9.80665
FS = 50.0
HOME = np.array([0.0, 0.0, -0.45, 0.0, 0.0, 0.0])
CG = np.array([0.0, 0.0, -0.05])


def level_flight(t, f_dev=None, omega=None, rpy=None):
    n = t.size
    f = np.tile([0.0, 0.0, -G], (n, 1)) + (0.0 if f_dev is None else f_dev)
    z = np.zeros((n, 3))
    return FlightSeries(t, z if rpy is None else rpy, z if omega is None else omega, f)


def smooth_flight(seed, duration=60.0, fs=FS, f_std=1.0, w_std=0.3, att_std=0.1):
    """A random, smooth, self-consistent flight: rates from the attitude (Eq 8)."""
    from auditor.core.frames import body_rates_from_euler_rates

    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 1.0 / fs)
    lp = signal.butter(2, 0.5, fs=fs, output="sos")
    rpy = signal.sosfiltfilt(lp, rng.normal(0, att_std * 8, (t.size, 3)), axis=0)
    rpy_rate = np.gradient(rpy, 1.0 / fs, axis=0)
    w = body_rates_from_euler_rates(rpy, rpy_rate) * (w_std / 0.3)
    f = np.array([0, 0, -G]) + signal.sosfiltfilt(lp, rng.normal(0, f_std * 8, (t.size, 3)), axis=0)
    return FlightSeries(t, rpy, w, f)


def test_level_unaccelerated_flight_gives_home_pose():
    t = np.arange(0.0, 30.0, 1.0 / FS)
    res = washout(level_flight(t), load_cueing(), home=HOME, cg_platform=CG)
    d = res.demand
    np.testing.assert_allclose(d.p_base, np.tile(HOME[:3], (t.size, 1)), atol=1e-12)
    np.testing.assert_allclose(d.rpy, 0.0, atol=1e-12)
    for a in (d.v_base, d.a_base, d.rpy_rate, d.rpy_acc):
        np.testing.assert_allclose(a, 0.0, atol=1e-12)
    assert res.events == ()


def test_step_in_specific_force_tilts_to_asin_and_returns_position_home():
    """Step of 1.5 m/s^2 forward at t = 1 s, gain K = 0.5 -> f_s,x = 0.75.

    - tilt: LP2 has unit DC gain, so pitch -> asin(0.75 / g) = 4.386 deg,
      inside the 10 deg limit; nose-up (positive pitch) for forward force;
      |pitch rate| <= 3 deg/s throughout (the step drives it into the limit).
    - translation: position = HP3/s^2 * a has zero DC gain (final value
      theorem: s * s/((s^2+2zws+w^2)(s+wb)) * A/s -> 0), so the reference
      point returns home; P's origin then sits at c_home - R(tilt) c.
    """
    t = np.arange(0.0, 300.0, 1.0 / FS)
    dev = np.zeros((t.size, 3))
    dev[t >= 1.0, 0] = 1.5
    p = load_cueing()
    res = washout(level_flight(t, f_dev=dev), p, home=HOME, cg_platform=CG)
    want = np.arcsin(0.5 * 1.5 / G)
    assert res.tilt[-1, 1] == pytest.approx(want, abs=1e-9)
    assert np.all(res.tilt[:, 1] >= -1e-12) and np.all(res.tilt[:, 0] == 0)
    r = p.tilt.rate_limit
    assert np.max(np.abs(res.demand.rpy_rate[:, 1])) <= r * (1 + 1e-12)
    assert np.max(np.abs(res.demand.rpy_rate[:, 1])) == pytest.approx(r)  # it was hit
    assert any(e.kind == "tilt_rate" and e.channel == "tilt_pitch" for e in res.events)
    assert np.max(np.abs(res.translation[:, 0])) > 1e-3  # there was a surge cue
    np.testing.assert_allclose(res.translation[-1], 0.0, atol=1e-6)
    R = matrices_from_rpy(res.demand.rpy[-1:])[0]
    np.testing.assert_allclose(res.demand.p_base[-1], HOME[:3] + CG - R @ CG, atol=1e-6)


def test_third_order_return_to_zero_matches_analytic_step_response():
    """Tilt off: x(t) is the step response of K A HP3/s^2 (scipy.signal.step).

    The bilinear discretisation matches the continuous response to the
    linearly interpolated input to O(h^2 x''): 5e-5 m next to the step
    (x'' = 0.75 m/s^2, h = 0.02 s), 5e-6 m once it is smooth. A second-order high-pass
    alone would leave A K / w^2 = 2.4 cm; the first-order stage removes it.
    """
    t = np.arange(0.0, 200.0, 1.0 / FS)
    dev = np.zeros((t.size, 3))
    dev[t >= 1.0, 0] = 1.5
    p = params_from_dict({"tilt": {"enabled": False}})
    res = washout(level_flight(t, f_dev=dev), p)
    tf = translational_filters(p, 0)[0]
    # lsim interpolates the sampled input linearly, as the trapezoid does
    u = np.where(t >= 1.0, 0.75, 0.0)
    _, y, _ = signal.lsim((tf.b, tf.a), U=u, T=t)
    np.testing.assert_allclose(res.translation[:, 0], y, atol=5e-5)
    np.testing.assert_allclose(res.translation[t > 3.0, 0], y[t > 3.0], atol=5e-6)
    assert abs(res.translation[-1, 0]) < 1e-6


def test_lateral_force_rolls_left_and_tilt_signs():
    """f_y > 0 (push to the right) -> roll = -asin(f/g): left wing down."""
    t = np.arange(0.0, 120.0, 1.0 / FS)
    dev = np.zeros((t.size, 3))
    dev[:, 1] = 1.0
    res = washout(level_flight(t, f_dev=dev), load_cueing())
    assert res.tilt[-1, 0] == pytest.approx(-np.arcsin(0.5 / G), abs=1e-9)


def test_tilt_angle_limit_holds_and_is_reported():
    t = np.arange(0.0, 120.0, 1.0 / FS)
    dev = np.zeros((t.size, 3))
    dev[:, 0] = 3.5  # K f = 1.75 m/s^2 -> 10.3 deg unlimited, beyond 10 deg
    p = params_from_dict({"limits": {"specific_force_m_s2": 20.0}})
    res = washout(level_flight(t, f_dev=dev), p)
    assert np.max(res.tilt[:, 1]) < np.radians(10.0)
    ev = [e for e in res.events if e.kind == "tilt_angle"]
    assert ev and ev[0].limit == pytest.approx(np.radians(10.0))
    assert ev[0].peak == pytest.approx(np.arcsin(1.75 / G))


def _check_derivatives(d, s=slice(50, -5), rtol=2e-3, pairs=(0, 1, 2, 3), exclude=None):
    h = 1.0 / FS
    all_pairs = ((d.p_base, d.v_base), (d.v_base, d.a_base), (d.rpy, d.rpy_rate), (d.rpy_rate, d.rpy_acc))
    for i in pairs:
        x, v = all_pairs[i]
        num = np.gradient(x, h, axis=0)
        scale = np.max(np.abs(v), axis=0)
        bad = np.abs(num - v)
        if exclude is not None:
            bad[exclude] = 0.0
        err = np.max(bad[s], axis=0)
        assert np.all(err <= rtol * scale + 1e-12), (i, err, scale)


def test_velocity_and_acceleration_agree_with_derivatives_of_position():
    """Central differences of the demand's pose agree with its rates.

    Limiters off, so every channel is linear and smooth. The error of
    np.gradient is h^2/6 x^(3) (plus the O(h^2) of the rotational channel's
    differenced input): with the 0.5 Hz content here that is ~1e-3 of the
    signal's scale; allow 2e-3 for pose vs rate and 5e-3 for rate vs
    acceleration (its rotational part differences the input twice). The
    first second is left out: this flight starts with a non-zero specific
    force, and the tilt starts level, so its low-pass sees a step at t = 0
    (trapezoid-exact, but no smooth signal for central differences).
    """
    fl = smooth_flight(1)
    res = washout(fl, _no_limits(CueingParams()))
    assert res.events == ()
    _check_derivatives(res.demand, pairs=(0, 2))
    _check_derivatives(res.demand, pairs=(1, 3), rtol=5e-3)


def test_derivatives_with_tilt_rate_limit_active():
    """With the tilt-rate clamp acting, the rate stays continuous (the clamp
    is inside the filter, and the angle is the trapezoid of the clamped rate),
    but the acceleration steps to zero where the clamp engages and back where
    it lets go. A central difference straddling such a kink is off by about
    h J / 4 for a jump J, so the three samples either side of each clamp
    transition are left out; elsewhere the tolerances are those of the
    unlimited case."""
    fl = smooth_flight(1)
    res = washout(fl, load_cueing())
    assert res.loop_steps > 0
    assert any(e.kind == "tilt_rate" for e in res.events)
    near = np.zeros(len(fl), dtype=bool)
    for e in res.events:
        if e.kind.startswith("tilt"):
            for te in (e.t_start, e.t_end):
                k = int(round(te * FS))
                near[max(k - 3, 0) : k + 4] = True
    _check_derivatives(res.demand, pairs=(0, 2), exclude=near)
    _check_derivatives(res.demand, pairs=(1, 3), rtol=5e-3, exclude=near)


def test_translational_outputs_obey_the_trapezoidal_rule_exactly():
    """Bilinear p, v, a filters: p[k+1]-p[k] = h/2 (v[k]+v[k+1]) to round-off."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(2000, 3))
    p = load_cueing()
    out = [filters.apply(f.sos(FS), a[:, 0], steady=True) for f in translational_filters(p, 0)]
    pos, vel, acc = out
    h = 1.0 / FS
    np.testing.assert_allclose(np.diff(pos), h / 2 * (vel[1:] + vel[:-1]), atol=1e-13)
    np.testing.assert_allclose(np.diff(vel), h / 2 * (acc[1:] + acc[:-1]), atol=1e-12)


def _no_limits(p: CueingParams, **over) -> CueingParams:
    data = {
        "limits": {"specific_force_m_s2": 1e6, "body_rate_deg_s": 1e6},
        "tilt": {"rate_limit_deg_s": 1e6, "angle_limit_deg": 89.0},
    }
    data.update(over)
    return params_from_dict(data)


def test_demand_scales_linearly_with_gains_when_limiters_inactive():
    """Linear channels are exactly linear in the gains; the rest to first order.

    - rotation: Euler rates from the vehicle attitude times K omega: linear.
    - translation with no platform rotation (tilt off, rates zero): R_sim = I,
      so it is linear exactly.
    - the whole demand: asin, R(rpy) and the point conversion are nonlinear,
      linear to first order; with cues of 1e-3 the relative error is ~1e-3.
    """
    fl = smooth_flight(2)
    base = _no_limits(CueingParams())
    r1, r2 = washout(fl, base), washout(fl, base, scale=2.0)
    np.testing.assert_allclose(r2.rotation, 2 * r1.rotation, rtol=0, atol=1e-12)

    t = fl.t_s
    fl_f = level_flight(t, f_dev=fl.f_body - np.array([0, 0, -G]))
    p = _no_limits(CueingParams(), tilt={"enabled": False})
    a1, a2 = washout(fl_f, p), washout(fl_f, p, scale=2.0)
    np.testing.assert_allclose(a2.translation, 2 * a1.translation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a2.demand.v_base, 2 * a1.demand.v_base, rtol=0, atol=1e-12)

    small = FlightSeries(
        t, fl.rpy * 1e-3, fl.omega_body * 1e-3, np.array([0, 0, -G]) + 1e-3 * (fl.f_body - np.array([0, 0, -G]))
    )
    b1, b2 = washout(small, base, home=HOME, cg_platform=CG), washout(small, base, scale=2.0, home=HOME, cg_platform=CG)
    for x1, x2 in (
        (b1.demand.p_base - HOME[:3], b2.demand.p_base - HOME[:3]),
        (b1.demand.rpy, b2.demand.rpy),
        (b1.demand.a_base, b2.demand.a_base),
    ):
        np.testing.assert_allclose(x2, 2 * x1, rtol=0, atol=5e-3 * np.max(np.abs(x2)))


def test_limiter_saturation_is_an_event_interval():
    t = np.arange(0.0, 20.0, 1.0 / FS)
    dev = np.zeros((t.size, 3))
    dev[(t >= 2.0) & (t < 4.0), 2] = -12.0  # K f = -6 m/s^2 > knee 2 m/s^2
    res = washout(level_flight(t, f_dev=dev), load_cueing())
    ev = [e for e in res.events if e.kind == "limiter"]
    assert [e.channel for e in ev] == ["specific_force_z"]
    assert ev[0].t_start == pytest.approx(2.0) and ev[0].t_end == pytest.approx(4.0 - 1 / FS)
    assert ev[0].peak == pytest.approx(6.0) and ev[0].limit == 4.0


def test_reference_point_offset_moves_specific_force():
    """Pure yaw rate r about the IMU: a point ahead by d feels -r^2 d along x."""
    t = np.arange(0.0, 60.0, 1.0 / FS)
    w = np.zeros((t.size, 3))
    w[t > 5.0, 2] = 1.0
    p0 = params_from_dict({"tilt": {"enabled": False}})
    p1 = params_from_dict({"tilt": {"enabled": False}, "reference": {"offset_body_m": [0.5, 0, 0]}})
    fl = level_flight(t, omega=w)
    from cueing.result import moved_specific_force

    f = moved_specific_force(fl, p1.reference.offset_body_m, FS)
    np.testing.assert_allclose(f[t > 5.1, 0], -0.5, atol=1e-12)
    assert not np.allclose(washout(fl, p1).translation, washout(fl, p0).translation)


def test_attitude_replay_follows_scaled_attitude():
    """Vehicle held at 10 deg roll: replay roll = 0.5 * 10 deg (linear part of
    the 15 deg limiter); yaw step washed out by the 0.05 Hz high-pass; a static
    tilted vehicle has no acceleration, so no translation; no tilt channel."""
    t = np.arange(0.0, 200.0, 1.0 / FS)
    rpy = np.zeros((t.size, 3))
    rpy[:, 0] = np.radians(10.0)
    rpy[t > 10.0, 2] = np.radians(30.0)
    R = matrices_from_rpy(rpy)
    f = np.einsum("nji,j->ni", R, [0.0, 0.0, -G])  # R^T (0, 0, -g)
    fl = FlightSeries(t, rpy, np.zeros((t.size, 3)), f)
    p = load_cueing("attitude-replay")
    res = washout(fl, p)
    assert res.mode == "attitude_replay"
    np.testing.assert_allclose(res.demand.rpy[:, 0], np.radians(5.0), atol=1e-12)
    assert abs(res.demand.rpy[-1, 2]) < 1e-3 * np.radians(15.0)
    np.testing.assert_allclose(res.translation, 0.0, atol=1e-12)
    np.testing.assert_allclose(res.tilt, 0.0)
    same = attitude_replay(fl, p, home=np.array([0, 0, -0.45, 0, 0, 0.0]), cg_platform=CG)
    np.testing.assert_allclose(same.demand.rpy, res.demand.rpy)


def test_attitude_replay_derivatives_consistent():
    """Replayed angles through the limiter's bend: chain-rule rates agree
    with central differences to 5e-3: the replayed rates are central
    differences of the input attitude, O(h^2) consistent, and this flight
    turns at up to 2 rad/s. The first second is left out: the flight starts
    turning, the high-passed yaw starts from its steady state and its
    acceleration from rest."""
    fl = smooth_flight(4, att_std=0.1)
    res = washout(fl, load_cueing("attitude-replay"))
    assert any(e.channel.startswith("attitude_") for e in res.events)  # the bend is used
    _check_derivatives(res.demand, rtol=5e-3)


def test_nyquist_and_time_base_are_checked():
    from auditor.core.errors import ConfigError, ShapeError

    t = np.arange(0.0, 10.0, 0.5)  # 2 Hz: Nyquist 1 Hz
    p = params_from_dict({"tilt": {"lp_cutoff_hz": 1.5}})
    with pytest.raises(ConfigError, match="tilt.lp_cutoff_hz"):
        washout(level_flight(t), p)
    t = np.cumsum(np.r_[0.0, np.full(50, 0.02), np.full(50, 0.03)])
    with pytest.raises(ShapeError, match="uniform"):
        washout(level_flight(t), load_cueing())


def test_reference_point_is_home_point_plus_translation():
    """The demand is of P's origin; c = p + R c_P is the cued point."""
    fl = smooth_flight(6)
    res = washout(fl, load_cueing(), home=HOME, cg_platform=CG)
    d = res.demand
    c_b = d.p_base + np.einsum("nij,j->ni", matrices_from_rpy(d.rpy), CG)
    np.testing.assert_allclose(c_b, HOME[:3] + CG + res.translation, atol=1e-12)
    np.testing.assert_allclose(d.rpy, res.tilt + res.rotation, atol=1e-15)


@pytest.mark.parametrize("seconds", [20.0, 400.0])  # 1,000 and 20,000 samples: one chunk and several
@pytest.mark.parametrize("mode", ["classical", "attitude_replay"])
def test_demand_is_read_only_and_finite_at_every_length(seconds, mode):
    fl = smooth_flight(3, duration=seconds)
    params = dataclasses.replace(load_cueing(), mode=mode)
    d = washout(fl, params, home=HOME, cg_platform=CG).demand
    for name in d.__dataclass_fields__:
        x = getattr(d, name)
        assert not x.flags.writeable, name
        assert np.all(np.isfinite(x)), name


@pytest.mark.parametrize("branch", ["bend the few", "bend all"])
def test_the_soft_limiter_is_its_closed_form_with_its_derivatives(branch, monkeypatch):
    """``y = x`` up to the knee ``k = f L``, then ``sign(x) (k + m tanh((|x| - k) / m))``, ``m = L - k``
    (closed form, per column); ``|y| <= L`` (below L but where tanh rounds to 1); ``dy`` and ``d2y``
    are the derivatives of ``y`` (central differences, step 1e-5: error O(h^2) on derivatives of
    order one over m); ``soft_limited`` is ``soft_limit``'s value and activity bit for bit. Both of its
    ways (the bend on the samples beyond the knee alone, or on all) give the same bits."""
    from cueing import limiters
    from cueing.limiters import soft_limit, soft_limited

    other = 10**9 if branch == "bend the few" else 0
    monkeypatch.setattr(limiters, "BEND_ALL_FROM", 0 if branch == "bend the few" else 10**9)

    rng = np.random.default_rng(5)
    x = rng.normal(0, 3.0, (4000, 3))
    lim, f = np.array([1.0, 2.5, np.inf]), 0.6
    y, dy, d2y, active = soft_limit(x, lim, f)
    with np.errstate(invalid="ignore"):  # the infinite limit's column: inf - inf, never bent
        k, m = f * lim, lim - f * lim
        bent = np.sign(x) * (k + m * np.tanh((np.abs(x) - k) / m))
    want = np.where(np.abs(x) > k, bent, x)
    assert np.array_equal(active, np.abs(x) > k) and active[:, :2].any() and not active[:, 2].any()
    np.testing.assert_allclose(y, want, rtol=0, atol=1e-15)
    assert np.all(np.abs(y[:, :2]) <= lim[:2]) and np.array_equal(y[:, 2], x[:, 2])  # tanh rounds to 1 far out
    h = 1e-5
    yp, yn = soft_limit(x + h, lim, f)[0], soft_limit(x - h, lim, f)[0]
    near_knee = np.abs(np.abs(x) - k) < 2 * h  # the second derivative jumps at the knee
    np.testing.assert_allclose(dy, (yp - yn) / (2 * h), atol=1e-8)
    d2 = (yp - 2 * y + yn) / h**2
    assert np.max(np.abs(np.where(near_knee, 0.0, d2y - d2))) < 1e-3
    y2, active2 = soft_limited(x, lim, f)
    assert np.array_equal(y2, y) and np.array_equal(active2, active)
    y1, a1 = soft_limited(x[:, 0], 1.0, f)  # one column, a scalar limit
    assert np.array_equal(y1, y[:, 0]) and np.array_equal(a1, active[:, 0])
    monkeypatch.setattr(limiters, "BEND_ALL_FROM", other)
    for got, want in zip(soft_limit(x, lim, f), (y, dy, d2y, active)):
        assert np.array_equal(got, want)
