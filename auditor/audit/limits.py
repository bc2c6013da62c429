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

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from auditor.audit.result import LimitName, LimitSummary, Violation
from auditor.core.limits import Limit, platform_limits, utilisations
from auditor.core.runs import intervals, run_maxima
from auditor.platform import ActuatorLoads, Platform

__all__ = [
    "MERGE_GAP_S",
    "Findings",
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


def home_condition(platform: Platform) -> float:
    """Eq 15's condition number at the home pose."""
    return platform.home_condition


def limit_values(platform: Platform) -> dict[str, Limit]:
    """What each checked quantity is held against (:class:`~auditor.core.limits.Limit`).

    The singularity limit is the platform file's ``max_condition``, else 10
    times Eq 15's condition number at home.
    """
    return platform_limits(platform, platform.max_condition[0])


def checked_values(platform: Platform, loads: ActuatorLoads) -> dict[str, NDArray]:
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
    found = Findings(t_s, limits)
    found.add(0, values)
    return found.summaries()


def violation_intervals(
    t_s: NDArray,
    values: Mapping[str, NDArray],
    limits: Mapping[str, Limit],
    merge_gap_s: float = MERGE_GAP_S,
    segments: Sequence[tuple[int, int]] | None = None,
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
    found = Findings(t_s, limits, merge_gap_s, segments)
    found.add(0, values)
    return found.violations()


class Findings:
    """Violations and worst cases of the checked values, gathered block by block.

    A long flight's model runs block by block (:mod:`cueing.blocks`); each
    block's checked values are reduced here and dropped, so the audit never
    holds them for the whole flight (152 B a sample). Per limit and leg a
    block leaves its runs of samples over the limit (first and last sample,
    first largest value and where), and per limit its first largest value.
    :meth:`violations` joins the runs as a whole flight's are joined (runs
    that touch, or lie :data:`MERGE_GAP_S` or less apart, never across a gap
    in the data), so the result is the same whatever the blocks, down to
    which sample is a peak.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        The whole flight's time, s.
    limits : Mapping of str to Limit
    merge_gap_s : float
    segments : tuple of (int, int), optional
        As :func:`violation_intervals` takes them.
    """

    def __init__(
        self,
        t_s: NDArray,
        limits: Mapping[str, Limit],
        merge_gap_s: float = MERGE_GAP_S,
        segments: Sequence[tuple[int, int]] | None = None,
    ) -> None:
        self.t = np.asarray(t_s, dtype=float)
        self.limits, self.merge_gap_s = limits, merge_gap_s
        self.breaks = np.array([a for a, _ in segments[1:]], dtype=np.int64) if segments else _NO_BREAKS
        #: (name, leg or None) -> list of (first, last, peak index, peak value) arrays, one per block
        self._runs: dict[tuple[str, int | None], list[tuple[NDArray, NDArray, NDArray, NDArray]]] = {}
        #: name -> (worst value, sample, leg or None): the first largest
        self._worst: dict[str, tuple[float, int, int | None]] = {}

    def add(self, start: int, values: Mapping[str, NDArray]) -> None:
        """Reduce the checked values of samples ``start, start + 1, ...`` (the blocks in order)."""
        for name, v in values.items():
            n = v.shape[0]
            if n == 0:
                continue
            j = np.unravel_index(np.argmax(v), v.shape)
            x, leg = float(v[j]), int(j[1]) + 1 if v.ndim == 2 else None
            best = self._worst.get(name)
            # np.argmax's order over the whole flight: the first largest, a NaN above all
            if best is None or (np.isnan(x) and not np.isnan(best[0])) or x > best[0]:
                self._worst[name] = (x, start + int(j[0]), leg)
            over = v > self.limits[name].value
            cols = over if over.ndim == 2 else over[:, None]
            vals = v if v.ndim == 2 else v[:, None]
            b = self.breaks[(self.breaks > start) & (self.breaks < start + n)] - start
            for k in np.flatnonzero(cols.any(axis=0)):
                first, stop = intervals(cols[:, k], b).T
                peak = _run_argmax(vals[:, k], first, stop - 1)
                key = (name, int(k) + 1 if v.ndim == 2 else None)
                self._runs.setdefault(key, []).append((first + start, stop - 1 + start, peak + start, vals[peak, k]))

    def summaries(self) -> dict[str, LimitSummary]:
        """The worst case of each limit (:class:`LimitSummary`)."""
        return {
            name: LimitSummary(self.limits[name], x, leg, float(self.t[i])) for name, (x, i, leg) in self._worst.items()
        }

    def violations(self) -> list[Violation]:
        """Merged intervals where each limit is exceeded, per leg, sorted by start time."""
        out = []
        t = self.t
        for (name, leg), parts in self._runs.items():
            first, last, at, x = (np.concatenate(a) for a in zip(*parts))
            new = _starts_interval(first, last, t, self.merge_gap_s, self.breaks)
            lo = np.flatnonzero(new)
            hi = np.r_[lo[1:], first.size] - 1
            top = np.maximum.reduceat(x, lo)
            # the first run of each interval holding its largest value (runs are in time order)
            group = np.cumsum(new) - 1
            hit = np.flatnonzero(x == top[group])
            peak = at[hit[np.searchsorted(group[hit], np.arange(lo.size))]]
            limit_value = self.limits[name].value
            limit = LimitName(name)
            out += [
                Violation(limit=limit, leg=leg, t_start=t0, t_end=t1, t_peak=tp, peak=xp, limit_value=limit_value)
                for t0, t1, tp, xp in zip(t[first[lo]].tolist(), t[last[hi]].tolist(), t[peak].tolist(), top.tolist())
            ]
        return sorted(out, key=lambda x: (x.t_start, x.limit, x.leg or 0))


def _starts_interval(first: NDArray, last: NDArray, t_s: NDArray, merge_gap_s: float, breaks: NDArray) -> NDArray:
    """Which runs (first and last sample, in time order) start a reported
    interval: those more than ``merge_gap_s`` after the run before, or after
    a gap in the data (``breaks``: the first sample of each segment after the
    first). Runs that touch (cut by the end of a block) are one."""
    new = np.ones(first.shape[0], dtype=bool)
    if first.size > 1:
        gap = t_s[first[1:]] - t_s[last[:-1]]
        # a gap of exactly merge_gap_s merges, whatever the rounding of t
        apart = (gap > merge_gap_s + 1e-9) & (first[1:] != last[:-1] + 1)
        if breaks.size:
            # a run after a gap in the data never merges with one before it
            apart |= np.searchsorted(breaks, first[1:], "right") != np.searchsorted(breaks, last[:-1], "right")
        new[1:] = apart
    return new


def _runs(mask: NDArray, t_s: NDArray, merge_gap_s: float, breaks: NDArray = _NO_BREAKS) -> tuple[NDArray, NDArray]:
    """First and last sample index of each reported interval of True in ``mask``."""
    first, stop = intervals(mask, breaks).T
    if first.size == 0:
        return first, first
    lo = np.flatnonzero(_starts_interval(first, stop - 1, t_s, merge_gap_s, breaks))
    return first[lo], stop[np.r_[lo[1:], first.size] - 1] - 1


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


def worst_utilisation(values: Mapping[str, NDArray], limits: Mapping[str, Limit]) -> float:
    """The largest utilisation of any limit anywhere (the pass/fail number)."""
    return max(limits[k].utilisation(float(np.max(v))) for k, v in values.items())
