"""The flight series: what the pipeline takes from a flight log."""

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from auditor.core.errors import ShapeError
from auditor.core.validate import check_array, check_times, frozen

MIN_FAITHFUL_RATE_HZ = 10.0
"""Below this source rate an audit is not faithful: motion above half the
rate (5 Hz at 10 Hz), which drives actuator speed and force, is absent."""


@dataclass(frozen=True)
class FlightSeries:
    """Attitude, body rates and specific force on one uniform time base.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Time in s from the start of the log, uniform and strictly increasing.
    rpy : ndarray, shape (n, 3)
        Roll, pitch, yaw of the body w.r.t. local NED (ZYX), rad.
    omega_body : ndarray, shape (n, 3)
        Body angular rates (p, q, r), rad/s, body frame.
    f_body : ndarray, shape (n, 3)
        Specific force a - g, m/s^2, body frame (at rest, level:
        (0, 0, -9.80665)).
    sources : dict
        Quantity name ("attitude", "rates", "specific_force", "time") ->
        a description of where it came from (message and fields).
    warnings : tuple of str
        Everything the reader noticed that a user must know.
    name : str
        Where the series came from (file name), for reports.
    native_rate_hz : dict
        Quantity name -> median sample rate of its source in the log, Hz,
        before resampling.
    faithful : bool
        False when a source is too slow (below
        :data:`MIN_FAITHFUL_RATE_HZ`) or has long gaps, or the vehicle rebooted,
        so motion the platform would have to follow is missing from the log;
        ``warnings`` says which and why.
    clock : dict
        The original clock: ``"field"`` (e.g. ``"time_boot_ms"``) and
        ``"t0_s"``, the vehicle-clock time (s) at ``t_s = 0``; counts of
        ``"resets"`` (per vehicle), ``"steps_back"``, ``"duplicates"``,
        ``"stale"`` and ``"outliers"`` (per clock) and ``"gaps"``; the gaps
        between segments as ``"gap_list"`` (``(t_start_s, length_s)`` in
        series time), every quantity's gaps as ``"quantity_gaps"``
        (``(quantity, t_start_s, length_s, bridged)``), and the offset of
        each boot as ``"boot_offsets_s"``; the cause of each gap between
        segments as ``"gap_causes"`` (``cause`` ``"reboot"`` or
        ``"no_samples"``, ``quantities``), the boots as ``"boots"``
        (``boot`` 1, 2, ..., ``t_start_s`` and ``t_end_s`` in series time,
        ``placed_by``, ``evidence``) and the counter wraps undone as
        ``"wraps"``. Readers fill what their format has (see
        :func:`auditor.logs.streams.assemble_series`).
    segments : tuple of (int, int)
        Half-open sample ranges ``(start, stop)`` that cover ``0..n`` in
        order. Within a segment ``t_s`` is uniform; between two segments
        lies a gap in the log too long to bridge, where ``t_s`` jumps by the
        gap's real length and no samples exist. Default: one segment.
    """

    t_s: NDArray[np.float64]
    rpy: NDArray[np.float64]
    omega_body: NDArray[np.float64]
    f_body: NDArray[np.float64]
    sources: dict = field(default_factory=dict)
    warnings: tuple = ()
    name: str = ""
    native_rate_hz: dict = field(default_factory=dict)
    faithful: bool = True
    clock: dict = field(default_factory=dict)
    segments: tuple = ()

    def __post_init__(self):
        t = check_times(self.t_s)
        n = t.shape[0]
        object.__setattr__(self, "t_s", frozen(t))
        for name in ("rpy", "omega_body", "f_body"):
            object.__setattr__(self, name, frozen(check_array(getattr(self, name), name, (n, 3))))
        object.__setattr__(self, "warnings", tuple(self.warnings))
        object.__setattr__(self, "segments", check_segments(self.segments, n))

    @property
    def gaps(self) -> tuple:
        """The gaps between segments, as ``(t_last_s, t_next_s)`` pairs of ``t_s``.

        ``t_last_s`` is the last sample before the gap, ``t_next_s`` the
        first after it.
        """
        return tuple((float(self.t_s[a - 1]), float(self.t_s[a])) for a, _ in self.segments[1:])

    def __len__(self) -> int:
        return self.t_s.shape[0]


def check_segments(segments, n: int) -> tuple:
    """Validate half-open ``(start, stop)`` ranges that tile ``0..n``.

    An empty ``segments`` means one segment, ``((0, n),)``.

    Raises
    ------
    ShapeError
        When the ranges are empty, overlap, leave samples out or run past n.
    """
    if not segments:
        return ((0, n),)
    out = tuple((int(a), int(b)) for a, b in segments)
    ok = out[0][0] == 0 and out[-1][1] == n and all(a < b for a, b in out)
    ok = ok and all(b == a2 for (_, b), (a2, _) in zip(out[:-1], out[1:]))
    if not ok:
        raise ShapeError(f"expected (start, stop) ranges that tile 0..{n} in order, got {out}, for `segments`")
    return out
