"""The scale search on known margin functions."""

import pytest

from auditor.audit.scale import search_scale


@pytest.mark.parametrize(
    "margin",
    [
        lambda k: 20.5 * k,  # speed-like: utilisation proportional to the cue
        lambda k: 0.1 + 3.0 * k**1.3,  # a static part and a nonlinear rise
        lambda k: 8.0 * k / (1 + 4.0 * k),  # saturating, as a limiter bends the cue
        lambda k: 1.0004 + 0.0 * k if k > 0.9995 else 0.5,  # a cliff just below 1
    ],
)
def test_guided_search_is_tight_in_few_runs(margin):
    runs = []

    def worst(k):
        runs.append(k)
        return margin(k)

    k = search_scale(worst, margin(1.0), margin(0.0))
    assert margin(k) <= 1.0 and (k == 1.0 or margin(1.01 * k) > 1.0)
    assert len(runs) <= 12


def test_guided_search_passing_and_hopeless():
    assert search_scale(lambda k: 0.5, 0.9, 0.0) == 1.0
    assert search_scale(lambda k: 2.0, 3.0, 1.5) is None


def test_guided_search_steps_over_a_thin_failing_pocket():
    def worst(k):
        return 2.0 if 0.30 < k < 0.302 else 2.0 * k

    k = search_scale(worst, worst(1.0), 0.0)
    assert worst(k) <= 1.0 and worst(1.01 * k) > 1.0


def test_a_wrong_guess_of_the_binding_samples_costs_runs_not_correctness():
    """The search runs the model on guessed candidate samples only, then
    verifies on every sample and searches again with any that failed. Start
    it from the worst possible guess (the one sample least likely to bind)
    and from every sample: both answers must meet the definition on the whole
    flight, k passes and 1.01 k fails, and the bad guess must have needed
    the verification to put it right (more pipeline runs)."""
    from pathlib import Path

    import numpy as np

    from auditor.audit import limits as lim
    from auditor.audit.evaluator import Evaluator
    from auditor.audit.scale import _largest_scale
    from auditor.core.recorder import Recorder
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing

    sample = Path(__file__).parents[1] / "samples" / "flight.tlog"
    flight, platform, params = read_flight(sample), load_platform(), load_cueing()
    ev = Evaluator(flight, platform, params, "paper", lim.limit_values(platform), Recorder())
    w_home = lim.worst_utilisation(ev.home_values, ev.limits)
    at_1 = ev.worst(1.0, 1.0)
    w_full, excess = at_1.worst, at_1.excess
    assert w_full > 1.0 >= w_home

    def both(k):
        return (k, k)

    answers = {}
    for guess, start in (("every sample", np.arange(len(flight))), ("worst guess", np.array([np.argmin(excess)]))):
        runs0 = ev.runs
        k = _largest_scale(ev, both, w_full, w_home, start)
        answers[guess] = (k, ev.runs - runs0)
        assert ev.worst(k, k).worst <= 1.0
        assert ev.worst(1.01 * k, 1.01 * k).worst > 1.0
    assert answers["worst guess"][1] > answers["every sample"][1]
    assert answers["worst guess"][0] == pytest.approx(answers["every sample"][0], rel=0.011)
