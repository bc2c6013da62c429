"""The benchmark corpus's generator writes valid logs of the shapes it claims (short flights, fast)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import corpus  # noqa: E402

from auditor.logs import read_flight  # noqa: E402

MINUTES = 0.2


@pytest.mark.parametrize("name", sorted(corpus.SHAPES))
def test_shape_writes_a_readable_tlog(tmp_path, name):
    path = tmp_path / f"{name}.tlog"
    corpus.write_shape(name, path, MINUTES)
    flight = read_flight(str(path))
    assert abs(len(flight) - MINUTES * 60 * 50) <= 2  # ATTITUDE at 50 Hz
    assert len(flight.segments) == 1
    assert not flight.warnings
    assert np.all(np.isfinite(flight.f_body)) and np.all(np.isfinite(flight.omega_body))


def _states(name, minutes=1.0):
    shape, seed = corpus.SHAPES[name]
    t = np.arange(0.0, minutes * 60.0, corpus.DT)
    return shape(t, np.random.default_rng(seed))


def test_tilt_shape_holds_a_reversing_horizontal_specific_force():
    _, rpy, _, f_body, _, _ = _states("tilt")
    assert np.max(np.abs(rpy[:, :2])) < 1e-9  # level: the accelerometer reads the acceleration itself
    fx, fy = f_body[:, 0], f_body[:, 1]
    assert np.mean(np.abs(fx) > 1.5) > 0.8 and np.mean(np.abs(fy) > 1.5) > 0.6
    assert np.count_nonzero(np.diff(np.sign(fx)) != 0) >= 6  # reverses every few seconds


def test_rotation_shape_has_large_rates_and_little_specific_force():
    t, _, omega, f_body, _, _ = _states("rotation")
    deviation = np.abs(f_body - np.array([0.0, 0.0, -corpus.G]))
    hover = t % 60.0 < 30.0  # the rotation-only half of each minute
    assert np.max(deviation[hover]) < 1e-6 and np.max(np.abs(omega[hover, 2])) > 0.5  # m/s^2, rad/s of yaw
    assert np.max(deviation) < 0.6 and np.max(np.abs(omega[~hover])) < 1e-6


def test_cruise_is_gentler_than_the_aggressive_flight():
    f_cruise = _states("cruise")[3]
    f_aggr = _states("aggressive")[3]
    dev = [np.percentile(np.linalg.norm(f - np.array([0.0, 0.0, -corpus.G]), axis=1), 99) for f in (f_cruise, f_aggr)]
    assert dev[0] < 1.5 < 3.0 < dev[1]


def test_real_flight_is_none_or_a_concatenation(tmp_path, monkeypatch):
    monkeypatch.setattr(corpus, "CACHE", tmp_path)
    path = corpus.flight_path("real")
    logs = corpus.real_logs()
    if not logs:
        assert path is None
        return
    assert path.stat().st_size == sum(p.stat().st_size for p in logs)
