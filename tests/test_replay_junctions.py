"""Replay's junctions (issue 26, item 7): every stop and both ramps continue the frames as sent.

All in-process, no sockets and no real time: the planning functions are what a replay sends. The
flight is the first 8 s of the sample (tests/_hostile.py) at its suggested scale, 60 Hz.

What a platform sees of the frames is their one-sided differences: it receives a set-point every
period, so frame i's velocity is ``v_i = (p_i - p_{i-1}) * rate`` and the one-frame velocity change
at frame i is ``v_{i+1} - v_i``. Those are computed here with ``np.diff`` from the poses alone,
independently of the plan's own checks.
"""

import random

import _hostile as H
import numpy as np
import pytest

import auditor
from auditor.core.demand import PlatformDemand
from auditor.platform import inverse_dynamics, load_platform
from auditor.replay.plan import (
    FLIGHT,
    RAMP_IN,
    RAMP_MARGIN,
    RAMP_OUT,
    brake,
    frame_state,
    plan_frames,
    sent_demand,
    stop_after,
)
from cueing import load_cueing

PLATFORM = load_platform()
HOME = np.asarray(PLATFORM.home, dtype=float)
RATE = 60.0


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    c = H.tlog_corpus(8.0)
    path = tmp_path_factory.mktemp("junctions") / "short.tlog"
    path.write_bytes(c.prefix + b"".join(c.records))
    params = load_cueing(None)
    scale = min(auditor.check(path, PLATFORM, params, scale=1.0, suggest=True).suggested_scale.overall, 1.0)
    return plan_frames(auditor.check(path, PLATFORM, params, scale=scale, suggest=False), PLATFORM, RATE)


def _velocity(pose):
    """v_i = (p_i - p_{i-1}) * rate, for i = 1..n-1 (row i - 1)."""
    return np.diff(pose, axis=0) * RATE


def _steps(pose):
    """|v_{i+1} - v_i| per axis: row j is the change at frame j + 1."""
    return np.abs(np.diff(_velocity(pose), axis=0))


def _worst(pose):
    """The worst utilisation of any limit over ``pose``, derivatives from np.diff (at rest before
    the first frame), through the model and the audit's own limits."""
    from auditor.audit import limits as lim

    v = np.vstack([np.zeros(6), _velocity(pose)])
    a = np.vstack([np.zeros(6), np.diff(v, axis=0) * RATE])
    t = np.arange(len(pose)) / RATE
    loads = inverse_dynamics(PLATFORM, PlatformDemand(t, pose[:, :3], pose[:, 3:], v[:, :3], v[:, 3:], a[:, :3],
                                                      a[:, 3:]))  # fmt: skip
    u = lim.utilisations(lim.checked_values(PLATFORM, loads), lim.limit_values(PLATFORM))
    return max(float(np.max(x)) for x in u.values())


def test_sent_demand_takes_one_sided_differences_so_a_one_frame_step_shows_whole():
    """A pose that steps by h at frame k: the platform sees v_k = h * rate and accelerations
    +h * rate^2 at k and -h * rate^2 at k + 1 (closed form); np.gradient's central differences would
    show h * rate / 2, half the step. Frame 0 is taken at rest."""
    h, k, n = 1e-3, 5, 12
    pose = np.tile(HOME, (n, 1))
    pose[k:, 1] += h
    d = sent_demand(np.arange(n) / RATE, pose)
    assert d.v_base[k, 1] == pytest.approx(h * RATE) and np.count_nonzero(d.v_base[:, 1]) == 1
    assert d.a_base[k, 1] == pytest.approx(h * RATE**2) and d.a_base[k + 1, 1] == pytest.approx(-h * RATE**2)
    assert np.max(np.gradient(pose[:, 1], 1 / RATE)) == pytest.approx(h * RATE / 2)
    assert np.all(d.v_base[0] == 0) and np.all(d.a_base[0] == 0)


def test_frame_state_is_the_parabola_through_the_last_three_frames():
    """Frames of p(t) = c0 + c1 t + c2 t^2 (exact for a parabola): at the last frame t_n, the
    velocity c1 + 2 c2 t_n and the acceleration 2 c2."""
    rng = np.random.default_rng(3)
    c0, c1, c2 = rng.normal(size=(3, 6))
    t = np.arange(10) / RATE
    p = c0 + c1 * t[:, None] + c2 * t[:, None] ** 2
    p_n, v, a = frame_state(p, RATE)
    assert np.allclose(p_n, p[-1]) and np.allclose(v, c1 + 2 * c2 * t[-1], atol=1e-9)
    assert np.allclose(a, 2 * c2, atol=1e-7)
    _, v1, a1 = frame_state(p[:1], RATE)  # one frame: at rest before it
    assert np.all(v1 == 0) and np.all(a1 == 0)


def test_the_brake_is_the_quartic_from_the_state_to_rest():
    """An independent solve: p(t) = p0 + v0 t + a0 t^2/2 + c3 t^3 + c4 t^4 with p'(T) = p''(T) = 0
    (two linear equations in c3, c4, solved by np.linalg.solve). The brake's frames are that
    polynomial at dt..T; it comes to rest at p0 + v0 T / 2 + a0 T^2 / 12."""
    rng = np.random.default_rng(11)
    p0, v0, a0 = HOME + rng.normal(size=6) * 0.01, rng.normal(size=6) * 0.2, rng.normal(size=6)
    T = 0.75
    frames = brake(p0, v0, a0, T, RATE)
    assert frames.shape == (round(T * RATE), 6)
    m = np.array([[3 * T**2, 4 * T**3], [6 * T, 12 * T**2]])
    c3, c4 = np.linalg.solve(m, np.vstack([-(v0 + a0 * T), -a0]))
    t = (np.arange(1, frames.shape[0] + 1) / RATE)[:, None]
    want = p0 + v0 * t + a0 * t**2 / 2 + c3 * t**3 + c4 * t**4
    assert np.allclose(frames, want, atol=1e-12)
    assert np.allclose(frames[-1], p0 + v0 * T / 2 + a0 * T**2 / 12, atol=1e-12)


def test_the_plans_junctions_continue_the_flight(frames):
    """Ramp in to flight and flight to ramp out: the one-frame velocity change at each junction is
    no larger, per axis, than the largest between consecutive frames of the flight; the whole plan
    starts and ends at home at rest and is within every limit as sent."""
    fl = np.flatnonzero(frames.phase == FLIGHT)
    largest = _steps(frames.pose[fl]).max(axis=0)
    steps = _steps(frames.pose)
    for i in (fl[0], fl[-1]):  # the junction frame and its neighbours: changes at frames i - 1 .. i + 1
        assert np.all(steps[i - 2 : i + 1] <= largest + 1e-12), (i, steps[i - 2 : i + 1] / largest)
    assert np.array_equal(frames.pose[0], HOME) and np.array_equal(frames.pose[-1], HOME)
    assert np.allclose(_velocity(frames.pose[-2:]), 0, atol=1e-4)  # min-jerk: ~10 d (dt / T)^3 / dt
    assert np.all(frames.phase[: fl[0]] == RAMP_IN) and np.all(frames.phase[fl[-1] + 1 :] == RAMP_OUT)
    assert _worst(frames.pose) <= 1.0
    assert np.allclose(frames.max_step, largest, rtol=1e-12, atol=0)


def test_a_stop_after_any_frame_continues_the_motion_and_stays_within_every_limit(frames):
    """A seeded sample of moments: mid ramp-in, around the fastest manoeuvre (the frames of the
    largest velocity and of the largest velocity change), anywhere in the flight, and in the ramp
    out. Each stop (what replay sends after that frame) begins with a one-frame velocity change
    no larger, per axis, than the flight's largest between consecutive frames; every frame of the
    replay so stopped is within every limit (as sent), using none more than the frames sent before
    it did or than the ramps' margin; and it ends at home, at rest."""
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    fl = np.flatnonzero(frames.phase == FLIGHT)
    ramp_in = np.flatnonzero(frames.phase == RAMP_IN)
    ramp_out = np.flatnonzero(frames.phase == RAMP_OUT)
    largest = _steps(frames.pose[fl]).max(axis=0)
    v = np.abs(_velocity(frames.pose[fl]))
    fastest = fl[1] + int(np.argmax(np.max(v / np.maximum(v.max(axis=0), 1e-300), axis=1)))
    sharpest = fl[1] + int(np.argmax(np.max(_steps(frames.pose[fl]) / np.maximum(largest, 1e-300), axis=1)))
    moments = {fastest, fastest + 1, sharpest, sharpest + 1, ramp_in[len(ramp_in) // 2], fl[0], fl[-1], 2}
    moments |= {rng.choice(ramp_in[2:]) for _ in range(6)} | {rng.choice(fl) for _ in range(14)}
    moments |= {rng.choice(ramp_out[:-1]) for _ in range(6)}
    for last in sorted(moments):
        stop = stop_after(PLATFORM, frames, last)
        seq = np.concatenate([frames.pose[: last + 1], stop.pose])
        junction = _steps(seq)[last - 1 : last + 1]  # the changes at the last frame sent and the first of the stop
        assert np.all(junction <= largest + 1e-12), (seed, last, junction / np.maximum(largest, 1e-300))
        assert stop.within_steps and stop.worst <= 1.0, (seed, last)
        # within every limit, and using none more than the frames before it did (or the ramps' 80 %)
        assert _worst(seq) <= max(RAMP_MARGIN, _worst(frames.pose[: last + 1])) + 1e-9 <= 1.0, (seed, last)
        assert np.array_equal(seq[-1], HOME) and np.allclose(_velocity(seq[-2:]), 0, atol=1e-4), (seed, last)
    assert len(stop_after(PLATFORM, frames, -1)) == 0  # nothing sent: nothing to stop
