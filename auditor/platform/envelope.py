"""The platform's performance envelope: the paper's method over a frequency grid.

For each DOF and each frequency omega, the envelope is the largest amplitude
A1 of Eq 18's sinusoid ``A = A1 cos(omega t)`` about home (rotations about a
point of the platform, the payload CG by default, the paper's Fig 6) at
which every leg stays inside its stroke, speed and force limits over the
whole cycle; and which limit stops it.

The results are frozen dataclasses of arrays. Their files are the reports':
JSON and CSV in :mod:`reports.envelope`, plots in :mod:`reports.envelope_plot`.

Method
------
Along one cycle (phase ``phi = omega t``) leg speeds are ``omega dL/dphi``
and actuator forces ``F0(phi) + omega^2 F2(phi)`` exactly (see
:mod:`auditor.platform.sine`); the stroke depends on A only. So two calls of
the model on a grid of amplitudes (one at rest, one at omega = 1), batched
over every DOF and amplitude at once, give every limit's utilisation at
every (DOF, A, omega) in closed form. For each cell (DOF, omega) the first
amplitude of the grid that fails brackets the envelope; the bracket is then
refined by evaluating the model directly at the cell's omega, for all cells
at once, until ``hi / lo <= 1 + rtol``: ``lo`` passes and ``hi`` fails on
the same phase grid.

Only half a cycle is evaluated: the pose at ``phi`` and ``2 pi - phi`` is
the same, the velocity changes sign, and every force term is even in the
velocity (accelerations are even in phi, velocity products quadratic), so
``|speed|`` and the forces repeat exactly.

What is assumed, and checked
----------------------------
Nothing is assumed monotonic. Stroke is monotonic in A (the poses of a
smaller amplitude are a subset), but speed and force need not be. The
envelope is the largest amplitude *below which every amplitude passes*
(on the search grid, ratio about 1.33): the first boundary met coming up
from zero. Where the grid finds a larger amplitude that passes again,
:attr:`Envelope.feasible_above` says so, rather than hiding it.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import ArrayLike, NDArray

from auditor.core.demand import PlatformDemand, demand_about_point
from auditor.core.errors import ConfigError
from auditor.core.frames import matrices_from_rpy
from auditor.core.limits import ACTUATOR_LIMITS, actuator_limits
from auditor.platform.config import Platform
from auditor.platform.dynamics import (
    _solve,
    check_model,
    inverse_dynamics,
    platform_wrench,
)
from auditor.platform.kinematics import inverse_kinematics, structure_matrices
from auditor.platform.sine import DOFS

#: The limits the envelope holds a motion against (:func:`~auditor.core.limits.actuator_limits`),
#: in the order of :attr:`Envelope.utilisation`'s last axis.
LIMITS = ACTUATOR_LIMITS

#: Largest rotation amplitude searched, rad: Eq 18's Euler angles meet
#: gimbal lock at a pitch of 90 deg. A cell that reaches it is labelled
#: "range". Translations are searched up to twice the longest leg, where
#: every leg is out of stroke, so they always find a binding limit.
MAX_ROTATION = np.deg2rad(80.0)

#: Amplitude grid of the bracketing stage: points per decade, decades below
#: the largest amplitude searched.
GRID_PER_DECADE = 8
GRID_DECADES = 7


def _is_rotation(dof: str) -> bool:
    return DOFS.index(dof) >= 3


def unit_of(dof: str) -> str:
    """The unit of a DOF's amplitude in SI: "rad" or "m"."""
    return "rad" if _is_rotation(dof) else "m"


def check_dofs(dofs: str | Sequence[str] | None) -> tuple[str, ...]:
    """Return ``dofs`` as a tuple of DOF names in :data:`~auditor.platform.sine.DOFS`."""
    if dofs is None or dofs == "all":
        return DOFS
    if isinstance(dofs, str):
        dofs = [d.strip() for d in dofs.split(",") if d.strip()]
    dofs = tuple(dofs)
    bad = [d for d in dofs if d not in DOFS]
    if bad or not dofs:
        raise ConfigError(f"expected DOFs among {', '.join(DOFS)} or 'all', got {', '.join(bad) or 'none'}")
    return dofs


def frequency_grid(freq_min_hz: float = 0.01, freq_max_hz: float = 10.0, points: int = 50) -> NDArray:
    """Log-spaced frequencies, Hz, shape (points,)."""
    if not (0 < freq_min_hz < freq_max_hz and np.isfinite(freq_max_hz)):
        raise ConfigError(f"expected 0 < freq-min < freq-max, got {freq_min_hz} and {freq_max_hz} Hz")
    if int(points) < 2:
        raise ConfigError(f"expected at least 2 frequency points, got {points}")
    return np.geomspace(freq_min_hz, freq_max_hz, int(points))


def half_cycle_phases(phases: int = 181) -> NDArray:
    """``phases`` phases on [0, pi], rad; 181 is a 1 deg step.

    The same points as the first half of a full cycle of ``2 phases - 1``
    samples (``sine_demand(..., samples=2 * phases - 1)``).
    """
    if int(phases) < 3:
        raise ConfigError(f"expected at least 3 phases per half cycle, got {phases}")
    return np.linspace(0.0, np.pi, int(phases))


def sine_demands(
    platform: Platform,
    dof_index: ArrayLike,
    amplitude: ArrayLike,
    omega: ArrayLike,
    phase: NDArray,
    about: ArrayLike | None = None,
) -> PlatformDemand:
    """Many Eq 18 cycles stacked into one demand, one cycle per row.

    Parameters
    ----------
    platform : Platform
    dof_index : ndarray of int, shape (m,)
        Index into :data:`~auditor.platform.sine.DOFS` per cycle.
    amplitude : ndarray, shape (m,)
        A1 per cycle, m or rad.
    omega : ndarray, shape (m,)
        rad/s per cycle (0 gives the poses at rest).
    phase : ndarray, shape (p,)
        Phases omega t, rad.
    about : array_like, shape (3,), optional
        Rotation point in P, m; default the payload CG.

    Returns
    -------
    PlatformDemand
        ``m * p`` samples, cycle-major (sample ``i * p + j`` is cycle i at
        ``phase[j]``). ``t_s`` is only a sample counter: the model does not
        use time, and cycles of different omega share one array.
    """
    k = np.asarray(dof_index, dtype=int)
    A = np.asarray(amplitude, dtype=float)[:, None]
    w = np.asarray(omega, dtype=float)[:, None]
    m, p = A.shape[0], phase.shape[0]
    c = platform.payload.cg if about is None else np.asarray(about, dtype=float)
    home = np.asarray(platform.home, dtype=float)
    c_home = platform.point_at_home(c)
    cos, sin = np.cos(phase)[None, :], np.sin(phase)[None, :]
    onehot = np.eye(6)[k][:, None, :]  # (m, 1, 6)
    x = np.concatenate([c_home, home[3:]])[None, None, :] + onehot * (A * cos)[..., None]
    v = onehot * (-w * A * sin)[..., None]
    a = onehot * (-(w**2) * A * cos)[..., None]
    x, v, a = (q.reshape(m * p, 6) for q in (x, v, a))
    point = PlatformDemand(np.arange(m * p, dtype=float), x[:, :3], x[:, 3:], v[:, :3], v[:, 3:], a[:, :3], a[:, 3:])
    return demand_about_point(point, c)


def _limits(platform: Platform) -> NDArray:
    """What stroke excursion, speed and force are held against, shape (3,): the
    :class:`~auditor.core.limits.Limit` values ``auditor check`` uses, in :data:`LIMITS` order."""
    limits = actuator_limits(platform)
    return np.array([limits[name].value for name in LIMITS])


def _parts(
    platform: Platform, dof_index: NDArray, amplitude: NDArray, phase: NDArray, about: ArrayLike | None, model: str
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Per cycle: stroke utilisation, max |dL/dphi| and F0, F2 of each (phase, leg).

    Returns stroke (m,), dldphi (m,) in m/rad, F0 and F2 (m, p, 6) in N and
    N s^2 (forces at omega are ``F0 + omega^2 F2``).
    """
    m, p = len(amplitude), len(phase)
    one = np.ones(m)
    dyn = inverse_dynamics(
        platform, sine_demands(platform, dof_index, amplitude, one, phase, about), model, condition=False
    )
    rest = inverse_dynamics(
        platform, sine_demands(platform, dof_index, amplitude, 0 * one, phase, about), model, condition=False
    )
    lim = _limits(platform)
    mid = platform.actuator.mid_length
    L = dyn.kinematics.length.reshape(m, p, 6)
    stroke = np.abs(L - mid).max(axis=(1, 2)) / lim[0]
    dldphi = np.abs(dyn.kinematics.speed.reshape(m, p, 6)).max(axis=(1, 2))
    F0 = rest.force.reshape(m, p, 6)
    F2 = dyn.force.reshape(m, p, 6) - F0
    return stroke, dldphi, F0, F2


def cycle_utilisation(
    platform: Platform,
    dof_index: Sequence[int] | NDArray,
    amplitude: Sequence[float] | NDArray,
    omega: Sequence[float] | NDArray,
    phase: NDArray,
    about: ArrayLike | None = None,
    model: str = "paper",
) -> tuple[NDArray, NDArray]:
    """Each limit's worst utilisation over cycles, evaluated directly.

    Parameters are those of :func:`sine_demands`, plus the dynamics model.

    Returns
    -------
    utilisation : ndarray, shape (m, 3)
        Largest stroke excursion / (half stroke - margin), |speed| /
        max_speed and |force| / max_force over the cycle and the legs (in
        the order of :data:`LIMITS`); ``inf`` for a force at an exactly
        singular pose. At most 1 everywhere: the cycle is feasible.
    leg : ndarray of int, shape (m, 3)
        0-based leg where each occurs.
    """
    m, p = len(amplitude), len(phase)
    loads = inverse_dynamics(
        platform, sine_demands(platform, dof_index, amplitude, omega, phase, about), model, condition=False
    )
    kin = loads.kinematics
    force = np.abs(loads.force)
    force[~np.isfinite(force)] = np.inf
    per = np.stack(
        [
            np.abs(kin.length - platform.actuator.mid_length),
            np.abs(kin.speed),
            force,
        ]
    )  # (3, m*p, 6)
    per = per.reshape(3, m, p, 6).max(axis=2) / _limits(platform)[:, None, None]  # (3, m, 6)
    return per.max(axis=2).T, per.argmax(axis=2).T


@dataclass(frozen=True)
class Envelope:
    """The largest feasible sinusoid amplitude per DOF and frequency.

    Attributes
    ----------
    dofs : tuple of str, length d
        DOF names (surge, sway, heave in m along x, y, z of B, heave
        positive down; roll, pitch, yaw in rad).
    frequency_hz : ndarray, shape (f,)
        Frequency grid, Hz.
    omega : ndarray, shape (f,)
        The same, rad/s.
    amplitude : ndarray, shape (d, f)
        Envelope amplitude A1, m or rad (see :func:`unit_of`): every
        amplitude up to it passes stroke, speed and force over the cycle;
        ``amplitude * (1 + rtol)`` fails one of them. 0 where even home fails.
    binding : ndarray of str, shape (d, f)
        The limit exceeded just above the envelope: "stroke", "speed",
        "force", or "range" when nothing binds up to the largest amplitude
        searched (:data:`MAX_ROTATION` for rotations).
    leg : ndarray of int, shape (d, f)
        1-based leg that exceeds the binding limit (0 for "range").
    utilisation : ndarray, shape (d, f, 3)
        Stroke, speed and force utilisation at the envelope amplitude (all
        <= 1, the binding one close to 1).
    feasible_above : ndarray of bool, shape (d, f)
        The search grid found a larger amplitude that passes again (a
        feasible island above the first boundary).
    model : str
    about : ndarray, shape (3,)
        Rotation point in P, m.
    phases : int
        Phases per half cycle the cycle was evaluated at.
    rtol : float
        Relative width of the final bracket.
    platform : str
        The platform's name or source.
    """

    dofs: tuple
    frequency_hz: NDArray
    omega: NDArray
    amplitude: NDArray
    binding: NDArray
    leg: NDArray
    utilisation: NDArray
    feasible_above: NDArray
    model: str
    about: NDArray
    phases: int
    rtol: float
    platform: str = ""

    def curve(self, dof: str) -> NDArray:
        """The envelope amplitude of one DOF, shape (f,), m or rad."""
        return self.amplitude[self.dofs.index(dof)]


def envelope(
    platform: Platform,
    dofs: str | Sequence[str] | None = None,
    frequency_hz: ArrayLike | None = None,
    *,
    model: str = "paper",
    about: ArrayLike | None = None,
    phases: int = 181,
    rtol: float = 1e-3,
    max_iterations: int = 40,
) -> Envelope:
    """The largest Eq 18 amplitude per DOF and frequency that every leg can follow.

    Parameters
    ----------
    platform : Platform
    dofs : sequence of str or "all", optional
        DOFs among surge, sway, heave, roll, pitch, yaw; default all six.
    frequency_hz : array_like, shape (f,), optional
        Frequencies, Hz, > 0; default :func:`frequency_grid` (0.01-10 Hz,
        50 points, log-spaced).
    model : {"paper", "exact"}
    about : array_like, shape (3,), optional
        Rotation point in P, m; default the payload CG (the paper's Fig 6).
    phases : int
        Phases on the half cycle [0, pi] (181: 1 deg steps); the other half
        repeats them exactly.
    rtol : float
        The result passes and ``(1 + rtol)`` times it fails.
    max_iterations : int
        Cap on the refinement steps (each is one batched model call).

    Returns
    -------
    Envelope

    Notes
    -----
    Stroke is held against ``half_stroke - stroke_margin`` about mid-stroke,
    as :func:`auditor.check` does. A pose where Eq 15 is exactly singular
    counts as a force violation. Limits are checked on the sampled phases;
    between 1 deg samples a smooth peak can be higher by about 4e-5 of
    itself.

    Examples
    --------
    >>> from auditor.platform import load_platform
    >>> env = envelope(load_platform(), ["surge"], [0.1])
    >>> env.binding[0, 0], round(float(env.amplitude[0, 0]), 4)   # m
    ('speed', 0.0375)
    """
    check_model(model)
    dofs = check_dofs(dofs)
    f_hz = frequency_grid() if frequency_hz is None else np.asarray(frequency_hz, dtype=float).ravel()
    if f_hz.size == 0 or not np.all(np.isfinite(f_hz) & (f_hz > 0)):
        raise ConfigError("expected frequencies > 0 Hz")
    if not 0 < rtol < 0.5:
        raise ConfigError(f"expected 0 < rtol < 0.5, got {rtol}")
    omega = 2 * np.pi * f_hz
    phase = half_cycle_phases(phases)
    about = platform.payload.cg if about is None else np.asarray(about, dtype=float)
    d, nf = len(dofs), len(omega)
    lim = _limits(platform)

    # Stage 1: every (DOF, grid amplitude), utilisation at every omega in closed form.
    caps = np.array([MAX_ROTATION if _is_rotation(q) else 2 * platform.actuator.max_length for q in dofs])
    n_grid = GRID_PER_DECADE * GRID_DECADES + 1
    grid = caps[:, None] * np.logspace(-GRID_DECADES, 0, n_grid)[None, :]  # (d, g)
    k = np.repeat([DOFS.index(q) for q in dofs], n_grid)
    stroke, dldphi, F0, F2 = _parts(platform, k, grid.ravel(), phase, about, model)
    stroke, dldphi = stroke.reshape(d, n_grid), dldphi.reshape(d, n_grid)
    F0 = F0.reshape(d, n_grid, -1)
    F2 = F2.reshape(d, n_grid, -1)
    u_grid = np.empty((d, n_grid, nf))
    for j, w in enumerate(omega):
        force = np.abs(F0 + w**2 * F2).max(axis=2) / lim[2]
        force[~np.isfinite(force)] = np.inf
        u_grid[:, :, j] = np.maximum(np.maximum(stroke, w * dldphi / lim[1]), force)
    u_grid = u_grid.transpose(0, 2, 1)  # (d, f, g)
    ok = u_grid <= 1

    # Home (amplitude 0) at rest: if it fails, nothing moves.
    home_u, home_leg = cycle_utilisation(platform, [DOFS.index(dofs[0])], [0.0], [0.0], phase[:1], about, model)
    home_ok = bool(np.all(home_u <= 1))

    fail = ~ok
    first = np.where(fail.any(axis=2), fail.argmax(axis=2), n_grid)  # first failing grid index
    in_range = first < n_grid
    feasible_above = np.zeros((d, nf), dtype=bool)
    for i, j in zip(*np.nonzero(first < n_grid - 1)):
        feasible_above[i, j] = bool(ok[i, j, first[i, j] + 1 :].any())
    rows = np.arange(d)[:, None]
    pad = np.concatenate([np.zeros((d, 1)), grid, grid[:, -1:]], axis=1)
    lo = np.where(in_range, pad[rows, first], grid[:, -1:])  # grid[first - 1], 0 below the grid
    hi = np.where(in_range, pad[rows, first + 1], np.inf)  # grid[first]
    u_pad = np.concatenate([np.zeros((d, nf, 1)), u_grid, u_grid[..., -1:]], axis=2)
    cols = np.arange(nf)[None, :]
    f_safe = np.minimum(first, n_grid - 1)
    u_lo = u_pad[rows, cols, f_safe]
    u_hi = u_pad[rows, cols, f_safe + 1]
    # Root estimate: log utilisation linear in log amplitude across the bracket.
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = -np.log(u_lo) / (np.log(u_hi) - np.log(u_lo))
        guess = lo * (hi / lo) ** np.clip(frac, 0.05, 0.95)
    guess = np.where(np.isfinite(guess) & (lo > 0), guess, np.nan)

    # Stage 2: refine [lo, hi] by direct evaluation at each cell's omega, all cells at once.
    kk = np.broadcast_to(np.array([DOFS.index(q) for q in dofs])[:, None], (d, nf))
    ww = np.broadcast_to(omega[None, :], (d, nf))
    active = in_range & home_ok
    straddle = np.sqrt(1 + rtol) * (1 - 1e-6)
    for it in range(max_iterations):
        active &= hi > lo * (1 + rtol)
        if not active.any():
            break
        idx = np.nonzero(active)
        a_lo, a_hi = lo[idx], hi[idx]
        with np.errstate(divide="ignore"):
            log_span = np.log(a_hi / a_lo)
        if it == 0:
            # Straddle the interpolated estimate; with luck one step brackets it.
            centre = guess[idx]
            centre = np.where(np.isfinite(centre), centre, np.sqrt(a_lo * a_hi))
            trials = np.stack([centre / straddle, centre * straddle], axis=1)
        else:
            # Trisect the bracket in log amplitude (narrow ones: straddle its middle).
            third = np.exp(log_span / 3)
            trials = np.stack([a_lo * third, a_lo * third**2], axis=1)
            narrow = log_span < 3 * np.log(1 + rtol)
            mid = np.sqrt(a_lo * a_hi)
            trials[narrow] = np.stack([mid[narrow] / straddle, mid[narrow] * straddle], axis=1)
        zero = a_lo == 0  # first grid point failed: walk down by decades
        trials[zero] = np.stack([0.01 * a_hi[zero], 0.1 * a_hi[zero]], axis=1)
        trials = np.clip(trials, a_lo[:, None], a_hi[:, None])
        n = trials.shape[0]
        u, _ = cycle_utilisation(
            platform, np.repeat(kk[idx], 2), trials.ravel(), np.repeat(ww[idx], 2), phase, about, model
        )
        passed = np.all(u <= 1, axis=1).reshape(n, 2)
        # Keep the bracket contiguous from below: the lowest failing trial caps it,
        # and only passing trials below that raise lo.
        t_hi = np.where(~passed, trials, np.inf).min(axis=1)
        new_hi = np.minimum(a_hi, t_hi)
        t_lo = np.where(passed & (trials < new_hi[:, None]), trials, -np.inf).max(axis=1)
        new_lo = np.maximum(a_lo, t_lo)
        lo[idx], hi[idx] = new_lo, new_hi
    amplitude = np.where(home_ok, lo, 0.0)

    # Utilisation at the envelope, and the limit that fails just above it.
    cells = d * nf
    A_eval = np.concatenate([amplitude.ravel(), np.where(np.isfinite(hi), hi, amplitude).ravel()])
    u, leg = cycle_utilisation(platform, np.tile(kk.ravel(), 2), A_eval, np.tile(ww.ravel(), 2), phase, about, model)
    u_at, u_above, leg_above = u[:cells], u[cells:], leg[cells:]
    which = np.argmax(u_above, axis=1)
    binding = np.array(LIMITS, dtype=object)[which]
    leg_out = leg_above[np.arange(cells), which] + 1
    binding = np.where(in_range.ravel(), binding, "range")
    leg_out = np.where(in_range.ravel(), leg_out, 0)
    if not home_ok:
        which = int(np.argmax(home_u[0]))
        binding[:] = LIMITS[which]
        leg_out[:] = home_leg[0, which] + 1
    return Envelope(
        dofs=dofs,
        frequency_hz=f_hz,
        omega=omega,
        amplitude=amplitude,
        binding=binding.astype(str).reshape(d, nf),
        leg=leg_out.reshape(d, nf).astype(int),
        utilisation=u_at.reshape(d, nf, 3),
        feasible_above=feasible_above,
        model=model,
        about=np.asarray(about, dtype=float),
        phases=len(phase),
        rtol=rtol,
        platform=platform.name or str(platform.source),
    )


@dataclass(frozen=True)
class PayloadCurve:
    """Eq 17's heaviest payload against frequency, for one DOF and amplitude.

    Attributes
    ----------
    dof : str
    amplitude : float
        A1, m or rad.
    frequency_hz, omega : ndarray, shape (f,)
        Hz and rad/s.
    mass : ndarray, shape (f,)
        Heaviest payload mass, kg, at which every leg's force stays within
        +-max_force over the cycle (CG and inertia as the platform file
        gives them); NaN where no mass does.
    leg : ndarray of int, shape (f,)
        1-based leg that reaches the force limit at that mass (0 if none).
    phase : ndarray, shape (f,)
        omega t where it does, rad (NaN if none).
    force : ndarray, shape (f,)
        That leg's force there, +-max_force, N (NaN if none).
    kinematic_ok : ndarray of bool, shape (f,)
        Stroke and speed are within their limits at this amplitude and
        frequency (they do not depend on the payload).
    model : str
    """

    dof: str
    amplitude: float
    frequency_hz: NDArray
    omega: NDArray
    mass: NDArray
    leg: NDArray
    phase: NDArray
    force: NDArray
    kinematic_ok: NDArray
    model: str


def payload_curve(
    platform: Platform,
    dof: str,
    amplitude: float,
    frequency_hz: ArrayLike | None = None,
    *,
    model: str = "paper",
    about: ArrayLike | None = None,
    phases: int = 181,
) -> PayloadCurve:
    """Heaviest payload (Eq 17) that meets the force limit, per frequency.

    The batched form of :func:`~auditor.platform.dynamics.payload_capacity`
    over one Eq 18 cycle per frequency: forces are affine in the payload
    mass, ``F = F0 + m F1`` (F0 with no payload, F1 per kg), so each phase
    and leg bounds m to an interval and the capacity is the top of their
    intersection. At the binding phase and leg it is the mass Eq 17
    (:func:`~auditor.platform.dynamics.eq17_payload`) gives for a force of
    +-max_force.

    Parameters
    ----------
    platform : Platform
    dof : str
        One of surge, sway, heave, roll, pitch, yaw.
    amplitude : float
        A1, m or rad, > 0.
    frequency_hz : array_like, shape (f,), optional
        Default :func:`frequency_grid`.
    model, about, phases
        As for :func:`envelope`.

    Returns
    -------
    PayloadCurve
    """
    check_model(model)
    (dof,) = check_dofs([dof])
    if not (np.isfinite(amplitude) and amplitude > 0):
        raise ConfigError(f"expected an amplitude > 0, got {amplitude}")
    f_hz = frequency_grid() if frequency_hz is None else np.asarray(frequency_hz, dtype=float).ravel()
    if f_hz.size == 0 or not np.all(np.isfinite(f_hz) & (f_hz > 0)):
        raise ConfigError("expected frequencies > 0 Hz")
    omega = 2 * np.pi * f_hz
    phase = half_cycle_phases(phases)
    nf, p = len(omega), len(phase)
    demand = sine_demands(platform, np.full(nf, DOFS.index(dof)), np.full(nf, float(amplitude)), omega, phase, about)
    kin = inverse_kinematics(platform, demand)
    F0 = inverse_dynamics(platform.unloaded, kin, model, condition=False).force
    A, _ = structure_matrices(platform, kin)
    unit_force, _ = platform_wrench(platform, kin, mass=1.0)
    F1 = _solve(A, np.concatenate([unit_force, np.zeros_like(unit_force)], axis=-1))
    fmax = platform.actuator.max_force
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(F1 > 0, (fmax - F0) / F1, np.where(F1 < 0, (-fmax - F0) / F1, np.inf))
        low = np.where(F1 > 0, (-fmax - F0) / F1, np.where(F1 < 0, (fmax - F0) / F1, -np.inf))
    bad = ((F1 == 0) & (np.abs(F0) > fmax)) | ~np.isfinite(F0) | ~np.isfinite(F1)
    up, low, bad, F1c = (q.reshape(nf, p * 6) for q in (up, low, bad, F1))
    j = np.argmin(up, axis=1)
    top = up[np.arange(nf), j]
    none = bad.any(axis=1) | (top < np.maximum(low.max(axis=1), 0.0)) | ~np.isfinite(top)
    sign = np.where(F1c[np.arange(nf), j] > 0, 1.0, -1.0)
    lim = _limits(platform)
    L = kin.length.reshape(nf, p, 6)
    kin_ok = (np.abs(L - platform.actuator.mid_length).max(axis=(1, 2)) <= lim[0]) & (
        np.abs(kin.speed.reshape(nf, p, 6)).max(axis=(1, 2)) <= lim[1]
    )
    return PayloadCurve(
        dof=dof,
        amplitude=float(amplitude),
        frequency_hz=f_hz,
        omega=omega,
        mass=np.where(none, np.nan, top),
        leg=np.where(none, 0, j % 6 + 1).astype(int),
        phase=np.where(none, np.nan, phase[j // 6]),
        force=np.where(none, np.nan, sign * fmax),
        kinematic_ok=kin_ok,
        model=model,
    )


# ---- holding a flight against the envelope -----------------------------------------------


def pose_deviations(platform: Platform, p_base: ArrayLike, rpy: ArrayLike, about: ArrayLike | None = None) -> NDArray:
    """A platform trajectory as Eq 18's six DOFs: deviation from home, shape (n, 6).

    Translations are those of the rotation point (the payload CG by
    default), so that a pure rotation about it reads as rotation only, as
    the envelope's rotations are defined; angles are the Euler angles less
    home's.

    Parameters
    ----------
    platform : Platform
    p_base : ndarray, shape (n, 3)
        Position of P's origin in B, m.
    rpy : ndarray, shape (n, 3)
        Roll, pitch, yaw of P w.r.t. B, rad.
    about : array_like, shape (3,), optional
        Rotation point in P, m; default the payload CG.

    Returns
    -------
    ndarray, shape (n, 6)
        surge, sway, heave (m, in B, heave positive down), roll, pitch, yaw (rad).
    """
    c = platform.payload.cg if about is None else np.asarray(about, dtype=float)
    p = np.asarray(p_base, dtype=float)
    r = np.asarray(rpy, dtype=float)
    home = np.asarray(platform.home, dtype=float)
    c_b = p + np.einsum("nij,j->ni", matrices_from_rpy(r), c)
    c_home = platform.point_at_home(c)
    return np.concatenate([c_b - c_home, r - home[3:]], axis=1)


def sinusoid_amplitudes(
    t_s: ArrayLike, x: ArrayLike, frequency_hz: ArrayLike, cycles: int = 4
) -> tuple[NDArray, NDArray]:
    """Largest local sinusoid amplitude per frequency, comparable to Eq 18's A1.

    At each frequency f the signal is fitted, over every span of ``cycles``
    periods (hop: an eighth of a span), by a sinusoid at f: the Hann-weighted
    demodulation ``2 |sum w (x - xbar) e^(-i 2 pi f tau)| / sum w``, with
    ``xbar`` the span's weighted mean. The largest over the record is
    returned. A steady sinusoid ``A cos(2 pi f t)`` gives A at f; a static
    offset gives nothing; a burst of a few cycles gives its own amplitude,
    not one diluted by the rest of the record (as a whole-record FFT would).

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Time, s, uniformly sampled (it is resampled linearly if not).
    x : ndarray, shape (n, k)
        Signals, any unit.
    frequency_hz : ndarray, shape (f,)
        Frequencies, Hz.
    cycles : int
        Periods per span (>= 2). Where the record is shorter than that, the
        whole record is one span.

    Returns
    -------
    amplitude : ndarray, shape (f, k)
        In x's units; NaN above a quarter of the sample rate.
    spans : ndarray, shape (f,)
        Periods actually in one span (fewer than ``cycles`` at frequencies
        whose span is longer than the record).
    """
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[0] != t.shape[0] or t.shape[0] < 8:
        raise ConfigError("expected at least 8 samples of (n, k) signals to take a spectrum")
    if int(cycles) < 2:
        raise ConfigError(f"expected at least 2 cycles per span, got {cycles}")
    dt = float(np.median(np.diff(t)))
    if np.ptp(np.diff(t)) > 1e-6 * dt:
        tu = np.arange(t[0], t[-1] + 0.5 * dt, dt)
        x = np.stack([np.interp(tu, t, x[:, j]) for j in range(x.shape[1])], axis=1)
        t = tu
    n, fs = t.shape[0], 1.0 / dt
    f_hz = np.asarray(frequency_hz, dtype=float).ravel()
    out = np.full((f_hz.size, x.shape[1]), np.nan)
    spans = np.zeros(f_hz.size)
    for j, f in enumerate(f_hz):
        if f > fs / 4:
            continue
        N = min(n, int(round(cycles * fs / f)))
        hop = max(1, N // 8)
        tau = np.arange(N) * dt
        w = 0.5 - 0.5 * np.cos(2 * np.pi * (np.arange(N) + 0.5) / N)
        kern = w * np.exp(-2j * np.pi * f * tau)
        win = sliding_window_view(x, N, axis=0)[::hop]  # (m, k, N)
        s1 = win @ kern
        s0 = win @ w
        amp = 2 * np.abs(s1 - s0 * (kern.sum() / w.sum())) / w.sum()
        out[j] = amp.max(axis=0)
        spans[j] = N * f / fs
    return out, spans


@dataclass(frozen=True)
class FlightSpectrum:
    """A flight's platform demand per DOF and frequency, held against the envelope.

    Attributes
    ----------
    dofs : tuple of str
    frequency_hz : ndarray, shape (f,)
    demand : ndarray, shape (d, f)
        Largest local sinusoid amplitude of the demand's deviation from
        home (:func:`sinusoid_amplitudes`), m or rad; NaN where not measurable.
    envelope : Envelope
        The platform's envelope on the same grid.
    ratio : ndarray, shape (d, f)
        demand / envelope amplitude (inf where the envelope is 0).
    exceeds : ndarray of bool, shape (d, f)
        ratio > 1: the platform cannot follow a sinusoid that large there.
    spans : ndarray, shape (f,)
        Periods in one fitted span.
    """

    dofs: tuple
    frequency_hz: NDArray
    demand: NDArray
    envelope: Envelope
    ratio: NDArray
    exceeds: NDArray
    spans: NDArray


def flight_spectrum(
    platform: Platform,
    t_s: ArrayLike,
    p_base: ArrayLike,
    rpy: ArrayLike,
    env: Envelope | None = None,
    *,
    cycles: int = 4,
    **envelope_options: Any,
) -> FlightSpectrum:
    """Hold a platform demand against the envelope, per DOF and frequency.

    Parameters
    ----------
    platform : Platform
    t_s : ndarray, shape (n,)
        Time, s.
    p_base : ndarray, shape (n, 3)
        Position of P's origin in B, m (``AuditResult.series.p_base``).
    rpy : ndarray, shape (n, 3)
        Platform attitude, rad (``AuditResult.series.rpy_platform``).
    env : Envelope, optional
        Default: :func:`envelope` of all six DOFs on :func:`frequency_grid`
        up to a quarter of the sample rate, with ``envelope_options``.
    cycles : int
        See :func:`sinusoid_amplitudes`.

    Returns
    -------
    FlightSpectrum

    Notes
    -----
    The envelope is for one sinusoid in one DOF at a time. A flight mixes
    frequencies and DOFs, so a demand inside the envelope everywhere can
    still fail (the audit is the verdict); a demand above it at a frequency
    shows a motion component the platform cannot follow on its own.
    """
    t = np.asarray(t_s, dtype=float)
    if env is None:
        fs = (t.size - 1) / (t[-1] - t[0]) if t.size > 1 else 0.0
        f = frequency_grid()
        f = f[f <= fs / 4] if np.any(f <= fs / 4) else f[:2]
        env = envelope(platform, "all", f, **envelope_options)
    dev = pose_deviations(platform, p_base, rpy, env.about)
    cols = [DOFS.index(d) for d in env.dofs]
    amp, spans = sinusoid_amplitudes(t, dev[:, cols], env.frequency_hz, cycles)
    demand = amp.T
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(env.amplitude > 0, demand / env.amplitude, np.where(demand > 0, np.inf, 0.0))
    exceeds = np.nan_to_num(ratio, nan=0.0) > 1.0
    return FlightSpectrum(env.dofs, env.frequency_hz, demand, env, ratio, exceeds, spans)
