"""Inverse dynamics of the Stewart platform (paper Eqs 11-17).

Gravity has its physical sign throughout: ``g = (0, 0, +gravity)`` in B (z
down) and a body of mass m feels the force ``m g``.

Leg i (two rigid parts, zero axial inertia; docs/model.md) with axis s, length
L, angular velocity w and acceleration alpha_leg. ``F_i`` is the force the
leg exerts on the platform at its platform joint and ``F_a,i`` the actuator
force (positive pushes the platform away from the base). With
``l1 = L - d1`` and ``J = I1c + I2c + m1 l1^2 + m2 l2^2`` (about the base
joint):

- moment about the base joint (Eq 12)::

      J alpha_leg + [2 m1 l1 L_dot w] = (m1 l1 + m2 l2) s x g - L s x F_i

  which fixes the transverse part ``F_T,i = (M x s) / L`` of ``F_i``, M being
  the right-hand side moment without the ``L s x F_i`` term;
- rod along its axis (Eq 11)::

      m1 (L_ddot - [l1 |w|^2]) = F_a,i + m1 g.s - F_i.s

- platform and payload, about the CG c (Eqs 13-14), with ``u_i = R (r_i - c)``::

      sum F_i + m_p g = m_p a_cg
      sum u_i x F_i = R (I_p alpha_P + omega_P x I_p omega_P)

  Substituting ``F_i = (F_a,i + k_i) s_i + F_T,i`` gives Eq 15, a 6x6 solve
  per sample for the six F_a,i.

The terms in brackets are kept by ``model="exact"`` (full Newton-Euler; the
power balance holds to round-off) and dropped by ``model="paper"``, which is
Eqs 11-12 as the paper writes them and the default.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from auditor.core.demand import PlatformDemand
from auditor.core.errors import ConfigError
from auditor.core.models import MODELS  # the model's names, defined below every layer for --help
from auditor.platform import _fast
from auditor.platform import kinematics as _kin
from auditor.platform.config import Platform
from auditor.platform.kinematics import LegKinematics, inverse_kinematics, structure_matrices

#: Above this condition number Eq 15 is treated as singular: in double
#: precision the forces could be wrong in their fifth digit or worse, so they
#: are reported as NaN rather than as a number.
SINGULAR_CONDITION = 1e10


@dataclass(frozen=True)
class ActuatorLoads:
    """Forces for a demand, per sample and leg.

    Attributes
    ----------
    force : ndarray, shape (n, 6)
        Actuator force F_a, N; positive pushes the platform away from the
        base. NaN where Eq 15's matrix is singular (exactly, or with a
        condition number above :data:`SINGULAR_CONDITION` when computed).
    joint_force : ndarray, shape (n, 6, 3)
        Force each leg exerts on the platform at its joint, in B, N; stored
        component-major like :class:`LegKinematics`' vectors.
    condition : ndarray, shape (n,) or None
        2-norm condition number of Eq 15's matrix (moment arms about the CG,
        in m), ``inf`` where singular; None if not asked for.
    model : str
        "paper" or "exact".
    kinematics : LegKinematics
        The motion the forces are for (computed from the demand, or as given).
    """

    force: NDArray
    joint_force: NDArray = field(metadata=_fast.COMPONENT_MAJOR)
    condition: NDArray | None
    model: str
    kinematics: LegKinematics


def check_model(model: str) -> str:
    """Return ``model`` if it is one of :data:`MODELS`, else raise ConfigError."""
    if model not in MODELS:
        raise ConfigError(f"expected model 'paper' or 'exact', got {model!r}")
    return model


def leg_reactions(platform: Platform, kin: LegKinematics, model: str = "paper") -> tuple[NDArray, NDArray]:
    """What each leg adds to the platform force besides ``F_a s`` (Eqs 11-12).

    Returns
    -------
    k : ndarray, shape (n, 6)
        Axial offset, N: ``F_i . s_i = F_a,i + k_i`` with
        ``k = m1 g.s - m1 L_ddot`` (paper) or ``m1 g.s - m1 (L_ddot - l1 |w|^2)``
        (exact).
    F_T : ndarray, shape (n, 6, 3)
        Transverse part of ``F_i`` (perpendicular to s), in B, N: the paper's
        "inertia force due to the actuator angular motion", plus the legs'
        own weight moment.
    """
    check_model(model)
    return _fast.leg_reactions(platform, kin, model == "exact")


def platform_wrench(platform: Platform, kin: LegKinematics, mass: float | None = None) -> tuple[NDArray, NDArray]:
    """Force and moment the legs must apply to the payload (Eqs 13-14).

    Returns
    -------
    force : ndarray, shape (n, 3)
        ``m_p (a_cg - g)`` in B, N.
    moment : ndarray, shape (n, 3)
        ``R (I_p alpha_P + omega_P x I_p omega_P)`` about the CG, in B, N m.
    """
    return _fast.platform_wrench(platform, kin, platform.payload.mass if mass is None else mass)


def _solve(A: NDArray, b: NDArray) -> NDArray:
    """Batched ``A x = b``; NaN rows where A is exactly singular."""
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        bad = np.linalg.matrix_rank(A) < A.shape[-1]
        A = A.copy()
        A[bad] = np.eye(A.shape[-1])
        x = np.linalg.solve(A, b[..., None])[..., 0]
        x[bad] = np.nan
        return x


def inverse_dynamics(
    platform: Platform,
    demand: PlatformDemand | LegKinematics,
    model: str = "paper",
    *,
    condition: bool = True,
    certify_below: float | None = None,
    compiled: bool = False,
) -> ActuatorLoads:
    """Actuator forces for a demand (Eq 15), per sample.

    Parameters
    ----------
    platform : Platform
        Geometry, actuator and payload (:class:`~auditor.platform.config.Platform`).
    demand : PlatformDemand or LegKinematics
        The motion, n samples; kinematics are computed if not given.
    model : {"paper", "exact"}
        See the module docstring.
    condition : bool
        True: also compute Eq 15's condition number per sample and report
        forces at numerically singular poses as NaN. False: none, and only
        an exactly singular matrix gives NaN: use it only for poses known to
        be far from singular.
    certify_below : float, optional
        With ``condition``: instead of an SVD per sample (the costliest
        step), certify the condition number against this threshold. It is
        exact only where :func:`condition_bounds` cannot prove it below the
        threshold, and an upper bound elsewhere: pass/fail against the
        threshold is the same as with exact numbers, at a fraction of the
        cost.
    compiled : bool
        Run the compiled (numba) kernels rather than numpy, chunks of 64
        samples or more: the same numbers to round-off (tests hold them to
        1e-12 relative), faster on long demands, ~1 s to load the first time
        in a process. The audit asks for them on long flights only.

    Returns
    -------
    ActuatorLoads
        Forces ``force`` (n, 6), N, joint forces and condition numbers per
        sample, with the kinematics they were computed from.

    Examples
    --------
    >>> from auditor.platform import load_platform
    >>> pf = load_platform()
    >>> inverse_dynamics(pf, pf.home_demand).force.round(3)  # N, each leg at rest
    array([[9.336, 9.336, 9.336, 9.336, 9.336, 9.336]])
    """
    check_model(model)
    if certify_below is not None and not condition:
        raise ValueError("certify_below needs condition=True")
    home = None if certify_below is None else (platform.home_structure, *platform.home_singular_values)
    cond = _Condition(condition, certify_below, home)
    if isinstance(demand, LegKinematics):
        kin = demand
        return _fast.map_chunks(
            lambda sl: _dynamics(platform, _slice(kin, sl), model, cond, compiled), kin.length.shape[0]
        )
    d = demand
    return _fast.map_chunks(
        lambda sl: _dynamics(platform, _kin._chunk(platform, d.rows(sl), compiled), model, cond, compiled), len(d)
    )


@dataclass(frozen=True)
class _Condition:
    """What :func:`inverse_dynamics` computes of Eq 15's condition number."""

    wanted: bool
    threshold: float | None
    home: tuple[NDArray, float, float] | None  # with a threshold: Eq 15's matrix at home, its sigma max and min

    def numbers(self, A: NDArray) -> NDArray | None:
        """Condition numbers of ``A`` (n, 6, 6): exact, certified, or None."""
        if not self.wanted:
            return None
        if self.threshold is None:
            return _exact_condition(A)
        assert self.home is not None  # set with the threshold
        cond = _weyl_bound(A, *self.home)
        need = np.flatnonzero(~(cond <= min(self.threshold, SINGULAR_CONDITION)))
        if need.shape[0]:
            cond[need] = _exact_condition(A[need])
        return cond


def _slice(kin: LegKinematics, sl: slice) -> LegKinematics:
    """The samples ``sl`` of leg kinematics (views)."""
    return LegKinematics(**{f.name: getattr(kin, f.name)[sl] for f in dataclasses.fields(kin)})


def _dynamics(
    platform: Platform, kin: LegKinematics, model: str, condition: _Condition, compiled: bool = False
) -> ActuatorLoads:
    """:func:`inverse_dynamics` on one chunk: compiled or numpy (see
    :func:`auditor.platform._fast.compiled`)."""
    jit = _fast.compiled(kin.length.shape[0], compiled)
    if jit is not None:
        # a child compiling this kernel into numba's cache (the first long read on an empty cache) is
        # waited for: the kernel then loads from the cache
        from auditor.core import precompile

        precompile.wait("dynamics")
        if not condition.wanted:
            mode = _fast.CONDITION_NONE
        else:
            mode = _fast.CONDITION_EXACT if condition.threshold is None else _fast.CONDITION_CERTIFIED
        limit = SINGULAR_CONDITION if condition.threshold is None else min(condition.threshold, SINGULAR_CONDITION)
        F_a, joint_force, cond = _fast.compiled_dynamics(
            jit, platform, kin, model == "exact", mode, (limit, SINGULAR_CONDITION)
        )
        return ActuatorLoads(F_a, joint_force, cond, model, kin)
    k, F_T = leg_reactions(platform, kin, model)
    A, u = structure_matrices(platform, kin)
    force_need, moment_need = platform_wrench(platform, kin)
    legs_force, legs_moment = _fast.leg_sums(kin, k, F_T, u)
    b = np.concatenate([force_need - legs_force, moment_need - legs_moment], axis=-1)
    F_a = _solve(A, b)
    cond = condition.numbers(A)
    if cond is not None:
        F_a[cond > SINGULAR_CONDITION] = np.nan
    joint_force = (F_a + k)[..., None] * kin.axis + F_T
    return ActuatorLoads(F_a, joint_force, cond, model, kin)


def reference_forces(platform: Platform, kin: LegKinematics, model: str = "paper") -> NDArray:
    """Actuator forces of Eq 15 written plainly, to be read against the paper.

    The oracle of the fast kernels in the tests (no singularity handling).
    Per leg (Eqs 11-12, module docstring), with ``l1 = L - d1``::

        M   = (m1 l1 + m2 l2) s x g - J alpha_leg [- 2 m1 l1 L_dot w]
        F_T = (M x s) / L
        k   = m1 g.s - m1 (L_ddot [- l1 |w|^2])

    and for the payload about its CG (Eqs 13-14), ``u_i = R (r_i - c)``::

        sum (F_a,i + k_i) s_i + F_T,i            = m_p (a_cg - g)
        sum u_i x ((F_a,i + k_i) s_i + F_T,i)    = R (I_p alpha_P + omega_P x I_p omega_P)

    Returns
    -------
    force : ndarray, shape (n, 6)
        F_a, N.
    """
    check_model(model)
    act, pay = platform.actuator, platform.payload
    g = platform.g_base
    s, w, L = kin.axis, kin.omega_leg, kin.length[..., None]
    l1 = L - act.d1
    J = act.I1c + act.I2c + act.m1 * l1**2 + act.m2 * act.l2**2
    M = (act.m1 * l1 + act.m2 * act.l2) * np.cross(s, g) - J * kin.alpha_leg
    axial = kin.acceleration
    if model == "exact":
        M = M - 2.0 * act.m1 * l1 * kin.speed[..., None] * w
        axial = axial - l1[..., 0] * np.einsum("nki,nki->nk", w, w)
    F_T = np.cross(M, s) / L
    k = act.m1 * (s @ g) - act.m1 * axial
    R = kin.R_platform2base
    c = pay.cg
    w_p, al_p = kin.omega_platform, kin.alpha_platform
    a_cg = kin.a_base + np.einsum("nij,nj->ni", R, np.cross(al_p, c) + np.cross(w_p, np.cross(w_p, c)))
    moment = np.einsum("nij,nj->ni", R, al_p @ pay.inertia.T + np.cross(w_p, w_p @ pay.inertia.T))
    u = kin.rho_base - (R @ c)[:, None, :]
    other = k[..., None] * s + F_T  # each leg's force on the platform besides F_a s
    A = np.concatenate([s, np.cross(u, s)], axis=-1).transpose(0, 2, 1)
    b = np.concatenate([pay.mass * (a_cg - g) - other.sum(axis=1), moment - np.cross(u, other).sum(axis=1)], axis=-1)
    return np.linalg.solve(A, b[..., None])[..., 0]


def condition_bounds(platform: Platform, kin: LegKinematics) -> NDArray:
    """Upper bounds on Eq 15's condition number, without an SVD per sample.

    With A0 the matrix at home and d = ||A - A0||_F (which bounds the
    2-norm of the difference), Weyl's inequality gives
    ``sigma_max(A) <= sigma_max(A0) + d`` and
    ``sigma_min(A) >= sigma_min(A0) - d``, so
    ``cond(A) <= (sigma_max0 + d) / (sigma_min0 - d)`` while d < sigma_min0
    (``inf`` beyond). Near home, where most of a flight is, the bound is
    tight enough to prove a pose far from singular at a fraction of the cost.

    Returns
    -------
    bound : ndarray, shape (n,)
        An upper bound on each sample's 2-norm condition number (``inf``
        where d >= sigma_min0).
    """
    return _weyl_bound(structure_matrices(platform, kin)[0], platform.home_structure, *platform.home_singular_values)


def _weyl_bound(A: NDArray, A0: NDArray, s_max: float, s_min: float) -> NDArray:
    """:func:`condition_bounds` for the matrices ``A`` (n, 6, 6)."""
    diff = (A - A0).reshape(A.shape[0], -1)
    d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    with np.errstate(divide="ignore"):
        return np.where(d < s_min, (s_max + d) / (s_min - d), np.inf)


def _exact_condition(A: NDArray) -> NDArray:
    """2-norm condition numbers of the matrices ``A`` (n, 6, 6); ``inf`` if singular."""
    cond = np.linalg.cond(A)
    cond[~np.isfinite(cond)] = np.inf
    return cond


def eq17_payload(
    platform: Platform, demand: PlatformDemand | LegKinematics, leg: int, force: float | NDArray, model: str = "paper"
) -> tuple[NDArray, NDArray]:
    """Payload mass that makes one leg's force equal ``force`` (Eq 17).

    Eq 15 rearranged with the payload mass and the other five actuator
    forces unknown, leg ``leg``'s force given; the payload's CG and inertia
    stay as the platform file gives them.

    Parameters
    ----------
    platform : Platform
        Geometry, actuator and payload; the payload's mass is the unknown.
    demand : PlatformDemand or LegKinematics
        The motion, n samples; kinematics are computed if not given.
    leg : int
        0-based leg index.
    force : float or ndarray, shape (n,)
        The prescribed actuator force of that leg, N (e.g. +-max_force).
    model : {"paper", "exact"}
        The dynamic model (module docstring).

    Returns
    -------
    mass : ndarray, shape (n,)
        Payload mass per sample, kg (may be negative or infinite: no payload
        gives that force in that sample).
    forces : ndarray, shape (n, 6)
        All six actuator forces at that mass (``forces[:, leg] == force``).
    """
    kin = demand if isinstance(demand, LegKinematics) else inverse_kinematics(platform, demand)
    k, F_T = leg_reactions(platform, kin, model)
    A, u = structure_matrices(platform, kin)
    unit_force, moment_need = platform_wrench(platform, kin, mass=1.0)
    legs_force, legs_moment = _fast.leg_sums(kin, k, F_T, u)
    rhs = np.concatenate([-legs_force, moment_need - legs_moment], axis=-1)
    rhs -= np.asarray(force, dtype=float)[..., None] * A[:, :, leg]
    M = A.copy()
    M[:, :3, leg] = -unit_force  # g - a_cg
    M[:, 3:, leg] = 0.0
    x = _solve(M, rhs)
    forces = x.copy()
    forces[:, leg] = force
    return x[:, leg], forces


@dataclass(frozen=True)
class PayloadCapacity:
    """The heaviest payload that keeps every leg within the force limit.

    Attributes
    ----------
    mass : float or None
        kg; None when no payload mass satisfies the limit (``reason`` says why).
    leg : int or None
        0-based leg that binds at that mass.
    sample : int or None
        Sample index where it binds.
    force : float or None
        That leg's force there, N (+-max_force).
    reason : str
    """

    mass: float | None
    leg: int | None
    sample: int | None
    force: float | None
    reason: str = ""


def payload_capacity(
    platform: Platform, demand: PlatformDemand | LegKinematics, model: str = "paper", max_force: float | None = None
) -> PayloadCapacity:
    """Largest payload mass for which a motion meets the force limit.

    Actuator forces are affine in the payload mass m (the CG and inertia held
    fixed): ``F = F0 + m F1``, F1 being the response to a unit mass. Each
    sample and leg then bounds m to an interval, and the capacity is the top
    of their intersection. At the binding sample and leg this is the same
    mass Eq 17 (:func:`eq17_payload`) gives for ``force = +-max_force``.

    Parameters
    ----------
    platform : Platform
        Geometry, actuator and payload; the payload's CG and inertia are
        held, its mass is the unknown.
    demand : PlatformDemand or LegKinematics
        The motion, n samples; kinematics are computed if not given.
    model : {"paper", "exact"}
        The dynamic model (module docstring).
    max_force : float, optional
        Force limit, N; default the actuator's ``max_force``.

    Returns
    -------
    PayloadCapacity
        The largest mass (kg), and the leg, sample and force that bind at
        it; or no mass, with the reason.
    """
    fmax = platform.actuator.max_force if max_force is None else max_force
    kin = demand if isinstance(demand, LegKinematics) else inverse_kinematics(platform, demand)
    F0 = inverse_dynamics(platform.unloaded, kin, model, condition=False).force
    A, _ = structure_matrices(platform, kin)
    unit_force, _ = platform_wrench(platform, kin, mass=1.0)
    b1 = np.concatenate([unit_force, np.zeros_like(unit_force)], axis=-1)
    F1 = _solve(A, b1)
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(F1 > 0, (fmax - F0) / F1, np.where(F1 < 0, (-fmax - F0) / F1, np.inf))
        lo = np.where(F1 > 0, (-fmax - F0) / F1, np.where(F1 < 0, (fmax - F0) / F1, -np.inf))
    # Where F1 == 0 the mass does not matter, but F0 itself must be inside.
    flat = (F1 == 0) & (np.abs(F0) > fmax)
    if np.any(flat) or not np.all(np.isfinite(F0)):
        return PayloadCapacity(None, None, None, None, "the legs' own inertia exceeds the force limit")
    hi = float(up.min())
    if hi < max(float(lo.max()), 0.0):
        return PayloadCapacity(None, None, None, None, "no payload mass keeps every leg within the force limit")
    n, leg = np.unravel_index(np.argmin(up), up.shape)
    f = fmax if F1[n, leg] > 0 else -fmax
    return PayloadCapacity(hi, int(leg), int(n), float(f))
