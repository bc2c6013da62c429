"""``auditor tune``: the search, its result on the full pipeline, its file, its errors.

The flights are short windows of the sample flight, written as real MAVLink
tlogs by ``samples/make_flight.py``'s record writer (pymavlink), so each
search here is a few generations over a few hundred samples. The checks
are independent of the search: the verdict and the fidelity come from
``auditor check --cueing tuned.toml --json`` (the full pipeline, read back
from the file the command wrote), and the sha256 from hashlib on the log.
"""

import hashlib
import importlib.util
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import cueing
import perception
from auditor.cli import main
from auditor.logs import read_flight
from auditor.platform import load_platform
from auditor.tuning import knobs, rotation_threshold_deg_s, tune
from auditor.tuning.space import params_at, vector_of

ROOT = Path(__file__).resolve().parents[1]

_spec = importlib.util.spec_from_file_location("make_flight", ROOT / "samples" / "make_flight.py")
assert _spec is not None and _spec.loader is not None
make_flight = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_flight)


def _window(path: Path, t0: float, t1: float, seed: int = 3) -> Path:
    """The sample flight's states from t0 to t1 (s), as a tlog starting at 0."""
    t, rpy, omega, f, p, v = make_flight.flight_states(make_flight.FLIGHT_S)
    keep = (t >= t0) & (t < t1)
    states = (t[keep] - t[keep][0], rpy[keep], omega[keep], f[keep], p[keep], v[keep])
    make_flight.write_tlog(path, make_flight.records_of_states(*states, seed=seed))
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Two short flights: the S-turns and stop (tuned for), and the jinks (held out)."""
    d = tmp_path_factory.mktemp("tune")
    return _window(d / "turns.tlog", 40.0, 52.0), _window(d / "jinks.tlog", 60.0, 72.0, seed=5)


def _check_json(capsys, log, cue, tmp_path, name):
    out = tmp_path / f"{name}.json"
    code = main(["check", str(log), "--cueing", str(cue), "--json", str(out), "--no-suggest", "-q"])
    capsys.readouterr()
    return code, json.loads(out.read_text())


def _tune(capsys, argv):
    code = main(["tune", *argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_knobs_map_a_cueing_to_a_vector_and_back():
    """Within the bounds a cueing survives the round trip; outside it is clipped; the tilt
    rate's bound is the perception set's smaller roll and pitch threshold (2.04 deg/s, Benson)."""
    felt = perception.load_perception()
    thr = rotation_threshold_deg_s(felt)
    assert thr == pytest.approx(min(felt.thresholds.rate_deg_s[:2])) == pytest.approx(2.04)
    start = cueing.load_cueing()
    ks = knobs(start, thr)
    inside = params_at(vector_of(start, ks), start, ks)
    assert inside.tilt.rate_limit_deg_s == pytest.approx(thr)  # the default's 3 deg/s is above it
    assert inside.translation == start.translation and inside.scale.specific_force == start.scale.specific_force
    rng = np.random.default_rng(0)
    lo, hi = np.array([k.bounds for k in ks]).T
    x = lo + (hi - lo) * rng.random(lo.size)
    assert np.allclose(vector_of(params_at(x, start, ks), ks), x)
    tilt = next(k for k in ks if k.key == "rate_limit_deg_s")
    assert tilt.high == pytest.approx(thr)
    with pytest.raises(Exception, match="classical"):
        knobs(cueing.load_cueing("attitude-replay"), thr)


def test_cheap_evaluation_agrees_with_the_full_audit(logs):
    """The search's fidelity is the full audit's (``auditor.audit.audit``, its ``fidelity``)
    to round-off, its worst utilisation is at most the audit's (fewer samples) and close to it,
    and with two flights it is the largest of each flight's alone."""
    from auditor.audit import audit
    from auditor.tuning.objective import cases, evaluate

    flights = [read_flight(p) for p in logs]
    pf, felt = load_platform(None), perception.load_perception()
    params = cueing.load_cueing().scaled(0.05)
    alone = []
    for flight in flights:
        e = evaluate(params, cases([flight], pf, params, felt), felt)
        full = audit(flight, pf, params, suggest=False, series=False, perception=felt)
        worst = max(s.utilisation for s in full.limits.values())
        assert e.total_thr == pytest.approx(full.fidelity.fidelity.total_thr, rel=1e-12)
        assert e.worst <= worst + 1e-12 and e.worst == pytest.approx(worst, rel=0.05)
        alone.append(e)
    both = evaluate(params, cases(flights, pf, params, felt), felt)
    assert both.total_thr == max(e.total_thr for e in alone) and both.worst == max(e.worst for e in alone)


def test_search_is_deterministic_for_a_seed(logs):
    """The same seed gives the same result; another seed another (so the comparison can fail)."""
    flight = read_flight(logs[0])
    pf, felt = load_platform(None), perception.load_perception()
    start = cueing.load_cueing()
    runs = [tune([flight], pf, start, felt, seed=s, generations=2, budget_s=1e4) for s in (7, 7, 8)]
    a, b, c = runs
    assert a.stopped == "generations" and a.generations == 2
    assert a.params == b.params and a.evaluations == b.evaluations
    assert a.params != c.params


def test_result_passes_at_scale_1_and_beats_a_passing_start(capsys, logs, tmp_path):
    """A start that passes at scale 1 (the default at a fifth of its suggested scale, its tilt
    rate within the threshold): the tuned file passes on the full pipeline (``check``, exit 0)
    with a total_thr no larger than the start's, both read from check's own JSON."""
    log = logs[0]
    base = cueing.load_cueing()
    k = main(["check", str(log), "--json", str(tmp_path / "d.json"), "-q"])
    assert k == 1  # the default fails this flight at scale 1
    capsys.readouterr()
    k_sug = json.loads((tmp_path / "d.json").read_text())["suggested_scale"]["overall"]
    start = tmp_path / "start.toml"
    start.write_text(
        f"[scale]\nspecific_force = {0.2 * k_sug * base.scale.specific_force[0]}\n"
        f"body_rate = {0.2 * k_sug * base.scale.body_rate[0]}\n[tilt]\nrate_limit_deg_s = 2.0\n"
    )
    code_s, start_report = _check_json(capsys, log, start, tmp_path, "s")
    assert code_s == 0
    tuned = tmp_path / "tuned.toml"
    code, out, err = _tune(capsys, [str(log), "--cueing", str(start), "--out", str(tuned), "--generations", "3"])
    assert code == 0, err
    assert "tuned" in out and "start" in out and "reid-nahon-1986" in out
    code_t, tuned_report = _check_json(capsys, log, tuned, tmp_path, "t")
    assert code_t == 0 and tuned_report["verdict"] == "pass"
    t_start = start_report["fidelity"]["total_thr"]
    t_tuned = tuned_report["fidelity"]["total_thr"]
    assert t_tuned <= t_start + 1e-9
    params = cueing.load_cueing(tuned)
    assert params.tilt.rate_limit_deg_s <= 2.04 + 1e-12


def test_the_file_records_what_made_it_and_check_reads_it(capsys, logs, tmp_path):
    """notes: the flight's name and sha256 (hashlib of the file), the platform, the
    perception set, the seed and the budget; ``cueing show`` reads the file back to the same values."""
    log = logs[0]
    tuned = tmp_path / "tuned.toml"
    code, out, err = _tune(
        capsys, [str(log), "--out", str(tuned), "--generations", "1", "--seed", "11", "--budget-s", "42",
                 "--perception", "chalmers-benson"],
    )  # fmt: skip
    assert code == 0, err
    data = tomllib.loads(tuned.read_text())
    notes = data["notes"]
    sha = hashlib.sha256(log.read_bytes()).hexdigest()
    assert f"{log.name} (sha256 {sha})" in notes
    assert "Seed 11" in notes and "budget 42 s" in notes and "chalmers-benson" in notes
    assert "Yomchinda" in notes or "embedded default" in notes
    params = cueing.load_cueing(tuned)
    assert params == cueing.params_from_dict(data)
    assert math.isclose(params.tilt.rate_limit_deg_s, min(params.tilt.rate_limit_deg_s, 2.04))
    assert main(["check", str(log), "--cueing", str(tuned), "-q"]) == 0
    capsys.readouterr()


def test_holdout_reports_the_unseen_flights(capsys, logs, tmp_path):
    """The held-out flight's pass at scale 1 and total_thr at its suggested scale, beside the default's."""
    tuned = tmp_path / "tuned.toml"
    code, out, err = _tune(capsys, [str(logs[0]), "--out", str(tuned), "--generations", "1", "--holdout", str(logs[1])])
    assert code == 0, err
    assert "held-out flight" in out and logs[1].name in out
    assert "holdout: passes at scale 1 on " in out and " of 1 held-out flights" in out
    passed = main(["check", str(logs[1]), "--cueing", str(tuned), "-q"]) == 0
    capsys.readouterr()
    assert f"on {int(passed)} of 1" in out


def test_several_flights_each_pass_and_the_table_has_each(capsys, logs, tmp_path):
    """Two flights: the result passes both at scale 1 (``check`` on each), the table has a row per
    flight and cueing, and the summary's largest total_thr is the larger of check's two."""
    tuned = tmp_path / "tuned.toml"
    code, out, err = _tune(capsys, [str(logs[0]), str(logs[1]), "--out", str(tuned), "--generations", "1"])
    assert code == 0, err
    totals = []
    for log in logs:
        assert sum(1 for line in out.splitlines() if log.name in line) == 5  # start x2, two presets, tuned
        c, report = _check_json(capsys, log, tuned, tmp_path, log.stem)
        assert c == 0
        totals.append(report["fidelity"]["total_thr"])
    assert f"largest total_thr {max(totals):.3f}" in out


def test_no_passing_candidate_exits_1_and_writes_nothing(capsys, logs, tmp_path):
    """A payload the legs cannot hold even at rest: no cueing passes; exit 1, no file."""
    heavy = tmp_path / "heavy.toml"
    heavy.write_text(
        (ROOT / "samples" / "platforms" / "table1.toml").read_text().replace("mass = 4.0", "mass = 400.0", 1)
    )
    tuned = tmp_path / "tuned.toml"
    code, out, err = _tune(capsys, [str(logs[0]), "--platform", str(heavy), "--out", str(tuned), "--generations", "1"])
    assert code == 1, err
    assert "no candidate passes" in out and "not written" in out
    assert not tuned.exists()


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--seed", "-1"], "argument --seed"),
        (["--budget-s", "0"], "argument --budget-s"),
        (["--generations", "0"], "argument --generations"),
        (["--cueing", "attitude-replay"], "classical"),
        (["--perception", "no-such-set"], "no-such-set"),
        (["--cueing", "no-such-cueing"], "no-such-cueing"),
    ],
)
def test_bad_options_exit_2_in_one_line(capsys, logs, tmp_path, argv, match):
    tuned = tmp_path / "tuned.toml"
    code, out, err = _tune(capsys, [str(logs[0]), "--out", str(tuned), *argv])
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and match in err, err
    assert not tuned.exists()


def test_bad_paths_exit_2_in_one_line(capsys, logs, tmp_path):
    cases = [
        ([str(logs[0]), "--out", str(logs[0])], "refusing to overwrite"),
        ([str(logs[0]), "--out", str(tmp_path / "t.toml"), "--holdout", str(logs[0])], "also a flight to tune for"),
        ([str(tmp_path / "nope.tlog"), "--out", str(tmp_path / "t.toml")], "no such file"),
        ([str(logs[0]), "--out", str(tmp_path / "no" / "t.toml")], "does not exist"),
        ([str(logs[0])], "--out"),
    ]
    for argv, match in cases:
        code, out, err = _tune(capsys, argv)
        assert code == 2, (argv, err)
        assert len(err.strip().splitlines()) == 1 and match in err, (argv, err)
    assert logs[0].stat().st_size > 0


def test_a_winner_that_fails_in_full_is_scaled_down_to_pass(logs):
    """When every candidate the search kept fails the full audit (a peak between the cheap
    evaluation's samples), the best is scaled down to the largest scale at which it passes in full
    (the audit's own suggested scale) rather than thrown away for a seed cueing: the result passes
    at scale 1, and is the audit of that candidate at that scale, bit for bit."""
    from auditor.audit import audit
    from auditor.core.recorder import Recorder
    from auditor.tuning.search import _checked_in_full

    flight = read_flight(str(logs[0]))
    pf, felt, start = load_platform(None), perception.load_perception(), cueing.load_cueing()
    ks = knobs(start, rotation_threshold_deg_s(felt))
    x = vector_of(start, ks)
    at_1 = audit(flight, pf, params_at(x, start, ks), suggest=True, series=False, perception=felt)
    assert not at_1.passed and at_1.suggested_scale.overall is not None  # the candidate fails at scale 1
    k = at_1.suggested_scale.overall
    params, checks, source, tried = _checked_in_full([tuple(x)], [flight], pf, start, ks, felt, (), Recorder())
    assert source == "scaled" and tried == 2 and checks[0].passed
    want = audit(flight, pf, params_at(x, start, ks), scale=k, suggest=False, series=False, perception=felt)
    assert checks[0].total_thr == want.fidelity.fidelity.total_thr
    assert params == params_at(x, start, ks).scaled(k, k)
    # with a seed that passes and scores worse (a quarter of the scale), the scaled candidate still wins
    worse = start.scaled(k / 4, k / 4)
    assert _checked_in_full([tuple(x)], [flight], pf, start, ks, felt, (worse,), Recorder())[2] == "scaled"
