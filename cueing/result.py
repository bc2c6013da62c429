"""The cueing result and the helpers the cueing modes share."""

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from auditor.core.demand import PlatformDemand
from auditor.core.errors import ConfigError, ShapeError
from auditor.core.series import FlightSeries
from auditor.core.validate import check_array, frozen, uniform_rate
from cueing.layout import Layout, gradient

G = 9.80665  #: standard gravity, m/s^2
G_BASE = np.array([0.0, 0.0, G])  #: gravity in the base frame B (z down)


@dataclass(frozen=True)
class CueResult:
    """The platform demand and how each cueing channel made it.

    Attributes
    ----------
    demand : PlatformDemand
        Pose of P's origin in B with velocities and accelerations.
    events : tuple of CueEvent
        Intervals where a limiter, the tilt-rate or the tilt-angle limit
        acted, in time order.
    translation : ndarray, shape (n, 3)
        Translational channel: displacement of the cueing reference point
        from its home position, base frame B, m.
    tilt : ndarray, shape (n, 3)
        Tilt-coordination channel: its (roll, pitch, 0) share of the
        platform's Euler angles, rad.
    rotation : ndarray, shape (n, 3)
        Rotational (or attitude-replay) channel: its (roll, pitch, yaw) share
        of the Euler angles, rad. ``demand.rpy = home_rpy + tilt + rotation``
        and the reference point sits at ``home point + translation``.
    mode : str
        ``"classical"`` or ``"attitude_replay"``.
    loop_steps : int
        Samples that went through the sequential tilt-rate limiter loop.
    warnings : tuple of str
        What the cueing could not do as asked, one line each (e.g. segments
        between gaps too short to cue, held at home).
    segments : tuple of (int, int)
        The flight's segments (:attr:`FlightSeries.segments`), each cued on
        its own; empty means one.
    """

    demand: PlatformDemand
    events: tuple
    translation: NDArray[np.float64]
    tilt: NDArray[np.float64]
    rotation: NDArray[np.float64]
    mode: str
    loop_steps: int = 0
    warnings: tuple = ()
    segments: tuple = ()

    def __post_init__(self) -> None:
        n = len(self.demand)
        for name in ("translation", "tilt", "rotation"):
            object.__setattr__(self, name, frozen(check_array(getattr(self, name), name, (n, 3))))
        object.__setattr__(self, "events", tuple(sorted(self.events, key=lambda e: e.t_start)))
        object.__setattr__(self, "warnings", tuple(self.warnings))

    def event_counts(self) -> dict[str, int]:
        """How many events of each kind ("limiter", "tilt_rate", ...), by kind name."""
        return dict(sorted(Counter(e.kind for e in self.events).items()))


def sample_rate(flight: FlightSeries) -> float:
    """The uniform sample rate of a flight series within its segments, Hz.

    The steps between two segments (a gap, :attr:`FlightSeries.segments`)
    are not sample intervals and are left out; every other step must be
    the same.

    Raises
    ------
    ShapeError
        Fewer than 3 samples, no segment of 2 or more, or a time base that is
        not uniform within its segments.
    """
    t = flight.t_s
    if t.shape[0] < 3:
        raise ShapeError(f"expected at least 3 samples, got {t.shape[0]}, for `t_s`")
    return uniform_rate(t, [a for a, _ in flight.segments[1:]])


def check_pose_inputs(home: ArrayLike, cg_platform: ArrayLike) -> tuple[NDArray, NDArray]:
    """Validate ``home`` (6,) and ``cg_platform`` (3,); return them as arrays."""
    return check_array(home, "home", (6,)), check_array(cg_platform, "cg_platform", (3,))


def check_cutoffs(fs: float, cutoffs: dict) -> None:
    """Every cut-off must lie below the Nyquist frequency ``fs / 2``.

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    cutoffs : dict
        Dotted TOML key -> value or tuple of values, Hz.

    Raises
    ------
    ConfigError
        Naming the key.
    """
    nyq = 0.5 * fs
    for key, value in cutoffs.items():
        vals = value if isinstance(value, tuple) else (value,)
        if max(vals) >= nyq:
            raise ConfigError(
                f"expected cut-offs below the Nyquist frequency {nyq:g} Hz of this "
                f"{fs:g} Hz flight, got {max(vals):g}, for `{key}`"
            )


def moved_specific_force(
    flight: FlightSeries, offset_body: ArrayLike, fs: float, layout: Layout | None = None
) -> NDArray:
    """Specific force at a point ``offset_body`` from the IMU, body frame.

    ``f_ref = f + alpha x r + omega x (omega x r)`` (rigid body), with
    ``alpha`` the time derivative of the body rates (central differences,
    within each segment of ``layout``, a :class:`cueing.layout.Layout`).

    Returns
    -------
    f_ref : ndarray, shape (n, 3)
        m/s^2, body frame.
    """
    r = np.asarray(offset_body, dtype=float)
    f = flight.f_body
    if not np.any(r):
        return np.array(f)
    w = flight.omega_body
    alpha = gradient(w, 1.0 / fs, layout)
    return f + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
