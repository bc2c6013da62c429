"""What each motion feeds the vestibular model: six channels per sample.

Both motions give, in the frame of the head that feels them, the angular
velocity (roll, pitch, yaw rate, rad/s) and the specific force (x, y, z,
m/s^2), in aerospace axes (x forward, y right, z down, docs/model.md). The
specific force includes gravity, so either motion at rest reads
(0, 0, -9.80665) m/s^2.

- The vehicle (:func:`vehicle_channels`): the flight series' body rates,
  and its specific force moved from the IMU to the cueing reference point
  (``reference.offset_body_m``), as the cueing moves it.
- The platform (:func:`platform_channels`): the angular velocity of the
  platform frame P expressed in P, and the specific force at the head
  point h (fixed in P), expressed in P::

      f = R^T (a_head - g_B),   a_head = a_O + alpha x (R h) + omega x (omega x (R h))

  with R the rotation from P to B, a_O the acceleration of P's origin,
  omega and alpha the platform's angular velocity and acceleration in B,
  and g_B = (0, 0, +9.80665) m/s^2. The platform quantities come as plain
  arrays, as a ``PlatformDemand`` carries them, so this layer needs no
  platform model.
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core import frames
from auditor.core.validate import check_array

#: Standard gravity, m/s^2; B's z axis points down, so g_B = (0, 0, +G).
G = 9.80665


def _gradient(x: NDArray, h: float, starts: NDArray, stops: NDArray) -> NDArray:
    """``np.gradient(x, h, axis=0)`` within each segment (one-sided at each segment's edges)."""
    out = np.gradient(x, h, axis=0) if x.shape[0] > 1 else np.zeros_like(x)
    single = stops - starts == 1
    a, e = starts[1:][~single[1:]], stops[:-1][~single[:-1]] - 1  # first after a gap, last before one
    out[a] = (x[a + 1] - x[a]) / h
    out[e] = (x[e] - x[e - 1]) / h
    out[starts[single]] = 0.0  # one sample: no rate of change is known
    return out


def vehicle_channels(
    omega_body: ArrayLike, f_body: ArrayLike, offset_body_m: ArrayLike = (0.0, 0.0, 0.0), *, fs_hz=None, segments=()
) -> NDArray:
    """The vehicle's six channels at the cueing reference point.

    Parameters
    ----------
    omega_body : array_like, shape (n, 3)
        Body rates p, q, r, rad/s (the same at every point of a rigid body).
    f_body : array_like, shape (n, 3)
        Specific force at the IMU, body frame, m/s^2.
    offset_body_m : array_like, shape (3,)
        Cueing reference point relative to the IMU, body frame, m:
        ``f_ref = f + alpha x r + omega x (omega x r)``, alpha the time
        derivative of the body rates (central differences within each
        segment). Zero: ``f_body`` itself, and ``fs_hz`` is not needed.
    fs_hz : float, optional
        Sample rate, Hz; needed for a non-zero offset.
    segments : sequence of (int, int), optional
        Half-open ranges between gaps (as ``FlightSeries.segments``).

    Returns
    -------
    ndarray, shape (n, 6)
        p, q, r (rad/s), then f_ref x, y, z (m/s^2).
    """
    w = check_array(omega_body, "omega_body", (None, 3))
    n = w.shape[0]
    f = check_array(f_body, "f_body", (n, 3))
    r = check_array(offset_body_m, "offset_body_m", (3,))
    if np.any(r):
        if fs_hz is None or not fs_hz > 0:
            raise ValueError("a non-zero offset_body_m needs the sample rate fs_hz")
        seg = np.asarray(segments if len(segments) else ((0, n),), dtype=np.int64).reshape(-1, 2)
        alpha = _gradient(w, 1.0 / fs_hz, seg[:, 0], seg[:, 1])
        f = f + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
    return np.concatenate([w, f], axis=1)


def platform_channels(
    rpy: ArrayLike, rpy_rate: ArrayLike, rpy_acc: ArrayLike, a_base: ArrayLike, head_platform_m: ArrayLike
) -> NDArray:
    """The platform's six channels at the head point.

    Parameters
    ----------
    rpy, rpy_rate, rpy_acc : array_like, shape (n, 3)
        ZYX Euler angles of P w.r.t. B (rad) and their first and second time
        derivatives (rad/s, rad/s^2), as ``PlatformDemand`` holds them.
    a_base : array_like, shape (n, 3)
        Acceleration of P's origin in B, m/s^2 (``PlatformDemand.a_base``).
    head_platform_m : array_like, shape (3,)
        The head point in P coordinates, m.

    Returns
    -------
    ndarray, shape (n, 6)
        Angular velocity of P in P (rad/s), then the specific force at the
        head point in P (m/s^2).
    """
    rpy = check_array(rpy, "rpy", (None, 3))
    n = rpy.shape[0]
    rate = check_array(rpy_rate, "rpy_rate", (n, 3))
    acc = check_array(rpy_acc, "rpy_acc", (n, 3))
    a_o = check_array(a_base, "a_base", (n, 3))
    h = check_array(head_platform_m, "head_platform_m", (3,))
    trig = frames.euler_trig(rpy)
    omega_p = frames.body_rates_from_euler_rates(trig, rate)
    alpha_p = frames.body_accelerations_from_euler(trig, rate, acc)
    R = frames.matrices_from_rpy(trig)
    # omega x (R h) = R (omega_P x h) for a rotation, and the same for alpha
    (lever_b,) = frames.rotate(trig, np.cross(alpha_p, h) + np.cross(omega_p, np.cross(omega_p, h)))
    a_head = a_o + lever_b
    f_p = np.einsum("nji,nj->ni", R, a_head - np.array([0.0, 0.0, G]))
    return np.concatenate([omega_p, f_p], axis=1)
