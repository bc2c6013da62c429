"""Cue events as reported: merged like violations (0.1 s, never across a gap), held or bent."""

import math

import pytest

from auditor import check
from auditor.audit.events import event_warning, merged_events
from cueing import CueEvent
from reports import formatting as f

SAMPLE = "samples/flight.tlog"


TEN_DEG = math.radians(10)


def _ev(t0, t1, peak, kind="tilt_angle", channel="tilt_pitch", limit=TEN_DEG):
    return CueEvent(kind, channel, t0, t1, peak, limit)


def test_runs_0p1_s_apart_merge_into_one_with_the_largest_peak():
    out = merged_events([_ev(1.0, 1.0, 0.09), _ev(1.1, 1.2, 0.2), _ev(1.5, 1.5, 0.1)])
    assert [(e["t_start"], e["t_end"]) for e in out] == [(1.0, 1.2), (1.5, 1.5)]
    assert out[0]["peak"] == 0.2 and out[0]["held"] is True and out[1]["held"] is False


def test_a_gap_of_exactly_0p1_s_merges_whatever_the_rounding():
    for t0 in (0.0, 31.004, 1.7e3):
        a, b = t0 + 1.02, t0 + 1.12  # 0.1 s apart in decimal, either side of it in float
        assert len(merged_events([_ev(a - 0.02, a, 0.1), _ev(b, b, 0.1)])) == 1


def test_no_merge_across_a_gap_in_the_log_or_between_kinds_and_channels():
    evs = [_ev(1.0, 1.0, 0.1), _ev(1.06, 1.06, 0.1)]
    assert len(merged_events(evs, gaps=[(1.0, 1.06)])) == 2
    other = [_ev(1.0, 1.0, 0.1), _ev(1.02, 1.02, 0.1, channel="tilt_roll"), _ev(1.04, 1.04, 0.1, kind="tilt_rate")]
    assert len(merged_events(other)) == 3


def test_warning_counts_held_and_bent():
    out = merged_events([_ev(1.0, 1.0, 0.2), _ev(3.0, 3.0, 0.1), _ev(5.0, 5.0, 0.05)])
    line = event_warning(out)
    assert "limited in 3 intervals (tilt_angle 3)" in line
    assert "held at its limit in 1 and bent below it by a soft limiter's knee in 2" in line
    assert event_warning([]) is None


def test_rows_are_in_degrees_and_m_per_s2_with_the_unit():
    row = f.event_row({**_ev(1.0, 1.0, 0.1).__dict__, "held": False})
    assert row[4] == f"{math.degrees(0.1):.4g} deg" and row[5] == "10 deg" and row[6] == "knee"
    rate = {
        "kind": "tilt_rate",
        "channel": "tilt_roll",
        "t_start": 1.0,
        "t_end": 1.5,
        "peak": 0.1,
        "limit": math.radians(3),
        "held": True,
    }
    rate = f.event_row(rate)
    assert rate[4].endswith("deg/s") and rate[5] == "3 deg/s" and rate[6] == "held"
    force = f.event_row(
        {"kind": "limiter", "channel": "specific_force_z", "t_start": 2.0, "t_end": 2.1, "peak": 2.0, "limit": 4.0}
    )
    assert force[4] == "2 m/s\u00b2" and force[6] == ""  # a report from before `held`: no word


@pytest.fixture(scope="module")
def sample():
    return check(SAMPLE, suggest=False)


def test_sample_events_are_merged_and_none_is_closer_than_0p1_s(sample):
    ev = sample.events
    assert 100 < len(ev) < 201  # 201 runs of samples before merging
    by = {}
    for e in ev:
        by.setdefault((e["kind"], e["channel"]), []).append(e)
    for group in by.values():
        for a, b in zip(group, group[1:]):
            assert b["t_start"] - a["t_end"] > 0.1 + 1e-9
    # most tilt-angle events peak below the 10 deg limit: bent, not held
    tilt = [e for e in ev if e["kind"] == "tilt_angle"]
    assert sum(not e["held"] for e in tilt) > len(tilt) / 2
    assert all(e["held"] == (e["peak"] > e["limit"]) for e in ev)
