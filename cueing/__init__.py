"""Motion cueing: a flight series into a platform demand.

The stage between :mod:`auditor.logs` and :mod:`auditor.platform`
(docs/cueing.md): scale and limit the vehicle's specific force and body rates,
wash them out into a pose trajectory the platform can hold, with
velocities and accelerations taken from the filters themselves.

Public API
----------
washout(flight, params, *, home, cg_platform, scale=1.0) -> CueResult
load_cueing(path=None) -> CueingParams
presets() -> list of preset names
CueingParams, CueResult, CueEvent

Everything is in aerospace frames, z down (docs/model.md): body x forward,
y right, z down; the base frame B has gravity (0, 0, +9.80665) m/s^2.
"""

import numpy as np
from numpy.typing import ArrayLike

from auditor.core.errors import ConfigError
from auditor.core.series import FlightSeries
from cueing.classical import attitude_replay, classical_washout
from cueing.limiters import CueEvent
from cueing.params import OPTIMAL_NEEDS_MODEL, CueingParams, load_cueing, params_from_dict, presets
from cueing.result import CueResult

__all__ = [
    "CueEvent",
    "CueResult",
    "CueingParams",
    "attitude_replay",
    "classical_washout",
    "load_cueing",
    "params_from_dict",
    "presets",
    "washout",
]

#: Home pose of the embedded platform, (x, y, z, roll, pitch, yaw) in B.
DEFAULT_HOME = (0.0, 0.0, -0.45, 0.0, 0.0, 0.0)
#: Payload CG of the embedded platform in P, m: the default cueing point.
DEFAULT_CG_PLATFORM = (0.0, 0.0, -0.05)


def washout(
    flight: FlightSeries,
    params: CueingParams,
    *,
    home: ArrayLike = DEFAULT_HOME,
    cg_platform: ArrayLike = DEFAULT_CG_PLATFORM,
    scale: float = 1.0,
    record_events: bool = True,
) -> CueResult:
    """Cue a flight series into a platform demand.

    Runs the classical washout or the attitude replay, as ``params.mode``
    says, with every cue gain multiplied by ``scale``. The optimal cueing
    (``mode = "optimal"``) needs the platform's model and is made by
    :func:`auditor.audit.optimal.optimal_cue` instead: here it raises
    ``ConfigError``.

    Parameters
    ----------
    flight : auditor.core.series.FlightSeries
        Uniform time base within each of its ``segments``; attitude (rad),
        body rates (rad/s), specific force (m/s^2, body frame, at the IMU).
        Each segment is cued on its own, restarted from rest as a flight's
        start is, so nothing is filtered or differentiated across a gap
        (:mod:`cueing.segments`).
    params : CueingParams
        From :func:`load_cueing`.
    home : array_like, shape (6,)
        Home pose of P's origin in B: x, y, z in m, roll, pitch, yaw in rad.
        Default: the embedded platform's (0, 0, -0.45, 0, 0, 0).
    cg_platform : array_like, shape (3,)
        Cueing reference point (the centre of rotation) in P coordinates, m.
        Default: the embedded payload CG (0, 0, -0.05).
    scale : float
        Multiplies every cue gain (``--scale``), > 0.
    record_events : bool
        False: leave ``.events`` empty (faster, for runs that only need the
        demand).

    Returns
    -------
    CueResult
        ``.demand`` (PlatformDemand of P's origin), ``.events``, and the
        per-channel contributions ``.translation``, ``.tilt``, ``.rotation``.

    Raises
    ------
    ConfigError
        A cut-off at or above the Nyquist frequency, or a bad scale.
    ShapeError
        Too few samples or a time base not uniform within its segments.

    Examples
    --------
    >>> import numpy as np
    >>> from auditor.core.series import FlightSeries
    >>> t = np.arange(0, 10, 0.02)
    >>> f = np.tile([0.0, 0.0, -9.80665], (t.size, 1))
    >>> z = np.zeros((t.size, 3))
    >>> res = washout(FlightSeries(t, z, z, f), load_cueing())
    >>> np.allclose(res.demand.p_base, [0, 0, -0.45])
    True
    """
    if scale != 1.0:
        params = params.scaled(scale)
    home = np.asarray(home, dtype=float)
    cg = np.asarray(cg_platform, dtype=float)
    if params.mode == "optimal":
        raise ConfigError(OPTIMAL_NEEDS_MODEL)
    if params.mode == "attitude_replay":
        return attitude_replay(flight, params, home=home, cg_platform=cg, record_events=record_events)
    return classical_washout(flight, params, home=home, cg_platform=cg, record_events=record_events)
