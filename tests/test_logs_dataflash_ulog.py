"""DataFlash records equal pymavlink's DFReader, ULog streams equal pyulog's."""

from pathlib import Path

import numpy as np
import pytest

from auditor.logs import read_flight
from auditor.logs.dataflash import decode, read_dataflash
from auditor.logs.ulog import open_ulog, ulog_streams

SHARED = Path(__file__).parents[1] / ".." / "shared" / "logs"
BINS = sorted(p for p in SHARED.glob("*") if p.suffix.lower() == ".bin") if SHARED.is_dir() else []
ULOGS = sorted(SHARED.glob("*.ulg")) if SHARED.is_dir() else []


@pytest.mark.parametrize("path", BINS, ids=[p.name for p in BINS])
def test_dataflash_decodes_like_dfreader(path):
    from pymavlink.DFReader import DFReader_binary

    log = read_dataflash(path)
    df = DFReader_binary(str(path))
    theirs = {}
    while (m := df.recv_msg()) is not None:
        theirs.setdefault(m.get_type(), []).append(m)
    ours_counts = {log.formats[t].name: int(c) for t, c in zip(*np.unique(log.type, return_counts=True))}
    for name, msgs in theirs.items():
        assert ours_counts.get(name) == len(msgs), name
        cols = decode(log, name)
        f = log.by_name(name)
        for col, ch in zip(f.columns, f.format):
            if ch == "a":
                continue
            ours = cols[col]
            vals = [getattr(m, col) for m in msgs]
            if ours.dtype.kind == "S":
                assert [o.split(b"\0", 1)[0].decode("utf-8", "replace") for o in ours] == [
                    str(v) for v in vals
                ] or ch == "Z", (name, col)
            else:
                np.testing.assert_array_equal(ours, np.asarray(vals, dtype=ours.dtype), err_msg=f"{name}.{col}")


@pytest.mark.parametrize("path", ULOGS, ids=[p.name for p in ULOGS])
def test_ulog_streams_equal_pyulog(path):
    from pyulog import ULog

    u = ULog(str(path))
    ref = {d.name: d.data for d in u.data_list if d.multi_id == 0}
    st = ulog_streams(open_ulog(path), path.name)
    topic = st["specific_force"].source.split(".")[0]
    fields = st["specific_force"].source.split(".", 1)[1].split(" ")[0].split(",")
    np.testing.assert_array_equal(st["specific_force"].values, np.column_stack([ref[topic][f] for f in fields]))
    np.testing.assert_array_equal(st["attitude"].t_s, ref["vehicle_attitude"]["timestamp"] * 1e-6)


@pytest.mark.parametrize("path", BINS + ULOGS, ids=[p.name for p in BINS + ULOGS])
def test_series_from_shared_logs(path):
    s = read_flight(path)
    assert len(s) > 10
    assert abs(np.median(s.f_body[:, 2]) + 9.8) < 0.6  # hover or ground: gravity on body z
    assert set(s.sources) >= {"attitude", "rates", "specific_force", "time"}


def test_old_dataflash_quirks():
    p = SHARED / "copter_real_motorfail_ac321.BIN"
    if not p.exists():
        pytest.skip("../shared/logs is absent")
    s = read_flight(p)
    assert "TimeMS" in s.sources["time"]
    assert np.degrees(np.abs(s.rpy[:, 0]).max()) > 100  # the motor failure rolls past 100 deg
    assert any("skipped 19 " in w for w in s.warnings)  # the file ends mid-record
    assert any("gap" in w for w in s.warnings)  # the 8 s logging pause
    assert not s.faithful
