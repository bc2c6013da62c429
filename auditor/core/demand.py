"""The platform demand: a pose trajectory of P in B with its derivatives."""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core import chunks, frames
from auditor.core.errors import ShapeError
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

    def __post_init__(self) -> None:
        t = check_times(self.t_s)
        n = t.shape[0]
        object.__setattr__(self, "t_s", frozen(t))
        for name in ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc"):
            object.__setattr__(self, name, frozen(check_array(getattr(self, name), name, (n, 3))))

    def __len__(self) -> int:
        return self.t_s.shape[0]

    def __setstate__(self, state: dict) -> None:
        """Unpickled (e.g. in a batch worker), the arrays are read-only again."""
        for name, value in state.items():
            object.__setattr__(self, name, frozen(value))

    def rows(self, idx: slice | NDArray) -> "PlatformDemand":
        """The samples ``idx``: a slice (views) or increasing indices (copies).

        Rows of a valid demand are one, so they are not checked again (this
        runs once per chunk of every model run): only the indices are, for
        increasing order. The arrays are read-only like the demand's.

        Raises
        ------
        ShapeError
            If ``idx`` is a slice with a negative step, or indices that do not
            increase.
        """
        if isinstance(idx, slice):
            if idx.step is not None and idx.step <= 0:
                raise ShapeError("expected a slice with a positive step, for `idx`")
        else:
            idx = np.asarray(idx)
            if idx.dtype == bool:
                idx = np.flatnonzero(idx)
            if idx.ndim != 1 or np.any(np.diff(idx) <= 0):
                raise ShapeError("expected increasing sample indices, for `idx`")
            # take: the same rows as fancy indexing, 2-3 times faster on (n, 3) arrays
            return self._valid(**{f: getattr(self, f).take(idx, axis=0) for f in self.__dataclass_fields__})
        return self._valid(**{f: getattr(self, f)[idx] for f in self.__dataclass_fields__})

    @classmethod
    def _valid(cls, **fields: NDArray) -> "PlatformDemand":
        """A demand from arrays already checked (read-only views of a valid
        demand's, or validated by the caller): frozen, not checked again."""
        out = object.__new__(cls)
        for name in cls.__dataclass_fields__:
            object.__setattr__(out, name, frozen(fields[name]))
        return out

    @classmethod
    def static(cls, t_s: ArrayLike, p_base: ArrayLike, rpy: ArrayLike) -> "PlatformDemand":
        """A demand with zero velocity and acceleration at the given poses."""
        t = np.asarray(t_s, dtype=float)
        p = np.broadcast_to(np.asarray(p_base, dtype=float), (t.shape[0], 3))
        r = np.broadcast_to(np.asarray(rpy, dtype=float), (t.shape[0], 3))
        z = np.zeros((t.shape[0], 3))
        return cls(t, p, r, z, z, z, z)


def demand_about_point(point_demand: PlatformDemand, c_platform: ArrayLike) -> PlatformDemand:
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
        The same motion, described by P's origin. Its time and attitude
        series are the point demand's own (read-only) arrays; the three new
        ones are checked (finite) once, here, where they are made.
    """
    c = check_array(c_platform, "c_platform", (3,))
    d = point_demand
    # pointwise in time: in cache-sized chunks, on all cores, like the model
    p, v, a = chunks.about_point(d.rpy, d.rpy_rate, d.rpy_acc, d.p_base, d.v_base, d.a_base, c)
    n = len(d)
    new = {k: check_array(x, k, (n, 3)) for k, x in (("p_base", p), ("v_base", v), ("a_base", a))}
    return PlatformDemand._valid(t_s=d.t_s, rpy=d.rpy, rpy_rate=d.rpy_rate, rpy_acc=d.rpy_acc, **new)


def _about_point_reference(d: PlatformDemand, c: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`demand_about_point`'s p, v, a written plainly: the oracle of its
    chunked kernel (``auditor.core.chunks.about_point``) in the tests.

    With ``rc = R c`` (Eq 2), ``omega = R omega_P`` and ``alpha = R alpha_P``
    in B (Eqs 8 and its derivative)::

        p = c_B - rc,  v = v_c - omega x rc,  a = a_c - alpha x rc - omega x (omega x rc)
    """
    R = frames.matrices_from_rpy(d.rpy)
    omega = np.einsum("nij,nj->ni", R, frames.body_rates_from_euler_rates(d.rpy, d.rpy_rate))
    alpha = np.einsum("nij,nj->ni", R, frames.body_accelerations_from_euler(d.rpy, d.rpy_rate, d.rpy_acc))
    rc = R @ c
    p = d.p_base - rc
    v = d.v_base - np.cross(omega, rc)
    a = d.a_base - np.cross(alpha, rc) - np.cross(omega, np.cross(omega, rc))
    return p, v, a


def sent_demand(t_s: NDArray, pose: NDArray) -> PlatformDemand:
    """The demand of frames as a platform receives them: one-sided (backward) differences.

    Frame i's velocity is ``(pose[i] - pose[i-1]) / (t[i] - t[i-1])`` and its
    acceleration the same difference of those velocities, so a one-frame
    step shows at its full size (``np.gradient``'s central differences halve
    it). Before the first frame the platform is taken at rest there (a replay
    starts at neutral, at rest): frame 0 has velocity and acceleration 0.
    Units: m, rad, s; poses are P in B.
    """
    t = np.asarray(t_s, dtype=float)
    pose = np.asarray(pose, dtype=float)
    dt = np.diff(t)[:, None]
    v = np.zeros_like(pose)
    v[1:] = np.diff(pose, axis=0) / dt
    a = np.zeros_like(pose)
    a[1:] = np.diff(v, axis=0) / dt
    return PlatformDemand(t, pose[:, :3], pose[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])
