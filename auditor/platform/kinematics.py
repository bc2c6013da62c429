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
"""

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from auditor.core import frames
from auditor.core.demand import PlatformDemand
from auditor.platform import _fast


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


def inverse_kinematics(platform, demand: PlatformDemand, *, compiled: bool = False) -> LegKinematics:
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


def _chunk(platform, d: PlatformDemand, compiled: bool = False) -> LegKinematics:
    """:func:`inverse_kinematics` on one chunk (the kernel is :func:`auditor.platform._fast.kinematics`)."""
    return LegKinematics(
        **_fast.kinematics(platform, d.rpy, d.rpy_rate, d.rpy_acc, d.p_base, d.v_base, d.a_base, compiled)
    )


def reference_kinematics(platform, demand: PlatformDemand) -> LegKinematics:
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


def structure_matrices(platform, kin: LegKinematics) -> tuple[NDArray, NDArray]:
    """Eq 15's matrix ``[s; u x s]`` per sample, with moment arms about the CG.

    Parameters
    ----------
    platform : Platform
    kin : LegKinematics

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


def reference_structure_matrices(platform, kin: LegKinematics) -> tuple[NDArray, NDArray]:
    """:func:`structure_matrices` written plainly (the kernel's oracle)."""
    u = kin.rho_base - (kin.R_platform2base @ platform.payload.cg)[:, None, :]
    A = np.concatenate([kin.axis, np.cross(u, kin.axis)], axis=-1).transpose(0, 2, 1)
    return A, u
