"""The model's fast kernels: Eqs 1-15 on component arrays, chunk by chunk.

All of the model's speed machinery is here, and only here:

- 3-vectors over a chunk of samples are held as tuples ``(x, y, z)`` of
  component arrays, each a contiguous (n, 6) array (or (n, 1) for per-sample
  vectors, which broadcast). Arithmetic on separate contiguous components is
  several times faster than on the last axis of an (n, 6, 3) array;
- outputs are written in place into component-major buffers;
- :func:`map_chunks` (from the bottom layer) runs a kernel over cache-sized
  chunks on all cores.

Each kernel has a plain numpy reference of the same equations in the public
module (:func:`auditor.platform.kinematics.reference_kinematics`,
:func:`auditor.platform.dynamics.reference_forces`), written to be read
against the paper; the tests hold the kernels to them.

A caller that asks for them (``compiled=True`` on
:func:`~auditor.platform.inverse_dynamics`; the audit does for flights of
:data:`COMPILED_FROM_SAMPLES` samples or more) runs chunks of
:data:`COMPILED_MIN_SAMPLES` samples or more in the compiled kernels of
:mod:`auditor.platform._compiled` (numba), loaded then. Otherwise the numpy
path here runs and numba is never imported. The choice depends only on the
call, never on what the process ran before, so an input gives the same
numbers in every process.
"""

from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from auditor.core import frames
from auditor.core.chunks import COMPONENT_MAJOR, map_chunks

if TYPE_CHECKING:  # the names only, for the signatures: both modules import this one
    from auditor.platform.config import Platform
    from auditor.platform.kinematics import LegKinematics

__all__ = ["COMPONENT_MAJOR", "map_chunks"]

#: Chunks of at least this many samples may use the compiled kernels.
COMPILED_MIN_SAMPLES = 64

#: Flights of at least this many samples (50 min at 50 Hz) are audited with
#: the compiled kernels. Loading them costs ~1 s (numba's import and the
#: cached machine code; a first compilation ~7 s of CPU, once per install), the
#: numpy path ~0.3-0.5 s per 100,000 samples and pipeline run: a short flight
#: never loads them (numba also adds ~60-90 MB of RSS), a long one repays
#: them. Both paths give the same numbers to round-off (the tests hold them
#: to 1e-12 relative).
COMPILED_FROM_SAMPLES = 150_000


def compiled(n: int, wanted: bool) -> ModuleType | None:
    """The compiled kernels' module if a chunk of ``n`` samples should use them (``wanted`` by the caller
    and the chunk not tiny), else None."""
    if not wanted or n < COMPILED_MIN_SAMPLES:
        return None
    # Imported here, on first use: importing numba costs ~0.7 s.
    from auditor.platform import _compiled

    return _compiled


#: A 3-vector as its components: arrays that broadcast together, or floats for a constant vector.
Vec = tuple[Any, Any, Any]


# --- vectors as tuples of components ---------------------------------------------


def components(v: NDArray) -> Vec:
    """The three components of an (..., 3) array (views)."""
    return v[..., 0], v[..., 1], v[..., 2]


def columns(v: NDArray) -> Vec:
    """Components of per-sample vectors (n, 3) as (n, 1) columns, to broadcast over legs."""
    return v[:, 0, None], v[:, 1, None], v[:, 2, None]


def stacked(v: Vec) -> NDArray:
    """Back to shape (..., 3), stored component-major (``out[..., k]`` contiguous)."""
    return np.moveaxis(np.stack(np.broadcast_arrays(*v), axis=0), 0, -1)


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a: Vec, b: Vec) -> NDArray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


# --- inverse kinematics, Eqs 1-10 ---------------------------------------------------


def kinematics(
    platform: "Platform",
    rpy: NDArray,
    rpy_rate: NDArray,
    rpy_acc: NDArray,
    p_base: NDArray,
    v_base: NDArray,
    a_base: NDArray,
    compiled_: bool = False,
) -> dict[str, NDArray]:
    """The fields of :class:`~auditor.platform.kinematics.LegKinematics` for one
    chunk of a demand (arrays (n, 3)); vectors (n, 6, 3) component-major;
    ``compiled_``: in the compiled kernel (see :func:`compiled`)."""
    n = np.shape(rpy)[0]
    jit = compiled(n, compiled_)
    if jit is None:
        return _numpy_kinematics(platform, rpy, rpy_rate, rpy_acc, p_base, v_base, a_base)
    L, Ld, Ldd = (np.empty((n, 6)) for _ in range(3))
    s, w, al, rho = (np.empty((3, n, 6)) for _ in range(4))
    R = np.empty((n, 3, 3))
    om_p, al_p = np.empty((n, 3)), np.empty((n, 3))
    inputs = (np.ascontiguousarray(x, dtype=float) for x in (rpy, rpy_rate, rpy_acc, p_base, v_base, a_base))
    jit.kinematics(*inputs, platform.platform_joints, platform.base_joints, L, Ld, Ldd, s, w, al, rho, R, om_p, al_p)
    return _kinematics_fields(L, Ld, Ldd, s, w, al, rho, R, om_p, al_p, a_base)


def _kinematics_fields(
    L: NDArray,
    L_dot: NDArray,
    L_ddot: NDArray,
    s_buf: NDArray,
    w_buf: NDArray,
    al_buf: NDArray,
    rho_buf: NDArray,
    R: NDArray,
    omega_p: NDArray,
    alpha_p: NDArray,
    a_base: NDArray,
) -> dict[str, NDArray]:
    """:class:`~auditor.platform.kinematics.LegKinematics`'s fields from either path's outputs; the
    (3, n, 6) buffers are returned as (n, 6, 3) component-major views."""
    return {
        "length": L,
        "speed": L_dot,
        "acceleration": L_ddot,
        "axis": np.moveaxis(s_buf, 0, -1),
        "omega_leg": np.moveaxis(w_buf, 0, -1),
        "alpha_leg": np.moveaxis(al_buf, 0, -1),
        "rho_base": np.moveaxis(rho_buf, 0, -1),
        "R_platform2base": R,
        "omega_platform": omega_p,
        "alpha_platform": alpha_p,
        "a_base": np.asarray(a_base),
    }


def _numpy_kinematics(
    platform: "Platform",
    rpy: NDArray,
    rpy_rate: NDArray,
    rpy_acc: NDArray,
    p_base: NDArray,
    v_base: NDArray,
    a_base: NDArray,
) -> dict[str, NDArray]:
    """:func:`kinematics` in numpy, on component arrays."""
    trig = frames.EulerTrig(rpy)
    R = frames.matrices_from_rpy(trig)
    omega_p = frames.body_rates_from_euler_rates(trig, rpy_rate)
    alpha_p = frames.body_accelerations_from_euler(trig, rpy_rate, rpy_acc)
    om_b, al_b = frames.rotate(trig, omega_p, alpha_p)
    om, al = columns(om_b), columns(al_b)
    p, v, a = (columns(np.asarray(x)) for x in (p_base, v_base, a_base))

    r, b = platform.platform_joints, platform.base_joints
    n = R.shape[0]
    # Outputs are written straight into component-major (3, n, 6) buffers.
    rho_buf, s_buf, w_buf, al_buf = (np.empty((3, n, 6)) for _ in range(4))
    for i in range(3):
        np.multiply(R[:, i, 0, None], r[:, 0], out=rho_buf[i])
        rho_buf[i] += R[:, i, 1, None] * r[:, 1]
        rho_buf[i] += R[:, i, 2, None] * r[:, 2]
    rho = (rho_buf[0], rho_buf[1], rho_buf[2])
    leg = (rho[0] + (p[0] - b[:, 0]), rho[1] + (p[1] - b[:, 1]), rho[2] + (p[2] - b[:, 2]))
    L = np.sqrt(dot(leg, leg))
    inv_L = 1.0 / L
    for k in range(3):
        np.multiply(leg[k], inv_L, out=s_buf[k])
    s = (s_buf[0], s_buf[1], s_buf[2])

    om_rho = cross(om, rho)
    dq = (v[0] + om_rho[0], v[1] + om_rho[1], v[2] + om_rho[2])
    L_dot = dot(s, dq)
    for k, c in enumerate(cross(s, dq)):
        np.multiply(c, inv_L, out=w_buf[k])
    w = (w_buf[0], w_buf[1], w_buf[2])

    al_rho, om_om_rho = cross(al, rho), cross(om, om_rho)
    ddq = tuple(a[k] + al_rho[k] + om_om_rho[k] for k in range(3))
    ddq3 = (ddq[0], ddq[1], ddq[2])
    L_ddot = dot(s, ddq3) + L * dot(w, w)
    s_ddq = cross(s, ddq3)
    for k in range(3):
        np.multiply(s_ddq[k] - 2.0 * L_dot * w[k], inv_L, out=al_buf[k])

    return _kinematics_fields(L, L_dot, L_ddot, s_buf, w_buf, al_buf, rho_buf, R, omega_p, alpha_p, a_base)


def structure_matrices(cg: NDArray, kin: "LegKinematics") -> tuple[NDArray, NDArray]:
    """Eq 15's matrix ``[s; u x s]`` and the moment arms u (see
    :func:`auditor.platform.kinematics.structure_matrices`)."""
    c_base = columns(kin.R_platform2base @ cg)
    rho, s = components(kin.rho_base), components(kin.axis)
    u = (rho[0] - c_base[0], rho[1] - c_base[1], rho[2] - c_base[2])
    A = np.stack([*s, *cross(u, s)], axis=1)  # rows: force x, y, z, moment x, y, z
    return A, stacked(u)


# --- inverse dynamics, Eqs 11-15 ------------------------------------------------------


def leg_reactions(platform: "Platform", kin: "LegKinematics", exact: bool) -> tuple[NDArray, NDArray]:
    """``k`` (n, 6) and ``F_T`` (n, 6, 3) of Eqs 11-12 (see
    :func:`auditor.platform.dynamics.leg_reactions`)."""
    act = platform.actuator
    g = platform.gravity  # gravity in B is (0, 0, g)
    L = kin.length
    s, w, al = components(kin.axis), components(kin.omega_leg), components(kin.alpha_leg)
    l1 = L - act.d1
    J = act.I1c + act.I2c + act.m1 * l1**2 + act.m2 * act.l2**2
    weight = (act.m1 * l1 + act.m2 * act.l2) * g  # s x (0, 0, g) = g (s_y, -s_x, 0)
    M = (weight * s[1] - J * al[0], -weight * s[0] - J * al[1], -J * al[2])
    axial = act.m1 * kin.acceleration
    if exact:
        dJ = 2.0 * act.m1 * l1 * kin.speed
        M = (M[0] - dJ * w[0], M[1] - dJ * w[1], M[2] - dJ * w[2])
        axial = axial - act.m1 * l1 * dot(w, w)
    inv_L = 1.0 / L
    Ms = cross(M, s)
    F_T = stacked((Ms[0] * inv_L, Ms[1] * inv_L, Ms[2] * inv_L))
    k = act.m1 * g * s[2] - axial
    return k, F_T


def leg_sums(kin: "LegKinematics", k: NDArray, F_T: NDArray, u: NDArray) -> tuple[NDArray, NDArray]:
    """Sum over legs of ``k s + F_T`` and of its moment ``u x (k s + F_T)``, (n, 3) each."""
    s, ft = components(kin.axis), components(F_T)
    other = (k * s[0] + ft[0], k * s[1] + ft[1], k * s[2] + ft[2])
    moment = cross(components(u), other)
    return (np.stack([c.sum(axis=1) for c in other], axis=1), np.stack([c.sum(axis=1) for c in moment], axis=1))


def platform_wrench(platform: "Platform", kin: "LegKinematics", mass: float) -> tuple[NDArray, NDArray]:
    """Force ``m (a_cg - g)`` and moment about the CG the legs apply to the
    payload, (n, 3) each in B (Eqs 13-14; see
    :func:`auditor.platform.dynamics.platform_wrench`)."""
    pay = platform.payload
    # Both terms in P axes, then one rotation to B:
    # a_cg = a + R (alpha x c + omega x (omega x c)), moment = R (I alpha + omega x I omega).
    w, al = components(kin.omega_platform), components(kin.alpha_platform)
    c = (float(pay.cg[0]), float(pay.cg[1]), float(pay.cg[2]))
    w_c = cross(w, c)
    acc_p = [x + y for x, y in zip(cross(al, c), cross(w, w_c))]
    J = pay.inertia
    J_w = tuple(J[i, 0] * w[0] + J[i, 1] * w[1] + J[i, 2] * w[2] for i in range(3))
    J_w3 = (J_w[0], J_w[1], J_w[2])
    mom_p = [J[i, 0] * al[0] + J[i, 1] * al[1] + J[i, 2] * al[2] + x for i, x in enumerate(cross(w, J_w3))]
    both = np.matmul(kin.R_platform2base, np.stack([*acc_p, *mom_p], axis=-1).reshape(-1, 2, 3).transpose(0, 2, 1))
    a_cg = kin.a_base + both[:, :, 0]
    return mass * (a_cg - platform.g_base), both[:, :, 1]


# --- Eq 15 solved and conditioned, compiled -------------------------------------------

#: ``mode`` of :func:`auditor.platform._compiled.dynamics`
CONDITION_NONE, CONDITION_EXACT, CONDITION_CERTIFIED = 0, 1, 2


def compiled_dynamics(
    jit: ModuleType, platform: "Platform", kin: "LegKinematics", exact: bool, mode: int, limits: tuple[float, float]
) -> tuple[NDArray, NDArray, NDArray | None]:
    """Forces (n, 6), joint forces (n, 6, 3) component-major and condition
    numbers (n,) or None of one chunk, by the compiled kernel (see
    :func:`auditor.platform._compiled.dynamics` for ``mode`` and ``limits``:
    the certification threshold, and the condition number above which
    forces are NaN)."""
    act, pay = platform.actuator, platform.payload
    n = kin.length.shape[0]
    A0 = np.ascontiguousarray(platform.home_structure)
    V0 = np.linalg.svd(A0)[2].T  # right singular vectors at home: Jacobi starts nearly converged
    sv0 = np.array(platform.home_singular_values)
    actuator = np.array([act.m1, act.m2, act.l2, act.d1, act.I1c, act.I2c, platform.gravity, float(exact)])
    payload = np.array([pay.mass, *np.asarray(pay.cg, dtype=float)])

    def legs(v: NDArray) -> NDArray:
        return np.ascontiguousarray(np.moveaxis(v, -1, 0), dtype=float)

    def rows(x: NDArray) -> NDArray:
        return np.ascontiguousarray(x, dtype=float)

    F_a, F_j = np.empty((n, 6)), np.empty((3, n, 6))
    cond = np.empty(n)
    jit.dynamics(
        *(rows(x) for x in (kin.length, kin.speed, kin.acceleration)),
        *(legs(v) for v in (kin.axis, kin.omega_leg, kin.alpha_leg, kin.rho_base)),
        *(rows(x) for x in (kin.R_platform2base, kin.omega_platform, kin.alpha_platform, kin.a_base)),
        actuator,
        payload,
        rows(pay.inertia),
        rows(platform.g_base),
        A0,
        V0,
        sv0,
        mode,
        np.array(limits, dtype=float),
        F_a,
        F_j,
        cond,
    )
    return F_a, np.moveaxis(F_j, 0, -1), None if mode == CONDITION_NONE else cond


def compiled_condition(jit: ModuleType, A: NDArray) -> NDArray:
    """2-norm condition numbers of the matrices ``A`` (n, 6, 6) by the compiled
    one-sided Jacobi SVD (from the identity basis); ``inf`` if singular."""
    out = np.empty(A.shape[0])
    jit.condition_numbers(np.ascontiguousarray(A, dtype=float), np.eye(6), out)
    return out
