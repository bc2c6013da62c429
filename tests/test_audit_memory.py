"""What ``check`` keeps per sample: only the series the reports show, and the same findings without them."""

import numpy as np
import pytest

from auditor import check
from auditor.platform import PlatformDemand, inverse_kinematics, load_platform
from reports.recording import platform_joints_base

SAMPLE = "samples/flight.tlog"


@pytest.fixture(scope="module")
def both():
    return check(SAMPLE, series=True), check(SAMPLE, series=False)


def test_no_series_same_report(both):
    full, lean = both
    assert full.verdict == "fail"  # the sample fails: violations, attribution and the search all run
    assert lean.to_dict() == full.to_dict()
    assert not lean.series and lean.series.arrays() == {} and lean.series.utilisation == {}
    np.testing.assert_array_equal(lean.t_s, full.t_s)


def test_series_hold_no_joints_and_one_condition(both):
    full, _ = both
    s = full.series
    assert s.platform_joints_base is None
    assert s.condition is not None and s.leg_length is not None
    n = full.samples
    held = [*s.arrays().values(), *s.utilisation.values()]
    per_sample = sum(np.asarray(v).nbytes for v in held) / n
    assert per_sample <= 520  # legs 144, condition 8, utilisations 152, flight 72, pose 48 (+ joint angles if set)


def test_recording_joints_are_the_kinematics(both):
    full, _ = both
    idx = np.array([0, 17, full.samples // 2, full.samples - 1])
    s = full.series
    pf = load_platform()
    z = np.zeros((idx.size, 3))
    d = PlatformDemand(full.t_s[idx], s.p_base[idx], s.rpy_platform[idx], z, z, z, z)
    kin = inverse_kinematics(pf, d)
    want = kin.rho_base + np.asarray(d.p_base)[:, None, :]
    got = platform_joints_base(full, idx)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(got - pf.base_joints, axis=2), s.leg_length[idx], atol=1e-12)


def _spy(fn, calls):
    """``fn`` that notes each call that cues again (no channels kept)."""

    def wrapped(*args, **kwargs):
        calls.append(kwargs.get("kept") is None)
        return fn(*args, **kwargs)

    return wrapped


def _close(a, b, path=""):
    """Equal reports, floats to 1e-9 relative: a flight cued in blocks differs from
    one cued whole by the tilt limiter's round-off only (tests/test_cueing_blocks.py)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), path
    else:
        assert a == b, path


@pytest.mark.parametrize("series, keep_channels", [(False, 0), (True, 1 << 20)])
def test_a_flight_in_blocks_gives_the_report_of_one_block(monkeypatch, both, series, keep_channels):
    """The sample (6000 samples, 2 min) audited in cue blocks of 700 samples: the cue,
    the model, the violations (runs cut by a block's end joined), their attribution
    (from the channels kept, or cued again at the peaks), the events and the
    suggested scale are those of the flight in one block."""
    import auditor.audit.evaluator as evaluator

    monkeypatch.setattr(evaluator, "BLOCK", 700)
    monkeypatch.setattr(evaluator, "KEEP_CHANNELS", keep_channels)
    recued = []
    monkeypatch.setattr(evaluator.Evaluator, "channels_at", _spy(evaluator.Evaluator.channels_at, recued))
    blocked = check(SAMPLE, series=series)
    one = both[0 if series else 1]
    assert blocked.verdict == one.verdict == "fail" and len(blocked.violations) > 100
    _close(blocked.to_dict(), one.to_dict())
    assert recued == [not keep_channels]
    if series:
        for name, a in one.series.arrays().items():
            np.testing.assert_allclose(blocked.series.arrays()[name], a, rtol=1e-9, atol=1e-12, err_msg=name)


def test_a_long_flight_is_audited_in_300_bytes_a_sample(monkeypatch):
    """Issue 13: at most 300 B per audited sample on a long flight, the flight itself
    (80 B) included. 600,000 samples (3.3 hours at 50 Hz, nine cue blocks) of a moving
    flight, audited without the series the plots need, under tracemalloc (every
    array numpy allocates). Before the cue and the model ran in blocks, the reported
    run alone held the flight, its cue (224 B) and its checked values (152 B)."""
    import tracemalloc

    import auditor.audit.evaluator as evaluator
    from auditor.audit.pipeline import audit
    from auditor.core.series import FlightSeries
    from cueing import load_cueing

    monkeypatch.setattr(evaluator, "COMPILED_FROM_SAMPLES", 1 << 40)  # numpy's model: no compilation in CI
    n = 600_000
    t = np.arange(n) * 0.02
    s = np.stack([np.sin(t / 3.0), np.sin(t / 5.0 + 1.0), np.sin(t / 7.0 + 2.0)], axis=1)
    flight = FlightSeries(t, 0.2 * s, 0.1 * np.cos(s), np.array([0.0, 0.0, -9.80665]) + 2.0 * s)
    platform = load_platform()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        result = audit(flight, platform, load_cueing(), suggest=False, series=False)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert result.verdict == "fail" and result.violations  # the model and the findings ran on every block
    held = sum(a.nbytes for a in (flight.t_s, flight.rpy, flight.omega_body, flight.f_body))  # made before tracing
    per_sample = (peak + held) / n
    assert per_sample <= 300, f"{per_sample:.0f} B a sample"


def test_attribution_in_small_row_chunks_is_the_same(monkeypatch, both):
    """The attribution evaluates the model at the violations' peaks a few thousand rows at a
    time (memory bounded on a flight with 10^5 violations); the rows are independent, so
    chunks of three rows give the report bit for bit."""
    import auditor.audit.attribution as attribution

    monkeypatch.setattr(attribution, "ATTRIBUTION_ROWS", 3)
    small = check(SAMPLE, series=False, suggest=False)
    one = both[1]
    assert len(small.violations) > 100 and any(v.channel for v in small.violations)
    assert [(v.channel, v.channel_shares) for v in small.violations] == [
        (v.channel, v.channel_shares) for v in one.violations
    ]
