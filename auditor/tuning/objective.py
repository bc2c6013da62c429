"""The cheap evaluation of a candidate cueing, run thousands of times by the search.

One evaluation cues each flight whole (the filters have memory, so no
sample can be skipped there), runs the platform model on every
``stride``-th sample only (the model is evaluated sample by sample, and a
limit's peak lasts longer than a few samples at 50 Hz), first on a quarter
of those (a candidate that fails there fails, and most do), and scores the
cue's fidelity on every sample by the audit's own route
(:mod:`auditor.audit.fidelity`, :mod:`perception`): the vehicle's
perceived motion, which no knob changes, is filtered once per flight, the
platform's at each evaluation (the filters are linear and per channel, so
this is :func:`perception.score` to the last bit). The winner is checked on the full pipeline afterwards
(:func:`auditor.tuning.search.tune`): a peak the stride stepped over costs
a fall-back, never a wrong verdict.

The search minimises :func:`energy`: a candidate that passes every flight
at scale 1 scores its largest ``total_thr``; one that does not scores
:data:`INFEASIBLE` plus its worst utilisation, so any passing candidate
beats any failing one, and among failing ones the nearer to passing wins
(Deb's feasibility rule, as one number).
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from auditor.audit import limits as lim
from auditor.audit.evaluator import Evaluator
from auditor.audit.fidelity import head_point, platform_part, vehicle_input
from auditor.core.errors import ConfigError
from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import Platform
from cueing import CueingParams, washout
from cueing.result import sample_rate
from perception import PerceptionParams, channel_models, fidelity, perceive, rest_perceived

__all__ = ["INFEASIBLE", "Case", "Evaluation", "cases", "energy", "evaluate"]

#: Added to a failing candidate's energy: above any total_thr a cue can have.
INFEASIBLE = 1e6
#: The model runs on samples this far apart at most, s (every other sample at 50 Hz).
MODEL_STEP_S = 0.04


@dataclass(frozen=True)
class Case:
    """One flight prepared for the search.

    Attributes
    ----------
    flight : FlightSeries
    evaluator : Evaluator
        The platform model and its limits (its own cueing is not used).
    vehicle : ndarray, shape (n, 6)
        The vehicle's perception input (it does not depend on the tuned knobs).
    rows, coarse : ndarray of int
        The samples the model runs on, and the quarter of them it runs on first.
    perceived : ndarray, shape (n, 6)
        The vehicle's motion as perceived (:func:`perception.perceive`).
    head : ndarray, shape (3,)
        The head point in P, m.
    """

    flight: FlightSeries
    evaluator: Evaluator
    vehicle: NDArray
    rows: NDArray
    coarse: NDArray
    perceived: NDArray
    head: NDArray


@dataclass(frozen=True)
class Evaluation:
    """What one candidate does on the flights.

    Attributes
    ----------
    worst : float
        The largest utilisation of any limit, leg, model sample and flight
        at scale 1 (<= 1 passes); inf when the cueing cannot run.
    total_thr : float
        The largest ``total_thr`` among the flights (dimensionless); inf
        when the candidate failed on the first model samples (not scored).
    """

    worst: float
    total_thr: float

    @property
    def passes(self) -> bool:
        return self.worst <= 1.0


def cases(
    flights: list[FlightSeries],
    platform: Platform,
    start: CueingParams,
    perception: PerceptionParams,
    model: str = "paper",
) -> tuple[Case, ...]:
    """Each flight with what every evaluation of it shares."""
    models = channel_models(perception)
    limits = lim.limit_values(platform)
    out = []
    for flight in flights:
        n = len(flight)
        stride = max(1, int(math.floor(MODEL_STEP_S * sample_rate(flight) + 1e-9)))
        rows = np.union1d(np.arange(0, n, stride), [n - 1])
        ev = Evaluator(flight, platform, start, model, limits, Recorder())
        vehicle = vehicle_input(flight, start)
        felt = perceive(flight.t_s, vehicle, models, tuple(flight.segments))
        out.append(Case(flight, ev, vehicle, rows, rows[::4], felt, head_point(platform)))
    return tuple(out)


def evaluate(params: CueingParams, cs: tuple[Case, ...], perception: PerceptionParams) -> Evaluation:
    """The candidate on every flight: the worst utilisation on the model samples, the largest total_thr."""
    worst = total = 0.0
    for c in cs:
        pf = c.evaluator.platform
        try:
            demand = washout(c.flight, params, home=pf.home, cg_platform=pf.payload.cg, record_events=False).demand
        except ConfigError:  # a cut-off this flight's rate cannot take
            return Evaluation(math.inf, math.inf)
        coarse = float(c.evaluator.margins(demand.rows(c.coarse)).utilisation.max())
        if coarse > 1.0:
            return Evaluation(max(worst, coarse), math.inf)
        worst = max(worst, float(c.evaluator.margins(demand.rows(c.rows)).utilisation.max()))
        felt = perceive(
            c.flight.t_s, platform_part(demand, c.head), channel_models(perception), tuple(c.flight.segments)
        )
        fid = fidelity(c.perceived, felt, perception.thresholds.si, rest_perceived(perception))
        total = max(total, float(fid.total_thr))
    return Evaluation(worst, total)


def energy(e: Evaluation) -> float:
    """The number the search minimises (module doc)."""
    if e.passes:
        return e.total_thr
    return INFEASIBLE + min(e.worst, INFEASIBLE)
