"""Rotations and Euler-angle kinematics, vectorised over samples.

Conventions (docs/model.md), stated once here:

- Frames are aerospace style, z down. Attitude is ZYX Euler angles
  ``rpy = (roll, pitch, yaw)`` in rad, of a body w.r.t. a reference frame:
  the aircraft body w.r.t. local NED, or the platform frame P w.r.t. the
  base frame B.
- ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body (P) coordinates to reference
  (B) coordinates: the paper's Eq 2, ``R_body2ned`` / ``R_platform2base``.
- Body angular rate ``omega_body = (p, q, r)`` in rad/s is expressed in the
  body frame; Euler rates are ``rpy_rate`` (Eqs 8 and 9).

All functions take time-first arrays: ``(n, 3)`` in, ``(n, 3)`` or
``(n, 3, 3)`` out. Wherever they take ``rpy`` they also take an
:class:`EulerTrig` of it, which computes its sines and cosines once for
several calls.
"""

from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray


class EulerTrig:
    """Cosines and sines of roll, pitch and yaw, each computed once.

    Every function here accepts one in place of ``rpy``, so a caller that
    needs several of them on the same attitudes pays for the trigonometric
    functions (the costly part on long series) once.

    Parameters
    ----------
    rpy : ndarray, shape (..., 3)
        Roll, pitch, yaw in rad.

    Attributes
    ----------
    roll, pitch, yaw : tuple of ndarray
        ``(cos, sin)`` of each angle, shape ``rpy.shape[:-1]``.
    """

    def __init__(self, rpy: ArrayLike):
        self.rpy = np.asarray(rpy, dtype=float)
        self.shape = self.rpy.shape

    @cached_property
    def roll(self) -> tuple[NDArray, NDArray]:
        return np.cos(self.rpy[..., 0]), np.sin(self.rpy[..., 0])

    @cached_property
    def pitch(self) -> tuple[NDArray, NDArray]:
        return np.cos(self.rpy[..., 1]), np.sin(self.rpy[..., 1])

    @cached_property
    def yaw(self) -> tuple[NDArray, NDArray]:
        return np.cos(self.rpy[..., 2]), np.sin(self.rpy[..., 2])


#: Attitudes as the functions here take them: ZYX Euler angles ``rpy``, shape
#: (n, 3) in rad, or an :class:`EulerTrig` of them (sines and cosines computed once).
Attitude = NDArray | EulerTrig


def euler_trig(rpy: "Attitude | ArrayLike") -> EulerTrig:
    """``rpy`` as an :class:`EulerTrig` (returned as is if it is one)."""
    return rpy if isinstance(rpy, EulerTrig) else EulerTrig(rpy)


def matrices_from_rpy(rpy: Attitude) -> NDArray:
    """Rotation matrices ``Rz(yaw) Ry(pitch) Rx(roll)`` (paper Eq 2).

    Parameters
    ----------
    rpy : ndarray, shape (n, 3), or EulerTrig
        Roll, pitch, yaw in rad.

    Returns
    -------
    R : ndarray, shape (n, 3, 3)
        Maps body (P) coordinates to reference (B) coordinates.
    """
    trig = euler_trig(rpy)
    R = np.empty(trig.shape[:-1] + (3, 3))
    for i, row in enumerate(_rotation_rows(trig)):
        for j, entry in enumerate(row):
            R[..., i, j] = entry
    return R


def _rotation_rows(trig: EulerTrig) -> tuple:
    """The entries of Eq 2's matrix, row by row, from the angles' sines and cosines."""
    cf, sf = trig.roll
    ct, st = trig.pitch
    cp, sp = trig.yaw
    st_sf, st_cf = st * sf, st * cf
    return (
        (cp * ct, cp * st_sf - sp * cf, cp * st_cf + sp * sf),
        (sp * ct, sp * st_sf + cp * cf, sp * st_cf - cp * sf),
        (-st, ct * sf, ct * cf),
    )


def rotate(rpy: Attitude, *vectors: NDArray) -> tuple[NDArray, ...]:
    """``R(rpy) v`` for each of ``vectors``, without forming the matrices.

    The same rotation as :func:`matrices_from_rpy` (body/P coordinates to
    reference/B coordinates), written out per component: on long series it
    is several times faster than ``einsum`` over stored matrices.

    Parameters
    ----------
    rpy : ndarray, shape (n, 3), or EulerTrig
        Roll, pitch, yaw in rad.
    *vectors : ndarray, shape (n, 3) or (3,)
        Vectors in body (P) coordinates; a (3,) vector is the same for every
        sample.

    Returns
    -------
    tuple of ndarray, shape (n, 3)
        Each vector in reference (B) coordinates, in the order given.
    """
    trig = euler_trig(rpy)
    rows = _rotation_rows(trig)
    out = []
    for v in vectors:
        v = np.asarray(v, dtype=float)
        x, y, z = (v[..., 0], v[..., 1], v[..., 2])
        r = np.empty(trig.shape)
        for i, (a, b, c) in enumerate(rows):
            r[:, i] = a * x + b * y + c * z
        out.append(r)
    return tuple(out)


def rate_matrices_from_rpy(rpy: Attitude) -> NDArray:
    """The matrices E of Eq 8, ``omega_body = E(rpy) rpy_rate``.

    Parameters
    ----------
    rpy : ndarray, shape (n, 3), or EulerTrig
        Roll, pitch, yaw in rad.

    Returns
    -------
    E : ndarray, shape (n, 3, 3)
    """
    trig = euler_trig(rpy)
    cf, sf = trig.roll
    ct, st = trig.pitch
    E = np.zeros(trig.shape[:-1] + (3, 3))
    E[..., 0, 0] = 1.0
    E[..., 0, 2] = -st
    E[..., 1, 1] = cf
    E[..., 1, 2] = sf * ct
    E[..., 2, 1] = -sf
    E[..., 2, 2] = cf * ct
    return E


def body_rates_from_euler_rates(rpy: Attitude, rpy_rate: NDArray) -> NDArray:
    """Body angular rates from Euler-angle rates (Eq 8).

    Parameters
    ----------
    rpy : ndarray, shape (n, 3), or EulerTrig
        Roll, pitch, yaw in rad.
    rpy_rate : ndarray, shape (n, 3)
        Their time derivatives in rad/s.

    Returns
    -------
    omega_body : ndarray, shape (n, 3)
        (p, q, r) in rad/s, body frame.
    """
    trig = euler_trig(rpy)
    d = np.asarray(rpy_rate, dtype=float)
    cf, sf = trig.roll
    ct, st = trig.pitch
    return np.stack(
        [
            d[..., 0] - st * d[..., 2],
            cf * d[..., 1] + sf * ct * d[..., 2],
            -sf * d[..., 1] + cf * ct * d[..., 2],
        ],
        axis=-1,
    )


def euler_rates_from_body_rates(rpy: Attitude, omega_body: NDArray) -> NDArray:
    """Euler-angle rates from body angular rates (Eq 9).

    Singular at pitch = +-90 deg, where yaw and roll rates are not defined;
    the result there is infinite or NaN and the caller must decide.

    Parameters
    ----------
    rpy : ndarray, shape (n, 3), or EulerTrig
        Roll, pitch, yaw in rad.
    omega_body : ndarray, shape (n, 3)
        (p, q, r) in rad/s, body frame.

    Returns
    -------
    rpy_rate : ndarray, shape (n, 3)
        In rad/s.
    """
    trig = euler_trig(rpy)
    w = np.asarray(omega_body, dtype=float)
    cf, sf = trig.roll
    ct, st = trig.pitch
    tt = st / ct
    q_r = sf * w[..., 1] + cf * w[..., 2]
    return np.stack(
        [w[..., 0] + tt * q_r, cf * w[..., 1] - sf * w[..., 2], q_r / ct],
        axis=-1,
    )


def rate_matrix_derivatives(rpy: Attitude, rpy_rate: NDArray) -> NDArray:
    """Time derivative of Eq 8's matrix E along a trajectory.

    Parameters
    ----------
    rpy, rpy_rate : ndarray, shape (n, 3)
        Euler angles (rad) and their rates (rad/s).

    Returns
    -------
    E_dot : ndarray, shape (n, 3, 3)
        In 1/s.
    """
    trig = euler_trig(rpy)
    d = np.asarray(rpy_rate, dtype=float)
    cf, sf = trig.roll
    ct, st = trig.pitch
    fd, td = d[..., 0], d[..., 1]
    Ed = np.zeros(trig.shape[:-1] + (3, 3))
    Ed[..., 0, 2] = -ct * td
    Ed[..., 1, 1] = -sf * fd
    Ed[..., 1, 2] = cf * ct * fd - sf * st * td
    Ed[..., 2, 1] = -cf * fd
    Ed[..., 2, 2] = -sf * ct * fd - cf * st * td
    return Ed


def body_accelerations_from_euler(rpy: Attitude, rpy_rate: NDArray, rpy_acc: NDArray) -> NDArray:
    """Body angular acceleration ``d(omega_body)/dt`` from Euler derivatives.

    ``alpha_body = E rpy_acc + E_dot rpy_rate`` (the derivative of Eq 8).
    Because ``omega_body`` is a body-frame vector of the body's own rotation,
    ``R alpha_body`` is also the angular acceleration in the reference frame.

    Returns
    -------
    alpha_body : ndarray, shape (n, 3)
        In rad/s^2, body frame.
    """
    trig = euler_trig(rpy)
    d = np.asarray(rpy_rate, dtype=float)
    dd = np.asarray(rpy_acc, dtype=float)
    cf, sf = trig.roll
    ct, st = trig.pitch
    fd, td, pd = d[..., 0], d[..., 1], d[..., 2]
    # E rpy_acc + E_dot rpy_rate, written out (E and E_dot as in the functions above)
    yaw_term = sf * ct * dd[..., 2] + (cf * ct * fd - sf * st * td) * pd
    return np.stack(
        [
            dd[..., 0] - st * dd[..., 2] - ct * td * pd,
            cf * dd[..., 1] - sf * fd * td + yaw_term,
            -sf * dd[..., 1] - cf * fd * td + cf * ct * dd[..., 2] - (sf * ct * fd + cf * st * td) * pd,
        ],
        axis=-1,
    )


def euler_accelerations_from_body(rpy: Attitude, rpy_rate: NDArray, alpha_body: NDArray) -> NDArray:
    """Euler-angle accelerations from the body angular acceleration.

    Inverts :func:`body_accelerations_from_euler`:
    ``rpy_acc = E^-1 (alpha_body - E_dot rpy_rate)``.

    Returns
    -------
    rpy_acc : ndarray, shape (n, 3)
        In rad/s^2.
    """
    Ed = rate_matrix_derivatives(rpy, rpy_rate)
    rhs = np.asarray(alpha_body, dtype=float) - np.einsum("nij,nj->ni", Ed, rpy_rate)
    return euler_rates_from_body_rates(rpy, rhs)


def point_in_base(pose: ArrayLike, c_body: ArrayLike) -> NDArray:
    """Where a point of the body is, in the reference frame, at one pose.

    ``p + R(rpy) c`` for ``pose = (x, y, z, roll, pitch, yaw)`` (m, rad):
    e.g. the payload CG at the platform's home pose.

    Parameters
    ----------
    pose : array_like, shape (6,)
        Position (m) and ZYX Euler angles (rad) of the body in the reference frame.
    c_body : array_like, shape (3,)
        The point in body coordinates, m.

    Returns
    -------
    ndarray, shape (3,)
        The point in reference coordinates, m.
    """
    pose = np.asarray(pose, dtype=float)
    return pose[:3] + matrices_from_rpy(pose[None, 3:])[0] @ np.asarray(c_body, dtype=float)
