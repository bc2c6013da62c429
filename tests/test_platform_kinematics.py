"""Inverse kinematics (Eqs 1-10) against finite differences, closed forms
and a per-sample reference written independently of the vectorised code."""

import numpy as np
import pytest
from _motion import derivative, pose_at, random_motion
from scipy.spatial.transform import Rotation

from auditor.core import frames
from auditor.platform import PlatformDemand, demand_about_point, inverse_kinematics, load_platform


@pytest.fixture(scope="module")
def platform():
    return load_platform()


def _demand_at(params, t):
    x, v, a = pose_at(params, t)
    return PlatformDemand(t, x[:, :3], x[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])


def test_rotation_matches_scipy_zyx():
    """Eq 2 is intrinsic Z-Y-X (yaw, pitch, roll): scipy's 'ZYX'."""
    rng = np.random.default_rng(1)
    rpy = rng.uniform(-1.5, 1.5, size=(50, 3))
    ref = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    np.testing.assert_allclose(frames.matrices_from_rpy(rpy), ref, rtol=0, atol=1e-15)


def test_rotate_equals_the_matrices_and_trig_once_equals_trig_each_time():
    """frames.rotate is R(rpy) v written out; every function given an
    EulerTrig returns exactly what it returns for the angles themselves."""
    rng = np.random.default_rng(3)
    rpy, v, w, acc = (rng.uniform(-1.5, 1.5, size=(40, 3)) for _ in range(4))
    R = frames.matrices_from_rpy(rpy)
    c = np.array([0.1, -0.2, 0.3])
    rv, rc = frames.rotate(rpy, v, c)
    np.testing.assert_allclose(rv, np.einsum("nij,nj->ni", R, v), rtol=0, atol=1e-15)
    np.testing.assert_allclose(rc, R @ c, rtol=0, atol=1e-15)
    trig = frames.EulerTrig(rpy)
    for fn, args in (
        (frames.matrices_from_rpy, ()),
        (frames.rate_matrices_from_rpy, ()),
        (frames.body_rates_from_euler_rates, (w,)),
        (frames.euler_rates_from_body_rates, (w,)),
        (frames.rate_matrix_derivatives, (w,)),
        (frames.body_accelerations_from_euler, (w, acc)),
        (frames.euler_accelerations_from_body, (w, acc)),
    ):
        np.testing.assert_array_equal(fn(trig, *args), fn(rpy, *args), err_msg=fn.__name__)
    np.testing.assert_array_equal(frames.rotate(trig, v)[0], rv)


def test_euler_rate_maps_invert_each_other():
    rng = np.random.default_rng(2)
    rpy = rng.uniform(-1.2, 1.2, size=(100, 3))
    w = rng.normal(size=(100, 3))
    back = frames.body_rates_from_euler_rates(rpy, frames.euler_rates_from_body_rates(rpy, w))
    np.testing.assert_allclose(back, w, rtol=1e-12, atol=1e-12)
    acc = rng.normal(size=(100, 3))
    rate = rng.normal(size=(100, 3))
    alpha = frames.body_accelerations_from_euler(rpy, rate, acc)
    np.testing.assert_allclose(frames.euler_accelerations_from_body(rpy, rate, alpha), acc, atol=1e-11)


def test_written_out_rates_equal_the_matrices_of_eq8():
    """body_rates and body_accelerations are Eq 8's E rpy_rate and its
    derivative E rpy_acc + E_dot rpy_rate, written out for speed."""
    rng = np.random.default_rng(7)
    rpy, rate, acc = (rng.uniform(-1.2, 1.2, size=(50, 3)) for _ in range(3))
    E = frames.rate_matrices_from_rpy(rpy)
    Ed = frames.rate_matrix_derivatives(rpy, rate)
    np.testing.assert_allclose(
        frames.body_rates_from_euler_rates(rpy, rate), np.einsum("nij,nj->ni", E, rate), atol=1e-15
    )
    np.testing.assert_allclose(
        frames.body_accelerations_from_euler(rpy, rate, acc),
        np.einsum("nij,nj->ni", E, acc) + np.einsum("nij,nj->ni", Ed, rate),
        atol=1e-14,
    )


def test_body_rate_is_skew_of_rdot():
    """omega_body from Eq 8 equals vee(R^T dR/dt), with dR/dt by differences."""
    rng = np.random.default_rng(3)
    demand, params = random_motion(rng, np.linspace(0, 5, 40), np.zeros(6), rot_amp=0.8)

    def R(t):
        return frames.matrices_from_rpy(pose_at(params, t)[0][:, 3:])

    t = demand.t_s
    W = np.einsum("nji,njk->nik", R(t), derivative(R, t, 1e-3))
    omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    ref = frames.body_rates_from_euler_rates(demand.rpy, demand.rpy_rate)
    np.testing.assert_allclose(omega, ref, rtol=0, atol=1e-9)


def test_derivatives_match_finite_differences(platform):
    """L_dot, L_ddot, w and alpha_leg against 8th-order differences of L and s."""
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 6.0, 60)
    demand, params = random_motion(rng, t, platform.home)
    kin = inverse_kinematics(platform, demand)
    h = 1e-3

    def k_at(tt):
        return inverse_kinematics(platform, _demand_at(params, tt))

    np.testing.assert_allclose(derivative(lambda tt: k_at(tt).length, t, h), kin.speed, atol=1e-10)
    np.testing.assert_allclose(derivative(lambda tt: k_at(tt).speed, t, h), kin.acceleration, atol=1e-9)
    s_dot = derivative(lambda tt: k_at(tt).axis, t, h)
    np.testing.assert_allclose(np.cross(kin.axis, s_dot), kin.omega_leg, atol=1e-10)
    w_dot = derivative(lambda tt: k_at(tt).omega_leg, t, h)
    np.testing.assert_allclose(w_dot, kin.alpha_leg, atol=1e-9)
    # the motion is not trivial: speeds of cm/s, angular rates of 0.1 rad/s
    assert np.abs(kin.speed).max() > 0.01 and np.abs(kin.omega_leg).max() > 0.05


def _reference_ik(platform, d):
    """Per-sample, per-leg loop of Eqs 1-10 with scipy's rotation."""
    n = len(d)
    out = {k: np.empty((n, 6)) for k in ("L", "Ld", "Ldd")}
    out.update({k: np.empty((n, 6, 3)) for k in ("s", "w", "al")})
    for j in range(n):
        roll, pitch, yaw = d.rpy[j]
        R = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
        cf, sf, ct, st = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
        E = np.array([[1, 0, -st], [0, cf, sf * ct], [0, -sf, cf * ct]])  # Eq 8
        fd, td = d.rpy_rate[j, 0], d.rpy_rate[j, 1]
        Ed = np.array(
            [
                [0, 0, -ct * td],
                [0, -sf * fd, cf * ct * fd - sf * st * td],
                [0, -cf * fd, -sf * ct * fd - cf * st * td],
            ]
        )
        om = R @ (E @ d.rpy_rate[j])
        al = R @ (E @ d.rpy_acc[j] + Ed @ d.rpy_rate[j])
        for i in range(6):
            rho = R @ platform.platform_joints[i]
            Lv = d.p_base[j] + rho - platform.base_joints[i]
            L = np.linalg.norm(Lv)
            s = Lv / L
            qd = d.v_base[j] + np.cross(om, rho)
            qdd = d.a_base[j] + np.cross(al, rho) + np.cross(om, np.cross(om, rho))
            Ld = s @ qd
            w = np.cross(s, qd) / L
            out["L"][j, i], out["Ld"][j, i] = L, Ld
            out["Ldd"][j, i] = s @ qdd + L * (w @ w)
            out["s"][j, i], out["w"][j, i] = s, w
            out["al"][j, i] = (np.cross(s, qdd) - 2 * Ld * w) / L
    return out


def test_vectorised_equals_reference_loop(platform):
    rng = np.random.default_rng(5)
    demand, _ = random_motion(rng, np.linspace(0, 4, 25), platform.home, rot_amp=0.3)
    kin = inverse_kinematics(platform, demand)
    ref = _reference_ik(platform, demand)
    for got, key in [
        (kin.length, "L"),
        (kin.speed, "Ld"),
        (kin.acceleration, "Ldd"),
        (kin.axis, "s"),
        (kin.omega_leg, "w"),
        (kin.alpha_leg, "al"),
    ]:
        np.testing.assert_allclose(got, ref[key], rtol=1e-12, atol=1e-12, err_msg=key)


def test_home_lengths_closed_form(platform):
    """At home every leg has length sqrt(rb^2 + rp^2 - 2 rb rp cos 30deg + h^2).

    Table 1: base joints 27.5 deg either side of 0/120/240, platform joints
    2.5 deg either side of 60/180/300, so each leg spans 30 deg of azimuth.
    """
    kin = inverse_kinematics(platform, PlatformDemand.static([0.0], platform.home[:3], [0, 0, 0]))
    L = np.sqrt(0.25**2 + 0.2**2 - 2 * 0.25 * 0.2 * np.cos(np.pi / 6) + 0.45**2)
    np.testing.assert_allclose(kin.length, L, rtol=1e-14)


def test_pure_yaw_symmetry(platform):
    """Yaw psi about the centre: legs 1, 3, 5 span 30+psi deg, legs 2, 4, 6 span
    30-psi deg, so each triple stays equal, L^2 follows the closed form, and
    near home the two triples move at equal and opposite speed."""
    t = np.linspace(0, 2, 21)
    psi = 0.2 * np.sin(t)
    rpy = np.stack([0 * t, 0 * t, psi], axis=1)
    rate = np.stack([0 * t, 0 * t, 0.2 * np.cos(t)], axis=1)
    p = np.broadcast_to(platform.home[:3], (21, 3))
    z = np.zeros((21, 3))
    kin = inverse_kinematics(platform, PlatformDemand(t, p, rpy, z, rate, z, z))
    L = kin.length
    gap = np.deg2rad(30.0)
    for legs, sign in (([0, 2, 4], +1), ([1, 3, 5], -1)):
        L2 = 0.25**2 + 0.2**2 - 2 * 0.25 * 0.2 * np.cos(gap + sign * psi) + 0.45**2
        np.testing.assert_allclose(L[:, legs] ** 2, np.repeat(L2[:, None], 3, 1), rtol=1e-13)
    # at t = 0 (psi = 0, max yaw rate) all six legs move at the same |speed|
    np.testing.assert_allclose(np.abs(kin.speed[0]), np.abs(kin.speed[0, 0]), rtol=1e-12)
    assert np.all(kin.speed[0, [0, 2, 4]] > 0) and np.all(kin.speed[0, [1, 3, 5]] < 0)


def test_demand_about_point_keeps_the_point_fixed(platform):
    """Rotating about c: P's origin moves, but p + R c stays where c was,
    with zero velocity and acceleration (checked by differences)."""
    rng = np.random.default_rng(6)
    t = np.linspace(0, 5, 30)
    c = platform.payload.cg
    c_home = platform.home[:3] + c
    _, params = random_motion(rng, t, np.r_[c_home, 0, 0, 0], trans_amp=0.0)

    def about(tt):
        x, v, a = pose_at(params, tt)
        pt = PlatformDemand(tt, x[:, :3], x[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])
        return demand_about_point(pt, c)

    d = about(t)
    R = frames.matrices_from_rpy(d.rpy)
    np.testing.assert_allclose(d.p_base + R @ c, np.broadcast_to(c_home, (30, 3)), atol=1e-15)
    np.testing.assert_allclose(derivative(lambda tt: about(tt).p_base, t, 1e-3), d.v_base, atol=1e-10)
    np.testing.assert_allclose(derivative(lambda tt: about(tt).v_base, t, 1e-3), d.a_base, atol=1e-9)
    assert np.abs(d.v_base).max() > 1e-3
