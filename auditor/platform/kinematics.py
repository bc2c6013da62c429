"""Inverse kinematics of the Stewart platform (paper Eqs 1-10).

Everything is vectorised over samples: a demand of n samples gives per-leg
arrays of shape (n, 6) and (n, 6, 3). Vectors are expressed in the base
frame B unless the name says otherwise.

For leg i, with ``rho_i = R r_i`` the platform joint relative to P's origin::

    q_i    = p + rho_i                    L_i s_i = q_i - b_i            (Eq 1)
    dq_i   = v + omega x rho_i            L_dot  = s . dq_i              (Eq 6)
                                          w      = s x dq_i / L
    ddq_i  = a + alpha x rho_i + omega x (omega x rho_i)                 (Eq 10)
             L_ddot = s . ddq_i + L |w|^2
             alpha_leg = (s x ddq_i - 2 L_dot w) / L

``w`` and ``alpha_leg`` are the leg's angular velocity and acceleration
perpendicular to its axis (spin about the axis carries no inertia).

Forward kinematics (:func:`pose_from_lengths`, the pose whose legs have given
lengths) is Newton's method on :func:`leg_lengths` with the analytic leg
Jacobian :func:`leg_jacobian`.
"""

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core import frames
from auditor.core.demand import PlatformDemand
from auditor.platform import _fast

if TYPE_CHECKING:  # the name only, for the signatures: auditor.platform.config imports this module
    from auditor.platform.config import Platform


@dataclass(frozen=True)
class LegKinematics:
    """Motion of the platform and of every leg, per sample.

    Attributes
    ----------
    length, speed, acceleration : ndarray, shape (n, 6)
        L (m), dL/dt (m/s) and d2L/dt2 (m/s^2) of each leg.
    axis : ndarray, shape (n, 6, 3)
        Unit vector s from base joint to platform joint, in B. This and the
        other (n, 6, 3) arrays are stored component-major (``axis[..., k]``
        is contiguous), the layout the model's arithmetic works in, at every
        length; the others are C-contiguous.
    omega_leg, alpha_leg : ndarray, shape (n, 6, 3)
        Leg angular velocity (rad/s) and acceleration (rad/s^2), in B,
        perpendicular to the axis.
    rho_base : ndarray, shape (n, 6, 3)
        Platform joints relative to P's origin, ``R r_i``, in B, m.
    R_platform2base : ndarray, shape (n, 3, 3)
        Rotation matrix of P's axes to B's (``v_B = R v_P``), Eq 2.
    omega_platform, alpha_platform : ndarray, shape (n, 3)
        Platform angular velocity (rad/s) and acceleration (rad/s^2) in P
        axes (the paper's ``omega_P^P``, Eq 7).
    a_base : ndarray, shape (n, 3)
        Acceleration of P's origin in B, m/s^2 (from the demand).
    """

    length: NDArray
    speed: NDArray
    acceleration: NDArray
    axis: NDArray = field(metadata=_fast.COMPONENT_MAJOR)
    omega_leg: NDArray = field(metadata=_fast.COMPONENT_MAJOR)
    alpha_leg: NDArray = field(metadata=_fast.COMPONENT_MAJOR)
    rho_base: NDArray = field(metadata=_fast.COMPONENT_MAJOR)
    R_platform2base: NDArray
    omega_platform: NDArray
    alpha_platform: NDArray
    a_base: NDArray


def inverse_kinematics(platform: "Platform", demand: PlatformDemand, *, compiled: bool = False) -> LegKinematics:
    """Leg lengths, rates and angular motion for a pose trajectory.

    Parameters
    ----------
    platform : Platform
        Joints ``base_joints`` (6, 3) in B and ``platform_joints`` (6, 3) in P.
    demand : PlatformDemand
        Pose of P in B and its first and second derivatives, n samples.
    compiled : bool
        Run the compiled (numba) kernels rather than numpy: the same numbers
        to round-off, faster on long demands, ~1 s to load the first time in
        a process (:mod:`auditor.platform._fast`).

    Returns
    -------
    LegKinematics
        See its attributes; per-leg arrays have shape (n, 6) or (n, 6, 3).

    Examples
    --------
    >>> from auditor.platform import load_platform
    >>> pf = load_platform()
    >>> kin = inverse_kinematics(pf, pf.home_demand)
    >>> kin.length.shape
    (1, 6)
    """
    return _fast.map_chunks(lambda sl: _chunk(platform, demand.rows(sl), compiled), len(demand))


def _chunk(platform: "Platform", d: PlatformDemand, compiled: bool = False) -> LegKinematics:
    """:func:`inverse_kinematics` on one chunk (the kernel is :func:`auditor.platform._fast.kinematics`)."""
    return LegKinematics(
        **_fast.kinematics(platform, d.rpy, d.rpy_rate, d.rpy_acc, d.p_base, d.v_base, d.a_base, compiled)
    )


def reference_kinematics(platform: "Platform", demand: PlatformDemand) -> LegKinematics:
    """:func:`inverse_kinematics` written plainly, to be read against the paper.

    The oracle of the fast kernel in the tests; the equations are those of
    the module docstring, on (n, 6, 3) arrays with ``np.cross`` and
    ``einsum``. Same arguments and result (C-contiguous arrays).
    """
    R = frames.matrices_from_rpy(demand.rpy)  # Eq 2
    omega_p = frames.body_rates_from_euler_rates(demand.rpy, demand.rpy_rate)  # Eq 8
    alpha_p = frames.body_accelerations_from_euler(demand.rpy, demand.rpy_rate, demand.rpy_acc)
    omega = np.einsum("nij,nj->ni", R, omega_p)[:, None, :]  # in B, broadcast over legs
    alpha = np.einsum("nij,nj->ni", R, alpha_p)[:, None, :]
    p, v, a = (x[:, None, :] for x in (demand.p_base, demand.v_base, demand.a_base))
    rho = np.einsum("nij,kj->nki", R, platform.platform_joints)  # R r_i
    leg = p + rho - platform.base_joints  # L s = q - b (Eq 1)
    L = np.linalg.norm(leg, axis=-1)
    s = leg / L[..., None]
    dq = v + np.cross(omega, rho)  # Eq 6
    L_dot = np.einsum("nki,nki->nk", s, dq)
    w = np.cross(s, dq) / L[..., None]
    ddq = a + np.cross(alpha, rho) + np.cross(omega, np.cross(omega, rho))  # Eq 10
    L_ddot = np.einsum("nki,nki->nk", s, ddq) + L * np.einsum("nki,nki->nk", w, w)
    alpha_leg = (np.cross(s, ddq) - 2.0 * L_dot[..., None] * w) / L[..., None]
    return LegKinematics(
        length=L,
        speed=L_dot,
        acceleration=L_ddot,
        axis=s,
        omega_leg=w,
        alpha_leg=alpha_leg,
        rho_base=rho,
        R_platform2base=R,
        omega_platform=omega_p,
        alpha_platform=alpha_p,
        a_base=np.asarray(demand.a_base),
    )


def structure_matrices(platform: "Platform", kin: LegKinematics) -> tuple[NDArray, NDArray]:
    """Eq 15's matrix ``[s; u x s]`` per sample, with moment arms about the CG.

    Parameters
    ----------
    platform : Platform
        Its payload's CG ``c`` (m, in P) is the moments' origin.
    kin : LegKinematics
        The legs' axes ``s`` and joint arms ``rho = R r`` (in B), n samples.

    Returns
    -------
    A : ndarray, shape (n, 6, 6)
        Column i is leg i's unit force and its moment about the payload CG:
        ``A[:, :3, i] = s_i``, ``A[:, 3:, i] = u_i x s_i`` with
        ``u_i = R (r_i - c)`` in B, m.
    u : ndarray, shape (n, 6, 3)
        The moment arms ``u_i``, m.
    """
    return _fast.structure_matrices(platform.payload.cg, kin)


def reference_structure_matrices(platform: "Platform", kin: LegKinematics) -> tuple[NDArray, NDArray]:
    """:func:`structure_matrices` written plainly (the kernel's oracle)."""
    u = kin.rho_base - (kin.R_platform2base @ platform.payload.cg)[:, None, :]
    A = np.concatenate([kin.axis, np.cross(u, kin.axis)], axis=-1).transpose(0, 2, 1)
    return A, u


# --- forward kinematics ---------------------------------------------------------


def _legs(platform: "Platform", pose: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Lengths (n, 6), unit axes s (n, 6, 3), joint arms rho = R r (n, 6, 3) and R (n, 3, 3) at ``pose``."""
    pose = np.asarray(pose, dtype=float).reshape(-1, 6)
    R = frames.matrices_from_rpy(pose[:, 3:])
    rho = np.einsum("nij,kj->nki", R, platform.platform_joints)
    leg = pose[:, None, :3] + rho - platform.base_joints  # L s = q - b (Eq 1)
    L = np.sqrt(np.einsum("nki,nki->nk", leg, leg))
    return L, leg / L[..., None], rho, R


def leg_lengths(platform: "Platform", pose: ArrayLike) -> NDArray:
    """The six actuator lengths (m) at each pose, Eq 1.

    Parameters
    ----------
    platform : Platform
        Joints ``base_joints`` (6, 3) in B and ``platform_joints`` (6, 3) in P, m.
    pose : array_like, shape (6,) or (n, 6)
        x, y, z (m) of P's origin in B and roll, pitch, yaw (rad, ZYX) of P in B.

    Returns
    -------
    ndarray, shape (n, 6)
        ``L_i = |p + R r_i - b_i|``, m (n = 1 for one pose).
    """
    pose = np.asarray(pose, dtype=float)
    if pose.shape == (6,):  # one pose (the emulator's each packet): the single-pose arithmetic
        return _one_pose(pose, platform.platform_joints.T, platform.base_joints.T, jacobian=False)[0][None]
    return _legs(platform, pose)[0]


def leg_jacobian(platform: "Platform", pose: ArrayLike) -> NDArray:
    """``d L_i / d pose_j`` at each pose: the analytic leg Jacobian, shape (n, 6, 6).

    Row i is leg i; columns are x, y, z (m/m) and roll, pitch, yaw (m/rad),
    the pose as :func:`leg_lengths` takes it.

    Derivation, in docs/model.md's frames (B, z down) and Euler convention
    (``R = Rz(yaw) Ry(pitch) Rx(roll)``, P to B). With ``rho_i = R r_i``,
    ``L_i s_i = p + rho_i - b_i`` and ``L_i^2 = |p + rho_i - b_i|^2``, so
    ``dL_i = s_i . (dp + d rho_i)``:

    - position: ``dL_i/dp = s_i`` (the unit leg vector, in B);
    - attitude: each Euler angle turns P about an axis fixed in B at that
      instant, ``dR/dangle_j = [e_j]x R``, so ``d rho_i/dangle_j = e_j x rho_i``
      and ``dL_i/dangle_j = s_i . (e_j x rho_i) = e_j . (rho_i x s_i)``, with
      the axes in B ``e_roll = Rz Ry x = (cos yaw cos pitch, sin yaw cos
      pitch, -sin pitch)``, ``e_pitch = Rz y = (-sin yaw, cos yaw, 0)`` and
      ``e_yaw = z = (0, 0, 1)``.

    Singular where the legs' Plücker lines are dependent (Eq 15's matrix is
    singular there too); the tests hold it to finite differences.

    Parameters
    ----------
    platform : Platform
        Joints ``base_joints`` (6, 3) in B and ``platform_joints`` (6, 3) in P, m.
    pose : array_like, shape (6,) or (n, 6)
        x, y, z (m) of P's origin in B and roll, pitch, yaw (rad, ZYX) of P in B.

    Returns
    -------
    ndarray, shape (n, 6, 6)
        ``J[:, i, j] = d L_i / d pose_j``: m/m for x, y, z, m/rad for roll,
        pitch, yaw (n = 1 for one pose).
    """
    _, s, rho, _ = _legs(platform, pose)
    return _jacobian(np.asarray(pose, dtype=float).reshape(-1, 6), s, rho)


def _jacobian(pose: NDArray, s: NDArray, rho: NDArray) -> NDArray:
    cp, sp = np.cos(pose[:, 4]), np.sin(pose[:, 4])
    cy, sy = np.cos(pose[:, 5]), np.sin(pose[:, 5])
    zero, one = np.zeros_like(cp), np.ones_like(cp)
    E = np.stack([np.stack([cy * cp, sy * cp, -sp], -1), np.stack([-sy, cy, zero], -1),
                  np.stack([zero, zero, one], -1)], axis=-1)  # fmt: skip  # columns e_roll, e_pitch, e_yaw (n, 3, 3)
    arm = np.cross(rho, s)  # rho_i x s_i (n, 6, 3)
    return np.concatenate([s, np.einsum("nki,nij->nkj", arm, E)], axis=-1)


def pose_from_lengths(
    platform: "Platform", lengths: ArrayLike, guess: ArrayLike, iterations: int = 20, tol_m: float = 1e-12
) -> NDArray:
    """Forward kinematics: the pose whose six legs have ``lengths``, by Newton's method from ``guess``.

    Parameters
    ----------
    platform : Platform
        Joints ``base_joints`` (6, 3) in B and ``platform_joints`` (6, 3) in P, m.
    lengths : array_like, shape (6,)
        Actuator lengths, m.
    guess : array_like, shape (6,)
        A pose near the answer (as :func:`leg_lengths` takes it): the last
        known pose. From the pose one frame earlier two or three iterations
        converge (Newton's method converges quadratically this close).
    iterations : int
        At most this many Newton steps.
    tol_m : float
        Stop once every leg is within this of its length, m, or after a step
        smaller than 1e-6 (m, rad), which leaves an error of ~1e-11.

    Returns
    -------
    ndarray, shape (6,)
        The pose: x, y, z (m) and roll, pitch, yaw (rad) of P in B. Which of
        the several poses with these lengths is found depends on ``guess``:
        the one connected to it.
    """
    pose = np.asarray(guess, dtype=float).reshape(6).copy()
    target = np.asarray(lengths, dtype=float).reshape(6)
    rT, bT = np.asarray(platform.platform_joints).T.copy(), np.asarray(platform.base_joints).T.copy()
    for _ in range(iterations):
        L, jac = _one_pose(pose, rT, bT)
        assert jac is not None
        miss = target - L
        if np.max(np.abs(miss)) < tol_m:
            break
        step = np.linalg.solve(jac, miss)
        pose += step
        if np.max(np.abs(step)) < _LAST_STEP:  # quadratic convergence: what is left is ~ step^2, far below tol_m
            break
    return pose


#: A Newton step smaller than this (m, rad) is the last one taken: Newton's error after it is of the
#: order of its square over the legs' length (~1e-11 m, rad for legs of a few decimetres).
_LAST_STEP = 1e-6


def _one_pose(pose: NDArray, rT: NDArray, bT: NDArray, jacobian: bool = True) -> tuple[NDArray, NDArray | None]:
    """:func:`leg_lengths` and :func:`leg_jacobian` at one pose (6,), with the joints given as
    (3, 6) arrays (``rT = r.T``, ``bT = b.T``): the same arithmetic on 3 x 6 arrays without the
    batch machinery, which costs more than the arithmetic at n = 1."""
    cf, sf = math.cos(pose[3]), math.sin(pose[3])
    cp, sp = math.cos(pose[4]), math.sin(pose[4])
    cy, sy = math.cos(pose[5]), math.sin(pose[5])
    R = np.array([[cy * cp, cy * sp * sf - sy * cf, cy * sp * cf + sy * sf],
                  [sy * cp, sy * sp * sf + cy * cf, sy * sp * cf - cy * sf],
                  [-sp, cp * sf, cp * cf]])  # fmt: skip  # Rz(yaw) Ry(pitch) Rx(roll), Eq 2
    rho = R @ rT  # column i: R r_i
    leg = rho - bT
    leg[0] += pose[0]
    leg[1] += pose[1]
    leg[2] += pose[2]
    L = np.sqrt(leg[0] * leg[0] + leg[1] * leg[1] + leg[2] * leg[2])
    if not jacobian:
        return L, None
    s = leg / L
    (x, y, z), (u, v, w) = rho, s
    arm = np.array([y * w - z * v, z * u - x * w, x * v - y * u])  # rho_i x s_i, column i
    E = np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])  # columns e_roll, e_pitch, e_yaw
    jac = np.empty((6, 6))
    jac[:, :3] = s.T
    jac[:, 3:] = arm.T @ E
    return L, jac
