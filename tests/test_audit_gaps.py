"""A flight with a gap: two segments, each cued from rest, audited and reported apart.

The flights are built by hand as FlightSeries with ``segments``: uniform
at 50 Hz within a segment, a 30 s jump in ``t_s`` between them.
"""

import json
import xml.etree.ElementTree as ET
from contextlib import contextmanager

import numpy as np
import pytest

import cueing
import reports
from auditor import check
from auditor.audit import limits as lim
from auditor.core.errors import ShapeError
from auditor.core.limits import Limit
from auditor.core.runs import intervals
from auditor.core.series import FlightSeries
from cueing.segments import segment_of

G = 9.80665
FS = 50.0
HOME = np.array([0.0, 0.0, -0.45, 0.0, 0.0, 0.0])
CG = np.array([0.0, 0.0, -0.05])


def two_segments(first_s=20.0, gap_s=30.0, second_s=20.0, fs=FS):
    """Times of two segments (0..first_s, then after a gap of gap_s) and the segments."""
    t1 = np.arange(0.0, first_s, 1.0 / fs)
    t2 = t1[-1] + gap_s + np.arange(0.0, second_s, 1.0 / fs)
    return np.r_[t1, t2], ((0, t1.size), (t1.size, t1.size + t2.size))


def moving_flight(seed=3):
    """Smooth random motion in both segments, strong enough to clip cues and break limits."""
    from scipy import signal

    from auditor.core.frames import body_rates_from_euler_rates

    t, segs = two_segments()
    rng = np.random.default_rng(seed)
    lp = signal.butter(2, 0.8, fs=FS, output="sos")
    rpy = signal.sosfiltfilt(lp, rng.normal(0, 1.5, (t.size, 3)), axis=0)
    rate = np.gradient(rpy, 1.0 / FS, axis=0)  # within the synthetic truth, not part of the audit
    w = body_rates_from_euler_rates(rpy, rate) * 3.0
    f = np.array([0.0, 0.0, -G]) + signal.sosfiltfilt(lp, rng.normal(0, 25.0, (t.size, 3)), axis=0)
    return FlightSeries(t, rpy, w, f, name="two segments", segments=segs)


def yaw_pulse_in_second_segment(t_pulse_after_start=10.0):
    """Hover in the first segment; in the second, a 1 s yaw-rate pulse of 0.8 rad/s."""
    t, segs = two_segments()
    t_pulse = t[segs[1][0]] + t_pulse_after_start
    r = np.where((t >= t_pulse - 1e-9) & (t < t_pulse + 1.0 - 1e-9), 0.8, 0.0)
    yaw = np.cumsum(r) / FS
    z = np.zeros_like(t)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    return FlightSeries(t, np.stack([z, z, yaw], 1), np.stack([z, z, r], 1), f, name="pulse", segments=segs), t_pulse


def _demand_arrays(d):
    return [d.p_base, d.rpy, d.v_base, d.rpy_rate, d.a_base, d.rpy_acc]


@contextmanager
def rate_of(flight):
    """Within the block, every washout takes ``flight``'s sample rate as its own.

    A flight with gaps is cued at its one rate (:func:`cueing.result.sample_rate`
    over every segment); a segment cued alone measures its own rate from its
    own steps, which can differ from it in the last bit (50.0 against
    49.99999999999999 here). At the same rate the arithmetic is the same, so
    the per-segment results must be equal bit for bit.
    """
    from cueing import classical
    from cueing.result import sample_rate

    fs = sample_rate(flight)
    saved = classical.sample_rate
    classical.sample_rate = lambda fl: fs
    try:
        yield fs
    finally:
        classical.sample_rate = saved


def alone_at_rate(fl, a, b, params, **kw):
    """Segment ``a:b`` of ``fl`` cued on its own, at ``fl``'s sample rate."""
    with rate_of(fl):
        return cueing.washout(segment_of(fl, a, b), params, **kw)


#: A segment cued alone, at its own measured rate, against its part of the
#: joined result: the rates differ by up to an ulp (see :func:`rate_of`),
#: which the filters carry to ~5e-13 of each array's largest value.
REL_OWN_RATE = 1e-12


def assert_segment_equals_alone(joined, fl, params, a, b, own_rate_rel=REL_OWN_RATE, **kw):
    """Bit for bit at the flight's rate; within ``own_rate_rel`` of the largest value at the segment's own
    (None: not compared at its own rate)."""
    alone = alone_at_rate(fl, a, b, params, **kw)
    own = cueing.washout(segment_of(fl, a, b), params, **kw)
    for x, y, z in zip(_demand_arrays(joined.demand), _demand_arrays(alone.demand), _demand_arrays(own.demand)):
        assert np.array_equal(x[a:b], y)
        if own_rate_rel is not None:
            np.testing.assert_allclose(x[a:b], z, rtol=0, atol=own_rate_rel * max(np.max(np.abs(z)), 1e-300))
    for name in ("translation", "tilt", "rotation"):
        assert np.array_equal(getattr(joined, name)[a:b], getattr(alone, name))
    return alone


@pytest.mark.parametrize("preset", [None, "attitude-replay"])
def test_each_segment_equals_its_washout_alone_bit_for_bit(preset):
    fl = moving_flight()
    params = cueing.load_cueing(preset)
    joined = cueing.washout(fl, params, home=HOME, cg_platform=CG)
    assert joined.segments == fl.segments
    assert np.array_equal(joined.demand.t_s, fl.t_s)
    n_events = 0
    for a, b in fl.segments:
        alone = assert_segment_equals_alone(joined, fl, params, a, b, home=HOME, cg_platform=CG)
        mine = [e for e in joined.events if fl.t_s[a] <= e.t_start <= fl.t_s[b - 1]]
        assert sorted(mine, key=repr) == sorted(alone.events, key=repr)
        n_events += len(alone.events)
        # each segment starts from rest, as a flight does: no translation yet
        np.testing.assert_allclose(joined.translation[a], 0.0, atol=1e-9)
    assert len(joined.events) == n_events > 0


def test_one_segment_flight_is_unchanged_by_the_segment_path():
    """A flight of one segment never goes through the per-segment join."""
    t = np.arange(0.0, 20.0, 1.0 / FS)
    fl = moving_flight()
    one = FlightSeries(t, fl.rpy[: t.size], fl.omega_body[: t.size], fl.f_body[: t.size])
    res = cueing.washout(one, cueing.load_cueing(), home=HOME, cg_platform=CG)
    assert res.segments == ()


def _spans_a_gap(t0, t1, gaps):
    return any(t0 <= a and t1 >= b for a, b in gaps)


def test_no_violation_or_event_interval_spans_the_gap():
    fl = moving_flight()
    res = check(fl, suggest=False)
    assert res.gaps == fl.gaps and len(res.gaps) == 1
    assert res.violations and res.events
    a, b = res.gaps[0]
    for v in res.violations:
        assert not _spans_a_gap(v.t_start, v.t_end, res.gaps), v
        assert not (a < v.t_peak < b)
    for e in res.events:
        assert not _spans_a_gap(e["t_start"], e["t_end"], res.gaps), e


def test_violation_runs_break_at_a_gap_and_never_merge_across_it():
    """Violating on both sides of a gap: two intervals, even for a gap under MERGE_GAP_S."""
    t = np.r_[np.arange(10) * 0.02, 0.18 + 0.05 + np.arange(10) * 0.02]  # a 0.05 s gap after sample 9
    segs = ((0, 10), (10, 20))
    over = np.zeros(20, bool)
    over[6:14] = True
    values = {"speed": np.where(over, 2.0, 0.5)[:, None] * np.ones((1, 6))}
    speed = {"speed": Limit("speed", 1.0, (-1.0, 1.0))}
    found = lim.violation_intervals(t, values, speed, segments=segs)
    leg1 = [(v.t_start, v.t_end) for v in found if v.leg == 1]
    assert leg1 == [(t[6], t[9]), (t[10], t[13])]
    # without the segments the same mask is one interval (the test can fail)
    assert len([v for v in lim.violation_intervals(t, values, speed) if v.leg == 1]) == 1
    assert intervals(over, [10]).tolist() == [[6, 10], [10, 14]]
    assert intervals(over, [3, 10, 16]).tolist() == [[6, 10], [10, 14]]
    assert intervals(over).tolist() == [[6, 14]]


def test_cue_events_end_and_restart_at_the_gap():
    """A body rate beyond its limiter throughout: one event per segment, each ending at its segment's edge."""
    t, segs = two_segments()
    z = np.zeros((t.size, 3))
    w = np.tile([0.0, 0.0, 3.0], (t.size, 1))
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    fl = FlightSeries(t, z, w, f, segments=segs)
    res = cueing.washout(fl, cueing.load_cueing(), home=HOME, cg_platform=CG)
    ev = [(e.t_start, e.t_end) for e in res.events if e.channel == "body_rate_r"]
    (a, b), (c, d) = segs
    assert ev == [(t[a], t[b - 1]), (t[c], t[d - 1])]


def test_a_violation_in_the_second_segment_alone_is_reported_there():
    fl, t_pulse = yaw_pulse_in_second_segment()
    res = check(fl)
    a, b = fl.segments[1]
    t2 = fl.t_s[a:b]
    assert {v.limit for v in res.violations} == {"speed"}
    assert all(t2[0] <= v.t_start <= v.t_peak <= v.t_end <= t2[-1] for v in res.violations)
    assert {round(v.t_start, 9) for v in res.violations} == {round(t_pulse, 9), round(t_pulse + 1.0, 9)}
    assert all(v.channel == "rotation" for v in res.violations)
    # the same as auditing the second segment on its own
    alone = check(segment_of(fl, a, b))
    key = [(v.limit, v.leg, v.t_start, v.t_end, v.t_peak, v.peak, v.channel) for v in res.violations]
    assert key == [(v.limit, v.leg, v.t_start, v.t_end, v.t_peak, v.peak, v.channel) for v in alone.violations]
    assert res.limits["speed"].worst == alone.limits["speed"].worst
    assert res.limits["speed"].t == alone.limits["speed"].t
    # the scale search cues every segment at each trial, and finds the same scale
    k = res.suggested_scale.overall
    assert 0 < k < 1 and k == pytest.approx(alone.suggested_scale.overall, rel=0.011)
    assert check(fl, scale=k, suggest=False).verdict == "pass"
    assert check(fl, scale=1.01 * k, suggest=False).verdict == "fail"


def test_a_step_in_attitude_across_the_gap_gives_no_velocity_spike():
    """Level, then rolled 0.3 rad after the gap: replayed, the platform holds each attitude still."""
    t, segs = two_segments()
    z = np.zeros((t.size, 3))
    rpy = z.copy()
    rpy[segs[1][0] :, 0] = 0.3
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    fl = FlightSeries(t, rpy, z, f, segments=segs)
    res = cueing.washout(fl, cueing.load_cueing("attitude-replay"), home=HOME, cg_platform=CG)
    d = res.demand
    # differenced across the gap, the step would be a rate of 0.15 / (2 / 50) = 3.75 rad/s
    assert np.max(np.abs(d.rpy_rate)) < 1e-9 and np.max(np.abs(d.rpy_acc)) < 1e-9
    assert d.rpy[0, 0] == 0.0 and d.rpy[-1, 0] > 0.1  # the second segment is rolled
    audit = check(fl, cueing="attitude-replay", suggest=False)
    assert np.max(np.abs(audit.series.leg_speed)) < 1e-9


def test_a_step_in_body_rate_across_the_gap_gives_no_angular_acceleration():
    """The moved specific force differentiates the body rates: never across the gap."""
    t, segs = two_segments()
    w = np.zeros((t.size, 3))
    w[segs[1][0] :, 2] = 0.5
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    fl = FlightSeries(t, np.zeros((t.size, 3)), w, f, segments=segs)
    params = cueing.params_from_dict({"reference": {"offset_body_m": [0.3, 0.0, 0.0]}})
    joined = cueing.washout(fl, params, home=HOME, cg_platform=CG)
    for a, b in segs:
        alone = alone_at_rate(fl, a, b, params, home=HOME, cg_platform=CG)
        assert np.array_equal(joined.demand.a_base[a:b], alone.demand.a_base)
    # a constant rate after the gap: no onset at its first sample (differenced
    # across the gap, alpha = 0.5 / (2 / 50) rad/s^2 would push the moved
    # specific force by 3.75 m/s^2; here only the tilt's slow start is left)
    a = segs[1][0]
    assert np.max(np.abs(joined.demand.a_base[a : a + 3])) < 0.01


def test_sample_rate_is_taken_within_segments():
    from cueing.result import sample_rate

    fl = moving_flight()
    assert sample_rate(fl) == pytest.approx(FS, rel=1e-12)
    t, segs = two_segments()
    t2 = np.r_[t[: segs[0][1]], t[segs[1][0]] + np.arange(segs[1][1] - segs[1][0]) / 25.0]
    z = np.zeros((t.size, 3))
    with pytest.raises(ShapeError, match="uniform"):
        sample_rate(FlightSeries(t2, z, z, z, segments=segs))
    # and with one segment a jump is still uneven steps
    with pytest.raises(ShapeError, match="uniform"):
        sample_rate(FlightSeries(t, z, z, z))


def test_a_segment_too_short_to_cue_is_held_at_home_with_a_warning():
    t, segs = two_segments()
    t = np.r_[t[: segs[0][1]], t[segs[0][1]] + 0.0, t[segs[0][1]] + 40.0 + np.arange(100) / FS]
    n1 = segs[0][1]
    segs = ((0, n1), (n1, n1 + 1), (n1 + 1, t.size))
    fl = moving_flight()
    rpy = np.r_[fl.rpy[:n1], fl.rpy[n1 : n1 + 101]]
    w = np.r_[fl.omega_body[:n1], fl.omega_body[n1 : n1 + 101]]
    f = np.r_[fl.f_body[:n1], fl.f_body[n1 : n1 + 101]]
    short = FlightSeries(t, rpy, w, f, segments=segs)
    res = cueing.washout(short, cueing.load_cueing(), home=HOME, cg_platform=CG)
    assert np.array_equal(res.demand.p_base[n1], HOME[:3]) and np.all(res.demand.v_base[n1] == 0)
    assert any("fewer than 3 samples" in w and "held at home" in w for w in res.warnings)
    audit = check(short, suggest=False)
    assert len(audit.gaps) == 2 and any("held at home" in w for w in audit.warnings)


# --- reports ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gap_result():
    fl, _ = yaw_pulse_in_second_segment()
    return check(fl)


def test_json_lists_the_gap_and_validates(gap_result, tmp_path):
    import jsonschema

    d = json.loads(reports.to_json(gap_result))
    jsonschema.validate(d, reports.load_schema())
    (a, b) = gap_result.gaps[0]
    assert d["gaps"] == [{"t_start": a, "t_end": b, "duration_s": b - a}]
    assert d["gaps"][0]["duration_s"] == pytest.approx(30.0)
    assert list(d)[: list(d).index("gaps") + 1][-2:] == ["duration_s", "gaps"]
    assert d["log"]["sample_rate_hz"] == pytest.approx(FS, rel=1e-9)
    # a malformed gap is refused by the schema (the test can fail)
    bad = dict(d, gaps=[{"t_start": a, "t_end": b}])
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, reports.load_schema())


def test_every_format_names_the_gap(gap_result):
    (a, b) = gap_result.gaps[0]
    span = f"{a:.3f}-{b:.3f} s"
    text = reports.to_text(gap_result)
    lines = [ln for ln in text.splitlines() if "not audited" in ln]
    assert len(lines) == 1 and span in lines[0] and "1 not audited (30.0 s)" in lines[0]
    assert max(len(ln) for ln in text.splitlines()) <= 100
    md = reports.to_markdown(gap_result)
    assert "Not audited: 1 gap in the log" in md and f"| {a:.3f} | {b:.3f} | 30.000 |" in md
    html = reports.to_html(gap_result, plots=False)
    assert 'id="gaps"' in html and 'id="gaps-table"' in html and f"{a:.3f}" in html
    root = ET.fromstring(reports.to_junit(gap_result))
    props = {p.get("name"): p.get("value") for p in root.iter("property")}
    assert span in props["gaps"]
    out = root.find("testsuite").findall("system-out")[-1].text
    assert f"gap not audited: {span} (30.000 s)" in out


def test_text_caps_the_gap_listing_to_one_line():
    gaps = [{"t_start": 1000.0 * i, "t_end": 1000.0 * i + 12.5, "duration_s": 12.5} for i in range(1, 8)]
    from reports import formatting as f

    line = f.gap_summary(gaps)
    assert line.startswith("7 not audited (87.5 s): 1000.000-1012.500 s, 2000.000-2012.500 s, ... and 5 more")


def test_reports_without_gaps_say_nothing_about_them(passing):
    assert "gaps" not in passing.to_dict()
    assert "not audited" not in reports.to_text(passing)
    assert "gap" not in reports.to_markdown(passing).lower()


def test_recording_marks_the_gap(gap_result, tmp_path):
    from reports import blueprint as bp
    from reports import recording

    path = recording.write_recording(gap_result, tmp_path / "gap.rrd")
    props = recording.read_properties(path)
    assert props["gaps"] == 1
    import rerun as rr

    texts = []
    for chunk in rr.chunk.RrdReader(str(path)).stream().filter(content=bp.GAP_LOG):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith("TextLog:text"):
                texts += [x for cell in batch.column(name).to_pylist() for x in (cell or [])]
    (a, b) = gap_result.gaps[0]
    assert texts == [recording.gap_text(a, b)] and "not audited" in texts[0]


def test_plot_lines_break_at_the_gap(gap_result):
    from reports import plots

    (a, b) = gap_result.gaps[0]
    fig = plots.figures(gap_result)[1].figure  # leg speed
    line = fig.axes[0].get_lines()[0]
    x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    k = np.flatnonzero(np.isnan(y))
    assert k.size == 1 and x[k[0] - 1] == a and x[k[0] + 1] == b


@pytest.mark.parametrize("mode", ["classical", "attitude_replay"])
def test_the_join_of_one_segment_is_the_washout_itself(mode):
    """per_segment on a one-segment flight reproduces the direct path bit for bit,
    so splitting a flight changes nothing but where the filters restart."""
    from cueing import classical
    from cueing.segments import per_segment

    fl = moving_flight()
    a, b = fl.segments[0]
    one = segment_of(fl, a, b)
    fn = getattr(classical, "classical_washout" if mode == "classical" else "attitude_replay")
    params = cueing.load_cueing(None if mode == "classical" else "attitude-replay")
    direct = fn(one, params, home=HOME, cg_platform=CG)
    joined = per_segment(fn, mode, one, params, home=HOME, cg_platform=CG, record_events=True)
    for x, y in zip(_demand_arrays(direct.demand), _demand_arrays(joined.demand)):
        assert np.array_equal(x, y)
    assert joined.events == direct.events and joined.mode == direct.mode


def test_a_flight_without_gaps_writes_no_gaps_key():
    """The sample's report is unchanged by the gap handling: no new key, no new line."""
    from pathlib import Path

    r = check(Path(__file__).parents[1] / "samples" / "flight.tlog", suggest=False)
    assert r.gaps == () and "gaps" not in r.to_dict()
    assert "gaps" not in reports.to_text(r) and "gap" not in reports.to_junit(r)


def test_attribution_differences_stay_inside_the_peak_segment():
    """A peak on either edge of the gap is attributed as in its segment alone."""
    from auditor.audit.attribution import attribute
    from auditor.audit.result import Violation
    from auditor.platform import load_platform

    pf = load_platform()
    fl = moving_flight()
    params = cueing.load_cueing()
    cue = cueing.washout(fl, params, home=pf.home, cg_platform=pf.payload.cg)
    (a, b), (c, d) = fl.segments
    blamed = 0
    for lo, hi, k in ((a, b, b - 1), (a, b, b - 2), (c, d, c), (c, d, c + 1)):
        v = Violation("speed", 2, fl.t_s[k], fl.t_s[k], fl.t_s[k], 1.0, 0.02)
        alone = cueing.washout(segment_of(fl, lo, hi), params, home=pf.home, cg_platform=pf.payload.cg)
        (got,) = attribute(pf, cue, "paper", [v])
        (want,) = attribute(pf, alone, "paper", [v])
        assert got.channel_shares == want.channel_shares and got.channel == want.channel
        blamed += got.channel is not None
    assert blamed >= 2  # the platform moves at the end of the first segment


# --- many segments, all cued in one pass --------------------------------------------------------------------

#: Segment lengths across the stacking buckets of cueing.layout (powers of two and either side of them),
#: with segments too short to cue (1 and 2 samples) between them.
MANY_LENGTHS = (3, 1000, 4, 2, 5, 7, 8, 9, 1, 16, 17, 31, 33, 64, 65, 127, 200, 2, 256, 300, 511, 3, 700, 1025, 40)


def many_segments(lengths=MANY_LENGTHS, seed=5):
    """Strong random motion (tilt rate limited, cues clipped), yaw wrapping through +-pi, 1.5 s gaps."""
    from scipy import signal

    rng = np.random.default_rng(seed)
    n = int(np.sum(lengths))
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    seg_id = np.repeat(np.arange(len(lengths)), lengths)
    t = np.arange(n) / FS + 1.5 * seg_id
    lp = signal.butter(2, 1.0, fs=FS, output="sos")
    rpy = signal.sosfilt(lp, rng.normal(0, 1.0, (n, 3)), axis=0)
    rpy[:, 2] = np.angle(np.exp(1j * (1.3 * np.arange(n) / FS + rpy[:, 2])))  # wraps every ~5 s
    w = signal.sosfilt(lp, rng.normal(0, 3.0, (n, 3)), axis=0)
    f = np.array([0.0, 0.0, -G]) + signal.sosfilt(lp, rng.normal(0, 30.0, (n, 3)), axis=0)
    segs = tuple(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
    return FlightSeries(t, rpy, w, f, name="many", segments=segs)


@pytest.mark.parametrize(
    "preset, cfg",
    [(None, {}), ("attitude-replay", None), (None, {"reference": {"offset_body_m": [0.3, -0.1, 0.2]}})],
)
def test_many_segments_each_equal_their_washout_alone(preset, cfg):
    """Every segment of a flight with 24 gaps, cued in one pass, is that segment cued alone."""
    fl = many_segments()
    params = cueing.params_from_dict(cfg) if cfg else cueing.load_cueing(preset)
    joined = cueing.washout(fl, params, home=HOME, cg_platform=CG)
    assert joined.segments == fl.segments
    events = 0
    loop_steps = 0
    for a, b in fl.segments:
        if b - a < 3:
            assert np.array_equal(joined.demand.p_base[a:b], np.tile(HOME[:3], (b - a, 1)))
            assert not np.any(joined.tilt[a:b]) and not np.any(joined.rotation[a:b])
            continue
        # A segment of a few samples at t ~ 100 s measures its own rate only to ~1e-12 (the rounding of
        # its few steps), amplified in its accelerations; the flight's rate is the mean of all steps.
        # Compared at its own rate, a long segment agrees to 1e-10; a short one is compared at the flight's.
        own = 1e-10 if b - a >= 100 else None
        alone = assert_segment_equals_alone(joined, fl, params, a, b, own, home=HOME, cg_platform=CG)
        mine = [e for e in joined.events if fl.t_s[a] <= e.t_start <= fl.t_s[b - 1]]
        assert sorted(mine, key=repr) == sorted(alone.events, key=repr)
        assert all(e.t_end <= fl.t_s[b - 1] for e in mine)
        events += len(alone.events)
        loop_steps += alone.loop_steps
    assert len(joined.events) == events > 0
    assert joined.loop_steps == loop_steps
    if params.mode == "classical":
        assert loop_steps > 0  # the tilt-rate limiter acted, in several segments
    assert any("held at home" in w for w in joined.warnings)


def test_stacked_filtering_equals_one_call_per_segment():
    """cueing.filters.apply over a Layout: each segment as if filtered alone, steady or at rest, bit for bit."""
    from cueing import filters
    from cueing.layout import Layout

    lengths = (1, 2, 3, 500, 4, 63, 64, 65, 1000)
    n = sum(lengths)
    b = np.concatenate([[0], np.cumsum(lengths)])
    layout = Layout(tuple(zip(b[:-1].tolist(), b[1:].tolist())), n)
    x = np.random.default_rng(1).normal(0, 1, (n, 3))
    sos = filters.highpass3(0.3, 0.8, 0.1).integrated(1).sos(FS)
    for steady in (True, False):
        y = filters.apply(sos, x, steady=steady, layout=layout)
        for a, c in zip(b[:-1], b[1:]):
            assert np.array_equal(y[a:c], filters.apply(sos, x[a:c], steady=steady))
        y1 = filters.apply(sos, x[:, 1], steady=steady, layout=layout)
        assert np.array_equal(y1, y[:, 1])
    # the layout matters: without it the filter runs on across the gaps (the test can fail)
    assert not np.array_equal(filters.apply(sos, x, steady=True), y)


def test_segmented_gradient_and_unwrap_are_numpys_per_segment():
    from cueing.layout import Layout, gradient, unwrap

    lengths = (3, 4, 50, 3, 200)
    n = sum(lengths)
    b = np.concatenate([[0], np.cumsum(lengths)])
    layout = Layout(tuple(zip(b[:-1].tolist(), b[1:].tolist())), n)
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.normal(0, 1.0, (n, 3)), axis=0)
    for order in (1, 2):
        g = gradient(x, 0.02, layout, edge_order=order)
        for a, c in zip(b[:-1], b[1:]):
            assert np.array_equal(g[a:c], np.gradient(x[a:c], 0.02, axis=0, edge_order=order))
    u = unwrap(np.angle(np.exp(1j * x)), layout)
    for a, c in zip(b[:-1], b[1:]):
        assert np.array_equal(u[a:c], np.unwrap(np.angle(np.exp(1j * x[a:c])), axis=0))
    assert not np.array_equal(u, np.unwrap(np.angle(np.exp(1j * x)), axis=0))


def test_a_flight_with_gaps_in_blocks_gives_the_report_of_one_block(monkeypatch):
    """The moving two-segment flight (1000 samples each side of a gap) audited in cue
    blocks of 300: each segment is cut into pieces that carry the washout's state, and
    the report (violations, none across the gap; attribution; events; suggested scale)
    is the one-block report to round-off."""
    import auditor.audit.evaluator as evaluator
    from tests.test_audit_memory import _close

    fl = moving_flight()
    one = check(fl, series=False)
    monkeypatch.setattr(evaluator, "BLOCK", 300)
    monkeypatch.setattr(evaluator, "KEEP_CHANNELS", 0)
    blocked = check(fl, series=False)
    assert one.verdict == "fail" and one.violations and one.events
    _close(blocked.to_dict(), one.to_dict())
