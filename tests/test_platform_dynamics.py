"""Inverse dynamics (Eqs 11-17) checked against physics.

The reference quantities here (energy, potential, positions of every body)
are computed from the pose alone with scipy's rotations and finite
differences, independently of auditor's kinematics and force code.
"""

import dataclasses

import numpy as np
import pytest
from _motion import derivative, pose_at, random_motion
from scipy.spatial.transform import Rotation

from auditor.platform import (
    PlatformDemand,
    eq17_payload,
    inverse_dynamics,
    inverse_kinematics,
    load_platform,
    payload_capacity,
)
from auditor.platform.kinematics import structure_matrices


@pytest.fixture(scope="module")
def platform():
    return load_platform()


def _bodies(platform, x):
    """Positions of every body for poses x (n, 6): an independent model.

    Returns R (n,3,3), the payload CG (n,3), the leg axes s (n,6,3), lengths
    L (n,6) and the CoMs of the rod x1 and cylinder x2 (n,6,3), all in B.
    """
    act = platform.actuator
    R = Rotation.from_euler("ZYX", x[:, [5, 4, 3]]).as_matrix()
    q = x[:, None, :3] + np.einsum("nij,kj->nki", R, platform.platform_joints)
    cg = x[:, :3] + R @ platform.payload.cg
    leg = q - platform.base_joints
    L = np.linalg.norm(leg, axis=-1)
    s = leg / L[..., None]
    x1 = platform.base_joints + (L - act.d1)[..., None] * s
    x2 = platform.base_joints + act.l2 * s
    return R, cg, s, L, x1, x2


def potential_energy(platform, x):
    """Gravity potential of payload and all twelve leg parts, J (V = -m g.x)."""
    act = platform.actuator
    g = platform.g_base
    _, cg, _, _, x1, x2 = _bodies(platform, x)
    return -(platform.payload.mass * cg @ g + act.m1 * (x1 @ g).sum(1) + act.m2 * (x2 @ g).sum(1))


def mechanism_energy(platform, params, t, h=1e-4):
    """Kinetic plus potential energy of the whole mechanism at times t, J.

    Velocities are 8th-order central differences of body positions; the
    platform's body rate is vee(R^T dR/dt); each leg part's angular velocity
    is s x ds/dt (spin about the axis carries no inertia).
    """
    act = platform.actuator
    pay = platform.payload

    def bodies(tt):
        return _bodies(platform, pose_at(params, tt)[0])

    R, cg, s, L, x1, x2 = bodies(t)
    dR, dcg, ds, _, dx1, dx2 = (derivative(lambda tt, k=k: bodies(tt)[k], t, h) for k in range(6))
    W = np.einsum("nji,njk->nik", R, dR)
    om = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
    w = np.cross(s, ds)
    w2 = (w * w).sum(-1)
    kinetic = (
        0.5 * pay.mass * (dcg * dcg).sum(-1)
        + 0.5 * np.einsum("ni,ij,nj->n", om, pay.inertia, om)
        + (0.5 * act.m1 * (dx1 * dx1).sum(-1) + 0.5 * act.m2 * (dx2 * dx2).sum(-1)).sum(1)
        + (0.5 * (act.I1c + act.I2c) * w2).sum(1)
    )
    return kinetic + potential_energy(platform, pose_at(params, t)[0])


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_exact_model_power_balance(platform, seed):
    """sum_i F_a,i L_dot_i = dE/dt (no friction, joints workless).

    dE/dt by an 8th-order difference (step 5 ms) of the independent energy.
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.5, 8.0, 80)
    demand, params = random_motion(rng, t, platform.home, trans_amp=0.04, rot_amp=0.2, omega_max=4)
    loads = inverse_dynamics(platform, demand, "exact")
    power = (loads.force * loads.kinematics.speed).sum(axis=1)
    dEdt = derivative(lambda tt: mechanism_energy(platform, params, tt), t, 5e-3)
    residual = np.abs(power - dEdt).max() / np.abs(power).max()
    assert residual < 1e-8
    # The paper model drops terms, so it does not balance (the test can fail).
    paper = inverse_dynamics(platform, demand, "paper")
    residual_paper = np.abs((paper.force * paper.kinematics.speed).sum(1) - dEdt).max()
    assert residual_paper / np.abs(power).max() > 1e3 * residual


def _tilted_poses(platform):
    home = platform.home
    poses = [home, home + [0.02, -0.01, 0.03, 0.1, -0.05, 0.2], home + [-0.03, 0.02, -0.02, -0.15, 0.12, -0.3]]
    x = np.array(poses)
    return PlatformDemand.static(np.arange(3.0), x[:, :3], x[:, 3:]), x


def test_static_equilibrium_by_virtual_work(platform):
    """At rest, for any small twist of the platform, the actuators' virtual
    work sum F_a dL equals the change in gravity potential of everything."""
    demand, x = _tilted_poses(platform)
    rng = np.random.default_rng(20)
    for model in ("paper", "exact"):
        F = inverse_dynamics(platform, demand, model).force
        for _ in range(4):
            d = rng.normal(size=6) * [0.01, 0.01, 0.01, 0.05, 0.05, 0.05]

            def along(e, d=d):
                return x + e[:, None, None] * d

            dL = derivative(
                lambda e: _bodies(platform, along(e).reshape(-1, 6))[3].reshape(len(e), 3, 6), np.zeros(1), 1e-3
            )[0]
            dV = derivative(
                lambda e: potential_energy(platform, along(e).reshape(-1, 6)).reshape(len(e), 3), np.zeros(1), 1e-3
            )[0]
            np.testing.assert_allclose((F * dL).sum(1), dV, rtol=1e-9, atol=1e-10)


def test_static_force_and_moment_balance(platform):
    """At rest the joint forces hold the payload's weight, with no net moment
    about the CG, and each leg is in equilibrium about its base joint."""
    demand, x = _tilted_poses(platform)
    loads = inverse_dynamics(platform, demand, "paper")
    kin = loads.kinematics
    F = loads.joint_force
    m, g = platform.payload.mass, platform.g_base
    np.testing.assert_allclose(F.sum(1) + m * g, 0, atol=1e-12)
    A, u = structure_matrices(platform, kin)
    np.testing.assert_allclose(np.cross(u, F).sum(1), 0, atol=1e-12)
    act = platform.actuator
    l1 = kin.length - act.d1
    s = kin.axis
    moment = (act.m1 * l1 + act.m2 * act.l2)[..., None] * np.cross(s, g) - kin.length[..., None] * np.cross(s, F)
    np.testing.assert_allclose(moment, 0, atol=1e-12)
    axial = loads.force + act.m1 * (s @ g) - (s * F).sum(-1)
    np.testing.assert_allclose(axial, 0, atol=1e-12)


def test_paper_equals_exact_at_rest(platform):
    demand, _ = _tilted_poses(platform)
    a = inverse_dynamics(platform, demand, "paper")
    b = inverse_dynamics(platform, demand, "exact")
    np.testing.assert_array_equal(a.force, b.force)
    np.testing.assert_array_equal(a.joint_force, b.joint_force)


def test_paper_differs_from_exact_by_the_dropped_terms(platform):
    """exact - paper solves Eq 15 with only the dropped terms on the right:

    the moment term dJ/dt w = 2 m1 l1 L_dot w (Eq 12) changes the transverse
    joint force by -(dJ/dt w x s)/L; the centripetal term -m1 l1 |w|^2
    (Eq 11) changes the axial offset by +m1 l1 |w|^2. Both reach the
    platform through [s; u x s] with a minus sign (they move to Eq 15's left).
    """
    rng = np.random.default_rng(30)
    demand, _ = random_motion(rng, np.linspace(0, 6, 50), platform.home, trans_amp=0.05, rot_amp=0.3, omega_max=6)
    paper = inverse_dynamics(platform, demand, "paper")
    exact = inverse_dynamics(platform, demand, "exact")
    kin = paper.kinematics
    act = platform.actuator
    l1 = kin.length - act.d1
    w = kin.omega_leg
    dJw = (2 * act.m1 * l1 * kin.speed)[..., None] * w
    d_FT = -np.cross(dJw, kin.axis) / kin.length[..., None]
    d_k = act.m1 * l1 * (w * w).sum(-1)
    d_other = d_k[..., None] * kin.axis + d_FT
    A, u = structure_matrices(platform, kin)
    rhs = -np.concatenate([d_other.sum(1), np.cross(u, d_other).sum(1)], axis=-1)
    diff = exact.force - paper.force
    np.testing.assert_allclose(np.einsum("nij,nj->ni", A, diff), rhs, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(
        exact.joint_force - paper.joint_force, diff[..., None] * kin.axis + d_k[..., None] * kin.axis + d_FT, atol=1e-12
    )
    assert np.abs(diff).max() > 1e-6  # the terms are not zero here


def _reference_forces(platform, kin, model):
    """Per-sample loop: build Eq 15 leg by leg and solve it sample by sample."""
    act, pay, g = platform.actuator, platform.payload, platform.g_base
    n = kin.length.shape[0]
    out = np.empty((n, 6))
    for j in range(n):
        R = kin.R_platform2base[j]
        om, al = R @ kin.omega_platform[j], R @ kin.alpha_platform[j]
        c = R @ pay.cg
        a_cg = kin.a_base[j] + np.cross(al, c) + np.cross(om, np.cross(om, c))
        A = np.empty((6, 6))
        b = np.r_[
            pay.mass * (a_cg - g),
            R
            @ (
                pay.inertia @ kin.alpha_platform[j]
                + np.cross(kin.omega_platform[j], pay.inertia @ kin.omega_platform[j])
            ),
        ]
        for i in range(6):
            s, L, w = kin.axis[j, i], kin.length[j, i], kin.omega_leg[j, i]
            l1 = L - act.d1
            J = act.I1c + act.I2c + act.m1 * l1**2 + act.m2 * act.l2**2
            M = (act.m1 * l1 + act.m2 * act.l2) * np.cross(s, g) - J * kin.alpha_leg[j, i]
            inertia = act.m1 * kin.acceleration[j, i]
            if model == "exact":
                M -= 2 * act.m1 * l1 * kin.speed[j, i] * w
                inertia -= act.m1 * l1 * (w @ w)
            FT = np.cross(M, s) / L
            other = (act.m1 * (g @ s) - inertia) * s + FT
            u = kin.rho_base[j, i] - c
            A[:3, i], A[3:, i] = s, np.cross(u, s)
            b -= np.r_[other, np.cross(u, other)]
        out[j] = np.linalg.solve(A, b)
    return out


@pytest.mark.parametrize("model", ["paper", "exact"])
def test_vectorised_forces_equal_reference_loop(platform, model):
    rng = np.random.default_rng(40)
    demand, _ = random_motion(rng, np.linspace(0, 5, 30), platform.home, trans_amp=0.05, rot_amp=0.3, omega_max=5)
    loads = inverse_dynamics(platform, demand, model)
    ref = _reference_forces(platform, loads.kinematics, model)
    np.testing.assert_allclose(loads.force, ref, rtol=1e-12, atol=1e-12)


def test_condition_number_and_singular_pose(platform):
    """cond matches numpy's per sample; the half-angle reading of Table 1's
    psi (all legs radial) is singular: forces NaN, condition infinite."""
    rng = np.random.default_rng(41)
    demand, _ = random_motion(rng, np.linspace(0, 2, 10), platform.home)
    loads = inverse_dynamics(platform, demand)
    A, _ = structure_matrices(platform, loads.kinematics)
    np.testing.assert_allclose(loads.condition, [np.linalg.cond(a) for a in A], rtol=1e-10)
    from auditor.platform.config import symmetric_joints

    b, p = symmetric_joints(0.25, [0, 120, 240], 110, 0.2, [60, 180, 300], 10)
    radial = platform.replace_unchecked(base_joints=b, platform_joints=p)  # singular: no file may describe it
    bad = inverse_dynamics(radial, PlatformDemand.static([0.0, 1.0], platform.home[:3], [0, 0, 0]))
    assert np.all(np.isnan(bad.force)) and np.all(bad.condition > 1e12)


def test_eq17_round_trip_and_capacity(platform):
    """Eq 17 gives back the payload mass from one leg's force; the capacity
    mass, put back into the model, puts the binding leg exactly at the force
    limit and every other leg within it, and 1% more mass breaks it."""
    rng = np.random.default_rng(50)
    demand, _ = random_motion(rng, np.linspace(0, 6, 200), platform.home, trans_amp=0.05, rot_amp=0.3, omega_max=6)
    kin = inverse_kinematics(platform, demand)
    F = inverse_dynamics(platform, kin).force
    for leg in (0, 3):
        mass, forces = eq17_payload(platform, kin, leg, F[:, leg])
        np.testing.assert_allclose(mass, platform.payload.mass, rtol=1e-10)
        np.testing.assert_allclose(forces, F, rtol=1e-10, atol=1e-10)

    cap = payload_capacity(platform, kin)
    assert cap.mass is not None and cap.mass > platform.payload.mass
    heavy = dataclasses.replace(platform, payload=dataclasses.replace(platform.payload, mass=cap.mass))
    Fh = inverse_dynamics(heavy, kin).force
    fmax = platform.actuator.max_force
    assert Fh[cap.sample, cap.leg] == pytest.approx(cap.force, rel=1e-12)
    assert np.abs(Fh).max() <= fmax * (1 + 1e-12)
    m17, _ = eq17_payload(platform, kin, cap.leg, cap.force)
    assert m17[cap.sample] == pytest.approx(cap.mass, rel=1e-10)
    heavier = dataclasses.replace(platform, payload=dataclasses.replace(platform.payload, mass=1.01 * cap.mass))
    assert np.abs(inverse_dynamics(heavier, kin).force).max() > fmax


def test_condition_bounds_hold_and_certification_keeps_pass_fail(platform):
    """Weyl's bound is never below the true condition number; certified loads
    agree with exact ones wherever a sample could exceed the threshold."""
    from auditor.platform.dynamics import condition_bounds

    rng = np.random.default_rng(60)
    demand, _ = random_motion(rng, np.linspace(0, 20, 400), platform.home, trans_amp=0.08, rot_amp=0.5)
    exact = inverse_dynamics(platform, demand)
    bound = condition_bounds(platform, exact.kinematics)
    assert np.all(bound >= exact.condition * (1 - 1e-12))
    assert 0.0 < np.isfinite(bound).mean() < 1.0  # near home the bound is finite; far out, not
    thr = float(np.median(exact.condition))  # both sides of the threshold occur
    fast = inverse_dynamics(platform, demand, certify_below=thr)
    assert np.all(fast.condition >= exact.condition * (1 - 1e-12))
    np.testing.assert_array_equal(fast.condition > thr, exact.condition > thr)
    np.testing.assert_array_equal(fast.force, exact.force)
