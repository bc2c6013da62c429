"""A long flight cued in blocks equals the flight cued whole.

Reference: :func:`cueing.washout` of the whole flight. Blocked, the filters
carry their section states (the same recursion, so bit for bit), the
attitude replay its unwrapping correction (numpy's arithmetic, bit for bit),
and the tilt limiter its state (its clamped loop restarts from the carried
state where the whole run would hand over to the linear response
``x_lin + M^j e0``; the two are the same recursion in a different order, so
equal to round-off). Events cut by a block's end are joined.
"""

import dataclasses

import numpy as np
import pytest

from auditor.core.series import FlightSeries
from cueing import load_cueing, washout
from cueing.blocks import CueBlocks, plan_blocks
from cueing.carry import Carry
from cueing.layout import unwrap, unwrap_carried
from cueing.tilt import limited_lowpass2

G = 9.80665
HOME = (0.0, 0.0, -0.45, 0.0, 0.0, 0.0)
CG = (0.0, 0.0, -0.05)
DEMAND = ("p_base", "rpy", "v_base", "rpy_rate", "a_base", "rpy_acc")
CHANNELS = ("translation", "tilt", "rotation")


def rough_flight(seed: int, n: int, gaps: bool) -> FlightSeries:
    """Hard manoeuvres (the tilt rate limiter and every soft limiter act),
    yaw wrapping through +-pi, and optionally gaps with a too-short segment."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    rpy = np.stack([0.6 * np.sin(t / 7), 0.5 * np.sin(t / 5), np.cumsum(rng.normal(size=n)) * 0.02], axis=1)
    rpy[:, 2] = (rpy[:, 2] + np.pi) % (2 * np.pi) - np.pi
    w = 0.3 * np.gradient(rpy, 0.02, axis=0) + 0.1 * rng.normal(size=(n, 3))
    f = np.array([0.0, 0.0, -G]) + np.stack([6 * np.sin(t / 3), 5 * np.cos(t / 2.3), rng.normal(size=n)], axis=1)
    segments: tuple = ()
    if gaps:
        a, b, c = n // 3, n // 3 + 2, n // 3 + 40  # a segment of 2 samples: held at home, with a warning
        t[a:] += 5.0
        t[b:] += 7.0
        t[c:] += 9.0
        segments = ((0, a), (a, b), (b, c), (c, n))
    return FlightSeries(t, rpy, w, f, segments=segments)


def blocked(flight, params, block):
    cb = CueBlocks(flight, params, home=HOME, cg_platform=CG, block=block)
    parts = list(cb)
    return cb, parts


@pytest.mark.parametrize("mode", ["classical", "attitude_replay"])
@pytest.mark.parametrize("gaps", [False, True])
@pytest.mark.parametrize("n, block", [(20000, 4096), (20000, 1000), (1500, 4)])
def test_blocks_equal_the_whole_flight(mode, gaps, n, block):
    flight = rough_flight(5, n, gaps)
    params = dataclasses.replace(load_cueing(), mode=mode)
    whole = washout(flight, params, home=HOME, cg_platform=CG)
    cb, parts = blocked(flight, params, block)
    assert len(parts) > 1
    assert [sl.start for sl, _ in parts] == [b.start for b in cb.plan]
    assert np.concatenate([np.arange(len(flight))[sl] for sl, _ in parts]).tolist() == list(range(len(flight)))
    for name in DEMAND:
        got = np.concatenate([getattr(r.demand, name) for _, r in parts])
        want = getattr(whole.demand, name)
        scale = max(1.0, float(np.max(np.abs(want))))
        if mode == "attitude_replay":
            np.testing.assert_array_equal(got, want, err_msg=name)  # no tilt limiter: bit for bit
        else:
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale, err_msg=name)
    for name in CHANNELS:
        got = np.concatenate([getattr(r, name) for _, r in parts])
        np.testing.assert_allclose(got, getattr(whole, name), rtol=0, atol=1e-12, err_msg=name)
    assert len(whole.events) > 20  # the limiters acted...
    assert sum(len(r.events) for _, r in parts) > len(cb.events)  # ...and some events ran across blocks
    assert [(e.kind, e.channel, e.t_start, e.t_end) for e in cb.events] == [
        (e.kind, e.channel, e.t_start, e.t_end) for e in whole.events
    ]
    np.testing.assert_allclose([e.peak for e in cb.events], [e.peak for e in whole.events], rtol=1e-12)
    assert cb.warnings == whole.warnings
    if mode == "classical":
        assert cb.loop_steps >= whole.loop_steps > 0


def test_one_block_is_the_whole_washout():
    flight = rough_flight(1, 3000, True)
    params = load_cueing()
    whole = washout(flight, params, home=HOME, cg_platform=CG)
    cb, parts = blocked(flight, params, 1 << 16)
    ((sl, res),) = parts
    assert sl == slice(0, 3000)
    for name in DEMAND:
        np.testing.assert_array_equal(getattr(res.demand, name), getattr(whole.demand, name))
    assert cb.events == whole.events


def test_plan_cuts_long_segments_and_groups_short_ones():
    segs = ((0, 10), (10, 15), (15, 40), (40, 41), (41, 100))
    plan = plan_blocks(segs, 100, 20)
    assert [(b.start, b.stop) for b in plan] == [(0, 15), (15, 28), (28, 40), (40, 41), (41, 61), (61, 80), (80, 100)]
    assert [b.segment for b in plan] == [None, (15, 40), (15, 40), None, (41, 100), (41, 100), (41, 100)]
    assert [b.piece for b in plan] == [-1, 0, 1, -1, 0, 1, 2]
    assert [(b.start, b.stop) for b in plan_blocks((), 100, 100)] == [(0, 100)]
    with pytest.raises(ValueError):
        plan_blocks((), 100, 3)


@pytest.mark.parametrize("piece", [1, 2, 3, 97])
def test_tilt_limiter_carried_equals_whole(piece):
    rng = np.random.default_rng(3)
    u = np.clip(np.cumsum(rng.normal(size=3000)) * 0.01, -0.3, 0.3)
    args = (50.0, 0.5, 1.0, np.radians(3.0), np.radians(10.0))
    whole = limited_lowpass2(u, *args)
    assert whole.rate_active.mean() > 0.03
    carry = Carry()
    parts = [limited_lowpass2(u[a : a + piece], *args, carry=carry) for a in range(0, u.size, piece)]
    for name in ("angle", "rate", "acc", "rate_demanded"):
        got = np.concatenate([getattr(p, name) for p in parts])
        np.testing.assert_allclose(got, getattr(whole, name), rtol=0, atol=1e-13, err_msg=name)
    for name in ("rate_active", "angle_active"):
        got = np.concatenate([getattr(p, name) for p in parts])
        np.testing.assert_array_equal(got, getattr(whole, name))


def test_unwrap_carried_is_numpy_bit_for_bit():
    rng = np.random.default_rng(0)
    p = (np.cumsum(rng.normal(size=(500, 3)), axis=0) + np.pi) % (2 * np.pi) - np.pi
    want = unwrap(p)
    carry, got = Carry(), []
    edges = [0, 3, 100, 101, 350, 500]
    for a, b in zip(edges[:-1], edges[1:]):
        carry.before, carry.after = min(2, a), min(2, 500 - b)
        ext = p[a - carry.before : b + carry.after]
        got.append(unwrap_carried(ext, carry)[carry.kept(len(ext))])
    np.testing.assert_array_equal(np.concatenate(got), want)


@pytest.mark.parametrize("mode", ["classical", "attitude_replay"])
@pytest.mark.parametrize("gaps", [False, True])
@pytest.mark.parametrize("block", [1000, 1 << 16])
def test_rows_are_the_blocks_at_those_rows_and_nothing_after_them_is_cued(mode, gaps, block):
    """``CueBlocks(rows=)`` (the scale search's trials, issue 28) gives each block's cue at its rows among
    those asked for, bit for bit the full cue's rows there (the same filters run; only the demand is made
    at fewer samples), through pieces of long segments, whole segments, gaps and a segment too short to
    cue; blocks after the last row are not cued (the cue is causal)."""
    flight = rough_flight(7, 6000, gaps)
    params = dataclasses.replace(load_cueing(), mode=mode)
    rng = np.random.default_rng(3)
    rows = np.sort(rng.choice(4000, 300, replace=False))  # none in the last 2000 samples
    full = list(CueBlocks(flight, params, home=HOME, cg_platform=CG, block=block))
    cb = CueBlocks(flight, params, home=HOME, cg_platform=CG, block=block, rows=rows)
    sub = list(cb)
    assert len(sub) <= len(full)
    if block == 1000:
        assert len(sub) < len(full) and cb.cued < len(flight)
    for (sl, whole), (sl2, part) in zip(full, sub):
        assert sl == sl2
        mine = rows[(rows >= sl.start) & (rows < sl.stop)] - sl.start
        assert len(part.demand) == mine.size
        for name in DEMAND:
            np.testing.assert_array_equal(getattr(part.demand, name), getattr(whole.demand, name)[mine], err_msg=name)
        for name in CHANNELS:
            np.testing.assert_array_equal(getattr(part, name), getattr(whole, name)[mine], err_msg=name)
    assert sum(len(part.demand) for _, part in sub) == rows.size
