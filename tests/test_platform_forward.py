"""Forward kinematics (``pose_from_lengths``) and the analytic leg Jacobian, against the inverse
kinematics, finite differences and the leg speeds of Eq 6.

Poses are drawn inside the workspace: random offsets from home (seeded numpy, and hypothesis where
it is installed) kept when every leg is inside its stroke and Eq 15's matrix is well conditioned.
"""

import numpy as np
import pytest

from auditor.core import frames
from auditor.core.demand import PlatformDemand
from auditor.platform import inverse_kinematics, leg_jacobian, leg_lengths, load_platform, pose_from_lengths

PLATFORM = load_platform()
HOME = np.asarray(PLATFORM.home, dtype=float)
#: Offsets from home the draws span (m, m, m, rad, rad, rad): beyond Table 1's stroke on every axis.
SPAN = np.array([0.08, 0.08, 0.08, 0.35, 0.35, 0.5])


def _inside(poses):
    """The poses whose every leg is inside the stroke, away from its ends, and whose leg Jacobian is
    well conditioned (far from a singularity, where the pose is not locally unique)."""
    a = PLATFORM.actuator
    L = leg_lengths(PLATFORM, poses)
    ok = np.all((a.min_length + 0.005 < L) & (a.max_length - 0.005 > L), axis=1)
    cond = np.linalg.cond(leg_jacobian(PLATFORM, poses))
    return poses[ok & (cond < 1e3)]


def _workspace_poses(n, seed):
    rng = np.random.default_rng(seed)
    return _inside(HOME + rng.uniform(-1, 1, (20 * n, 6)) * SPAN)[:n]


def test_leg_lengths_are_the_inverse_kinematics():
    """leg_lengths is Eq 1, as inverse_kinematics computes it (its own code path)."""
    poses = _workspace_poses(200, 1)
    demand = PlatformDemand.static(np.arange(len(poses), dtype=float), poses[:, :3], poses[:, 3:])
    np.testing.assert_allclose(leg_lengths(PLATFORM, poses), inverse_kinematics(PLATFORM, demand).length,
                               rtol=0, atol=1e-15)  # fmt: skip
    one = np.vstack([leg_lengths(PLATFORM, p) for p in poses[:50]])  # the single-pose path
    np.testing.assert_allclose(one, inverse_kinematics(PLATFORM, demand).length[:50], rtol=0, atol=1e-15)


def test_forward_inverts_the_inverse_to_1e_9_from_home_and_from_the_frame_before():
    """For poses across the workspace, the pose found from the legs' lengths is the pose, to 1e-9 (m,
    rad): from home (up to ~8 cm and ~0.4 rad away), and from a pose one 60 Hz frame of a fast motion
    earlier (1 mm, 5 mrad) in at most 3 Newton steps."""
    poses = _workspace_poses(300, 2)
    assert len(poses) == 300
    lengths = leg_lengths(PLATFORM, poses)
    far = np.max(np.abs(poses - HOME), axis=0)
    assert np.all(far[:3] > 0.04) and np.all(far[3:] > 0.2)  # the draws do span the workspace
    for pose, L in zip(poses, lengths):
        np.testing.assert_allclose(pose_from_lengths(PLATFORM, L, HOME), pose, rtol=0, atol=1e-9)
    rng = np.random.default_rng(3)
    for pose, L in zip(poses[:100], lengths[:100]):
        guess = pose + rng.uniform(-1, 1, 6) * [1e-3, 1e-3, 1e-3, 5e-3, 5e-3, 5e-3]
        np.testing.assert_allclose(pose_from_lengths(PLATFORM, L, guess, iterations=3), pose, rtol=0, atol=1e-9)


def test_the_analytic_jacobian_is_the_lengths_derivative():
    """Against central differences of leg_lengths (step 1e-6; truncation ~1e-12, rounding ~1e-10)."""
    poses = _workspace_poses(100, 4)
    h = 1e-6
    fd = np.stack([(leg_lengths(PLATFORM, poses + h * e) - leg_lengths(PLATFORM, poses - h * e)) / (2 * h)
                   for e in np.eye(6)], axis=-1)  # fmt: skip
    np.testing.assert_allclose(leg_jacobian(PLATFORM, poses), fd, rtol=0, atol=1e-8)


def test_the_jacobian_maps_pose_rates_to_the_leg_speeds_of_eq_6():
    """dL/dt = J(pose) d(pose)/dt, where Eq 6 gives dL/dt = s . (v + omega x rho) with omega from the
    Euler rates (Eq 8): inverse_kinematics' speeds, computed without the Jacobian."""
    poses = _workspace_poses(100, 5)
    rng = np.random.default_rng(6)
    rates = rng.uniform(-1, 1, poses.shape) * [0.1, 0.1, 0.1, 0.5, 0.5, 0.5]
    z = np.zeros((len(poses), 3))
    demand = PlatformDemand(np.arange(len(poses), dtype=float), poses[:, :3], poses[:, 3:], rates[:, :3],
                            rates[:, 3:], z, z)  # fmt: skip
    speed = inverse_kinematics(PLATFORM, demand).speed
    np.testing.assert_allclose(np.einsum("nij,nj->ni", leg_jacobian(PLATFORM, poses), rates), speed,
                               rtol=0, atol=1e-13)  # fmt: skip


def test_the_jacobian_at_home_by_hand():
    """At home (level, yaw 0) the attitude columns are rho_i x s_i itself (E is the identity): the
    legs' moments about P's origin, computed here from the joints alone."""
    J = leg_jacobian(PLATFORM, HOME)[0]
    R = frames.matrices_from_rpy(HOME[None, 3:])[0]
    rho = PLATFORM.platform_joints @ R.T
    leg = HOME[:3] + rho - PLATFORM.base_joints
    s = leg / np.linalg.norm(leg, axis=1)[:, None]
    assert np.allclose(HOME[3:], 0.0)
    np.testing.assert_allclose(J, np.hstack([s, np.cross(rho, s)]), rtol=0, atol=1e-15)


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6))
def test_forward_inverts_the_inverse_anywhere_inside_the_workspace(unit):
    pose = HOME + np.asarray(unit) * SPAN
    if len(_inside(pose[None])) == 0:
        return  # outside the stroke or near a singularity: not a pose of the workspace
    L = leg_lengths(PLATFORM, pose)[0]
    np.testing.assert_allclose(pose_from_lengths(PLATFORM, L, HOME), pose, rtol=0, atol=1e-9)
