"""Constructed tlogs: versions, signing, big ids, systems, units, clocks."""

import numpy as np
import pytest

from auditor.core.errors import LogFormatError
from auditor.logs import read_flight
from auditor.logs.crc import crc_bytes, frame_crcs
from auditor.logs.mavlink_dialect import UNIT_TO_SI, layouts, si_factor
from auditor.logs.tlog import decode, read_tlog_frames
from auditor.logs.tlog_series import choose_vehicle

G = 9.80665


def _link(sysid, compid, signed=False):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    link = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if signed:
        link.signing.secret_key = bytes(range(32))
        link.signing.sign_outgoing = True
        link.signing.link_id = 1
        link.signing.timestamp = 1
    return mav, link


def write(path, records):
    with open(path, "wb") as fh:
        for stamp_us, frame in sorted(records, key=lambda r: r[0]):
            fh.write(int(stamp_us).to_bytes(8, "big") + frame)


def flight(sysid=1, compid=1, n=200, rate=50.0, roll=0.1, boot_ms=None, imu="RAW_IMU", v1=False, signed=False, hb=True):
    """Records of a level-ish hover: ATTITUDE, one IMU stream and HEARTBEAT."""
    mav, link = _link(sysid, compid, signed)
    t = np.arange(n) / rate
    ms = (np.round(t * 1000) + 5000).astype(int) if boot_ms is None else np.asarray(boot_ms)
    out = []
    for k in range(n):
        stamp = 1_600_000_000_000_000 + int(t[k] * 1e6) + 3000
        out.append(
            (
                stamp,
                bytes(
                    mav.MAVLink_attitude_message(int(ms[k]), roll, -0.05, 1.0, 0.01, 0.02, 0.03).pack(
                        link, force_mavlink1=v1
                    )
                ),
            )
        )
        f = np.array([0.0, G * np.sin(roll), -G * np.cos(roll)])  # level hover tilted by roll
        if imu == "RAW_IMU":
            m = mav.MAVLink_raw_imu_message(
                int(ms[k]) * 1000, *np.round(f / G * 1000).astype(int).tolist(), 10, 20, 30, 0, 0, 0, 0, 0
            )
        elif imu == "HIGHRES_IMU":
            m = mav.MAVLink_highres_imu_message(
                int(ms[k]) * 1000, *f.tolist(), 0.01, 0.02, 0.03, 0, 0, 0, 0, 0, 0, 0, 0, 0
            )
        elif imu == "SCALED_IMU":
            m = mav.MAVLink_scaled_imu_message(
                int(ms[k]), *np.round(f / G * 1000).astype(int).tolist(), 10, 20, 30, 0, 0, 0, 0
            )
        out.append((stamp + 500, bytes(m.pack(link, force_mavlink1=v1))))
        if hb and k % 50 == 0:
            out.append(
                (stamp + 900, bytes(mav.MAVLink_heartbeat_message(2, 3, 0x81, 0, 4, 3).pack(link, force_mavlink1=v1)))
            )
    return out


def test_unit_table_and_unknown_unit():
    assert si_factor("mG", "X.y") == pytest.approx(G / 1000)
    assert si_factor("mrad/s", "X.y") == 1e-3
    assert si_factor("cdeg", "X.y") == pytest.approx(np.pi / 18000)
    with pytest.raises(LogFormatError, match="unknown unit 'furlong' for X.y"):
        si_factor("furlong", "X.y")
    # every unit of the fields the reader uses is in the table
    by_name = {v.name: v for v in layouts().values()}
    for name in (
        "ATTITUDE",
        "ATTITUDE_QUATERNION",
        "HIGHRES_IMU",
        "SCALED_IMU",
        "RAW_IMU",
        "SCALED_IMU2",
        "SCALED_IMU3",
    ):
        for f, u in by_name[name].units.items():
            if f.startswith(("x", "y", "z", "time", "roll", "pitch", "yaw")) and "mag" not in f:
                assert u in UNIT_TO_SI, (name, f, u)


@pytest.mark.parametrize("imu", ["RAW_IMU", "HIGHRES_IMU", "SCALED_IMU"])
def test_imu_units_give_specific_force_in_m_s2(tmp_path, imu):
    p = tmp_path / "imu.tlog"
    write(p, flight(imu=imu))
    s = read_flight(p)
    roll = 0.1
    np.testing.assert_allclose(
        s.f_body.mean(0), [0, G * np.sin(roll), -G * np.cos(roll)], atol=0.006
    )  # 1 mG quantisation
    np.testing.assert_allclose(s.rpy[0], [0.1, -0.05, 1.0], atol=1e-6)
    np.testing.assert_allclose(s.omega_body[0], [0.01, 0.02, 0.03], atol=1e-6)
    assert imu in s.sources["specific_force"]
    assert s.faithful


def test_mixed_versions_signed_frames_and_big_ids(tmp_path):
    mav, gcs = _link(255, 190, signed=True)
    recs = flight(v1=True)
    signed = [
        (1_600_000_000_000_000 + k * 10_000 + 7, bytes(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(gcs)))
        for k in range(20)
    ]
    esc = [
        (
            1_600_000_000_000_000 + k * 10_000 + 9,
            bytes(
                mav.MAVLink_esc_telemetry_1_to_4_message(
                    [1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12]
                ).pack(gcs)
            ),
        )
        for k in range(20)
    ]
    p = tmp_path / "mixed.tlog"
    write(p, recs + signed + esc)
    fr = read_tlog_frames(p)
    assert fr.skipped_bytes == 0
    assert set(fr.version.tolist()) == {1, 2}
    assert fr.signed.sum() == 40
    cols = decode(fr, "ESC_TELEMETRY_1_TO_4")
    assert cols["_index"].shape[0] == 20 and cols["voltage"][0].tolist() == [5, 6, 7, 8]
    s = read_flight(p)
    assert "system 1 component 1" in s.sources["vehicle"]


def test_system_and_component_selection(tmp_path):
    p = tmp_path / "two.tlog"
    write(p, flight(1, 1, roll=0.1) + flight(2, 1, roll=-0.2) + flight(1, 154, roll=0.3, hb=False))
    fr = read_tlog_frames(p)
    assert choose_vehicle(fr)[:2] in {(1, 1), (2, 1)}
    assert read_flight(p, system=2).rpy[0, 0] == pytest.approx(-0.2)
    assert read_flight(p, system=1, component=1).rpy[0, 0] == pytest.approx(0.1)
    assert read_flight(p, system=1, component=154).rpy[0, 0] == pytest.approx(0.3)
    with pytest.raises(LogFormatError, match="no frames from system 9"):
        read_flight(p, system=9)


def test_gcs_heartbeat_is_not_the_autopilot(tmp_path):
    mav, gcs = _link(255, 190)
    extra = [
        (1_600_000_000_000_000 + k, bytes(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(gcs)))
        for k in range(2000)
    ]
    p = tmp_path / "gcs.tlog"
    write(p, flight(1, 1) + extra)
    assert choose_vehicle(read_tlog_frames(p))[:2] == (1, 1)


def test_clock_reset_steps_and_duplicates(tmp_path):
    n = 300
    ms = (np.arange(n) * 20 + 60_000).astype(int)
    ms[150:] = np.arange(n - 150) * 20 + 100  # reboot: boot clock restarts
    ms[40] = ms[39]  # duplicate
    ms[80] = ms[79] - 60  # small step back
    p = tmp_path / "reset.tlog"
    write(p, flight(n=n, boot_ms=ms))
    s = read_flight(p)
    assert s.clock.resets >= 1 and s.clock.duplicates >= 1 and s.clock.steps_back >= 1
    assert np.all(np.diff(s.t_s) > 0)
    assert s.t_s[-1] == pytest.approx((n - 1) / 50 - 0.02, abs=0.1)  # segments end to end
    assert any("reset" in w for w in s.warnings)


def test_gap_and_low_rate_are_reported(tmp_path):
    t_ms = np.concatenate((np.arange(0, 20_000, 500), np.arange(25_000, 40_000, 500))) + 1000
    p = tmp_path / "slow.tlog"
    write(p, flight(n=t_ms.size, rate=2.0, boot_ms=t_ms))
    s = read_flight(p)
    assert not s.faithful
    assert s.native_rate_hz["attitude"] == pytest.approx(2.0)
    assert any("too slow for a faithful audit" in w for w in s.warnings)
    assert any("gap" in w and "5 s" in w for w in s.warnings)
    assert s.clock.gaps >= 1


def test_crcs_of_frames_of_every_length_at_once_equal_pymavlink():
    """frame_crcs runs all frames together, longest first, two bytes a step;
    for random spans (odd and even), offsets (both parities) and CRC_EXTRA
    bytes it must equal pymavlink's x25crc frame by frame."""
    from pymavlink.generator.mavcrc import x25crc

    rng = np.random.default_rng(8)
    data = rng.integers(0, 256, 20000, dtype=np.uint8)
    data[-300:] = 0  # padding after the last frame
    first = rng.integers(0, 19000, 500)
    span = rng.integers(0, 290, 500)
    extra = rng.integers(0, 256, 500, dtype=np.uint8)
    got = frame_crcs(data, first, span, extra)
    for f, s, e, g in zip(first.tolist(), span.tolist(), extra.tolist(), got.tolist()):
        buf = data[f : f + s].tobytes() + bytes([e])
        assert g == x25crc(buf).crc == crc_bytes(buf)


def test_attitude_quaternion_alone_gives_the_attitude_pymavlink_decodes(tmp_path):
    """A vehicle that sends ATTITUDE_QUATERNION and no ATTITUDE (its q1..q4 have no unit in the dialect).

    Reference: pymavlink's own decoding of each frame, turned into roll, pitch, yaw by scipy's
    intrinsic z-y-x Euler angles of the quaternion w, x, y, z (the aerospace sequence of docs/model.md).
    """
    from pymavlink import mavutil
    from scipy.spatial.transform import Rotation

    mav, link = _link(1, 1)
    out = []
    for k in range(200):
        t = k / 50
        ms, stamp = int(round(t * 1000)) + 5000, 1_600_000_000_000_000 + int(t * 1e6) + 3000
        roll = 0.1 * np.sin(t)
        w, x, y, z = Rotation.from_euler("ZYX", [0.3 + 0.2 * t, -0.05, roll]).as_quat(scalar_first=True)
        out.append((stamp, bytes(mav.MAVLink_attitude_quaternion_message(ms, w, x, y, z, 0.01, 0.02, 0.03).pack(link))))
        f = np.array([0.0, G * np.sin(roll), -G * np.cos(roll)])
        imu = mav.MAVLink_raw_imu_message(
            ms * 1000, *np.round(f / G * 1000).astype(int).tolist(), 10, 20, 30, 0, 0, 0, 0, 0
        )
        out.append((stamp + 500, bytes(imu.pack(link))))
    path = tmp_path / "quat.tlog"
    write(path, out)
    series = read_flight(path)
    log = mavutil.mavlink_connection(str(path))
    q = []
    while (m := log.recv_match(type="ATTITUDE_QUATERNION")) is not None:
        q.append([m.q2, m.q3, m.q4, m.q1])
    ypr = Rotation.from_quat(np.array(q)).as_euler("ZYX")
    want = np.column_stack([ypr[:, 2], ypr[:, 1], np.unwrap(ypr[:, 0])])
    assert series.rpy.shape == (200, 3)
    np.testing.assert_allclose(series.rpy, want, atol=1e-9)
