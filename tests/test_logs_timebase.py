"""One time base for every quantity: reboots, stale packets, absurd stamps, late streams, gaps.

The hostile logs are written by ``samples/make_hostile.py`` (real MAVLink
from pymavlink's encoder, FMT-defined DataFlash records) into tmp_path, and
the exported series is compared with the generator's truth at the same
vehicle time.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from auditor.core.errors import LogFormatError
from auditor.logs import inspect_log, read_flight, write_csv
from auditor.logs.dataflash import decode, read_dataflash
from auditor.logs.streams import MAX_BRIDGE_S, MIN_SEGMENT_S, Stream, assemble_series
from auditor.logs.timebase import clean_clock
from samples.make_hostile import BOOT1_S, Scenario, bin_bytes, tlog_records, truth, write_tlog

SHARED = Path(__file__).parents[1] / ".." / "shared" / "logs"
RATE = 50.0


def _vehicle_time(s, sc: Scenario):
    """(boot, vehicle time) of every series sample, from the series' own clock."""
    c = s.t_s + s.clock.t0_s
    offs = s.clock.boot_offsets_s
    if sc.reboot_at is None:
        return np.zeros(c.shape, int), c
    boot = (c > BOOT1_S + sc.reboot_at).astype(int)
    return boot, c - np.asarray(offs)[boot]


def _assert_truth(s, sc: Scenario):
    """Roll and specific force equal the truth at the same vehicle time, within one sample."""
    boot, vt = _vehicle_time(s, sc)
    roll, f = truth(sc, boot, vt)
    step = 1.0 / RATE
    for got, want, quant, name in ((s.rpy[:, 0], roll, 1e-6, "roll"), (s.f_body, f, 0.01, "specific force")):
        before = truth(sc, boot, vt - step)[0 if name == "roll" else 1]
        after = truth(sc, boot, vt + step)[0 if name == "roll" else 1]
        tol = np.maximum(np.abs(after - want), np.abs(before - want)) + quant
        err = np.abs(got - want)
        worst = np.argmax(err.max(axis=-1) if err.ndim > 1 else err)
        assert np.all(err <= tol), f"{name}: worst {err.max():.4g} at t = {s.t_s[worst]:.3f} s"
        # the check can fail: five samples off is outside it
        shifted = truth(sc, boot, vt + 5 * step)[0 if name == "roll" else 1]
        assert np.any(np.abs(got - shifted) > tol)


SCENARIOS = {
    "reboot, stale burst, absurd stamp, late IMU": Scenario(),
    "receive clock at 1.05 s/s": Scenario(receive_rate=1.05),
    "IMU in Unix time, receive clock at 1.05 s/s": Scenario(
        receive_rate=1.05, imu_unix=True, latency={"ATTITUDE": 0.01, "RAW_IMU": 0.01}
    ),
    "no reboot, IMU from half way, drifting receive clock": Scenario(reboot_at=None, imu_from=15.0, receive_rate=1.1),
}


@pytest.mark.parametrize("sc", SCENARIOS.values(), ids=SCENARIOS.keys())
def test_tlog_series_equals_truth_at_the_same_vehicle_time(tmp_path, sc):
    p = write_tlog(tmp_path / "hostile.tlog", tlog_records(sc))
    s = read_flight(p)
    _assert_truth(s, sc)
    assert s.clock.resets == (0 if sc.reboot_at is None else 1)
    assert s.clock.stale == 3 and s.clock.outliers == 1
    assert s.t_s[-1] < sc.duration  # the absurd stamp did not stretch the flight


def test_tlog_reboot_is_one_gap_of_the_real_length(tmp_path):
    sc = Scenario()
    s = read_flight(write_tlog(tmp_path / "h.tlog", tlog_records(sc)))
    assert len(s.segments) == 2
    ((t_last, length),) = s.clock.gap_list
    assert length == pytest.approx(sc.reboot_s, abs=0.05)  # silence of the reboot, by the receive clock
    assert t_last == pytest.approx(sc.reboot_at - sc.imu_from, abs=0.05)  # the series starts with the IMU
    a, b = s.segments[1]
    np.testing.assert_allclose(np.diff(s.t_s[a:b]), 1 / RATE, atol=1e-9)
    assert any("stale sample" in w for w in s.warnings) and any("outlier" in w for w in s.warnings)


def test_dataflash_series_equals_truth(tmp_path):
    sc = Scenario()
    p = tmp_path / "hostile.bin"
    p.write_bytes(bin_bytes(sc))
    s = read_flight(p)
    _assert_truth(s, sc)
    assert s.clock.resets == 1 and s.clock.stale == 3 and s.clock.outliers == 1
    assert s.t_s[-1] < sc.duration  # not 1e8 s


def test_dataflash_file_reads_in_dfreader(tmp_path):
    """The generator's DataFlash is a real one: pymavlink's DFReader reads the same records."""
    from pymavlink.DFReader import DFReader_binary

    p = tmp_path / "h.bin"
    p.write_bytes(bin_bytes(Scenario()))
    df = DFReader_binary(str(p))
    n = {"ATT": 0, "IMU": 0}
    while (m := df.recv_msg()) is not None:
        if m.get_type() in n:
            n[m.get_type()] += 1

    log = read_dataflash(p)
    assert n == {k: decode(log, k)["TimeUS"].shape[0] for k in n}


def test_inspect_counts_resets_per_vehicle(tmp_path):
    p = write_tlog(tmp_path / "h.tlog", tlog_records(Scenario()))
    r = inspect_log(p)
    assert r.clock["resets"] == 1
    assert "1 reset(s)" in r.format_text()
    json.dumps(r.to_dict())
    assert any(not g["bridged"] for g in r.gaps)


# clean_clock on the cases


def test_late_packets_are_stale_not_a_reset():
    t = np.concatenate((np.arange(600, 611.95, 0.02), [610.541, 610.781], np.arange(612.042, 620, 0.02)))
    t = np.round(t, 3)
    c = clean_clock(t)
    assert c.resets == 0 and c.stale == 2
    assert not c.keep[np.flatnonzero(t == 610.541)].any()


def test_reset_to_a_new_boot():
    t = np.concatenate((np.arange(100, 200, 0.1), np.arange(3, 50, 0.1)))
    c = clean_clock(t)
    assert c.resets == 1 and c.stale == 0 and c.keep.all()
    assert c.boot[-1] == 1


def test_reset_inside_the_span_covered_by_a_log_started_at_boot():
    t = np.concatenate((np.arange(0.4, 60, 0.02), np.arange(3, 30, 0.02)))
    c = clean_clock(t)
    assert c.resets == 1 and c.stale == 0 and c.keep.all()


def test_one_absurd_stamp_is_an_outlier():
    t = np.arange(0, 20, 0.02)
    t[500] += 4e6
    c = clean_clock(t)
    assert c.outliers == 1 and c.resets == 0 and not c.keep[500] and c.keep.sum() == t.size - 1


def test_a_clock_that_steps_back_throughout_is_refused():
    t = np.tile([10.0, 5.0], 30_000)
    with pytest.raises(LogFormatError, match="vehicle clock unusable"):
        clean_clock(t)


# segments


def _streams(t, roll=None, t_imu=None):
    roll = np.sin(t) if roll is None else roll
    ti = t if t_imu is None else t_imu
    return {
        "attitude": Stream(t, np.column_stack((roll, 0 * t, 0 * t)), "A", clock_field="A.t"),
        "rates": Stream(t, np.zeros((t.size, 3)), "W"),
        "specific_force": Stream(ti, np.tile([0, 0, -9.80665], (ti.size, 1)), "F"),
    }


@pytest.mark.parametrize("where", ["before", "after"])
def test_a_block_of_records_logged_twice_is_stale_not_a_reboot(where):
    """Two seconds of records repeated bit for bit (no receive clock, as in DataFlash) step the clock back
    by more than the stale rule looks ahead; the copy, before or after the originals, is dropped as stale
    and the flight keeps its length. The same step back with other values stays a reboot."""
    t = np.arange(0, 10, 0.02)
    block = (t >= 1.0) & (t < 3.0)
    i = 0 if where == "before" else int(np.flatnonzero(t >= 3.0)[0])
    order = np.concatenate((np.arange(i), np.flatnonzero(block), np.arange(i, t.size)))
    s = assemble_series(_streams(t[order], np.sin(t)[order]), name="x", rate_hz=RATE)
    assert s.clock.resets == 0 and s.clock.stale == int(block.sum())
    assert s.t_s[-1] == pytest.approx(9.98, abs=0.021) and len(s.segments) == 1
    np.testing.assert_allclose(s.rpy[:, 0], np.sin(s.t_s), atol=1e-3)
    roll = np.sin(t)[order]
    roll[i : i + block.sum()] += 0.1  # not a copy: a new boot whose clock restarts at 1 s
    s = assemble_series(_streams(t[order], roll), name="x", rate_hz=RATE)
    assert s.clock.resets == 1


def test_short_gaps_are_bridged_long_ones_split_the_series():
    t = np.concatenate((np.arange(0, 10, 0.02), np.arange(10.5, 20, 0.02), np.arange(28.0, 40, 0.02)))
    s = assemble_series(_streams(t), name="x", rate_hz=RATE)
    assert len(s.segments) == 2  # the 0.5 s gap bridged, the 8 s one not
    ((t_last, length),) = s.clock.gap_list
    assert t_last == pytest.approx(19.98, abs=0.02) and length == pytest.approx(28.0 - 19.98, abs=0.02)
    assert len(s) == pytest.approx((19.98 + 12) * RATE, abs=3)  # nothing allocated for the gap
    a, b = s.segments[1]
    np.testing.assert_allclose(s.rpy[a:b, 0], np.sin(s.t_s[a:b]), atol=1e-3)  # same time base after the gap
    assert any("bridged by linear interpolation" in w for w in s.warnings)
    assert not s.faithful
    assert MAX_BRIDGE_S == 1.0


def test_stretches_too_short_to_audit_are_dropped():
    t = np.concatenate((np.arange(0, 10, 0.02), [15.0, 15.02, 15.04], np.arange(20, 30, 0.02)))
    s = assemble_series(_streams(t), name="x", rate_hz=RATE)
    assert len(s.segments) == 2
    assert any(f"shorter than {MIN_SEGMENT_S:g} s" in w for w in s.warnings)


def test_a_huge_span_allocates_only_what_the_samples_cover():
    t = np.concatenate((np.arange(0, 10, 0.02), 1e8 + np.arange(0, 10, 0.02)))
    s = assemble_series(_streams(t), name="x", rate_hz=RATE)
    assert len(s) < 2 * t.size and len(s.segments) == 2


def test_a_series_over_the_cap_is_refused_before_allocation():
    t = np.arange(0, 100, 0.02)
    with pytest.raises(LogFormatError, match="x: the series would hold"):
        assemble_series(_streams(t), name="x", rate_hz=1e6)


def test_streams_covering_part_of_the_log_are_not_shifted():
    """An IMU over the second half only, on the same clock, stays where its stamps say."""
    t = np.arange(0, 40, 0.02)
    ti = np.arange(20, 40, 0.02)
    f = np.column_stack((np.sin(ti), 0 * ti, 0 * ti - 9.8))
    st = _streams(t, t_imu=ti)
    st["specific_force"] = Stream(ti, f, "F", receive_s=1.7e9 + 1.3 * ti)  # a receive clock at 1.3 s/s
    st["attitude"] = Stream(t, st["attitude"].values, "A", receive_s=1.7e9 + 1.3 * t, clock_field="A.t")
    s = assemble_series(st, name="x", rate_hz=RATE)
    np.testing.assert_allclose(s.f_body[:, 0], np.sin(s.t_s + s.clock.t0_s), atol=1e-3)
    np.testing.assert_allclose(s.rpy[:, 0], np.sin(s.t_s + s.clock.t0_s), atol=1e-3)


def test_csv_round_trip_keeps_segments(tmp_path):
    t = np.concatenate((np.arange(0, 10, 0.02), np.arange(18.0, 30, 0.02)))
    s = assemble_series(_streams(t), name="x", rate_hz=RATE)
    p = write_csv(s, tmp_path / "s.csv")
    s2 = read_flight(p)
    assert len(s2.segments) == 2
    np.testing.assert_allclose(s2.t_s, s.t_s, atol=1e-9)


# real logs


def _shared(name):
    p = SHARED / name
    if not p.exists():
        pytest.skip("../shared/logs is absent")
    return p


def test_motorfail_bin_keeps_its_roll_and_splits_at_the_pause():
    s = read_flight(_shared("copter_real_motorfail_ac321.BIN"))
    assert len(s.segments) == 2
    (gap,) = s.clock.gap_list
    assert gap[1] == pytest.approx(8.1, abs=0.2)
    assert np.degrees(np.abs(s.rpy[:, 0]).max()) > 100  # the 108 deg roll of the failure


def test_ubc_tlog_with_a_reboot_spliced_in(tmp_path):
    """The real 1-2 Hz telemetry log twice in a row, the second copy a new boot (its boot clock restarts):
    every quantity of the second boot gets the same offset, so the second copy's series equals the first's
    at the same vehicle time."""
    from pymavlink import mavutil

    src = _shared("copter_real_ubc_m2_ac357.tlog")
    conn = mavutil.mavlink_connection(str(src), dialect="ardupilotmega")
    recs = []
    while (m := conn.recv_msg()) is not None:
        if m.get_type() != "BAD_DATA":
            recs.append((int(round(m._timestamp * 1e6)), bytes(m.get_msgbuf())))
    span = recs[-1][0] - recs[0][0] + 7_000_000  # 7 s of silence for the reboot
    p = write_tlog(tmp_path / "twice.tlog", recs + [(st + span, fr) for st, fr in recs])
    s = read_flight(p)
    assert s.clock.resets == 1
    off = s.clock.boot_offsets_s[1]
    c = s.t_s + s.clock.t0_s
    first = c < off
    second = ~first & (c - off > c[0]) & (c - off < c[first][-1])
    for x in (s.rpy[:, 0], s.f_body[:, 2]):
        again = np.interp(c[second] - off, c[first], x[first])
        step = np.abs(np.diff(x[first])).max()
        assert np.abs(x[second] - again).max() <= step + 1e-9


# CSV: a table, not a vehicle clock

HEADER = "t,roll,pitch,yaw,p,q,r,fx,fy,fz"


def _csv(path, t, header=HEADER, extra=None):
    x = np.column_stack([t, 0.1 * np.sin(t)] + [0 * t] * 7 + [0 * t - 9.8])
    if extra is not None:
        x = np.column_stack([x, extra])
    np.savetxt(path, x, delimiter=",", header=header, comments="")
    return path


def test_shuffled_csv_is_sorted_with_a_warning(tmp_path):
    t = np.arange(0, 20, 0.02)
    rng = np.random.default_rng(1)
    p = _csv(tmp_path / "shuffled.csv", t[rng.permutation(t.size)])
    s = read_flight(p)
    assert len(s) == t.size and s.clock.resets == 0
    assert s.t_s[-1] == pytest.approx(19.98)
    np.testing.assert_allclose(s.rpy[:, 0], 0.1 * np.sin(s.t_s), atol=1e-9)
    assert any("sorted by t" in w for w in s.warnings)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda p: _csv(p, np.arange(0, 2, 0.02), HEADER + ",roll", np.zeros(100)), "roll more than once"),
        (lambda p: _csv(p, np.array([0.0, 0.02])), "holds 2 row\\(s\\)"),
        (lambda p: _csv(p, np.arange(0, 20, 0.02) * 1e6), "time step 20000 s"),
        (lambda p: _csv(p, np.arange(1000) * 1e-9), "time step 1e-09 s"),
        (lambda p: p.write_text(HEADER + "\n") and p, "a header but no rows"),
    ],
    ids=["duplicated column", "two rows", "t in us", "1e-9 s step", "header only"],
)
def test_bad_csv_is_refused_naming_the_file(tmp_path, make, match, recwarn):
    p = make(tmp_path / "bad.csv")
    with pytest.raises(LogFormatError, match="bad.csv: .*" + match):
        read_flight(p)
    assert not [w for w in recwarn if "loadtxt" in str(w.message)]


def test_a_receive_clock_that_stands_still_is_not_used():
    """tlog stamps all equal: boots matched by order, no quantity shifted against another."""
    t = np.arange(0, 40, 0.02)
    ti = np.arange(20, 40, 0.02)
    st = _streams(t, t_imu=ti)
    st["attitude"] = Stream(t, st["attitude"].values, "A", receive_s=0 * t + 1.7e9, clock_field="A.t")
    st["rates"] = Stream(t, st["rates"].values, "W", receive_s=0 * t + 1.7e9)
    st["specific_force"] = Stream(ti, np.column_stack((np.sin(ti), 0 * ti, 0 * ti - 9.8)), "F", receive_s=0 * ti)
    s = assemble_series(st, name="x", rate_hz=RATE)
    np.testing.assert_allclose(s.f_body[:, 0], np.sin(s.t_s + s.clock.t0_s), atol=1e-3)
    assert any("receive clock does not follow" in w for w in s.warnings)


def test_a_spike_whose_successor_is_damaged_too_is_not_a_reset():
    """Corrupt DataFlash stamps come in pairs: one far ahead, the next far behind; neither is a boot."""
    t = np.arange(100, 140, 0.02)
    t[1000] = 3778.9
    t[1001] = 12.0
    c = clean_clock(t)
    assert c.resets == 0 and not c.keep[1000] and not c.keep[1001]
    assert c.keep.sum() == t.size - 2


def test_flipped_bytes_in_a_dataflash_log_keep_its_duration():
    """1 % of the motor-failure log's bytes flipped: corrupt stamps do not stretch the flight (was 1e8 s)."""
    d = np.fromfile(_shared("copter_real_motorfail_ac321.BIN"), dtype=np.uint8)
    rng = np.random.default_rng(3)
    i = rng.choice(d.size, d.size // 100, replace=False)
    d[i] = rng.integers(0, 256, i.size)
    import tempfile
    import warnings

    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "flipped.BIN"
        d.tofile(p)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # NaN casts in the reader's decode
            s = read_flight(p)
    assert s.t_s[-1] < 150 and len(s) < 8000 and s.clock.resets == 0
