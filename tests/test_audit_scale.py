"""The scale search on known margin functions, and on the pipeline."""

import math
from pathlib import Path

import numpy as np
import pytest

from auditor.audit.scale import CHANNEL_GRID, GRID, K_MIN, MAX_RUNS, TOLERANCE, search_scale

#: Margins the old search handled in a few runs (speed-like, static part, saturating, a cliff).
WELL_BEHAVED = {
    "proportional": lambda k: 20.5 * k,  # speed-like: utilisation proportional to the cue
    "static and nonlinear": lambda k: 0.1 + 3.0 * k**1.3,
    "saturating": lambda k: 8.0 * k / (1 + 4.0 * k),  # as a limiter bends the cue
    "cliff just below 1": lambda k: 1.0004 if k > 0.9995 else 0.5,
}


def _plateau_under(k):
    """The hour flight's translational-only search: w in 0.9996 .. 1.0000 from k = 0.17 to 0.38."""
    if k < 0.17:
        return 0.9 + (0.9996 - 0.9) * k / 0.17
    if k <= 0.38:
        return 0.9996 + 0.0004 * (k - 0.17) / 0.21
    return 1.0 + 2.0 * (k - 0.38)


#: Margins built to defeat false position: each must still take at most MAX_RUNS runs.
ADVERSARIAL = {
    "plateau just under 1": _plateau_under,
    "plateau just over 1": lambda k: 0.5 + 3.0 * k if k < 0.1666 else (1.0001 if k < 0.9 else 1.5),
    "step": lambda k: 0.3 if k <= 0.2 else 1.8,
    # flat below k = 0.25, then steep: the rotational channel at full scale holds a leg near its limit
    "hockey stick": lambda k: 0.956 + 0.05 * k + 6.0 * max(0.0, k - 0.25) ** 1.5,
    "thin failing pocket": lambda k: 2.0 if 0.30 < k < 0.302 else 2.0 * k,
    "oscillating": lambda k: 0.6 + 0.5 * k + 0.3 * math.sin(40.0 * k),
    "nearly flat": lambda k: 0.999 + 0.002 * k,
    "nearly flat over": lambda k: 0.9 if k < 0.01 else 1.0 + 1e-6 * k,
    "tiny answer": lambda k: 150.0 * k,
    "tinier answer": lambda k: 1e4 * k,
    "no answer above the floor": lambda k: 1e6 * k,
}


class Counted:
    """``worst(k)`` that records every call."""

    def __init__(self, margin):
        self.margin, self.calls = margin, []

    def __call__(self, k):
        self.calls.append(k)
        return self.margin(k)


def _holds(margin, calls, found, grid=GRID) -> None:
    """The definition, on the calls the search really made."""
    assert len(calls) == found.runs <= MAX_RUNS
    assert len(set(calls)) == len(calls)  # never the same scale twice
    k = found.k
    if k is None:
        assert found.floor == (margin(0.0) <= 1.0)
        if found.floor:  # the lowest scale searched was run, and failed
            low = (1 + TOLERANCE) ** (1 - grid)
            assert any(c == pytest.approx(low, rel=1e-12) for c in calls)
            assert margin(low) > 1.0
        return
    assert margin(k) <= 1.0
    assert k == 1.0 or k in calls
    if k < 1.0:
        up = [c for c in calls if c == pytest.approx((1 + TOLERANCE) * k, rel=1e-12)]
        assert (1 + TOLERANCE) * k == pytest.approx(1.0, rel=1e-12) or up  # 1.01 k was run (or is 1)
        assert margin((1 + TOLERANCE) * k) > 1.0


@pytest.mark.parametrize("grid", [GRID, CHANNEL_GRID])
@pytest.mark.parametrize("zero", ["known", "unknown"])
@pytest.mark.parametrize("name", sorted({**WELL_BEHAVED, **ADVERSARIAL}))
def test_search_meets_the_definition_within_the_bound(name, zero, grid):
    margin = {**WELL_BEHAVED, **ADVERSARIAL}[name]
    worst = Counted(margin)
    found = search_scale(worst, margin(1.0), margin(0.0) if zero == "known" else None, grid=grid)
    _holds(margin, worst.calls, found, grid)
    if zero == "unknown" and margin(0.0) <= 1.0:
        assert worst.calls[0] == 0.0  # the no-cue run is one of the counted runs


@pytest.mark.parametrize(("static", "slope"), [(0.0, 20.5), (0.1, 3.0), (0.6, 0.5)])
def test_straight_margins_take_two_runs(static, slope):
    """False position stays what makes the usual search cheap: a margin
    straight in the cue (a speed, a stroke about a static offset) is closed
    in two runs, the answer and 1.01 k."""

    def margin(k):
        return static + slope * k

    worst = Counted(margin)
    found = search_scale(worst, margin(1.0), margin(0.0))
    _holds(margin, worst.calls, found)
    assert found.runs == 2 and found.k == pytest.approx((1 - static) / slope, rel=TOLERANCE)


@pytest.mark.parametrize("grid", [GRID, CHANNEL_GRID])
@pytest.mark.parametrize("seed", range(40))
def test_random_staircases_stay_within_the_bound(seed, grid):
    """Piecewise-constant margins with random levels around 1 (any shape,
    monotonic or not): the bound and the definition hold on every one."""
    rng = np.random.default_rng(seed)
    edges = np.sort(rng.uniform(0.0, 1.0, rng.integers(1, 30)))
    levels = rng.uniform(0.95, 1.05, edges.size + 1)
    levels[-1] = 1.5  # k = 1 fails

    def margin(k):
        return float(levels[np.searchsorted(edges, k)])

    worst = Counted(margin)
    found = search_scale(worst, margin(1.0), None, grid=grid)
    _holds(margin, worst.calls, found, grid)


def test_passing_and_hopeless():
    assert search_scale(lambda k: 0.5, 0.9, 0.0).k == 1.0
    hopeless = search_scale(lambda k: 2.0, 3.0, 1.5)
    assert hopeless.k is None and not hopeless.floor and hopeless.runs == 0
    probed = search_scale(lambda k: 2.0, 3.0, None)
    assert probed.k is None and probed.runs == 1


def test_the_bound_is_the_grid_bisection():
    """The proof's arithmetic: the grid takes log2(GRID) bisections, which
    the budget covers with the no-cue run to spare; a budget that cannot is refused."""
    assert GRID == 2**10
    assert pytest.approx(1.01**-1024) == K_MIN
    assert MAX_RUNS >= 10 + 1
    with pytest.raises(ValueError, match="cannot close"):
        search_scale(lambda k: 2.0 * k, 2.0, None, max_runs=10)
    # with no slack at all, pure bisection still closes it in exactly log2(GRID) runs
    for margin in ADVERSARIAL.values():
        worst = Counted(margin)
        found = search_scale(worst, margin(1.0), margin(0.0), max_runs=10)
        _holds(margin, worst.calls, found)
        assert found.runs <= 10


SAMPLE = Path(__file__).parents[1] / "samples" / "flight.tlog"


def test_a_wrong_guess_of_the_binding_samples_costs_model_time_not_correctness():
    """Each run cues the whole flight and runs the model on guessed
    candidate samples, then, if they pass, on every other sample. Start it
    from the worst possible guess (the one sample least likely to bind) and
    from every sample: both answers meet the definition on the whole flight,
    within the bound, and the bad guess is put right without a further run."""
    from auditor.audit import limits as lim
    from auditor.audit.evaluator import Evaluator
    from auditor.audit.scale import _both, _search
    from auditor.core.recorder import Recorder
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing

    flight, platform, params = read_flight(SAMPLE), load_platform(), load_cueing()
    recorder = Recorder()
    ev = Evaluator(flight, platform, params, "paper", lim.limit_values(platform), recorder)
    w_home = lim.worst_utilisation(ev.home_values, ev.limits)
    at_1 = ev.worst(1.0, 1.0)
    w_full, excess = at_1.worst, at_1.excess
    assert w_full > 1.0 >= w_home

    answers = {}
    for guess, start in (("every sample", np.arange(len(flight))), ("worst guess", np.array([np.argmin(excess)]))):
        runs0 = ev.runs
        found = _search(ev, _both, guess, w_full, w_home, start)
        answers[guess] = found.k
        assert ev.runs - runs0 == found.runs == recorder.counts[f"scale search: {guess}"] <= MAX_RUNS
        k = found.k
        assert ev.worst(k, k).worst <= 1.0
        assert ev.worst(1.01 * k, 1.01 * k).worst > 1.0
    assert answers["worst guess"] == pytest.approx(answers["every sample"], rel=0.011)


def test_profile_shows_the_runs_of_each_search(capsys):
    from auditor.cli import main

    main(["check", str(SAMPLE), "--profile", "-q"])
    err = capsys.readouterr().err
    lines = err[err.index("pipeline runs\n") :].splitlines()[1:5]
    names = [line.rsplit(maxsplit=1)[0].strip() for line in lines]
    assert names == ["the audit", "scale search: overall", "scale search: translational", "scale search: rotational"]
    runs = [int(line.split()[-1]) for line in lines]
    assert runs[0] == 1 and all(1 <= n <= MAX_RUNS + 1 for n in runs[1:])
    assert f"{sum(runs)} pipeline runs" in err
    # each run with the samples it cued (the whole flight) and the model's: the audit's every sample,
    # a search's trials only their candidates, its verification every sample
    each = err[err.index("each run") :].splitlines()[1:]
    n = int(err.split(" samples, ")[0].rsplit("(", 1)[1])
    rows = [(line[:42].split(maxsplit=1)[1].strip(), int(line.split()[-2]), int(line.split()[-1])) for line in each]
    assert rows[0] == ("the audit", n, n)
    searches = [r for r in rows if r[0].startswith("scale search: ")]
    assert len(searches) == sum(runs[1:]) and all(cued == n for _, cued, _ in searches)
    overall = [m for name, _, m in searches if name == "scale search: overall"]
    assert max(overall[:-1]) < n and overall[-1] == n  # trials on candidates, then the verification


def _corpus_flight(name: str, minutes: float, tmp: Path):
    """A short flight of one of the benchmark corpus's shapes (benchmarks/corpus.py), written as a tlog."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import corpus

    from auditor.logs import read_flight

    path = tmp / f"{name}.tlog"
    corpus.write_shape(name, path, minutes)
    return read_flight(str(path))


def _both_searches(flight, preset):
    """Each of the three searches run twice on one flight: on the candidates with one verification
    (the search as shipped) and as before issue 28 (``whole``: every provisional pass decided on the
    whole flight, the reference). Returns ``{name: (shipped, reference, model samples shipped,
    model samples reference)}``."""
    from auditor.audit import limits as lim
    from auditor.audit.evaluator import Evaluator
    from auditor.audit.scale import (
        CHANNEL_GRID,
        FRACTION_FROM_FULL,
        _both,
        _rotation,
        _search,
        _translation,
        candidates,
    )
    from auditor.core.recorder import Recorder
    from auditor.platform import load_platform
    from cueing import load_cueing

    platform, params = load_platform(), load_cueing(preset)
    out = {}
    for name, pair, grid, w0 in (
        ("overall", _both, GRID, "home"),
        ("translational", _translation, CHANNEL_GRID, None),
        ("rotational", _rotation, CHANNEL_GRID, None),
    ):
        got = []
        for whole in (False, True):
            rec = Recorder()
            ev = Evaluator(flight, platform, params, "paper", lim.limit_values(platform), rec)
            at_1 = ev.worst(1.0, 1.0)
            w_home = lim.worst_utilisation(ev.home_values, ev.limits) if w0 == "home" else None
            start = candidates(at_1.excess, FRACTION_FROM_FULL)
            rec.runs.clear()
            found = _search(ev, pair, name, at_1.worst, w_home, start, grid, whole=whole)
            got.append((found, sum(r[2] for r in rec.runs)))
        (new, n_new), (ref, n_ref) = got
        out[name] = (new, ref, n_new, n_ref)
    return out


# Flights whose worst utilisation does not rise steadily with the scale (a dip of 0.3 to 2 % just
# under 1, measured on a 60-point grid of k): the tilt and rotation shapes under the attitude replay
# and Reid & Nahon's washout. The others rise steadily.
SEARCH_CASES = [
    ("sample", None),
    ("cruise", None),
    ("aggressive", None),
    ("tilt", None),
    ("rotation", None),
    ("tilt", "attitude-replay"),
    ("tilt", "reid-nahon-1986"),
    ("rotation", "attitude-replay"),
]


@pytest.mark.parametrize(("shape", "preset"), SEARCH_CASES)
def test_the_search_on_candidates_gives_the_answer_of_the_search_on_the_whole_flight(tmp_path, shape, preset):
    """Issue 28: the trials run the model on the candidate samples only and the answer is verified once
    on the whole flight. Its k must be bit for bit the k of the search before (every passing trial run
    on the whole flight), for the overall scale and each channel's, on flights of every shape and on
    ones whose worst utilisation dips as the scale rises. Its runs stay within their bound: a search of
    at most MAX_RUNS, one verification, and a second search only if the verification fails. What it saves (the model's
    samples, the demand's) is measured by benchmarks/bench_search.py, not here: on a half-minute
    flight the candidates are a large part of it."""
    from auditor.logs import read_flight

    flight = read_flight(str(SAMPLE)) if shape == "sample" else _corpus_flight(shape, 0.5, tmp_path)
    for name, (new, ref, _, _) in _both_searches(flight, preset).items():
        assert new.k == ref.k, (name, new, ref)
        assert new.floor == ref.floor
        assert new.runs <= 2 * MAX_RUNS + 1


def test_a_failed_verification_searches_again_on_the_whole_flight():
    """Started from the one sample least likely to bind, the trials on the candidates pass where the
    flight fails; the verification finds it, and the search runs again as before issue 28 from the
    samples seen to fail: the answer is the reference search's, from every sample."""
    from auditor.audit import limits as lim
    from auditor.audit.evaluator import Evaluator
    from auditor.audit.scale import _both, _search
    from auditor.core.recorder import Recorder
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing

    flight, platform, params = read_flight(SAMPLE), load_platform(), load_cueing()
    rec = Recorder()
    ev = Evaluator(flight, platform, params, "paper", lim.limit_values(platform), rec)
    w_home = lim.worst_utilisation(ev.home_values, ev.limits)
    at_1 = ev.worst(1.0, 1.0)
    worst_guess = np.array([np.argmin(at_1.excess)])
    rec.runs.clear()
    found = _search(ev, _both, "guess", at_1.worst, w_home, worst_guess)
    labels = [r[0] for r in rec.runs]
    assert labels == ["scale search: guess"] * found.runs
    # some run after the first verification evaluated the whole flight (the search again, whole)
    full = [i for i, r in enumerate(rec.runs) if r[2] == len(flight)]
    assert len(full) >= 2
    ref = _search(ev, _both, "every sample", at_1.worst, w_home, np.arange(len(flight)), whole=True)
    assert found.k == ref.k
    assert ev.worst(found.k, found.k).worst <= 1.0 < ev.worst(1.01 * found.k, 1.01 * found.k).worst
