"""ULog sources follow the rule of every format (docs/logs.md, "Sources and fallbacks", issue 26 item 5).

A later source is used only when the earlier one is absent or has more than
1.2 times fewer samples. Before, ``auditor/logs/ulog.py`` took the filtered
topics whatever their rate, so a PX4 SITL log got 20.8 Hz specific force
where 250 Hz ``sensor_combined`` was there. The ULogs here are written
record by record (the builders of ``tests/_hostile.py``), each topic with its
own signal, so the series tells which topic it came from; pyulog reads every
file back first, as the independent account of what the file holds.
"""

import struct

import numpy as np
import pytest
from _hostile import SHARED_LOGS, ULOG_MAGIC, _quaternions, _ulog_msg

from auditor.logs import read_flight
from auditor.logs.ulog import open_ulog, ulog_streams

#: topic -> (ULog format, struct of its data payload after msg_id)
TOPICS = {
    "vehicle_attitude": ("uint64_t timestamp;float[4] q;float rollspeed;float pitchspeed;float yawspeed;", "<Q7f"),
    "vehicle_angular_velocity": ("uint64_t timestamp;float[3] xyz;", "<Q3f"),
    "vehicle_acceleration": ("uint64_t timestamp;float[3] xyz;", "<Q3f"),
    "sensor_combined": ("uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2;", "<Q6f"),
}
T0_US, SPAN_S = 20_000_000, 20.0
#: The x value each topic's signal swings about (rates and specific force alike).
BASE = {"vehicle_angular_velocity": 0.1, "vehicle_acceleration": 0.5, "sensor_combined": 1.0, "vehicle_attitude": 0.3}


def _signal(topic: str, t):
    """Each topic's own values at times t (s): a level hover whose x values say which topic they are."""
    n = t.shape[0]
    x = BASE[topic] + 0.05 * np.sin(t)
    w = np.column_stack((x, np.zeros(n), np.zeros(n)))
    f = np.column_stack((x, np.zeros(n), np.full(n, -9.80665)))
    return w, f


def write_ulog(path, counts: dict):
    """A ULog holding ``counts[topic]`` samples of each topic over the same SPAN_S seconds, in time order."""
    prefix = ULOG_MAGIC + b"\x01" + struct.pack("<Q", T0_US)
    prefix += _ulog_msg(b"B", bytes(16) + bytes(24))
    names = [n for n in TOPICS if counts.get(n)]
    for name in names:
        prefix += _ulog_msg(b"F", f"{name}:{TOPICS[name][0]}".encode())
    for msg_id, name in enumerate(names):
        prefix += _ulog_msg(b"A", struct.pack("<BH", 0, msg_id) + name.encode())
    recs = []
    for msg_id, name in enumerate(names):
        t = np.arange(counts[name]) * (SPAN_S / counts[name])
        w, f = _signal(name, t)
        us = T0_US + np.round(t * 1e6).astype(np.int64) + msg_id  # distinct stamps per topic
        for k in range(t.shape[0]):
            if name == "vehicle_attitude":
                vals = (*_quaternions(np.zeros((1, 3)))[0], *w[k])
            elif name == "sensor_combined":
                vals = (*w[k], *f[k])
            else:
                vals = w[k] if name == "vehicle_angular_velocity" else f[k]
            payload = struct.pack("<H", msg_id) + struct.pack(TOPICS[name][1], int(us[k]), *map(float, vals))
            recs.append((int(us[k]), _ulog_msg(b"D", payload)))
    path.write_bytes(prefix + b"".join(r for _, r in sorted(recs, key=lambda r: r[0])))
    return path


def _pyulog_counts(path) -> dict:
    from pyulog import ULog

    return {d.name: d.data["timestamp"].shape[0] for d in ULog(str(path)).data_list}


def _topic_of(series, q: str) -> str:
    return series.sources[q].split(".")[0]


def test_sitl_rates_take_the_250_hz_sensor_combined(tmp_path):
    """The SITL log's layout: attitude and acceleration at 20 Hz, angular velocity at 50 Hz, sensor_combined at
    250 Hz. 5000 samples are more than 1.2 x 1000 and 1.2 x 400: both rates and specific force come from
    sensor_combined, and the series holds its values (x = 1.0 + 0.05 sin t, not 0.5 or 0.1)."""
    counts = {"vehicle_attitude": 400, "vehicle_angular_velocity": 1000, "vehicle_acceleration": 400,
              "sensor_combined": 5000}  # fmt: skip
    p = write_ulog(tmp_path / "sitl.ulg", counts)
    assert _pyulog_counts(p) == counts
    s = read_flight(p)
    assert _topic_of(s, "specific_force") == "sensor_combined" and _topic_of(s, "rates") == "sensor_combined"
    assert s.native_rate_hz["specific_force"] == pytest.approx(250.0, rel=1e-3)
    t = s.t_s + (s.clock.t0_s - T0_US * 1e-6)
    w, f = _signal("sensor_combined", t)
    np.testing.assert_allclose(s.f_body, f, atol=2e-4)  # a box average over 5 samples of a 1 rad/s sine
    np.testing.assert_allclose(s.omega_body, w, atol=2e-4)


@pytest.mark.parametrize(
    ("n_filtered", "n_combined", "used"),
    [(400, 480, "vehicle_acceleration"), (400, 481, "sensor_combined"), (400, 300, "vehicle_acceleration")],
)
def test_the_1_2_sample_rule_decides_specific_force(tmp_path, n_filtered, n_combined, used):
    """Exactly 1.2 times the samples is not enough to leave the preferred topic; one more is."""
    counts = {"vehicle_attitude": 400, "vehicle_angular_velocity": 1000, "vehicle_acceleration": n_filtered,
              "sensor_combined": n_combined}  # fmt: skip
    p = write_ulog(tmp_path / "a.ulg", counts)
    assert _pyulog_counts(p) == counts
    s = read_flight(p)
    assert _topic_of(s, "specific_force") == used
    t = s.t_s + (s.clock.t0_s - T0_US * 1e-6)
    np.testing.assert_allclose(s.f_body[:, 0], _signal(used, t)[1][:, 0], atol=2e-3)
    assert _topic_of(s, "rates") == "vehicle_angular_velocity"  # 1000 > 1.2 x n_combined in every case


def test_old_px4_attitude_rates_are_the_second_choice(tmp_path):
    """Without vehicle_angular_velocity, vehicle_attitude's rates are preferred to sensor_combined's gyro
    unless the gyro has more than 1.2 times the samples."""
    p = write_ulog(tmp_path / "old.ulg", {"vehicle_attitude": 1000, "sensor_combined": 1200})
    assert _topic_of(read_flight(p), "rates") == "vehicle_attitude"
    p = write_ulog(tmp_path / "old2.ulg", {"vehicle_attitude": 1000, "sensor_combined": 5000})
    s = read_flight(p)
    assert _topic_of(s, "rates") == "sensor_combined" and s.sources["rates"].startswith("sensor_combined.gyro_rad")


SITL = SHARED_LOGS / "quad_sitl_px4_events.ulg"


@pytest.mark.skipif(not SITL.is_file(), reason="../shared/logs is absent")
def test_shared_sitl_log_gets_250_hz_specific_force_equal_to_pyulog():
    """quad_sitl_px4_events.ulg: before, vehicle_acceleration at 20.8 Hz; sensor_combined holds 7783 samples
    (250 Hz) against 624. The stream now equals pyulog's sensor_combined accelerometer, value for value."""
    from pyulog import ULog

    ref = {d.name: d.data for d in ULog(str(SITL)).data_list if d.multi_id == 0}
    st = ulog_streams(open_ulog(SITL), SITL.name)
    sc = ref["sensor_combined"]
    np.testing.assert_array_equal(st["specific_force"].t_s, sc["timestamp"] * 1e-6)
    np.testing.assert_array_equal(
        st["specific_force"].values, np.column_stack([sc[f"accelerometer_m_s2[{j}]"] for j in range(3)])
    )
    assert sc["timestamp"].shape[0] > 1.2 * ref["vehicle_acceleration"]["timestamp"].shape[0]
    s = read_flight(SITL)
    assert s.native_rate_hz["specific_force"] == pytest.approx(250.0, rel=1e-3)
