"""Hold actuator loads against the platform's limits, sample by sample.

Every limit becomes a *utilisation*: the checked value over what it is
allowed to be, so 1.0 is at the limit and above 1 is a violation.

- stroke: ``|L - mid| / (half stroke - margin)``, per leg;
- speed: ``|dL/dt| / max_speed``; force: ``|F_a| / max_force`` (a force at a
  singular pose is unbounded: utilisation ``inf``);
- singularity: Eq 15's condition number over ``max_condition`` (one per
  sample, not per leg);
- joint angles, when the platform file sets them: the angle between the leg
  and the base normal (up, -z of B) or the platform normal (down, +z of P).
"""

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from auditor.audit.result import LimitSummary, Violation
from auditor.core.limits import Limit, platform_limits, utilisations
from auditor.core.runs import intervals, run_maxima

__all__ = [
    "MERGE_GAP_S",
    "checked_values",
    "home_condition",
    "limit_values",
    "summaries",
    "utilisations",
    "violation_intervals",
    "worst_utilisation",
]

#: Runs of violating samples this close or closer (from the last sample of
#: one to the first of the next) are reported as one interval, so a signal
#: dithering across a limit gives one finding, not dozens.
MERGE_GAP_S = 0.1

_NO_BREAKS = np.zeros(0, dtype=np.int64)


def home_condition(platform) -> float:
    """Eq 15's condition number at the home pose."""
    return platform.home_condition


def limit_values(platform) -> dict[str, Limit]:
    """What each checked quantity is held against (:class:`~auditor.core.limits.Limit`).

    The singularity limit is the platform file's ``max_condition``, else 10
    times Eq 15's condition number at home.
    """
    lim = platform.limits
    return platform_limits(platform, lim.max_condition if lim.max_condition else 10.0 * home_condition(platform))


def checked_values(platform, loads) -> dict:
    """The quantity each limit checks, per sample (and leg).

    Returns
    -------
    dict
        "stroke": excursion ``|L - mid|`` (n, 6), m; "speed" (n, 6), m/s;
        "force" ``|F_a|`` (n, 6), N (``inf`` where singular); "singularity"
        (n,); the joint angles (n, 6), deg, when the platform limits them.
    """
    kin = loads.kinematics
    a = platform.actuator
    force = np.abs(loads.force)
    force[np.isnan(force)] = np.inf
    out = {
        "stroke": np.abs(kin.length - a.mid_length),
        "speed": np.abs(kin.speed),
        "force": force,
        "singularity": loads.condition,
    }
    lim = platform.limits
    if lim.base_joint_max_deg is not None:
        # the base normal points up, -z of B: cos = -s_z
        out["base_joint_angle"] = np.rad2deg(np.arccos(np.clip(-kin.axis[..., 2], -1, 1)))
    if lim.platform_joint_max_deg is not None:
        # the platform normal points down, +z of P: R e_z in B, against -s
        n_b = kin.R_platform2base[:, :, 2]
        cos = -np.einsum("nkj,nj->nk", kin.axis, n_b)
        out["platform_joint_angle"] = np.rad2deg(np.arccos(np.clip(cos, -1, 1)))
    return out


def summaries(t_s: NDArray, values: Mapping[str, NDArray], limits: Mapping[str, Limit]) -> dict[str, LimitSummary]:
    """The worst case of each limit (:class:`LimitSummary`)."""
    out = {}
    for name, v in values.items():
        j = np.unravel_index(np.argmax(v), v.shape)
        leg = int(j[1]) + 1 if v.ndim == 2 else None
        out[name] = LimitSummary(limits[name], float(v[j]), leg, float(t_s[j[0]]))
    return out


def violation_intervals(
    t_s: NDArray,
    values: Mapping[str, NDArray],
    limits: Mapping[str, Limit],
    merge_gap_s: float = MERGE_GAP_S,
    segments=None,
) -> list[Violation]:
    """Merged intervals where each limit is exceeded, per leg.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
    values, limits : dict
        From :func:`checked_values` and :func:`limit_values`.
    merge_gap_s : float
        Runs this close are merged (:data:`MERGE_GAP_S`).
    segments : tuple of (int, int), optional
        The flight's segments (:attr:`FlightSeries.segments`): no interval
        spans a gap between two, and runs either side of one are never
        merged, however short the gap.

    Returns
    -------
    list of Violation
        Sorted by start time; ``channel`` not yet attributed.
    """
    out = []
    t = np.asarray(t_s, dtype=float)
    breaks = np.array([a for a, _ in segments[1:]], dtype=np.int64) if segments else _NO_BREAKS
    for name, v in values.items():
        over = v > limits[name].value
        cols = over if over.ndim == 2 else over[:, None]
        vals = v if v.ndim == 2 else v[:, None]
        for leg in np.flatnonzero(cols.any(axis=0)):
            first, last = _runs(cols[:, leg], t, merge_gap_s, breaks)
            peak = _run_argmax(vals[:, leg], first, last)
            out += [
                Violation(
                    limit=name,
                    leg=int(leg) + 1 if v.ndim == 2 else None,
                    t_start=t0,
                    t_end=t1,
                    t_peak=tp,
                    peak=x,
                    limit_value=limits[name].value,
                )
                for t0, t1, tp, x in zip(
                    t[first].tolist(), t[last].tolist(), t[peak].tolist(), vals[peak, leg].tolist()
                )
            ]
    return sorted(out, key=lambda x: (x.t_start, x.limit, x.leg or 0))


def _run_argmax(a: NDArray, first: NDArray, last: NDArray) -> NDArray:
    """Index of the first largest value of ``a[first:last + 1]``, per run."""
    peak = run_maxima(a, np.stack([first, last + 1], axis=1))
    # every sample of every run, flat: its run and its index into a
    length = last - first + 1
    run = np.repeat(np.arange(first.shape[0]), length)
    offset = np.arange(length.sum()) - np.repeat(np.cumsum(length) - length, length)
    pos = first[run] + offset
    at_peak = np.flatnonzero(a[pos] == peak[run])
    return pos[at_peak[np.searchsorted(run[at_peak], np.arange(first.shape[0]))]]


def _runs(mask: NDArray, t_s: NDArray, merge_gap_s: float, breaks: NDArray = _NO_BREAKS) -> tuple[NDArray, NDArray]:
    """First and last sample index of each run of True, closing small gaps
    within a segment (``breaks``: the first sample of each segment after the first)."""
    starts, stops = intervals(mask, breaks).T
    ends = stops - 1
    if starts.size > 1:
        gap = t_s[starts[1:]] - t_s[ends[:-1]]
        keep = gap > merge_gap_s + 1e-9  # a gap of exactly merge_gap_s merges, whatever the rounding of t
        if breaks.size:
            # a run after a gap in the data never merges with one before it
            keep |= np.searchsorted(breaks, starts[1:], "right") != np.searchsorted(breaks, ends[:-1], "right")
        starts = np.r_[starts[0], starts[1:][keep]]
        ends = np.r_[ends[:-1][keep], ends[-1]]
    return starts, ends


def worst_utilisation(values: Mapping[str, NDArray], limits: Mapping[str, Limit]) -> float:
    """The largest utilisation of any limit anywhere (the pass/fail number)."""
    return max(limits[k].utilisation(float(np.max(v))) for k, v in values.items())
