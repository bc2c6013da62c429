"""Limits, violation intervals and attribution on constructed motions."""

import numpy as np
import pytest
from scipy.optimize import brentq

from auditor.audit import limits as lim
from auditor.audit.attribution import attribute
from auditor.platform import PlatformDemand, inverse_dynamics, load_platform


@pytest.fixture(scope="module")
def platform():
    return load_platform()


def _pairs(runs):
    """(first, last) index arrays as a list of pairs."""
    return list(zip(runs[0].tolist(), runs[1].tolist()))


def _heave(platform, t, amp, omega):
    z = platform.home[2] + amp * np.sin(omega * t)
    zeros = np.zeros_like(t)
    p = np.stack([zeros, zeros, z], 1)
    v = np.stack([zeros, zeros, amp * omega * np.cos(omega * t)], 1)
    a = np.stack([zeros, zeros, -amp * omega**2 * np.sin(omega * t)], 1)
    z3 = np.zeros((t.size, 3))
    return PlatformDemand(t, p, z3, v, z3, a, z3)


def test_heave_speed_violation_times_match_the_closed_form(platform):
    """Pure heave z = -h0 + A sin(wt): every leg has L^2 = d^2 + z^2 (d the
    horizontal span), so dL/dt = z dz/dt / L. The speed limit is exceeded
    where |z z'| / L > v_max; the first crossing is a root of that."""
    fs, A, w = 200.0, 0.05, 0.6
    t = np.arange(0, 2 * np.pi / w, 1 / fs)
    loads = inverse_dynamics(platform, _heave(platform, t, A, w))
    values = lim.checked_values(platform, loads)
    limits = lim.limit_values(platform)
    found = lim.violation_intervals(t, values, limits)
    speed = [v for v in found if v.limit == "speed"]
    assert {v.leg for v in speed} == {1, 2, 3, 4, 5, 6}
    d2 = loads.kinematics.length[0, 0] ** 2 - platform.home[2] ** 2

    def excess(tt):
        z = platform.home[2] + A * np.sin(w * tt)
        return abs(z * A * w * np.cos(w * tt)) / np.sqrt(d2 + z * z) - platform.actuator.max_speed

    t_cross = brentq(excess, 0.0, np.pi / (2 * w))  # speed falls below the limit
    first = min(speed, key=lambda v: v.t_start)
    assert first.t_start == pytest.approx(0.0)
    assert first.t_end == pytest.approx(t_cross, abs=1 / fs)
    inside = (t >= first.t_start) & (t <= first.t_end)
    assert first.peak == np.abs(loads.kinematics.speed[inside, first.leg - 1]).max()
    s = lim.summaries(t, values, limits)["speed"]
    assert s.utilisation == pytest.approx(s.worst / platform.actuator.max_speed)
    assert s.utilisation > 1 and lim.summaries(t, values, limits)["stroke"].utilisation < 1


def test_runs_merge_short_gaps_only():
    t = np.arange(20) * 0.02
    mask = np.zeros(20, bool)
    mask[[2, 3, 5, 6, 15]] = True  # gap of one sample (0.04 s) merges; 0.18 s does not
    assert _pairs(lim._runs(mask, t, 0.1)) == [(2, 6), (15, 15)]
    assert _pairs(lim._runs(np.zeros(20, bool), t, 0.1)) == []


def test_singular_forces_count_as_unbounded(platform):
    from auditor.platform.config import symmetric_joints

    b, p = symmetric_joints(0.25, [0, 120, 240], 110, 0.2, [60, 180, 300], 10)
    radial = platform.replace_unchecked(base_joints=b, platform_joints=p)  # singular: no file may describe it
    loads = inverse_dynamics(radial, PlatformDemand.static([0.0, 0.02], platform.home[:3], [0, 0, 0]))
    values = lim.checked_values(radial, loads)
    assert np.all(np.isinf(values["force"]))
    s = lim.summaries(np.array([0.0, 0.02]), values, lim.limit_values(platform))
    assert s["force"].to_dict()["worst"] is None  # JSON has no infinity


def test_attribution_blames_the_channel_that_moves(platform):
    """A demand built only from the rotation channel is blamed on rotation."""

    class Cue:
        pass

    fs = 50.0
    t = np.arange(0, 10, 1 / fs)
    rot = np.zeros((t.size, 3))
    rot[:, 0] = 0.2 * np.sin(2.0 * t)
    cue = Cue()
    cue.translation = np.zeros_like(rot)
    cue.tilt = np.zeros_like(rot)
    cue.rotation = rot
    from auditor.core.frames import matrices_from_rpy
    from auditor.platform import demand_about_point

    c = platform.payload.cg
    c_home = platform.home[:3] + c
    rate = np.zeros_like(rot)
    rate[:, 0] = 0.4 * np.cos(2.0 * t)
    acc = np.zeros_like(rot)
    acc[:, 0] = -0.8 * np.sin(2.0 * t)
    z = np.zeros_like(rot)
    point = PlatformDemand(t, np.tile(c_home, (t.size, 1)), rot, z, rate, z, acc)
    cue.demand = demand_about_point(point, c)
    loads = inverse_dynamics(platform, cue.demand)
    values = lim.checked_values(platform, loads)
    found = lim.violation_intervals(t, values, lim.limit_values(platform))
    assert found
    blamed = attribute(platform, cue, "paper", found)
    assert all(v.channel == "rotation" and v.channel_shares["rotation"] == 1.0 for v in blamed)
    assert matrices_from_rpy(rot).shape == (t.size, 3, 3)


def test_gap_of_exactly_the_merge_gap_merges_whatever_the_rounding():
    """0.1 s between runs at 50 Hz is 71.12 - 71.02 in float, which rounds
    either side of 0.1 depending on the time offset: it must merge both ways."""
    for t0 in (0.0, 31.004, 1.7e3):
        t = t0 + np.arange(100) / 50.0
        mask = np.zeros(100, bool)
        mask[[10, 11, 16, 17]] = True  # samples 11 and 16 are 5 samples = 0.1 s apart
        assert _pairs(lim._runs(mask, t, 0.1)) == [(10, 17)]
        mask[16] = False  # 0.12 s apart: separate
        assert _pairs(lim._runs(mask, t, 0.1)) == [(10, 11), (17, 17)]


def test_run_peaks_equal_a_loop_over_the_runs():
    """Violation peaks are found for all runs at once (reduceat); they equal
    the first argmax of each run taken one by one, ties and run ends included."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        a = rng.integers(0, 4, size=rng.integers(1, 60)).astype(float)  # many ties
        mask = rng.random(a.shape[0]) < 0.5
        first, last = lim._runs(mask, np.arange(a.shape[0]) * 0.02, 0.05)
        if first.shape[0] == 0:
            continue
        loop = [i0 + int(np.argmax(a[i0 : i1 + 1])) for i0, i1 in zip(first, last)]
        assert lim._run_argmax(a, first, last).tolist() == loop


@pytest.mark.parametrize("seed", range(6))
def test_findings_block_by_block_equal_the_whole_flight(seed):
    """Violations and worst cases gathered block by block (as a long flight's
    model runs) equal those of the whole flight's values, exactly: the same
    intervals, peaks and peak samples, ties (first largest) included, with runs
    cut by a block's end, runs a merge gap apart across one, and gaps in the data."""
    rng = np.random.default_rng(seed)
    n = 3000
    dt = 0.02 if seed % 2 else 0.2  # at 5 Hz two touching runs are further apart than the merge gap
    t = np.arange(n) * dt
    segments = ((0, 1000), (1000, 1001), (1001, n)) if seed % 3 == 0 else None
    if segments:
        t[1000:] += 30.0
    limits = lim.limit_values(load_platform())
    values = {
        "stroke": rng.integers(0, 40, size=(n, 6)) * 0.01,  # many ties, runs of every length
        "speed": np.where(rng.random((n, 6)) < 0.3, 0.5, 0.0),
        "singularity": rng.integers(1, 30, size=n).astype(float) * 10.0,
    }
    whole = lim.violation_intervals(t, values, limits, segments=segments)
    assert len(whole) > 50
    found = lim.Findings(t, limits, segments=segments)
    cuts = np.unique(np.r_[0, rng.integers(1, n, size=40), 999, 1000, 1001, n])
    for a, b in zip(cuts[:-1], cuts[1:]):
        found.add(int(a), {k: v[a:b] for k, v in values.items()})
    assert found.violations() == whole
    assert found.summaries() == lim.summaries(t, values, limits)


def test_attribution_with_the_compiled_model_blames_as_numpy_does(platform):
    """A long flight's audit attributes its violations with the model's compiled kernels (the
    kernels it audited with); they give numpy's numbers to 1e-12, so every violation of a failing
    flight (the sample's first minute at full cue: legs' stroke, speed and force) has the same
    channel and the same shares, rounded to 4 digits, either way."""
    from pathlib import Path

    from auditor.logs import read_flight
    from cueing import load_cueing, washout
    from cueing.segments import segment_of

    flight = segment_of(read_flight(Path(__file__).resolve().parents[1] / "samples" / "flight.tlog"), 0, 3000)
    cue = washout(flight, load_cueing(), home=platform.home, cg_platform=platform.payload.cg)
    loads = inverse_dynamics(platform, cue.demand)
    found = lim.violation_intervals(np.asarray(cue.demand.t_s), lim.checked_values(platform, loads),
                                    lim.limit_values(platform))  # fmt: skip
    assert len(found) > 20 and len({v.limit for v in found}) >= 2
    plain = attribute(platform, cue, "paper", found)
    fast = attribute(platform, cue, "paper", found, compiled=True)
    assert [v.channel for v in fast] == [v.channel for v in plain]
    assert sum(v.channel is not None for v in plain) >= len(plain) // 2  # most are blamed on a channel
    for a, b in zip(fast, plain):
        assert a.channel_shares.keys() == b.channel_shares.keys()
        assert all(abs(a.channel_shares[k] - b.channel_shares[k]) <= 1e-4 for k in a.channel_shares)
