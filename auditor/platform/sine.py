"""The paper's sinusoid analysis (Eq 18) and the frequencies where limits bind.

One DOF moves as ``A = A0 + A1 cos(omega t)`` about the home pose (Eq 18);
rotations turn about a point of the platform (the payload CG by default,
the paper's Fig 6), which stays where it is at home.

Because every rate in the motion is proportional to omega, along one cycle
(phase ``phi = omega t``) leg speeds are ``omega dL/dphi`` and actuator
forces are exactly ``F0(phi) + omega^2 F2(phi)`` in both models: F0 is the
static load at that pose, and every dynamic term (accelerations,
velocity products) is quadratic in omega. This gives the frequency at which
each limit is first reached in closed form, on the sampled cycle.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.demand import PlatformDemand, demand_about_point
from auditor.core.errors import ConfigError
from auditor.platform.config import Platform
from auditor.platform.dynamics import inverse_dynamics

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def sine_demand(
    platform: Platform,
    dof: str,
    amplitude: float,
    omega: float,
    offset: float = 0.0,
    about: ArrayLike | None = None,
    samples: int = 721,
) -> PlatformDemand:
    """One cycle of Eq 18 in one DOF, about the home pose.

    Parameters
    ----------
    platform : Platform
    dof : {"surge", "sway", "heave", "roll", "pitch", "yaw"}
        Surge, sway, heave move P along x, y, z of B (heave positive down);
        roll, pitch, yaw turn it about the rotation point.
    amplitude : float
        A1, m or rad.
    omega : float
        rad/s, > 0.
    offset : float
        A0, relative to home, m or rad (the paper's heave A0 = 0.45 m is our
        home, offset 0).
    about : array_like, shape (3,), optional
        Rotation point in P, m; default the payload CG.
    samples : int
        Points on the cycle, including both ends (phase 0 and 2 pi).

    Returns
    -------
    PlatformDemand
        ``t_s = phase / omega`` for phase in [0, 2 pi].
    """
    if dof not in DOFS:
        raise ConfigError(f"expected a DOF among {', '.join(DOFS)}, got {dof!r}")
    if not omega > 0:
        raise ConfigError(f"omega must be > 0 rad/s, got {omega}")
    phase = np.linspace(0.0, 2 * np.pi, samples)
    t = phase / omega
    k = DOFS.index(dof)
    x = np.tile(np.asarray(platform.home, dtype=float), (samples, 1))
    v = np.zeros((samples, 6))
    a = np.zeros((samples, 6))
    x[:, k] += offset + amplitude * np.cos(phase)
    v[:, k] = -omega * amplitude * np.sin(phase)
    a[:, k] = -(omega**2) * amplitude * np.cos(phase)
    if k < 3:
        return PlatformDemand(t, x[:, :3], x[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])
    c = platform.payload.cg if about is None else np.asarray(about, dtype=float)
    c_home = platform.point_at_home(c)
    point = PlatformDemand(t, np.tile(c_home, (samples, 1)), x[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])
    return demand_about_point(point, c)


@dataclass(frozen=True)
class SineAnalysis:
    """One cycle of a sinusoid, per leg, and where each limit binds.

    Attributes
    ----------
    phase : ndarray, shape (k,)
        omega t over one cycle, rad.
    length, speed, force : ndarray, shape (k, 6)
        Leg length (m), speed (m/s) and actuator force (N) at ``omega``.
    speed_peak, force_peak : ndarray, shape (6,)
        Largest |speed| and |force| per leg.
    speed_phase, force_phase : ndarray, shape (6,)
        Phase (rad) where each occurs (the first, if several).
    omega_limit : dict
        "stroke", "speed", "force" -> the lowest omega (rad/s) at which that
        limit is reached at this amplitude: 0.0 if already at any frequency
        (stroke, or a static force), None if never.
    limit_leg : dict
        The same keys -> 0-based leg that reaches it first (None if never).
    """

    dof: str
    amplitude: float
    offset: float
    omega: float
    model: str
    phase: NDArray
    length: NDArray
    speed: NDArray
    force: NDArray
    speed_peak: NDArray
    speed_phase: NDArray
    force_peak: NDArray
    force_phase: NDArray
    omega_limit: dict
    limit_leg: dict


def sine_analysis(
    platform: Platform,
    dof: str,
    amplitude: float,
    omega: float,
    offset: float = 0.0,
    about: ArrayLike | None = None,
    model: str = "paper",
    samples: int = 3601,
) -> SineAnalysis:
    """Evaluate one cycle of Eq 18 and the frequencies where limits bind.

    Parameters are those of :func:`sine_demand`, plus the dynamics ``model``.
    """
    demand = sine_demand(platform, dof, amplitude, omega, offset, about, samples)
    loads = inverse_dynamics(platform, demand, model)
    kin = loads.kinematics
    phase = demand.t_s * omega
    act = platform.actuator

    # F = F0 + omega^2 F2: evaluate the same poses at rest to split them.
    static = PlatformDemand.static(demand.t_s, demand.p_base, demand.rpy)
    F0 = inverse_dynamics(platform, static, model).force
    F2 = (loads.force - F0) / omega**2

    limit: dict[str, float | None] = {}
    leg: dict[str, int | None] = {}
    L = kin.length
    out = (act.min_length > L) | (act.max_length < L)
    limit["stroke"], leg["stroke"] = (0.0, int(np.argmax(out.any(0)))) if out.any() else (None, None)

    dLdphi = np.abs(kin.speed) / omega
    j = np.unravel_index(np.argmax(dLdphi), dLdphi.shape)
    peak = dLdphi[j]
    limit["speed"], leg["speed"] = (act.max_speed / peak, int(j[1])) if peak > 0 else (None, None)

    fmax = act.max_force
    if np.any(np.abs(F0) > fmax):
        limit["force"], leg["force"] = 0.0, int(np.argmax((np.abs(F0) > fmax).any(0)))
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(F2 > 0, (fmax - F0) / F2, np.where(F2 < 0, (-fmax - F0) / F2, np.inf))
        j = np.unravel_index(np.argmin(lam), lam.shape)
        finite = np.isfinite(lam[j])
        limit["force"], leg["force"] = (float(np.sqrt(lam[j])), int(j[1])) if finite else (None, None)

    speed, force = kin.speed, loads.force
    si = np.argmax(np.abs(speed), axis=0)
    fi = np.argmax(np.abs(force), axis=0)
    legs = np.arange(6)
    return SineAnalysis(
        dof,
        amplitude,
        offset,
        omega,
        model,
        phase,
        L,
        speed,
        force,
        np.abs(speed[si, legs]),
        phase[si],
        np.abs(force[fi, legs]),
        phase[fi],
        limit,
        leg,
    )
