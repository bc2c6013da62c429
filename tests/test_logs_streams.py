"""Clock cleaning, resampling and quaternions on constructed cases."""

import numpy as np
import pytest

from auditor.core.frames import matrices_from_rpy
from auditor.logs.streams import (
    Stream,
    assemble_series,
    clean_clock,
    find_gaps,
    resample,
    rpy_from_quaternions,
)


def test_clean_clock_reset_placed_by_receive_clock():
    t = np.array([10.0, 10.1, 10.2, 0.05, 0.15, 0.25])
    recv = np.array([100.0, 100.1, 100.2, 103.2, 103.3, 103.4])
    c = clean_clock(t, recv)
    assert c.resets == 1 and c.keep.all()
    np.testing.assert_allclose(c.t_s, [10.0, 10.1, 10.2, 13.2, 13.3, 13.4])


def test_clean_clock_without_receive_uses_one_interval():
    c = clean_clock([5.0, 5.1, 5.2, 0.0, 0.1])
    np.testing.assert_allclose(c.t_s, [5.0, 5.1, 5.2, 5.3, 5.4])


def test_clean_clock_drops_duplicates_and_steps_back():
    c = clean_clock([0.0, 0.1, 0.1, 0.2, 0.15, 0.3])
    assert c.duplicates == 1 and c.steps_back == 1 and c.resets == 0
    np.testing.assert_array_equal(c.keep, [1, 1, 0, 1, 0, 1])


def test_find_gaps():
    t = np.concatenate((np.arange(0, 1, 0.02), np.arange(2, 3, 0.02)))
    (g,) = find_gaps(t)
    assert g[0] == pytest.approx(0.98) and g[1] == pytest.approx(1.02)


def test_resample_box_average_removes_fast_vibration():
    t = np.arange(0, 2, 0.001)  # 1 kHz
    x = 1.0 + np.sin(2 * np.pi * 100 * t)  # 100 Hz: 20 samples per 50 Hz interval
    out = resample(t, x[:, None], np.arange(0.1, 1.9, 0.02), 50.0)
    np.testing.assert_allclose(out[:, 0], 1.0, atol=0.06)


def test_resample_interpolates_slow_sources():
    t = np.array([0.0, 1.0, 2.0])
    out = resample(t, np.array([[0.0], [1.0], [4.0]]), np.array([0.5, 1.5]), 50.0)
    np.testing.assert_allclose(out[:, 0], [0.5, 2.5])


def test_quaternion_round_trip():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(5)
    rpy = np.column_stack((rng.uniform(-3, 3, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(-3, 3, 50)))
    q_xyzw = Rotation.from_matrix(matrices_from_rpy(rpy)).as_quat()
    q_wxyz = q_xyzw[:, [3, 0, 1, 2]]
    np.testing.assert_allclose(rpy_from_quaternions(q_wxyz), rpy, atol=1e-9)


def test_assemble_unwraps_yaw_and_reports_upsampling():
    t = np.arange(0, 10, 0.1)  # 10 Hz
    yaw = np.angle(np.exp(1j * 0.8 * t))  # wraps at +-pi
    att = Stream(t, np.column_stack((0 * t, 0 * t, yaw)), "A", clock_field="A.t")
    w = Stream(t, np.zeros((t.size, 3)), "W")
    f = Stream(t, np.tile([0, 0, -9.80665], (t.size, 1)), "F")
    s = assemble_series({"attitude": att, "rates": w, "specific_force": f}, name="x", rate_hz=50)
    assert np.all(np.diff(s.rpy[:, 2]) > 0)
    np.testing.assert_allclose(s.rpy[-1, 2], 0.8 * s.t_s[-1], atol=1e-9)
    assert s.t_s[1] == pytest.approx(0.02)
    assert any("interpolated linearly to 50 Hz" in m for m in s.warnings)
    assert s.faithful  # 10 Hz is the threshold


def test_epoch_clock_gives_an_exactly_uniform_time_base():
    """PX4 SITL stamps near the Unix epoch (~1.7e9 s), where a float64
    resolves only ~0.2 us: the series must still be exactly k / rate, so the
    cueing accepts it (regression: quad_sitl_px4_events.ulg)."""
    t = 1.7e9 + np.arange(0, 30, 0.02)
    att = Stream(t, np.zeros((t.size, 3)), "A", clock_field="A.t")
    w = Stream(t, np.zeros((t.size, 3)), "W")
    f = Stream(t, np.tile([0, 0, -9.80665], (t.size, 1)), "F")
    s = assemble_series({"attitude": att, "rates": w, "specific_force": f}, name="x", rate_hz=50)
    np.testing.assert_array_equal(s.t_s, np.arange(len(s)) / 50.0)
