"""The model's compiled kernels (numba): Eqs 1-15 one sample at a time.

Loaded by :mod:`auditor.platform._fast` on the first chunk large enough to
use them (importing numba costs ~0.7 s). Each kernel is the same arithmetic
as a numpy path that stays beside it, and as the plain references
(:func:`~auditor.platform.kinematics.reference_kinematics`,
:func:`~auditor.platform.dynamics.reference_forces`, ``np.linalg.cond``);
the tests hold them to 1e-12 relative.

Per sample the work is a few hundred flops on registers and a 6x6 stack
array, instead of numpy's dozens of passes over (n, 6) temporaries; the
kernels release the GIL, so the model's thread chunking keeps both cores
busy.

Array conventions: per-leg inputs and outputs are C-contiguous (n, 6)
arrays, one per component (the layout of
:data:`~auditor.core.chunks.COMPONENT_MAJOR` fields: ``x[..., k]`` of a
component-major (n, 6, 3) array); per-sample vectors are (n, 3), rotation
matrices (n, 3, 3), all in the frames of
:class:`~auditor.platform.kinematics.LegKinematics`.
"""

import math

import numba
import numpy as np
from numpy.typing import NDArray

#: Largest number of one-sided Jacobi sweeps (from the home basis they converge in 3-4).
_MAX_SWEEPS = 40


@numba.njit(cache=True, nogil=True, error_model="numpy")
def kinematics(  # noqa: C901
    rpy: NDArray,
    rate: NDArray,
    acc: NDArray,
    p: NDArray,
    v: NDArray,
    a: NDArray,
    r: NDArray,
    b: NDArray,
    L: NDArray,
    Ld: NDArray,
    Ldd: NDArray,
    s: NDArray,
    w: NDArray,
    al: NDArray,
    rho: NDArray,
    R: NDArray,
    om_p: NDArray,
    al_p: NDArray,
) -> None:
    """Eqs 1-10 (see :mod:`auditor.platform.kinematics`) into the outputs.

    Parameters
    ----------
    rpy, rate, acc : (n, 3)
        Attitude of P in B (rad), its rates (rad/s) and accelerations (rad/s^2).
    p, v, a : (n, 3)
        Position (m), velocity (m/s) and acceleration (m/s^2) of P's origin in B.
    r, b : (6, 3)
        Platform joints in P and base joints in B, m.
    L, Ld, Ldd : (n, 6), out
        Leg length (m), its rate (m/s) and its acceleration (m/s^2).
    s, w, al, rho : (3, n, 6), out
        Axis, leg angular velocity (rad/s) and acceleration (rad/s^2), and
        ``R r_i`` (m), in B, component-major.
    R : (n, 3, 3), out
        Rotation P to B (Eq 2).
    om_p, al_p : (n, 3), out
        Platform angular velocity (rad/s) and acceleration (rad/s^2) in P axes.
    """
    for i in range(rpy.shape[0]):
        cf, sf = math.cos(rpy[i, 0]), math.sin(rpy[i, 0])
        ct, st = math.cos(rpy[i, 1]), math.sin(rpy[i, 1])
        cp, sp = math.cos(rpy[i, 2]), math.sin(rpy[i, 2])
        st_sf, st_cf = st * sf, st * cf
        R[i, 0, 0], R[i, 0, 1], R[i, 0, 2] = cp * ct, cp * st_sf - sp * cf, cp * st_cf + sp * sf
        R[i, 1, 0], R[i, 1, 1], R[i, 1, 2] = sp * ct, sp * st_sf + cp * cf, sp * st_cf - cp * sf
        R[i, 2, 0], R[i, 2, 1], R[i, 2, 2] = -st, ct * sf, ct * cf
        fd, td, pd = rate[i, 0], rate[i, 1], rate[i, 2]
        # Eq 8 and its derivative (auditor.core.frames)
        w0, w1, w2 = fd - st * pd, cf * td + sf * ct * pd, -sf * td + cf * ct * pd
        yaw_term = sf * ct * acc[i, 2] + (cf * ct * fd - sf * st * td) * pd
        a0 = acc[i, 0] - st * acc[i, 2] - ct * td * pd
        a1 = cf * acc[i, 1] - sf * fd * td + yaw_term
        a2 = -sf * acc[i, 1] - cf * fd * td + cf * ct * acc[i, 2] - (sf * ct * fd + cf * st * td) * pd
        om_p[i, 0], om_p[i, 1], om_p[i, 2] = w0, w1, w2
        al_p[i, 0], al_p[i, 1], al_p[i, 2] = a0, a1, a2
        # both in B
        ox = R[i, 0, 0] * w0 + R[i, 0, 1] * w1 + R[i, 0, 2] * w2
        oy = R[i, 1, 0] * w0 + R[i, 1, 1] * w1 + R[i, 1, 2] * w2
        oz = R[i, 2, 0] * w0 + R[i, 2, 1] * w1 + R[i, 2, 2] * w2
        ax = R[i, 0, 0] * a0 + R[i, 0, 1] * a1 + R[i, 0, 2] * a2
        ay = R[i, 1, 0] * a0 + R[i, 1, 1] * a1 + R[i, 1, 2] * a2
        az = R[i, 2, 0] * a0 + R[i, 2, 1] * a1 + R[i, 2, 2] * a2
        for j in range(6):
            rx = R[i, 0, 0] * r[j, 0] + R[i, 0, 1] * r[j, 1] + R[i, 0, 2] * r[j, 2]
            ry = R[i, 1, 0] * r[j, 0] + R[i, 1, 1] * r[j, 1] + R[i, 1, 2] * r[j, 2]
            rz = R[i, 2, 0] * r[j, 0] + R[i, 2, 1] * r[j, 1] + R[i, 2, 2] * r[j, 2]
            lx, ly, lz = rx + (p[i, 0] - b[j, 0]), ry + (p[i, 1] - b[j, 1]), rz + (p[i, 2] - b[j, 2])  # Eq 1
            length = math.sqrt(lx * lx + ly * ly + lz * lz)
            inv = 1.0 / length
            sx, sy, sz = lx * inv, ly * inv, lz * inv
            # Eq 6: dq = v + omega x rho
            orx, ory, orz = oy * rz - oz * ry, oz * rx - ox * rz, ox * ry - oy * rx
            dx, dy, dz = v[i, 0] + orx, v[i, 1] + ory, v[i, 2] + orz
            ldot = sx * dx + sy * dy + sz * dz
            wx, wy, wz = (sy * dz - sz * dy) * inv, (sz * dx - sx * dz) * inv, (sx * dy - sy * dx) * inv
            # Eq 10: ddq = a + alpha x rho + omega x (omega x rho)
            ex = a[i, 0] + (ay * rz - az * ry) + (oy * orz - oz * ory)
            ey = a[i, 1] + (az * rx - ax * rz) + (oz * orx - ox * orz)
            ez = a[i, 2] + (ax * ry - ay * rx) + (ox * ory - oy * orx)
            L[i, j], Ld[i, j] = length, ldot
            Ldd[i, j] = (sx * ex + sy * ey + sz * ez) + length * (wx * wx + wy * wy + wz * wz)
            al[0, i, j] = ((sy * ez - sz * ey) - 2.0 * ldot * wx) * inv
            al[1, i, j] = ((sz * ex - sx * ez) - 2.0 * ldot * wy) * inv
            al[2, i, j] = ((sx * ey - sy * ex) - 2.0 * ldot * wz) * inv
            s[0, i, j], s[1, i, j], s[2, i, j] = sx, sy, sz
            w[0, i, j], w[1, i, j], w[2, i, j] = wx, wy, wz
            rho[0, i, j], rho[1, i, j], rho[2, i, j] = rx, ry, rz


# The helpers below are inline="always": numba puts their bodies into the caller's IR, so they are
# typed and lowered within it rather than compiled as functions of their own (about 0.5 s less CPU
# of a first compilation, and the exact-condition path ~15 % faster; the same arithmetic, bit for
# bit). dynamics calls condition from one place, so it is inlined once.
@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def lu_solve(A: NDArray, x: NDArray) -> bool:
    """Solve ``A y = x`` for one 6x6 ``A`` in place (Gaussian elimination with
    partial pivoting; ``A`` is overwritten). False if a pivot is exactly 0."""
    n = A.shape[0]
    for c in range(n):
        piv, big = c, abs(A[c, c])
        for r in range(c + 1, n):
            if abs(A[r, c]) > big:
                piv, big = r, abs(A[r, c])
        if big == 0.0:
            return False
        if piv != c:
            for k in range(c, n):
                A[c, k], A[piv, k] = A[piv, k], A[c, k]
            x[c], x[piv] = x[piv], x[c]
        inv = 1.0 / A[c, c]
        for r in range(c + 1, n):
            f = A[r, c] * inv
            if f != 0.0:
                for k in range(c + 1, n):
                    A[r, k] -= f * A[c, k]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        acc = x[c]
        for k in range(c + 1, n):
            acc -= A[c, k] * x[k]
        x[c] = acc / A[c, c]
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sweep(B: NDArray) -> float:
    """One cyclic sweep of one-sided Jacobi rotations over the column pairs of
    ``B`` (in place); returns the largest |cos| between two columns it met."""
    n = B.shape[1]
    eps = 2.220446049250313e-16
    worst = 0.0
    for p in range(n - 1):
        for q in range(p + 1, n):
            alpha = beta = gamma = 0.0
            for k in range(B.shape[0]):
                alpha += B[k, p] * B[k, p]
                beta += B[k, q] * B[k, q]
                gamma += B[k, p] * B[k, q]
            if gamma == 0.0 or abs(gamma) <= eps * math.sqrt(alpha * beta):
                continue
            worst = max(worst, abs(gamma) / math.sqrt(alpha * beta))
            zeta = (beta - alpha) / (2.0 * gamma)
            t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
            cs = 1.0 / math.sqrt(1.0 + t * t)
            sn = cs * t
            for k in range(B.shape[0]):
                bp, bq = B[k, p], B[k, q]
                B[k, p] = cs * bp - sn * bq
                B[k, q] = sn * bp + cs * bq
    return worst


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def condition(A: NDArray, V0: NDArray, B: NDArray) -> float:
    """2-norm condition number of one 6x6 ``A``: sigma_max / sigma_min, ``inf`` if singular.

    One-sided (Hestenes) Jacobi SVD of ``B = A V0``, ``V0`` orthogonal (the
    right singular vectors at home, so that B's columns start nearly
    orthogonal and few sweeps are needed; any orthogonal V0 gives the same
    singular values). Plane rotations of column pairs until every pair is
    orthogonal to machine precision; the singular values are then the
    column norms. Unlike the eigenvalues of ``A^T A`` this keeps sigma_min
    to the accuracy of an SVD of A (absolute error ~ eps sigma_max), so
    the number agrees with ``np.linalg.cond`` to ~eps cond relative.
    ``B`` (6, 6) is scratch.
    """
    n = A.shape[0]
    for r in range(n):
        for c in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[r, k] * V0[k, c]
            B[r, c] = acc
    last = False
    for _ in range(_MAX_SWEEPS):
        worst = _sweep(B)
        # Convergence is quadratic: a sweep that started with every |cos| below
        # 1e-8 leaves them near eps, so no sweep is needed only to confirm it.
        if worst == 0.0 or last:
            break
        last = worst < 1e-8
    s_max, s_min = 0.0, np.inf
    for c in range(n):
        acc = 0.0
        for k in range(n):
            acc += B[k, c] * B[k, c]
        sv = math.sqrt(acc)
        s_max, s_min = max(s_max, sv), min(s_min, sv)
    if not (s_min > 0.0) or not math.isfinite(s_max):
        return np.inf
    return s_max / s_min


@numba.njit(cache=True, nogil=True, error_model="numpy")
def condition_numbers(A: NDArray, V0: NDArray, out: NDArray) -> None:
    """:func:`condition` of each matrix of ``A`` (n, 6, 6) into ``out`` (n,)."""
    B = np.empty((6, 6))
    for i in range(A.shape[0]):
        out[i] = condition(A[i], V0, B)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def dynamics(  # noqa: C901
    L: NDArray,
    Ld: NDArray,
    Ldd: NDArray,
    s: NDArray,
    w: NDArray,
    al: NDArray,
    rho: NDArray,
    R: NDArray,
    om_p: NDArray,
    al_p: NDArray,
    a_base: NDArray,
    act: NDArray,
    pay: NDArray,
    inertia: NDArray,
    g: NDArray,
    A0: NDArray,
    V0: NDArray,
    sv0: NDArray,
    mode: int,
    limit: NDArray,
    F_a: NDArray,
    F_j: NDArray,
    cond: NDArray,
) -> None:
    """Eqs 11-15 per sample (see :mod:`auditor.platform.dynamics`) into the outputs.

    Parameters
    ----------
    L, Ld, Ldd : (n, 6); s, w, al, rho : (3, n, 6); R : (n, 3, 3); om_p, al_p, a_base : (n, 3)
        The leg kinematics (:class:`~auditor.platform.kinematics.LegKinematics`).
    act : (8,)
        The actuator's m1 (kg), m2 (kg), l2 (m), d1 (m), I1c, I2c (kg m^2),
        gravity (m/s^2), and 1.0 for the "exact" model's terms (else 0.0).
    pay : (4,)
        Payload mass (kg) and CG in P (m).
    inertia : (3, 3)
        Payload inertia about the CG in P, kg m^2.
    g : (3,)
        Gravity in B, m/s^2.
    A0, V0 : (6, 6)
        Eq 15's matrix at home and its right singular vectors.
    sv0 : (2,)
        sigma_max and sigma_min of A0.
    mode : int
        0: no condition numbers (NaN forces only where a pivot is exactly
        0); 1: exact condition numbers; 2: certified against ``limit``
        (Weyl's bound where it proves ``cond <= limit``, else exact).
    limit : (2,)
        The certification threshold, and the condition number above which
        forces are NaN (SINGULAR_CONDITION).
    F_a : (n, 6), out
        Actuator forces, N.
    F_j : (3, n, 6), out
        Joint forces in B, N, component-major.
    cond : (n,), out
        Condition numbers (not written with mode 0).
    """
    m1, m2, l2, d1, I1c, I2c, grav = act[0], act[1], act[2], act[3], act[4], act[5], act[6]
    exact = act[7] != 0.0
    mass, cx, cy, cz = pay[0], pay[1], pay[2], pay[3]
    A = np.empty((6, 6))
    M6 = np.empty((6, 6))
    B = np.empty((6, 6))
    x = np.empty(6)
    k = np.empty(6)
    ft = np.empty((3, 6))
    for i in range(L.shape[0]):
        # Eqs 13-14 in P axes, then rotated to B
        w0, w1, w2 = om_p[i, 0], om_p[i, 1], om_p[i, 2]
        a0, a1, a2 = al_p[i, 0], al_p[i, 1], al_p[i, 2]
        wc0, wc1, wc2 = w1 * cz - w2 * cy, w2 * cx - w0 * cz, w0 * cy - w1 * cx
        q0 = (a1 * cz - a2 * cy) + (w1 * wc2 - w2 * wc1)
        q1 = (a2 * cx - a0 * cz) + (w2 * wc0 - w0 * wc2)
        q2 = (a0 * cy - a1 * cx) + (w0 * wc1 - w1 * wc0)
        jw0 = inertia[0, 0] * w0 + inertia[0, 1] * w1 + inertia[0, 2] * w2
        jw1 = inertia[1, 0] * w0 + inertia[1, 1] * w1 + inertia[1, 2] * w2
        jw2 = inertia[2, 0] * w0 + inertia[2, 1] * w1 + inertia[2, 2] * w2
        m0 = inertia[0, 0] * a0 + inertia[0, 1] * a1 + inertia[0, 2] * a2 + (w1 * jw2 - w2 * jw1)
        mm1 = inertia[1, 0] * a0 + inertia[1, 1] * a1 + inertia[1, 2] * a2 + (w2 * jw0 - w0 * jw2)
        mm2 = inertia[2, 0] * a0 + inertia[2, 1] * a1 + inertia[2, 2] * a2 + (w0 * jw1 - w1 * jw0)
        for r in range(3):
            x[r] = mass * (a_base[i, r] + (R[i, r, 0] * q0 + R[i, r, 1] * q1 + R[i, r, 2] * q2) - g[r])
            x[3 + r] = R[i, r, 0] * m0 + R[i, r, 1] * mm1 + R[i, r, 2] * mm2
        ccx = R[i, 0, 0] * cx + R[i, 0, 1] * cy + R[i, 0, 2] * cz
        ccy = R[i, 1, 0] * cx + R[i, 1, 1] * cy + R[i, 1, 2] * cz
        ccz = R[i, 2, 0] * cx + R[i, 2, 1] * cy + R[i, 2, 2] * cz
        for j in range(6):
            sx, sy, sz = s[0, i, j], s[1, i, j], s[2, i, j]
            length = L[i, j]
            # Eqs 11-12
            l1 = length - d1
            J = I1c + I2c + m1 * l1 * l1 + m2 * l2 * l2
            weight = (m1 * l1 + m2 * l2) * grav
            Mx = weight * sy - J * al[0, i, j]
            My = -weight * sx - J * al[1, i, j]
            Mz = -J * al[2, i, j]
            axial = m1 * Ldd[i, j]
            if exact:
                wx, wy, wz = w[0, i, j], w[1, i, j], w[2, i, j]
                dJ = 2.0 * m1 * l1 * Ld[i, j]
                Mx, My, Mz = Mx - dJ * wx, My - dJ * wy, Mz - dJ * wz
                axial -= m1 * l1 * (wx * wx + wy * wy + wz * wz)
            inv = 1.0 / length
            tx, ty, tz = (My * sz - Mz * sy) * inv, (Mz * sx - Mx * sz) * inv, (Mx * sy - My * sx) * inv
            kj = m1 * grav * sz - axial
            k[j], ft[0, j], ft[1, j], ft[2, j] = kj, tx, ty, tz
            # Eq 15's column j, moment arm about the CG
            ux, uy, uz = rho[0, i, j] - ccx, rho[1, i, j] - ccy, rho[2, i, j] - ccz
            A[0, j], A[1, j], A[2, j] = sx, sy, sz
            A[3, j], A[4, j], A[5, j] = uy * sz - uz * sy, uz * sx - ux * sz, ux * sy - uy * sx
            ox, oy, oz = kj * sx + tx, kj * sy + ty, kj * sz + tz
            x[0] -= ox
            x[1] -= oy
            x[2] -= oz
            x[3] -= uy * oz - uz * oy
            x[4] -= uz * ox - ux * oz
            x[5] -= ux * oy - uy * ox
        for r in range(6):  # not M6[:, :] = A: a slice assignment compiles numba's shape-error message, ~7 s
            for j in range(6):
                M6[r, j] = A[r, j]
        ok = lu_solve(M6, x)
        c = 0.0
        exact_needed = mode == 1
        if mode == 2:
            d = 0.0
            for r in range(6):
                for j in range(6):
                    e = A[r, j] - A0[r, j]
                    d += e * e
            d = math.sqrt(d)
            c = (sv0[0] + d) / (sv0[1] - d) if d < sv0[1] else np.inf
            exact_needed = not (c <= limit[0])
        if exact_needed:
            c = condition(A, V0, B)
        if mode != 0:
            cond[i] = c
        bad = not ok or c > limit[1]
        for j in range(6):
            f = np.nan if bad else x[j]
            F_a[i, j] = f
            F_j[0, i, j] = (f + k[j]) * s[0, i, j] + ft[0, j]
            F_j[1, i, j] = (f + k[j]) * s[1, i, j] + ft[1, j]
            F_j[2, i, j] = (f + k[j]) * s[2, i, j] + ft[2, j]
