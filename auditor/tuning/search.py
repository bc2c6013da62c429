"""The search: differential evolution over the knobs, then the winner on the full pipeline.

scipy's ``differential_evolution`` (best1bin, immediate updating, one
process, no polishing: the energy jumps where a limit is reached) with the
given seed minimises :func:`~auditor.tuning.objective.energy`. Its first
population is a Latin hypercube drawn from the seed, with the start and
each given seed cueing (the start and the presets at their suggested
scales, which pass) in place of its first members, so the search begins
from cueings known to pass and its result is never worse, in the cheap
evaluation, than any of them.

It stops after ``generations`` generations, or at the end of the
generation in which ``budget_s`` seconds of search have passed. For a
given seed and flights, a run that ends by its generations is the same in
every process and on every machine; one that the budget ends depends on
the machine's speed (the result says which ended it).

Then the best passing candidates of the search, best first, are audited
in full at scale 1 on every flight (:func:`~auditor.tuning.checks.at_scale`)
until one passes; if none does, the seed cueings are, in the same way.
"""

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from auditor.core.recorder import Recorder
from auditor.core.series import FlightSeries
from auditor.platform import Platform
from auditor.tuning.checks import FlightCheck, at_scale, at_suggested
from auditor.tuning.objective import Evaluation, cases, energy, evaluate
from auditor.tuning.space import Knob, clip_to_bounds, knobs, params_at, vector_of
from cueing import CueingParams
from perception import PerceptionParams

__all__ = ["FULL_CHECKS", "Tuned", "population_size", "rotation_threshold_deg_s", "tune"]

#: The best candidates that, when none passes in full as it is, are scaled down to pass.
SCALED_CHECKS = 2

#: Passing candidates of the search kept for the full check, best first.
FULL_CHECKS = 6


def population_size(n_knobs: int) -> int:
    """Members of a generation: as many as the knobs, at least 10. DE's usual
    10 to 15 per knob would leave a minute and a half a few generations; on
    the sample, in 60 s beside another run, one per knob (19 generations) reached total_thr
    8.53, two per knob (10 generations) 9.07, a half (35) 8.80."""
    return max(10, n_knobs)


def rotation_threshold_deg_s(perception: PerceptionParams) -> float:
    """The smaller roll and pitch rate threshold, deg/s: the tilt rate stays below it.

    Parameters
    ----------
    perception : PerceptionParams
        Its ``thresholds.rate_deg_s`` (roll, pitch, yaw), deg/s.

    Returns
    -------
    float
        ``min(roll, pitch)`` of the rate thresholds, deg/s.
    """
    return float(min(perception.thresholds.rate_deg_s[:2]))


@dataclass(frozen=True)
class Tuned:
    """What :func:`tune` found.

    Attributes
    ----------
    params : CueingParams or None
        The result, checked in full: it passes every flight at scale 1.
        None when no candidate does.
    checks : tuple of FlightCheck
        The result's full audit at scale 1, one per flight (empty without a result).
    source : str
        ``"search"`` (the search's best passing candidate, or the next
        best when the best failed in full), ``"scaled"`` (none passed in
        full: one of the best, its gains scaled down to the largest scale
        at which it passes every flight in full), ``"seed"`` (a seed
        cueing, when it beat those) or ``"none"``.
    cheap : Evaluation or None
        The cheap evaluation of the result, when it came from the search.
    generations, evaluations : int
        Generations run, and candidates evaluated.
    stopped : str
        ``"generations"``, ``"budget"`` or ``"converged"``.
    full_checked : int
        Candidates audited in full before one passed.
    knobs : tuple of Knob
        The numbers searched (:func:`~auditor.tuning.space.knobs`).
    """

    params: CueingParams | None
    checks: tuple[FlightCheck, ...]
    source: str
    cheap: Evaluation | None
    generations: int
    evaluations: int
    stopped: str
    full_checked: int
    knobs: tuple[Knob, ...] = field(default=())


def _population(ks: tuple[Knob, ...], seeds: list[np.ndarray], seed: int) -> np.ndarray:
    """The first generation: a Latin hypercube from ``seed``, the seed vectors first."""
    n = len(ks)
    size = population_size(n)
    lo, hi = np.array([k.bounds for k in ks]).T
    pop = qmc.scale(qmc.LatinHypercube(d=n, seed=np.random.default_rng(seed)).random(size), lo, hi)
    for i, v in enumerate(seeds[:size]):
        pop[i] = v
    return pop


def tune(
    flights: list[FlightSeries],
    platform: Platform,
    start: CueingParams,
    perception: PerceptionParams,
    *,
    seed: int = 0,
    budget_s: float = 90.0,
    generations: int = 1000,
    seeds: tuple[CueingParams, ...] = (),
    model: str = "paper",
    recorder: Recorder | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> Tuned:
    """Tune the classical washout for ``flights`` (module doc).

    Parameters
    ----------
    flights : list of FlightSeries
        The flights the result must pass, each at scale 1.
    platform : Platform
        The platform they are audited on.
    start : CueingParams
        The classical washout whose other values the result keeps; its
        tuned values, clipped into the knobs' bounds, are the first member
        of the first generation.
    perception : PerceptionParams
        Scores the fidelity; its roll and pitch thresholds bound the tilt rate.
    seed : int
        The search's seed (the first population and every mutation).
    budget_s : float
        Seconds of search, s; checked at the end of each generation.
    generations : int
        The most generations.
    seeds : tuple of CueingParams
        Cueings that pass (the start and the presets at their suggested
        scales): members of the first generation, and the fall-back.
    model : {"paper", "exact"}
        The dynamic model of every audit.
    recorder : Recorder, optional
        Told the progress after each generation.
    clock : callable
        Seconds of a monotonic clock (``time.monotonic``), that ``budget_s``
        is measured on; the tests give a fake one.

    Returns
    -------
    Tuned
        The tuned cueing and its full audit per flight, or none, with what
        the search did.
    """
    rec = recorder if recorder is not None else Recorder()
    ks = knobs(start, rotation_threshold_deg_s(perception))
    cs = cases(flights, platform, start, perception, model)
    kept: list[tuple[float, int, tuple]] = []  # (-total_thr, order, x): a max-heap of the best passing
    count = [0]
    best: list = [math.inf, None]

    def objective(x: np.ndarray) -> float:
        e = evaluate(params_at(x, start, ks), cs, perception)
        count[0] += 1
        en = energy(e)
        if en < best[0]:
            best[0], best[1] = en, e
        if e.passes:
            item = (-e.total_thr, count[0], tuple(float(u) for u in x))
            if all(item[2] != other for _, _, other in kept):
                (heapq.heappush if len(kept) < FULL_CHECKS else heapq.heappushpop)(kept, item)
        return en

    t0 = clock()
    gens = [0]
    stopped = ["generations"]

    def progress(*_args, **_kwargs) -> bool:  # scipy's old (xk, convergence) and new (intermediate_result) forms
        gens[0] += 1
        e = best[1]
        what = (
            f"best total_thr {e.total_thr:.3f}, passes"
            if e is not None and e.passes
            else f"none passes yet (worst utilisation {e.worst:.2f})"
            if e is not None
            else "no candidate yet"
        )
        rec.say(f"tuning: generation {gens[0]}/{generations}, {count[0]} evaluations, {what}")
        if clock() - t0 >= budget_s:
            stopped[0] = "budget"
            return True
        return False

    pop = _population(ks, [vector_of(start, ks), *(vector_of(p, ks) for p in seeds)], seed)
    rec.say(f"tuning: {len(ks)} knobs, {pop.shape[0]} candidates a generation")
    res = differential_evolution(
        objective,
        [k.bounds for k in ks],
        maxiter=generations,
        init=pop,
        seed=np.random.default_rng(seed),  # `seed`, not `rng`: scipy >= 1.11 (rng came in 1.15)
        callback=progress,
        polish=False,
        tol=0.0,
        atol=1e-6,
        updating="immediate",
        workers=1,
    )
    if stopped[0] == "generations" and gens[0] < generations and res.success:
        stopped[0] = "converged"
    ranked = [x for _, _, x in sorted(kept, key=lambda it: (-it[0], it[1]))]
    params, checks, source, tried = _checked_in_full(ranked, flights, platform, start, ks, perception, seeds, rec)
    cheap = evaluate(params, cs, perception) if source == "search" and params is not None else None
    return Tuned(params, checks, source, cheap, gens[0], count[0], stopped[0], tried, ks)


def _checked_in_full(
    ranked: list[tuple],
    flights: list[FlightSeries],
    platform: Platform,
    start: CueingParams,
    ks: tuple[Knob, ...],
    perception: PerceptionParams,
    seeds: tuple[CueingParams, ...],
    rec: Recorder,
) -> tuple[CueingParams | None, tuple[FlightCheck, ...], str, int]:
    """The result on the full audit: ``(params or None, checks, source, candidates audited)``.

    The search's passing candidates in order (``ranked``, best first) until one passes every flight
    at scale 1 in full ("search"). If none does (a peak between the cheap evaluation's samples), the
    best :data:`SCALED_CHECKS` of them scaled down to the largest scale at which each passes every
    flight in full ("scaled"), and the seed cueings ("seed"): the lowest largest total_thr of those
    that pass every flight at scale 1.
    """
    tried = 0
    for x in ranked:
        params = params_at(np.array(x), start, ks)
        tried += 1
        rec.say(f"tuning: checking candidate {tried} on the full pipeline")
        checks = tuple(at_scale(f, platform, params, perception) for f in flights)
        if all(c.passed for c in checks):
            return params, checks, "search", tried
    passing: list[tuple[float, int, CueingParams, tuple, str]] = []
    for i, x in enumerate(ranked[:SCALED_CHECKS]):
        params = params_at(np.array(x), start, ks)
        rec.say(f"tuning: scaling candidate {i + 1} down to pass in full")
        found = [at_suggested(f, platform, params, perception).scale for f in flights]
        if any(k is None for k in found):
            continue
        k = min(k for k in found if k is not None)
        scaled = params.scaled(k, k)
        tried += 1
        checks = tuple(at_scale(f, platform, scaled, perception) for f in flights)
        if all(c.passed for c in checks):
            passing.append((max(c.total_thr or 0.0 for c in checks), len(passing), scaled, checks, "scaled"))
    for p in seeds:
        params = clip_to_bounds(p, ks)
        tried += 1
        checks = tuple(at_scale(f, platform, params, perception) for f in flights)
        if all(c.passed for c in checks):
            passing.append((max(c.total_thr or 0.0 for c in checks), len(passing), params, checks, "seed"))
    if not passing:
        return None, (), "none", tried
    _, _, params, checks, source = min(passing, key=lambda it: (it[0], it[1]))
    return params, checks, source, tried
