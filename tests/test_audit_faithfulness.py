"""Faithfulness in the verdict: why an audit may not have seen the flight, and --strict."""

import json

import numpy as np
import pytest

from auditor import check
from auditor.audit.faithfulness import MIN_FAITHFUL_DURATION_S, not_faithful
from auditor.cli import main
from auditor.core.series import FlightSeries
from auditor.logs import write_csv
from reports import to_html, to_markdown, to_text

G = 9.80665


def _hover(seconds: float, fs: float = 50.0, **kw) -> FlightSeries:
    t = np.arange(0.0, seconds, 1.0 / fs)
    z = np.zeros((t.size, 3))
    return FlightSeries(t, z, z, np.tile([0.0, 0.0, -G], (t.size, 1)), name="hover", **kw)


def test_reasons_are_the_slow_sources_the_gaps_and_a_short_log():
    assert not_faithful(_hover(60.0)) == ()
    assert not_faithful(_hover(60.0, native_rate_hz={"attitude": 9.85, "rates": 50.0})) == ("attitude 9.85 Hz",)
    assert not_faithful(_hover(0.4)) == ("0.38 s of data",)
    assert not_faithful(_hover(60.0, faithful=False)) == ("see the warnings",)
    # two segments of 30 s with a 30 s gap: 59.96 s of data, one gap
    t = np.concatenate([np.arange(0, 30, 0.02), 60 + np.arange(0, 30, 0.02)])
    z = np.zeros((t.size, 3))
    n = t.size // 2
    gapped = FlightSeries(t, z, z, np.tile([0.0, 0.0, -G], (t.size, 1)), segments=((0, n), (n, t.size)))
    assert not_faithful(gapped) == ("1 gap in the log",)
    # the threshold is on audited data, gaps excluded
    assert not_faithful(_hover(MIN_FAITHFUL_DURATION_S + 0.1)) == ()


def test_verdict_line_and_reports_say_not_faithful():
    res = check(_hover(5.0), suggest=False)
    assert res.passed and not res.faithful and res.not_faithful == ("5 s of data",)
    d = res.to_dict()
    assert d["faithful"] is False and d["not_faithful"] == ["5 s of data"]
    assert to_text(res).startswith("auditor check: PASS (not faithful: 5 s of data) - every limit holds")
    assert "**PASS** (not faithful: 5 s of data)" in to_markdown(res).splitlines()[0]
    assert "auditor check: PASS (not faithful: 5 s of data)" in to_html(res)
    ok = check(_hover(30.0), suggest=False)
    assert ok.faithful and ok.to_dict()["not_faithful"] == []
    assert to_text(ok).startswith("auditor check: PASS - every limit holds")


@pytest.mark.parametrize("strict, code", [(False, 0), (True, 1)])
def test_strict_fails_an_unfaithful_pass(tmp_path, capsys, strict, code):
    log = tmp_path / "short.csv"
    write_csv(_hover(5.0), log)
    out = tmp_path / "r.json"
    args = ["check", str(log), "--no-suggest", "--json", str(out), *(["--strict"] if strict else [])]
    assert main(args) == code
    cap = capsys.readouterr()
    assert cap.out.startswith("auditor check: PASS (not faithful: 5 s of data)")
    assert ("--strict: not faithful (5 s of data): exit 1" in cap.err) == strict
    assert json.loads(out.read_text())["verdict"] == "pass"  # the verdict is the limits'; --strict is the exit code
