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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.core import frames
from auditor.core.demand import PlatformDemand
from auditor.platform import vec


def cross(a: NDArray, b: NDArray) -> NDArray:
    """Cross product over the last axis of (..., 3) arrays (broadcasting)."""
    return vec.stacked(vec.cross(vec.components(a), vec.components(b)))


@dataclass(frozen=True)
class LegKinematics:
    """Motion of the platform and of every leg, per sample.

    Attributes
    ----------
    length, speed, acceleration : ndarray, shape (n, 6)
        L (m), dL/dt (m/s) and d2L/dt2 (m/s^2) of each leg.
    axis : ndarray, shape (n, 6, 3)
        Unit vector s from base joint to platform joint, in B.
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
    axis: NDArray
    omega_leg: NDArray
    alpha_leg: NDArray
    rho_base: NDArray
    R_platform2base: NDArray
    omega_platform: NDArray
    alpha_platform: NDArray
    a_base: NDArray


def inverse_kinematics(platform, demand: PlatformDemand) -> LegKinematics:
    """Leg lengths, rates and angular motion for a pose trajectory.

    Parameters
    ----------
    platform : Platform
        Joints ``base_joints`` (6, 3) in B and ``platform_joints`` (6, 3) in P.
    demand : PlatformDemand
        Pose of P in B and its first and second derivatives, n samples.

    Returns
    -------
    LegKinematics
        See its attributes; per-leg arrays have shape (n, 6) or (n, 6, 3).

    Examples
    --------
    >>> from auditor.platform import load_platform, PlatformDemand
    >>> pf = load_platform()
    >>> kin = inverse_kinematics(pf, PlatformDemand.static([0.0], pf.home[:3], pf.home[3:]))
    >>> kin.length.shape
    (1, 6)
    """
    from auditor.core._chunks import map_chunks

    return map_chunks(lambda sl: _kinematics(platform, demand.rows(sl)), len(demand))


def _kinematics(platform, demand: PlatformDemand) -> LegKinematics:
    """:func:`inverse_kinematics` on one chunk (component arithmetic, see :mod:`vec`)."""
    trig = frames.EulerTrig(demand.rpy)
    R = frames.matrices_from_rpy(trig)
    omega_p = frames.body_rates_from_euler_rates(trig, demand.rpy_rate)
    alpha_p = frames.body_accelerations_from_euler(trig, demand.rpy_rate, demand.rpy_acc)
    om, al = (vec.columns(x) for x in frames.rotate(trig, omega_p, alpha_p))
    p, v, a = (vec.columns(np.asarray(x)) for x in (demand.p_base, demand.v_base, demand.a_base))

    r, b = platform.platform_joints, platform.base_joints
    n = R.shape[0]
    # Outputs are written straight into component-major (3, n, 6) buffers.
    rho_buf, s_buf, w_buf, al_buf = (np.empty((3, n, 6)) for _ in range(4))
    for i in range(3):
        np.multiply(R[:, i, 0, None], r[:, 0], out=rho_buf[i])
        rho_buf[i] += R[:, i, 1, None] * r[:, 1]
        rho_buf[i] += R[:, i, 2, None] * r[:, 2]
    rho = tuple(rho_buf)
    leg = tuple(rho[k] + (p[k] - b[:, k]) for k in range(3))
    L = np.sqrt(vec.dot(leg, leg))
    inv_L = 1.0 / L
    for k in range(3):
        np.multiply(leg[k], inv_L, out=s_buf[k])
    s = tuple(s_buf)

    om_rho = vec.cross(om, rho)
    dq = tuple(v[k] + om_rho[k] for k in range(3))
    L_dot = vec.dot(s, dq)
    for k, c in enumerate(vec.cross(s, dq)):
        np.multiply(c, inv_L, out=w_buf[k])
    w = tuple(w_buf)

    al_rho, om_om_rho = vec.cross(al, rho), vec.cross(om, om_rho)
    ddq = tuple(a[k] + al_rho[k] + om_om_rho[k] for k in range(3))
    L_ddot = vec.dot(s, ddq) + L * vec.dot(w, w)
    s_ddq = vec.cross(s, ddq)
    for k in range(3):
        np.multiply(s_ddq[k] - 2.0 * L_dot * w[k], inv_L, out=al_buf[k])

    return LegKinematics(
        length=L,
        speed=L_dot,
        acceleration=L_ddot,
        axis=np.moveaxis(s_buf, 0, -1),
        omega_leg=np.moveaxis(w_buf, 0, -1),
        alpha_leg=np.moveaxis(al_buf, 0, -1),
        rho_base=np.moveaxis(rho_buf, 0, -1),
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
    c_base = vec.columns(kin.R_platform2base @ platform.payload.cg)
    rho, s = vec.components(kin.rho_base), vec.components(kin.axis)
    u = tuple(rho[k] - c_base[k] for k in range(3))
    A = np.stack([*s, *vec.cross(u, s)], axis=1)  # rows: force x, y, z, moment x, y, z
    return A, vec.stacked(u)
