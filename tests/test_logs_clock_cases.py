"""The clock cases of issue 26: reboots of any step, counter wraps, late packets, a slow receive clock.

Every case is a 40 s flight written with pymavlink's encoder: ATTITUDE and
an IMU (RAW_IMU, or SCALED_IMU) at 50 Hz, each frame received 50 ms after
the vehicle made it. The motion is known in closed form (:func:`motion`),
so the truth of every series sample is the motion at the wall time it
stands for. With the boots placed by the receive clock, the series' time
is the wall time shifted by one constant: the wall time of a series
sample is ``t_s + clock.t0_s - BOOT0_S`` (``BOOT0_S`` the first boot's
clock at wall time 0), in every boot. Each test asserts that every channel
(roll, the body rates, the specific force) equals the motion there, within
what one sample of the motion and the encoding (1 mG) allow, and that the
same check fails when the series is shifted by five samples.
"""

import json

import numpy as np
import pytest

from auditor import check
from auditor.logs import inspect_log, read_flight
from reports import to_markdown, to_text

G = 9.80665
RATE = 50.0
LATENCY_S = 0.05
EPOCH_US = 1_700_000_000_000_000
BOOT0_S = 100.0
DURATION_S = 40.0
WRAP_S = 2**32 * 1e-3  # uint32 ms


def motion(w):
    """The flight at wall times ``w`` (s): roll, pitch, yaw (rad), body rates (rad/s), specific force (m/s^2).

    Sums of sinusoids whose periods (0.9 to 6 s) make any shift of a few
    samples visible; the rates are the derivatives of the angles (the check
    is on where samples sit, not on the kinematics).
    """
    w = np.asarray(w, dtype=np.float64)[:, None]
    amp = np.array([[0.30, 0.10], [0.20, 0.08], [0.60, 0.20]])
    om = 2 * np.pi * np.array([[0.17, 0.9], [0.23, 1.1], [0.11, 0.7]])
    rpy = np.stack([(amp[i] * np.sin(om[i] * w)).sum(axis=1) for i in range(3)], axis=1)
    rates = np.stack([(amp[i] * om[i] * np.cos(om[i] * w)).sum(axis=1) for i in range(3)], axis=1)
    f = np.column_stack((2.0 * np.sin(2 * np.pi * 0.31 * w[:, 0]), 1.5 * np.sin(2 * np.pi * 0.43 * w[:, 0] + 1.0),
                         -G + 1.0 * np.sin(2 * np.pi * 0.27 * w[:, 0])))  # fmt: skip
    return rpy, rates, f


def _frames(wall, att_ms, imu_t, imu="RAW_IMU", rx_rate=1.0, rx_wall=None):
    """(receive stamp us, frame) for ATTITUDE and the IMU made at wall times ``wall``.

    ``att_ms``: ATTITUDE.time_boot_ms of each; ``imu_t``: the IMU's clock
    (RAW_IMU.time_usec in us, SCALED_IMU.time_boot_ms in ms); ``rx_wall``:
    when each frame is received (default ``wall + LATENCY_S``), on a
    receive clock running at ``rx_rate`` s per s.
    """
    from pymavlink.dialects.v20 import ardupilotmega as mav

    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    rpy, rates, f = motion(wall)
    acc = np.round(f / G * 1000).astype(int)
    gyr = np.round(rates * 1000).astype(int)
    rx = (wall + LATENCY_S) if rx_wall is None else rx_wall
    out = []
    for k in range(wall.shape[0]):
        stamp = EPOCH_US + int(round(rx[k] * rx_rate * 1e6))
        a = mav.MAVLink_attitude_message(int(att_ms[k]) % 2**32, *map(float, rpy[k]), *map(float, rates[k]))
        out.append((stamp, bytes(a.pack(link))))
        if imu == "RAW_IMU":
            m = mav.MAVLink_raw_imu_message(int(imu_t[k]), *acc[k].tolist(), *gyr[k].tolist(), 0, 0, 0, 0, 0)
        else:
            m = mav.MAVLink_scaled_imu_message(int(imu_t[k]) % 2**32, *acc[k].tolist(), *gyr[k].tolist(), 0, 0, 0, 0)
        out.append((stamp + 200, bytes(m.pack(link))))
    for k in range(0, wall.shape[0], int(RATE)):
        hb = mav.MAVLink_heartbeat_message(2, 3, 0x59, 5, 4, 3)
        out.append((EPOCH_US + int(round((rx[k] + 0.001) * rx_rate * 1e6)), bytes(hb.pack(link))))
    return out


def _write(path, records):
    with open(path, "wb") as fh:
        for stamp, frame in sorted(records, key=lambda r: r[0]):
            fh.write(int(stamp).to_bytes(8, "big") + frame)
    return path


def _wall(rate=RATE, silent=None):
    """Wall times of the samples, s, without those in the silence ``(start, stop)``."""
    w = np.arange(0.0, DURATION_S, 1.0 / rate)
    if silent is not None:
        w = w[(w < silent[0]) | (w >= silent[1])]
    return w


def _reboot(old_end_s, silence_s, new_start_s, boot0_s=0.5):
    """Wall times and boot times (ms) of a flight whose autopilot reboots once.

    The log starts at boot time ``boot0_s``; the old boot's last sample is
    at boot time ``old_end_s``; no frame for ``silence_s`` (from that sample
    to the next); the new boot's first sample is at boot time ``new_start_s``.
    """
    last = old_end_s - boot0_s
    first = last + silence_s
    w = np.arange(0.0, DURATION_S, 1.0 / RATE)
    w = w[(w < last + 0.01) | (w > first - 0.01)]
    second = w > last + 0.01
    vt = np.where(second, w - first + new_start_s, w + boot0_s)
    return w, np.round(vt * 1000).astype(np.int64)


def _assert_sits(s, wall_of=None, quants=(1e-6, 1e-3, 0.02)):
    """Every channel of ``s`` equals :func:`motion` at the wall time of its sample (see the module docstring),
    within the motion's change over one sample and the encoding's step ``quants`` (rad, rad/s, m/s^2);
    shifted by five samples, they do not."""
    w = s.t_s + s.clock.t0_s - BOOT0_S if wall_of is None else wall_of(s)
    step = 1.0 / RATE
    for shift, should in ((0.0, True), (5 * step, False)):
        want = motion(w + shift)
        near = [np.maximum(np.abs(a - b), np.abs(c - b)) for a, b, c in zip(motion(w - step), want, motion(w + step))]
        ok = True
        for k, (got, exp, tol, q) in enumerate(zip((s.rpy, s.omega_body, s.f_body), want, near, quants)):
            err = np.abs(np.angle(np.exp(1j * (got - exp)))) if k == 0 else np.abs(got - exp)  # angles mod 2 pi
            ok &= bool(np.all(err <= tol + q))
        assert ok == should, f"shift {shift} s: the channels {'do not ' * should}sit at their wall time"


def _report(s):
    d = check(s, suggest=False).to_dict()
    json.dumps(d)
    return d


# -- case 1: reboots whose boot clock steps back by less than 1 s, or forward


@pytest.mark.parametrize(
    "old_end, silence, new_start, lag_jump",
    [(6.0, 3.0, 5.5, 3.5), (3.0, 4.0, 3.5, 3.5)],
    ids=["a: back 0.5 s after 3 s silent", "b: forward 0.5 s after 4 s silent"],
)
def test_reboot_of_any_step_is_found_placed_by_the_receive_clock_and_not_faithful(
    tmp_path, old_end, silence, new_start, lag_jump
):
    """The old boot ends at boot time ``old_end``, the link is silent for ``silence`` s, the new boot starts
    at ``new_start``. The receive-minus-vehicle lag jumps by ``silence - (new_start - old_end)`` (3.5 s in
    both); the silence stays in the series as a gap of its real length (the receive clock's), and every
    channel of the new boot sits at its wall time."""
    w, ms = _reboot(old_end, silence, new_start)
    boot0 = 0.5  # boot time at wall 0
    p = _write(tmp_path / "reboot.tlog", _frames(w, ms, ms * 1000))
    s = read_flight(p)
    assert s.clock.resets == 1
    _assert_sits(s, lambda s: s.t_s + s.clock.t0_s - boot0)
    ((t_last, length),) = s.clock.gap_list
    assert length == pytest.approx(silence, abs=0.005)  # the silence, by the receive clock
    assert t_last + s.clock.t0_s - boot0 == pytest.approx(old_end - boot0, abs=1e-6)
    boots = s.clock.boots
    assert [b.boot for b in boots] == [1, 2]
    assert boots[1].t_start_s == pytest.approx(t_last + length, abs=1e-6)
    assert boots[0].t_end_s == pytest.approx(t_last, abs=1e-6)
    ev = boots[1].evidence
    assert ev.lag_jump_s == pytest.approx(lag_jump, abs=0.01)
    assert ev.step_s == pytest.approx(new_start - old_end, abs=0.001)
    assert boots[1].placed_by == "receive clock"
    assert not s.faithful
    d = _report(s)
    assert d["faithful"] is False and "1 reboot" in d["not_faithful"]
    assert [g["cause"] for g in d["gaps"]] == ["reboot"]
    assert [b["boot"] for b in d["boots"]] == [1, 2]
    assert d["boots"][1]["evidence"]["lag_jump_s"] == pytest.approx(lag_jump, abs=0.01)
    ins = inspect_log(p)
    assert ins.to_dict()["clock"]["boots"] == d["boots"]  # inspect shows the same boots, with their evidence
    text = ins.format_text()
    assert f"boot 2: from t = {boots[1].t_start_s:.3f} s" in text and "lag jump 3.5 s" in text
    assert "a reboot" in text  # the series split's cause
    res = check(s, suggest=False)
    assert "(reboot)" in to_text(res) and "placed by the receive clock (lag jump 3.5 s" in to_text(res)
    assert "| reboot |" in to_markdown(res)


def test_a_receive_clock_that_stands_still_gives_warnings_that_agree(tmp_path):
    """Every receive stamp equal (a recorder that stamped nothing): the receive clock is not used, the
    reboot is found by its step back and placed one interval after the old boot, and no warning says it
    was placed from the receive clock (one rover log said both)."""
    w, ms = _reboot(6.0, 3.0, 5.5)
    s = read_flight(_write(tmp_path / "still.tlog", _frames(w, ms, ms * 1000, rx_rate=0.0)))
    assert s.clock.resets == 1 and s.clock.boots[1].placed_by == "one interval after the previous boot"
    assert s.clock.boots[1].evidence.signs == ("step back",)
    said = " ".join(s.warnings)
    assert "boots placed without it" in said and "from the receive clock" not in said
    assert "one interval after the previous boot" in said


def test_a_dropout_is_not_a_reboot(tmp_path):
    """The link is silent 3 s while the vehicle runs on (its clock continues): no lag jump, one gap, no reboot."""
    w = _wall(silent=(15.0, 18.0))
    ms = np.round((w + BOOT0_S) * 1000).astype(np.int64)
    s = read_flight(_write(tmp_path / "drop.tlog", _frames(w, ms, ms * 1000)))
    assert s.clock.resets == 0 and len(s.clock.boots) == 1
    _assert_sits(s)
    d = _report(s)
    assert [g["cause"] for g in d["gaps"]] == ["no_samples"]
    assert "1 reboot" not in d["not_faithful"]


# -- case 2: a time_boot_ms wrap


def test_a_wrap_inside_a_dropout_is_unwrapped_by_the_receive_clock(tmp_path):
    """The link is silent for 3 s (wall 10.5 to 13.5 s) while time_boot_ms wraps (at wall 12 s): after the
    silence the counter is 1.5 s past 0, and the receive clock says 3 s went by, so it is a wrap, not a
    reboot: one boot, the silence a gap of 3 s with cause no_samples, every channel at its wall time."""
    w = _wall(silent=(10.52, 13.5))
    boot0 = WRAP_S - 12.0
    ms = np.round((w + boot0) * 1000).astype(np.int64)
    s = read_flight(_write(tmp_path / "wrapgap.tlog", _frames(w, ms, ms * 1000)))
    assert s.clock.resets == 0 and s.clock.wraps == 1
    _assert_sits(s, lambda s: s.t_s + s.clock.t0_s - boot0)
    ((t_last, length),) = s.clock.gap_list
    assert length == pytest.approx(3.0, abs=1e-6)
    assert [g["cause"] for g in _report(s)["gaps"]] == ["no_samples"]


@pytest.mark.parametrize("imu", ["RAW_IMU", "SCALED_IMU"])
def test_a_uint32_ms_wrap_is_unwrapped_nothing_lost(tmp_path, imu):
    """49.7 days up: time_boot_ms (uint32 ms) wraps to 0 at wall 12 s, while the receive clock runs on;
    RAW_IMU's time_usec (uint64) does not wrap, SCALED_IMU's time_boot_ms does. Unwrapped (2**32 ms
    added after the wrap), the flight is one flight of 40 s, every channel at its wall time, faithful,
    and the wrap is a note."""
    w = _wall()
    boot0 = WRAP_S - 12.0
    ms = np.round((w + boot0) * 1000).astype(np.int64)
    imu_t = ms * 1000 if imu == "RAW_IMU" else ms
    s = read_flight(_write(tmp_path / "wrap.tlog", _frames(w, ms, imu_t, imu=imu)))
    assert s.clock.resets == 0 and s.clock.wraps >= 1
    assert len(s.segments) == 1 and s.t_s[-1] == pytest.approx(DURATION_S - 0.02 - 0.0, abs=0.021)
    _assert_sits(s, lambda s: s.t_s + s.clock.t0_s - boot0)
    assert s.faithful
    d = _report(s)
    assert d["faithful"] is True and "gaps" not in d
    assert any("wrap" in x for x in d["warnings"])


# -- case 3: a dropout, then a late packet


def test_a_late_packet_after_a_dropout_is_dropped_the_valid_ones_kept(tmp_path):
    """After 1.5 s without frames, two valid frames arrive, then one the vehicle made as the dropout began
    (stamped 1.5 s earlier, never received before), then the flight goes on. The late one is dropped as
    stale; the two valid ones are kept, so the series after the dropout starts at the first of them."""
    w = _wall(silent=(15.0, 16.5))
    ms = np.round((w + BOOT0_S) * 1000).astype(np.int64)
    recs = _frames(w, ms, ms * 1000)
    late_w = np.array([15.0])  # made as the dropout began, received after the second valid frame
    late = _frames(late_w, np.round((late_w + BOOT0_S) * 1000), np.round((late_w + BOOT0_S) * 1e6),
                   rx_wall=np.array([16.52 + LATENCY_S + 0.005]))  # fmt: skip
    s = read_flight(_write(tmp_path / "late.tlog", recs + [r for r in late if len(r[1]) > 20]))
    assert s.clock.resets == 0 and s.clock.outliers == 0 and s.clock.stale >= 1
    _assert_sits(s)
    ((t_last, length),) = s.clock.gap_list
    assert t_last + length + s.clock.t0_s - BOOT0_S == pytest.approx(16.5, abs=1e-6)  # first valid one kept


# -- case 4: a SITL receive clock at 1/25 of real time, a stale burst in a 4 Hz stream


def test_a_slow_receive_clock_and_a_stale_burst_at_4_hz_are_no_reboot(tmp_path):
    """A 4 Hz stream whose receive clock runs at 1/25 s per s; at wall 8.5 s a burst of twelve frames
    made 3 s earlier arrives. No reboot, nothing of the first 8.5 s lost: every channel sits at its
    wall time (a 4 Hz stream interpolated: within the motion's change over one 0.25 s interval)."""
    rate = 4.0
    w = _wall(rate)
    ms = np.round((w + BOOT0_S) * 1000).astype(np.int64)
    recs = _frames(w, ms, ms * 1000, rx_rate=1 / 25)
    burst_w = 5.5 + np.arange(12) / rate
    burst = _frames(burst_w, np.round((burst_w + BOOT0_S) * 1000), np.round((burst_w + BOOT0_S) * 1e6),
                    rx_rate=1 / 25, rx_wall=8.5 + LATENCY_S + 0.001 + 0.0005 * np.arange(12))  # fmt: skip
    s = read_flight(_write(tmp_path / "sitl.tlog", recs + burst))
    assert s.clock.resets == 0 and len(s.clock.boots) == 1
    assert s.t_s[0] + s.clock.t0_s - BOOT0_S == pytest.approx(0.0, abs=1e-6)  # the first 8.5 s are there
    assert s.t_s[-1] == pytest.approx(DURATION_S - 0.25, abs=0.021)
    assert s.clock.stale == 12
    wall = s.t_s + s.clock.t0_s - BOOT0_S
    # linear interpolation of a 4 Hz source: each sample lies between the motion at the two source samples
    # around it (plus the encoding's 1 mG); a series shifted by two source intervals does not
    lo = np.floor(wall * rate + 1e-9) / rate
    for shift, should in ((0.0, True), (0.5, False)):
        ok = True
        for k, got in ((0, s.rpy), (1, s.omega_body), (2, s.f_body)):
            a, b = motion(lo + shift)[k], motion(lo + shift + 1 / rate)[k]
            q = 0.02 if k == 2 else 1e-3
            ok &= bool(np.all((got >= np.minimum(a, b) - q) & (got <= np.maximum(a, b) + q)))
        assert ok == should
    d = _report(s)
    assert "1 reboot" not in d["not_faithful"] and "gaps" not in d
    assert not any("reset" in x for x in d["warnings"])
    assert any("rescaled" in x for x in d["warnings"])


# -- case 1 without a receive clock: DataFlash and ULog (docs/logs.md, "Reboots")


def _dataflash(path, wall, us):
    """A modern DataFlash log (ATT and IMU at 50 Hz, ``TimeUS`` = ``us``) of :func:`motion` at ``wall``."""
    from _hostile import DF_FORMATS, _df_fmt_record, _df_record

    rpy, rates, f = motion(wall)
    deg = np.degrees(rpy)
    out = [_df_fmt_record(*x) for x in DF_FORMATS]
    for k in range(wall.shape[0]):
        imu = (int(us[k]), 0, *map(float, rates[k]), *map(float, f[k]), 0, 0, 35.0, 1, 1, 1000, 1000)
        out.append(_df_record(36, "QBffffffIIfBBHH", *imu))
        r, p, y = (int(round(x * 100)) for x in deg[k])
        out.append(_df_record(35, "QccccCCCCB", int(us[k]) + 300, r, r, p, p, y % 36000, y % 36000, 2, 3, 1))
    path.write_bytes(b"".join(out))
    return path


def _ulog(path, wall, us):
    """A ULog (vehicle_attitude, vehicle_angular_velocity, vehicle_acceleration at 50 Hz) of :func:`motion`."""
    import struct

    from _hostile import ULOG_MAGIC, ULOG_TOPICS, _quaternions, _ulog_msg

    rpy, rates, f = motion(wall)
    out = [ULOG_MAGIC + b"\x01" + struct.pack("<Q", int(us[0])), _ulog_msg(b"B", bytes(40))]
    out += [_ulog_msg(b"F", f"{name}:{fields}".encode()) for name, fields in ULOG_TOPICS]
    out += [_ulog_msg(b"A", struct.pack("<BH", 0, i) + name.encode()) for i, (name, _) in enumerate(ULOG_TOPICS)]
    q = _quaternions(rpy)
    for k in range(wall.shape[0]):
        out.append(_ulog_msg(b"D", struct.pack("<HQ4f", 0, int(us[k]), *map(float, q[k]))))
        out.append(_ulog_msg(b"D", struct.pack("<HQ3f", 1, int(us[k]) + 100, *map(float, rates[k]))))
        out.append(_ulog_msg(b"D", struct.pack("<HQ3f", 2, int(us[k]) + 200, *map(float, f[k]))))
    path.write_bytes(b"".join(out))
    return path


@pytest.mark.parametrize("fmt", ["bin", "ulg"])
def test_without_a_receive_clock_a_step_back_of_any_size_is_a_reboot(tmp_path, fmt):
    """DataFlash and ULog carry no receive clock: the sign is the step back (0.5 s here, under the 1 s
    that was the reset threshold), which lasts. The new boot is placed one interval after the old one (the
    pause is unknown), so each boot's channels sit at their wall time on that boot's own offset."""
    w, ms = _reboot(6.0, 3.0, 5.5)
    us = ms * 1000
    p = (_dataflash if fmt == "bin" else _ulog)(tmp_path / f"reboot.{fmt}", w, us)
    s = read_flight(p)
    assert s.clock.resets == 1
    b1, b2 = s.clock.boots
    assert b2.evidence.signs == ("step back",) and b2.evidence.step_s == pytest.approx(-0.5, abs=1e-3)
    assert b2.evidence.lag_jump_s is None
    assert b2.placed_by == "one interval after the previous boot"
    assert 0.02 <= b2.t_start_s - b1.t_end_s <= 0.02 + 2 / RATE  # one interval, and the 50 Hz grid
    second = w > 5.51

    def wall_of(s):
        c = s.t_s + s.clock.t0_s
        later = s.t_s >= b2.t_start_s - 1e-9
        return np.where(later, c - s.clock.boot_offsets_s[1] - 5.5 + w[second][0], c - 0.5)

    _assert_sits(s, wall_of, quants=(2e-4, 1e-6, 1e-5) if fmt == "bin" else (1e-6, 1e-6, 1e-5))
    d = _report(s)
    assert "1 reboot" in d["not_faithful"] and [g["cause"] for g in d["gaps"]] == ["reboot"]


def test_without_a_receive_clock_a_forward_step_is_a_pause_not_a_reboot(tmp_path):
    """The limit docs/logs.md states: a boot clock that steps forward (3.0 s to 3.5 s, 4 s silent) carries no
    sign of the reboot in a DataFlash log; it reads as a 0.5 s pause in the logging, bridged, one boot."""
    w, ms = _reboot(3.0, 4.0, 3.5)
    s = read_flight(_dataflash(tmp_path / "fwd.bin", w, ms * 1000))
    assert s.clock.resets == 0 and len(s.clock.boots) == 1
    assert [g[2] for g in s.clock.quantity_gaps if g[0] == "attitude"] == [pytest.approx(0.5, abs=1e-3)]


def test_without_a_receive_clock_a_late_sample_after_a_dropout_keeps_the_valid_ones(tmp_path):
    """Case 3 in DataFlash: after 1.5 s without records, two valid ones, then one stamped 1.5 s earlier,
    then the flight. On the vehicle clock alone the two valid ones are kept (the stream goes on at their
    level: no outliers) and the late one is stale."""
    w = _wall(silent=(15.0, 16.5))
    us = np.round((w + BOOT0_S) * 1e6).astype(np.int64)
    i = int(np.searchsorted(w, 16.53))
    w, us = np.insert(w, i, 15.0), np.insert(us, i, int((15.0 + BOOT0_S) * 1e6))
    s = read_flight(_dataflash(tmp_path / "late.bin", w, us))
    assert s.clock.resets == 0 and s.clock.outliers == 0 and s.clock.stale == 2  # ATT and IMU
    ((t_last, length),) = s.clock.gap_list
    assert t_last + length + s.clock.t0_s - BOOT0_S == pytest.approx(16.5, abs=1e-3)
    _assert_sits(s, quants=(2e-4, 1e-6, 1e-5))


def test_an_old_dataflash_timems_wrap_is_unwrapped(tmp_path):
    """Old DataFlash logs (ArduCopter 3.2) stamp records with ``TimeMS``, a uint32 ms counter: 49.7 days up,
    it wraps. Without a receive clock a wrap is the counter falling by about 2^32 ms while the samples
    around it stay one interval apart, so the flight goes on across it: one segment, every channel at its
    time since the first sample, faithful, with the wrap noted.
    """
    from _hostile import DF_HEAD, _df_fmt_record, _df_record

    wall = np.arange(0, 40, 1 / RATE)
    ms = (np.round(wall * 1000).astype(np.int64) + 2**32 - 10_000) % 2**32  # wraps 10 s in
    rpy, rates, f = motion(wall)
    deg = np.degrees(rpy)
    out = [_df_fmt_record(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"),
           _df_fmt_record(35, "ATT", "IccccCCCC", "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw"),
           _df_fmt_record(36, "IMU", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")]  # fmt: skip
    for k in range(wall.shape[0]):
        out.append(_df_record(36, "Iffffff", int(ms[k]), *map(float, rates[k]), *map(float, f[k])))
        r, p, y = (int(round(x * 100)) for x in deg[k])
        out.append(_df_record(35, "IccccCCCC", int(ms[k]), r, r, p, p, y % 36000, y % 36000, 2, 3))
    assert out[0].startswith(DF_HEAD)
    path = tmp_path / "old.bin"
    path.write_bytes(b"".join(out))
    s = read_flight(path)
    assert "TimeMS" in s.sources["time"]
    assert s.t_s[-1] - s.t_s[0] == pytest.approx(wall[-1], abs=1e-6)
    assert len(s) == wall.shape[0]
    _assert_sits(s, wall_of=lambda s: s.t_s - s.t_s[0], quants=(2e-4, 1e-6, 1e-5))
    d = _report(s)
    assert d["faithful"] and "gaps" not in d
    assert any("wrapped 1 time" in w for w in d["warnings"])
