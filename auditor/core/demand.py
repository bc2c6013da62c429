"""The platform demand: a pose trajectory of P in B with its derivatives."""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.core import frames
from auditor.core._chunks import map_chunks
from auditor.core.validate import check_array, check_times, frozen


@dataclass(frozen=True)
class PlatformDemand:
    """Pose, velocity and acceleration of the platform frame P, per sample.

    The pose is the position of P's origin in the base frame B plus the ZYX
    Euler angles of P w.r.t. B (docs/model.md); the home pose is
    ``(0, 0, -h0, 0, 0, 0)``. Derivatives are consistent with the pose (they
    come from the same model, not from differencing).

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Time in s, strictly increasing.
    p_base : ndarray, shape (n, 3)
        Position of P's origin in B, m.
    rpy : ndarray, shape (n, 3)
        Roll, pitch, yaw of P w.r.t. B, rad.
    v_base, a_base : ndarray, shape (n, 3)
        Velocity (m/s) and acceleration (m/s^2) of P's origin in B.
    rpy_rate, rpy_acc : ndarray, shape (n, 3)
        Euler-angle rates (rad/s) and accelerations (rad/s^2).
    """

    t_s: NDArray[np.float64]
    p_base: NDArray[np.float64]
    rpy: NDArray[np.float64]
    v_base: NDArray[np.float64]
    rpy_rate: NDArray[np.float64]
    a_base: NDArray[np.float64]
    rpy_acc: NDArray[np.float64]

    def __post_init__(self):
        t = check_times(self.t_s)
        n = t.shape[0]
        object.__setattr__(self, "t_s", frozen(t))
        for name in ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc"):
            object.__setattr__(self, name, frozen(check_array(getattr(self, name), name, (n, 3))))

    def __len__(self) -> int:
        return self.t_s.shape[0]

    def rows(self, idx) -> "PlatformDemand":
        """The samples ``idx``, increasing (a slice gives views, indices copies).

        Not validated again: rows of a valid demand are one (this runs once
        per chunk of every model run, where validation would cost more than
        some chunks' arithmetic).
        """
        return PlatformDemand.trusted(**{f: getattr(self, f)[idx] for f in self.__dataclass_fields__})

    @classmethod
    def trusted(cls, **fields) -> "PlatformDemand":
        """A demand from arrays known to be valid (computed from a valid
        one), without the checks of the constructor."""
        out = object.__new__(cls)
        for name in cls.__dataclass_fields__:
            object.__setattr__(out, name, fields[name])
        return out

    @classmethod
    def static(cls, t_s, p_base, rpy) -> "PlatformDemand":
        """A demand with zero velocity and acceleration at the given poses."""
        t = np.asarray(t_s, dtype=float)
        p = np.broadcast_to(np.asarray(p_base, dtype=float), (t.shape[0], 3))
        r = np.broadcast_to(np.asarray(rpy, dtype=float), (t.shape[0], 3))
        z = np.zeros((t.shape[0], 3))
        return cls(t, p, r, z, z, z, z)


#: Samples per chunk for light pointwise work (fewer, larger chunks than the model's).
POINTWISE_CHUNK = 16384


def demand_about_point(point_demand: PlatformDemand, c_platform) -> PlatformDemand:
    """Convert a demand given for a point c of the platform to P's origin.

    The paper rotates the platform about the payload CG (its Fig 6). A demand
    "for point c" gives the position, velocity and acceleration of c in B
    together with the platform's attitude and its derivatives; P's origin
    then follows from ``p = c_B - R c`` and its derivatives::

        v = v_c - omega x (R c)
        a = a_c - alpha x (R c) - omega x (omega x (R c))

    Parameters
    ----------
    point_demand : PlatformDemand
        ``p_base``, ``v_base``, ``a_base`` are those of point c, in B.
    c_platform : array_like, shape (3,)
        The point in P coordinates, m.

    Returns
    -------
    PlatformDemand
        The same motion, described by P's origin.
    """
    c = np.asarray(c_platform, dtype=float)
    d = point_demand
    # pointwise in time: in cache-sized chunks, on all cores, like the model; the time and the
    # attitude series are the point's own arrays, not copies (80 B a sample on a long flight)
    moved = map_chunks(lambda sl: _about_point(d.rows(sl), c), len(d), chunk=POINTWISE_CHUNK)
    return PlatformDemand.trusted(
        t_s=d.t_s, rpy=d.rpy, rpy_rate=d.rpy_rate, rpy_acc=d.rpy_acc, **moved
    )  # fmt: skip


def _about_point(d: PlatformDemand, c) -> dict:
    """:func:`demand_about_point`'s position, velocity and acceleration on one chunk (unchecked: see
    PlatformDemand.rows)."""
    trig = frames.EulerTrig(d.rpy)
    omega, alpha, rc = frames.rotate(
        trig,
        frames.body_rates_from_euler_rates(trig, d.rpy_rate),
        frames.body_accelerations_from_euler(trig, d.rpy_rate, d.rpy_acc),
        c,
    )
    return {
        "p_base": d.p_base - rc,
        "v_base": d.v_base - _cross(omega, rc),
        "a_base": d.a_base - _cross(alpha, rc) - _cross(omega, _cross(omega, rc)),
    }


def _cross(a: NDArray, b: NDArray) -> NDArray:
    """Row-wise cross product of (n, 3) arrays (np.cross, without its checks)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)
