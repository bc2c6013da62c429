"""auditor inspect / export, and the CSV format round trip."""

import json
from pathlib import Path

import numpy as np
import pytest

import auditor.cli as cli
from auditor.core.errors import LogFormatError
from auditor.logs import read_csv, read_flight, write_csv
from auditor.logs.csvio import COLUMNS

SAMPLE = Path(__file__).parents[1] / "samples" / "flight.tlog"


@pytest.fixture
def main():
    return cli.main


def test_export_writes_design_format(main, tmp_path, capsys):
    out = tmp_path / "flight.csv"
    assert main(["export", str(SAMPLE), "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0] == ",".join(COLUMNS)
    s = read_csv(out)
    ref = read_flight(SAMPLE)
    np.testing.assert_allclose(s.t_s, ref.t_s, atol=1e-9)
    np.testing.assert_allclose(s.f_body, ref.f_body, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(s.rpy, ref.rpy, rtol=1e-11, atol=1e-11)


def test_export_rate_option(main, tmp_path):
    out = tmp_path / "f.csv"
    assert main(["export", str(SAMPLE), "--out", str(out), "--rate", "20"]) == 0
    s = read_csv(out)
    assert s.t_s[1] == pytest.approx(0.05)
    assert main(["export", str(SAMPLE), "--out", str(out), "--rate", "-1"]) == 2


def test_inspect_text_and_json(main, capsys):
    assert main(["inspect", str(SAMPLE)]) == 0
    text = capsys.readouterr().out
    assert "ATTITUDE" in text and "RAW_IMU" in text and "faithful audit: yes" in text
    assert main(["inspect", str(SAMPLE), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["schema"] == "auditor.inspect/1"
    assert {m["name"] for m in d["messages"]} >= {
        "ATTITUDE",
        "RAW_IMU",
        "HEARTBEAT",
        "SYS_STATUS",
        "GLOBAL_POSITION_INT",
    }
    att = next(m for m in d["messages"] if m["name"] == "ATTITUDE")
    assert att["rate_hz"] == pytest.approx(50.0) and att["count"] == 6000
    assert [(v["system"], v["component"]) for v in d["vehicles"] if v["chosen"]] == [(1, 1)]
    assert d["duration_s"] == pytest.approx(120, abs=0.2)


def test_bad_input_is_one_line_and_exit_2(main, tmp_path, capsys):
    p = tmp_path / "junk.tlog"
    p.write_bytes(b"\x00" * 100)
    assert main(["export", str(p), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "junk.tlog" in err[0] and "Traceback" not in err[0]
    assert main(["inspect", str(tmp_path / "missing.tlog")]) == 2


def test_csv_round_trip_and_errors(tmp_path):
    s = read_flight(SAMPLE, rate_hz=10)
    p = write_csv(s, tmp_path / "a.csv")
    back = read_csv(p)
    np.testing.assert_allclose(back.omega_body, s.omega_body, rtol=1e-11, atol=1e-12)
    bad = tmp_path / "b.csv"
    bad.write_text("t,roll\n0,1\n")
    with pytest.raises(LogFormatError, match="b.csv: CSV lacks column"):
        read_csv(bad)
    bad.write_text(",".join(COLUMNS) + "\n0,1,2,3,4,5,6,7,8,x\n1,1,2,3,4,5,6,7,8,9\n")
    with pytest.raises(LogFormatError, match="not a numeric CSV"):
        read_flight(bad)


def test_nonuniform_csv_is_resampled(tmp_path):
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.5])
    table = np.column_stack([t] + [t * k for k in range(1, 10)])
    p = tmp_path / "n.csv"
    np.savetxt(p, table, delimiter=",", header=",".join(COLUMNS), comments="")
    s = read_csv(p)
    assert s.t_s[1] == pytest.approx(0.02)
    np.testing.assert_allclose(s.f_body[:, 2], 9 * s.t_s, atol=1e-9)


def test_inspect_gives_rates_only_where_they_mean_something(main, capsys):
    """A message seen fewer than 10 times, or with constant stamps, has no rate ("n/a", null in
    JSON), not "916 Hz" from three messages; --system that is not there lists the sources."""
    import json

    from auditor.logs.inspection import _rate

    assert _rate(np.array([0.0, 0.001, 0.002])) is None  # three messages
    assert _rate(np.full(50, 7.0)) is None  # constant stamps
    assert _rate(np.arange(50) * 0.02) == 50.0
    assert main(["inspect", str(SAMPLE), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert all(m["rate_hz"] is None or m["rate_hz"] > 0 for m in doc["messages"])
    assert main(["inspect", str(SAMPLE), "--system", "9"]) == 2
    err = capsys.readouterr().err
    assert "no frames from system 9; the log's sources (system/component): 1/1, 255/190" in err
