"""The tilt low-pass with rate and angle clamps (the one sequential loop)."""

import numpy as np
import pytest
from scipy import signal

from cueing import _fast, filters
from cueing.tilt import limited_lowpass2, stretch_reference, trapezoid_matrices

FS = 50.0


def reference_loop(u, fs, f_hz, zeta, r, amax):
    """Plain per-sample loop of the same clamped trapezoid step, from rest."""
    w = 2 * np.pi * f_hz
    M, N = trapezoid_matrices(fs, w, zeta)
    h = 1 / fs
    x = np.zeros(2)
    u_prev = 0.0
    out = np.empty((len(u), 2))
    for k, uk in enumerate(u):
        xn = M @ x + N * (u_prev + uk)
        if abs(xn[1]) > r:
            xn[1] = np.sign(xn[1]) * r
            xn[0] = x[0] + h / 2 * (x[1] + xn[1])
        if abs(xn[0]) > amax:
            xn = np.array([np.sign(xn[0]) * amax, 0.0])
        out[k] = xn
        x, u_prev = xn, uk
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hybrid_equals_plain_loop(seed):
    """Vectorised stretches + loop give the plain loop's answer (1e-12 rad)."""
    rng = np.random.default_rng(seed)
    lp = signal.butter(2, 0.7, fs=FS, output="sos")
    u = signal.sosfilt(lp, rng.normal(0, 0.4, 3000))
    r, amax = np.radians(3.0), np.radians(12.0)
    got = limited_lowpass2(u, FS, 0.8, 0.9, r, amax)
    ref = reference_loop(u, FS, 0.8, 0.9, r, amax)
    np.testing.assert_allclose(got.angle, ref[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.rate, ref[:, 1], rtol=0, atol=1e-12)
    assert 0 < got.loop_steps < len(u)
    assert np.max(np.abs(got.rate)) <= r * (1 + 1e-15)


def test_unlimited_equals_sosfilt_and_is_trapezoid_consistent():
    rng = np.random.default_rng(5)
    u = rng.normal(size=1000)
    got = limited_lowpass2(u, FS, 0.8, 1.0, np.inf, np.inf)
    sos = filters.lowpass2(0.8, 1.0).sos(FS)
    np.testing.assert_allclose(got.angle, signal.sosfilt(sos, u), atol=1e-13)
    assert got.loop_steps == 0
    h = 1 / FS
    # the first step starts from rest: x[-1] = 0, x'[-1] = 0, x''[-1] = 0
    x = np.r_[0.0, got.angle]
    v = np.r_[0.0, got.rate]
    a = np.r_[0.0, got.acc]
    np.testing.assert_allclose(np.diff(x), h / 2 * (v[1:] + v[:-1]), atol=1e-13)
    np.testing.assert_allclose(np.diff(v)[1:], (h / 2 * (a[1:] + a[:-1]))[1:], atol=1e-12)


def test_step_settles_at_command_with_rate_at_limit():
    """Step of 0.1 rad: settles at 0.1 (unit DC gain), rate pinned at 3 deg/s
    while the clamp acts, acceleration zero there."""
    u = np.full(2000, 0.1)
    r = np.radians(3.0)
    got = limited_lowpass2(u, FS, 0.8, 1.0, r, np.radians(10))
    assert got.angle[-1] == pytest.approx(0.1, abs=1e-12)
    assert np.all(np.abs(got.rate) <= r)
    np.testing.assert_allclose(got.rate[got.rate_active], r)
    np.testing.assert_allclose(got.acc[got.rate_active], 0.0)
    # ramp at the limit: ~0.1 / r = 1.9 s of clamping
    assert got.rate_active.sum() / FS == pytest.approx(0.1 / r, rel=0.25)


@pytest.mark.parametrize("angle_deg", [12.0, 4.0])
def test_segments_restart_from_rest_in_one_pass(angle_deg):
    """With a layout, each segment is the limited low-pass of that segment alone, bit for bit,
    whether the loop is busy at its end or has handed back to numpy."""
    from cueing.layout import Layout

    rng = np.random.default_rng(7)
    lengths = (3, 700, 4, 17, 64, 65, 1500, 5, 300)
    n = sum(lengths)
    b = np.concatenate([[0], np.cumsum(lengths)])
    layout = Layout(tuple(zip(b[:-1].tolist(), b[1:].tolist())), n)
    lp = signal.butter(2, 0.7, fs=FS, output="sos")
    u = signal.sosfilt(lp, rng.normal(0, 0.5, n)) + 0.1  # an offset: every segment tilts into it at the rate limit
    r, amax = np.radians(3.0), np.radians(angle_deg)
    got = limited_lowpass2(u, FS, 0.8, 0.9, r, amax, layout=layout)
    steps = 0
    for a, c in zip(b[:-1], b[1:]):
        alone = limited_lowpass2(u[a:c], FS, 0.8, 0.9, r, amax)
        for name in ("angle", "rate", "acc", "rate_demanded", "rate_active", "angle_active"):
            assert np.array_equal(getattr(got, name)[a:c], getattr(alone, name)), (name, a, c)
        steps += alone.loop_steps
        assert got.angle[a] == alone.angle[0] and abs(got.rate[a]) <= r
    assert got.loop_steps == steps > 0
    # without the layout the filter runs on across the segment edges (the test can fail)
    assert not np.array_equal(limited_lowpass2(u, FS, 0.8, 0.9, r, amax).angle, got.angle)


@pytest.mark.parametrize(
    "seed, start, last, r_deg, a_deg, quiet",
    [
        (0, 0, 2999, 3.0, 12.0, 16),  # a whole flight
        (1, 100, 2999, 1.0, 4.0, 16),  # mostly clamped
        (2, 5, 5, 3.0, 12.0, 16),  # nothing to do: start is last
        (3, 0, 1, 0.1, 0.5, 16),  # one step
        (4, 10, 2999, np.inf, np.inf, 16),  # no limits: stops after quiet calm steps
        (5, 10, 2999, 1e-300, 1e-300, 1),  # tiny limits, quiet 1
        (6, 2990, 2999, 2.0, 2.0, 50),  # stops at last, mid-clamp (a chunk boundary)
    ],
)
def test_compiled_stretch_equals_python_bit_for_bit(seed, start, last, r_deg, a_deg, quiet):
    rng = np.random.default_rng(seed)
    u = rng.normal(0, 0.5, 3000)
    x, xd = rng.normal(0, 0.2, 3000), rng.normal(0, 0.1, 3000)
    r, amax = np.radians(r_deg), np.radians(a_deg)
    M, N = trapezoid_matrices(FS, 2 * np.pi * 0.8, 0.9)
    x0, xd0 = x.copy(), xd.copy()
    want = [x.copy(), xd.copy(), np.zeros(3000, dtype=bool), np.zeros(3000, dtype=bool)]
    m_ref = stretch_reference(u, *want, start, last, M, N, 1 / FS, r, amax, quiet)
    ra, aa = np.zeros(3000, dtype=bool), np.zeros(3000, dtype=bool)
    m = _fast.tilt_stretch(u, x, xd, ra, aa, start, last, M, N, 1 / FS, r, amax, quiet)
    assert m == m_ref and (m > 0) == (last > start)
    for got, ref in zip((x, xd, ra, aa), want):
        assert np.array_equal(got, ref)
    # nothing outside the stretch is written
    assert np.array_equal(x[: start + 1], x0[: start + 1]) and np.array_equal(x[start + 1 + m :], x0[start + 1 + m :])
    assert np.array_equal(xd[start + 1 + m :], xd0[start + 1 + m :]) and not ra[start + 1 + m :].any()


@pytest.mark.parametrize("length", [0, 1, 2, 7, 2500])
@pytest.mark.parametrize("f_hz, zeta", [(0.8, 0.9), (0.05, 1.0), (5.0, 0.3), (20.0, 2.0)])
def test_compiled_recurrence_equals_lfilter_bit_for_bit(length, f_hz, zeta):
    M, _ = trapezoid_matrices(FS, 2 * np.pi * f_hz, zeta)
    a1, a2 = -np.trace(M), np.linalg.det(M)
    a = np.array([1.0, a1, a2])
    for y0, y1 in ((1.0, 0.0), (0.0, 1.0), (0.3, -1e-9), (0.0, 0.0)):
        zi = signal.lfiltic([1.0], a, y=[y1, y0])
        ref = signal.lfilter([1.0], a, np.zeros(length), zi=zi)[0]
        got = _fast.recurrence2(y0, y1, a1, a2, length)
        assert got.shape == (length,)
        assert np.array_equal(got, ref)


def _fields(res):
    return [res.angle, res.rate, res.acc, res.rate_demanded, res.rate_active, res.angle_active, res.loop_steps]


@pytest.mark.parametrize(
    "seed, lengths, f_hz, zeta, r_deg, a_deg",
    [
        (0, (3000,), 0.8, 0.9, 3.0, 12.0),
        (1, (3000,), 0.8, 0.9, 0.5, 3.0),  # clamped nearly everywhere
        (2, (3, 700, 4, 17, 64, 65, 1500, 5, 300), 0.8, 0.9, 3.0, 4.0),  # segment edges
        (3, (1,), 0.8, 0.9, 0.01, 0.01),  # one sample
        (4, (5000,), 0.02, 1.0, 0.1, 10.0),  # slow filter: the free response's window is long
        (5, (2000,), 8.0, 0.2, 20.0, 30.0),  # fast, lightly damped
        (6, (2, 2, 2), 0.8, 0.9, 1e-6, 1e-6),
    ],
)
def test_compiled_driver_equals_reference_bit_for_bit(monkeypatch, seed, lengths, f_hz, zeta, r_deg, a_deg):
    """limited_lowpass2 with the compiled driver gives the reference driver's every bit."""
    from cueing import tilt
    from cueing.layout import Layout

    rng = np.random.default_rng(seed)
    n = sum(lengths)
    b = np.concatenate([[0], np.cumsum(lengths)])
    layout = Layout(tuple(zip(b[:-1].tolist(), b[1:].tolist())), n) if len(lengths) > 1 else None
    u = signal.sosfilt(signal.butter(2, 0.7, fs=FS, output="sos"), rng.normal(0, 0.5, n)) + 0.05
    args = (u, FS, f_hz, zeta, np.radians(r_deg), np.radians(a_deg))
    monkeypatch.setattr(tilt, "COMPILED_FROM_VIOLATIONS", 0)  # the compiled driver, whatever is loaded
    got = limited_lowpass2(*args, layout=layout)
    monkeypatch.setattr(tilt._fast, "tilt_drive", tilt.drive_reference)
    ref = limited_lowpass2(*args, layout=layout)
    for g, r in zip(_fields(got), _fields(ref)):
        assert np.array_equal(g, r)
    assert got.loop_steps > 0
