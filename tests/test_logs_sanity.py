"""Values no sensor can produce, in every format (issue 26, item 6).

The reference for every case is the same log with the bad record removed,
read by the same reader: a record holding one value that is not finite or
beyond ``auditor.logs.sanity.PLAUSIBLE`` must be dropped whole (for every
quantity it carries), counted per quantity and named in one warning, and the
series, the audit and the export must then be exactly those of the log
without it. The logs are the project's own test logs (``tests/_hostile.py``:
the sample's first seconds as tlog frames written by pymavlink, and the same
flight as DataFlash, ULog and CSV records), each mutated in one record.
"""

import json
import math
import struct

import numpy as np
import pytest
from _hostile import (
    STAMP_LEN,
    bin_corpus,
    csv_corpus,
    tlog_boot_s,
    tlog_head_records,
    tlog_msgid,
    ulg_corpus,
)

from auditor import check
from auditor.cli import main
from auditor.logs import read_flight
from auditor.logs.sanity import PLAUSIBLE, plausible_records, plausible_rows, plausible_unwrapped

ATTITUDE = 30
WARNING = "dropped as physically implausible"
QUANTITIES = ("attitude", "rates", "specific_force")


# --------------------------------------------------------------------------- mutations of one record


def _tlog_attitude(rec: bytes, field: int, value: float) -> bytes:
    """An ATTITUDE record with float ``field`` (0 roll .. 5 yawspeed) set to ``value``.

    Decoded and packed again by pymavlink, with the frame's own version,
    sequence number and source, and the same receive stamp.
    """
    from pymavlink.dialects.v20 import ardupilotmega as mav

    assert tlog_msgid(rec) == ATTITUDE
    link = mav.MAVLink(None)
    m = link.decode(bytearray(rec[STAMP_LEN:]))
    vals = [m.roll, m.pitch, m.yaw, m.rollspeed, m.pitchspeed, m.yawspeed]
    vals[field] = value
    link.srcSystem, link.srcComponent, link.seq = m.get_srcSystem(), m.get_srcComponent(), m.get_seq()
    frame = mav.MAVLink_attitude_message(m.time_boot_ms, *vals).pack(link, force_mavlink1=rec[STAMP_LEN] == 0xFE)
    return rec[:STAMP_LEN] + bytes(frame)


def _bin_imu(rec: bytes, field: int, value: float) -> bytes:
    """An IMU record (``QBffffffIIfBBHH`` after the 3 header bytes) with float ``field`` (0 GyrX .. 5 AccZ) set."""
    r = bytearray(rec)
    r[3 + 9 + 4 * field : 3 + 13 + 4 * field] = struct.pack("<f", value)
    return bytes(r)


def _ulg_value(rec: bytes, index: int, value: float) -> bytes:
    """A ULog data message (3-byte header, msg_id, timestamp, floats) with float ``index`` set."""
    r = bytearray(rec)
    r[3 + 2 + 8 + 4 * index : 3 + 2 + 8 + 4 * index + 4] = struct.pack("<f", value)
    return bytes(r)


def _csv_value(rec: bytes, column: int, value: str) -> bytes:
    parts = rec.rstrip(b"\n").split(b",")
    parts[column] = value.encode()
    return b",".join(parts) + b"\n"


def _case(kind: str):
    """``(suffix, prefix, records, index of the record to damage, damage(record), quantities it carries)``."""
    if kind.startswith("tlog"):
        recs = tlog_head_records(12.0)
        att = [k for k, r in enumerate(recs) if tlog_msgid(r) == ATTITUDE]
        i = att[len(att) // 2]
        field, value = {"tlog-rate": (3, 1e30), "tlog-nan": (0, math.nan), "tlog-inf": (5, -math.inf)}[kind]
        return ".tlog", b"", recs, i, lambda r: _tlog_attitude(r, field, value), ("attitude", "rates")
    if kind == "bin":
        c = bin_corpus()
        i = [k for k, inf in enumerate(c.record_info) if inf["type"] == 36][200]
        return ".bin", c.prefix, list(c.records), i, lambda r: _bin_imu(r, 4, 1e30), ("rates", "specific_force")
    if kind == "ulg":
        c = ulg_corpus()
        i = 3 * 150  # the 151st vehicle_attitude sample (records cycle attitude, rates, acceleration)
        return ".ulg", c.prefix, list(c.records), i, lambda r: _ulg_value(r, 0, math.nan), ("attitude",)
    c = csv_corpus()
    return ".csv", c.prefix, list(c.records), 150, lambda r: _csv_value(r, 1, "1e308"), QUANTITIES


def _write(path, prefix, recs):
    path.write_bytes(prefix + b"".join(recs))
    return path


def _pair(tmp_path, kind):
    """The damaged log and the same log without the damaged record."""
    suffix, prefix, recs, i, damage, carried = _case(kind)
    bad = _write(tmp_path / f"bad{suffix}", prefix, recs[:i] + [damage(recs[i])] + recs[i + 1 :])
    ref = _write(tmp_path / f"ref{suffix}", prefix, recs[:i] + recs[i + 1 :])
    return bad, ref, carried


KINDS = ("tlog-rate", "tlog-nan", "tlog-inf", "bin", "ulg", "csv")


@pytest.mark.parametrize("kind", KINDS)
def test_a_record_no_sensor_can_produce_is_dropped_and_the_series_is_the_log_without_it(tmp_path, kind):
    bad, ref, carried = _pair(tmp_path, kind)
    s, r = read_flight(bad), read_flight(ref)
    for a in ("t_s", "rpy", "omega_body", "f_body"):
        np.testing.assert_array_equal(getattr(s, a), getattr(r, a), err_msg=a)
    assert s.segments == r.segments and s.faithful == r.faithful and s.faithful
    said = [w for w in s.warnings if WARNING in w]
    assert len(said) == 1, s.warnings
    assert [w for w in s.warnings if WARNING not in w] == list(r.warnings)
    assert s.clock.implausible == {q: int(q in carried) for q in QUANTITIES}
    assert r.clock.implausible == dict.fromkeys(QUANTITIES, 0)
    names = {"attitude": "attitude", "rates": "body rates", "specific_force": "specific force"}
    assert all(names[q] in said[0] for q in carried) and "1 sample of" in said[0]


def _report(path) -> dict:
    """The JSON report of ``auditor check`` (without the suggested-scale search), file identity removed."""
    d = check(path, suggest=False).to_dict()
    d["log"].pop("name"), d["log"].pop("sha256")
    d["warnings"] = [w for w in d["warnings"] if WARNING not in w]
    return json.loads(json.dumps(d))


def test_tlog_with_1e30_rad_s_in_one_attitude_audits_as_the_log_without_it(tmp_path):
    """The issue's case: one ATTITUDE of the sample's first 12 s carries 1e30 rad/s.

    Before: FAIL "no cue scale passes down to 3.8e-05", no word on the data.
    Now: the report equals the report of the log without that frame (the
    clean log's verdict), plus one warning.
    """
    bad, ref, _ = _pair(tmp_path, "tlog-rate")
    d_bad, d_ref = _report(bad), _report(ref)
    assert d_bad == d_ref
    assert d_bad["faithful"]
    warns = check(bad, suggest=False).to_dict()["warnings"]
    assert sum(WARNING in w for w in warns) == 1


def test_check_exit_code_and_one_warning_on_stderr(tmp_path, capsys):
    bad, ref, _ = _pair(tmp_path, "tlog-rate")
    rc_ref = main(["check", str(ref), "--no-suggest"])
    capsys.readouterr()
    assert main(["check", str(bad), "--no-suggest"]) == rc_ref
    err = capsys.readouterr().err.splitlines()
    said = [ln for ln in err if WARNING in ln]
    assert len(said) == 1 and said[0].startswith("auditor: warning: ") and "(1 of " in said[0], err


def _tlog_window(tmp_path, t_from, length_s):
    """The 40 s head of the sample with every ATTITUDE frame stamped in [t_from, t_from + length_s) damaged."""
    recs = tlog_head_records(40.0)
    t0 = tlog_boot_s(next(r for r in recs if tlog_msgid(r) == ATTITUDE))
    hit = [i for i, r in enumerate(recs) if tlog_msgid(r) == ATTITUDE and 0 <= tlog_boot_s(r) - t0 - t_from < length_s]
    bad = list(recs)
    for i in hit:
        bad[i] = _tlog_attitude(bad[i], 3, 1e30)
    ref = [r for i, r in enumerate(recs) if i not in set(hit)]
    return _write(tmp_path / "bad.tlog", b"", bad), _write(tmp_path / "ref.tlog", b"", ref), len(hit)


def test_a_hole_within_the_bridge_limit_is_bridged_and_the_audit_stays_faithful(tmp_path):
    """0.8 s of damaged ATTITUDE (40 frames at 50 Hz): a hole of 0.82 s, under streams.MAX_BRIDGE_S (1 s)."""
    bad, ref, n = _tlog_window(tmp_path, 20.0, 0.8)
    s, r = read_flight(bad), read_flight(ref)
    assert n == 40 and s.clock.implausible == {"attitude": 40, "rates": 40, "specific_force": 0}
    assert s.faithful and s.segments == r.segments == ((0, len(s)),)
    np.testing.assert_array_equal(s.rpy, r.rpy)
    np.testing.assert_array_equal(s.omega_body, r.omega_body)
    assert _report(bad) == _report(ref)


def test_a_hole_longer_than_the_bridge_limit_makes_the_audit_not_faithful(tmp_path):
    """1.5 s of damaged ATTITUDE: the hole (1.52 s, the 75 frames and one interval) splits the series there."""
    from auditor.logs.streams import MAX_BRIDGE_S

    bad, ref, n = _tlog_window(tmp_path, 20.0, 1.5)
    s = read_flight(bad)
    assert n == 75 and not s.faithful and len(s.segments) == 2
    ((t_last, length),) = s.clock.gap_list
    assert length > MAX_BRIDGE_S and abs(length - 1.52) < 0.03
    assert abs(t_last - 20.0) < 0.05  # the last sample before the hole: the frame stamped just before 20 s
    d = _report(bad)
    assert d["faithful"] is False and _report(ref) == d


def test_export_never_writes_a_dropped_value_back_out(tmp_path, capsys):
    """A CSV row with roll 1e308: before, ``export`` wrote it back out; now the export equals the one of
    the CSV without that row, and no exported value is beyond a sensor's range."""
    bad, ref, _ = _pair(tmp_path, "csv")
    assert main(["export", str(bad), "--out", str(tmp_path / "bad_out.csv")]) == 0
    err = capsys.readouterr().err
    assert err.count(WARNING) == 1
    assert main(["export", str(ref), "--out", str(tmp_path / "ref_out.csv")]) == 0
    got = (tmp_path / "bad_out.csv").read_bytes()
    assert got == (tmp_path / "ref_out.csv").read_bytes()
    table = np.loadtxt(tmp_path / "bad_out.csv", delimiter=",", skiprows=1)
    assert np.abs(table[:, 1:3]).max() <= math.pi and np.abs(table[:, 4:7]).max() <= PLAUSIBLE["rate"]


def test_csv_of_only_implausible_rows_is_refused_with_one_line(tmp_path, capsys):
    p = tmp_path / "nan.csv"
    p.write_text("t,roll,pitch,yaw,p,q,r,fx,fy,fz\n" + "".join(f"{k / 50},nan,0,0,0,0,0,0,0,-9.8\n" for k in range(50)))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nan.csv" in err[0] and "50 of 50 CSV row(s) hold values no sensor can produce" in err[0]


def test_a_csv_yaw_of_many_turns_is_sound(tmp_path):
    """Yaw in the export CSV is continuous: 10 turns in 60 s (1.05 rad/s) is a flight, not damage; a yaw
    further from the file's median than 8 pi + 100 rad/s x span is not."""
    t = np.arange(3000) / 50.0
    yaw = t * 20 * math.pi / 60.0
    vals = np.zeros((3000, 9))
    vals[:, 2], vals[:, 5], vals[:, 8] = yaw, 20 * math.pi / 60.0, -9.80665
    p = tmp_path / "spin.csv"
    np.savetxt(p, np.column_stack((t, vals)), delimiter=",", header="t,roll,pitch,yaw,p,q,r,fx,fy,fz",
               comments="", fmt="%.12g")  # fmt: skip
    s = read_flight(p)
    assert s.clock.implausible["attitude"] == 0 and not any(WARNING in w for w in s.warnings)
    np.testing.assert_allclose(s.rpy[:, 2], yaw, rtol=0, atol=1e-9)
    span = 59.98
    lim = PLAUSIBLE["angle"] + PLAUSIBLE["rate"] * span
    med = float(np.median(yaw))
    probe = np.array([med + 0.999 * lim, med - 0.999 * lim, med + 1.001 * lim, 1e308, np.nan, np.inf])
    assert plausible_unwrapped(np.concatenate((yaw, probe)), span)[-6:].tolist() == [True, True, False, False,
                                                                                       False, False]  # fmt: skip


def test_the_limits_are_inclusive_and_every_non_finite_value_is_dropped():
    lim = PLAUSIBLE["rate"]
    v = np.array([[lim, -lim, 0], [np.nextafter(lim, np.inf), 0, 0], [np.nan, 0, 0], [0, -np.inf, 0], [0, 0, 1e30]])
    assert plausible_rows(v, "rate").tolist() == [True, False, False, False, False]
    # one block per kind, columns scaled to SI (RAW_IMU's int16 mG: 32767 mG = 321 m/s^2 is sound)
    acc = np.array([32767, -32768, 1000], dtype=np.int16)
    rate = np.array([0.0, 2e5, 1.0], dtype=np.float32)  # mrad/s: 200 rad/s is beyond the gyro limit
    got = plausible_records([([acc, acc, acc], "force", 9.80665e-3), ([rate], "rate", 1e-3)], 3)
    assert got.tolist() == [True, False, True]
    # a quaternion must be near unit norm: all zeros is no rotation
    q = np.array([[1, 0, 0, 0], [0, 0, 0, 0], [0.5, 0.5, 0.5, 0.5], [0.3, 0.2, 0.1, 0.1], [1.6, 0, 0, 0]])
    assert plausible_rows(q, "quaternion").tolist() == [True, False, True, False, False]


def test_a_signalling_nan_is_dropped_without_a_warning(recwarn):
    snan = np.array([0x7FA00000, 0x3F800000], dtype=np.uint32).view(np.float32)
    assert plausible_records([(snan, "angle")], 2).tolist() == [False, True]
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize("kind", ["bin", "ulg"])
def test_a_quantity_whose_every_record_is_implausible_is_refused_saying_why(tmp_path, capsys, kind):
    """Every IMU record (DataFlash) or vehicle_attitude sample (ULog) holds a NaN: no source is left, and the
    one-line refusal says the records were dropped, not that the log lacks the message."""
    if kind == "bin":
        c = bin_corpus()
        recs = [_bin_imu(r, 4, math.nan) if inf["type"] == 36 else r for r, inf in zip(c.records, c.record_info)]
        what, source = "no body rates (IMU, GYR)", "IMU records"
    else:
        c = ulg_corpus()
        recs = [_ulg_value(r, 0, math.nan) if i % 3 == 0 else r for i, r in enumerate(c.records)]
        what, source = "no vehicle_attitude", "vehicle_attitude records"
    n = c.samples
    p = _write(tmp_path / f"allnan.{kind}", c.prefix, recs)
    assert main(["check", str(p), "--no-suggest"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0] and f"{WARNING}, " in err[0] and f"{n} of {n} {source}" in err[0], err
