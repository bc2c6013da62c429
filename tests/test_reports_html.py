"""HTML report: parses, holds the tables, the warnings and one image per figure."""

import base64
import dataclasses
import json
from html.parser import HTMLParser

import numpy as np
import pytest
from _reports import WARNINGS, make_result

import reports
from auditor.audit.result import AuditSeries, Record
from auditor.core.errors import ShapeError
from reports import plots, to_html, to_json


class _Doc(HTMLParser):
    """Collects tables (id -> rows of cell text), images, figures and text."""

    VOID = {"meta", "img", "br", "hr", "link", "input"}

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.tables, self.images, self.figures, self.text = [], {}, [], [], []
        self._table = self._row = self._cell = None
        self.li = []
        self._li = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag not in self.VOID:
            self.stack.append(tag)
        if tag == "table":
            self._table = self.tables.setdefault(a.get("id", f"t{len(self.tables)}"), [])
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "img":
            self.images.append(a)
        elif tag == "figure":
            self.figures.append(a.get("id"))
        elif tag == "li":
            self._li = []

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes <{self.stack[-1:]}>"
        self.stack.pop()
        if tag in ("td", "th"):
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr":
            self._table.append(self._row)
        elif tag == "li":
            self.li.append("".join(self._li).strip())
            self._li = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)
        if self._li is not None:
            self._li.append(data)


def _parse(text):
    doc = _Doc()
    doc.feed(text)
    doc.close()
    assert doc.stack == [], f"unclosed: {doc.stack}"
    return doc


@pytest.fixture(scope="module")
def failing_doc(failing):
    return _parse(to_html(failing))


def test_html_parses_and_holds_the_tables(failing, failing_doc):
    doc = failing_doc
    limits = doc.tables["limits-table"]
    assert limits[0][:2] == ["limit", "status"]
    assert [r[0] for r in limits[1:]] == list(failing.limits)
    assert all(r[1] == "FAIL" for r in limits[1:])
    viol = doc.tables["violations-table"]
    assert len(viol) - 1 == len(failing.violations)
    assert viol[1][0] == "force" and viol[1][5] == "inf N"
    events = doc.tables["events-table"]
    assert [r[1] for r in events[1:]] == ["specific_force_x", "tilt_pitch"]
    text = "".join(doc.text)
    assert "auditor check: FAIL" in text and "0.417" in text


def test_html_warnings_escaped(failing, failing_doc):
    assert [li.lstrip("\u26a0 ") for li in failing_doc.li[: len(WARNINGS)]] == list(WARNINGS)
    raw = to_html(failing)
    assert "&lt;see events&gt;" in raw and "<see events>" not in raw


def test_html_image_per_figure(failing, failing_doc):
    doc = failing_doc
    expected = [  # the utilisation first: it is on the first screen, beside the legs x limits grid
        "utilisation",
        "leg_length",
        "leg_speed",
        "leg_force",
        "condition",
        "rotational_cue",
        "translational_cue",
    ]
    assert doc.figures == [f"fig-{k}" for k in expected]
    assert len(doc.images) == len(expected)
    for img in doc.images:
        assert img["src"].startswith("data:image/png;base64,")
        png = base64.b64decode(img["src"].split(",", 1)[1], validate=True)
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
        assert img["alt"]


def test_html_self_contained(failing):
    raw = to_html(failing, plots=False)
    for ref in ("http://", "https://", "<script", "<link", 'src="/'):
        assert ref not in raw


def test_html_missing_series_leave_figures_out():
    r = make_result(failing=False)
    gone = dict.fromkeys(("leg_force", "condition", "rpy", "rpy_platform", "f_body"))
    r = dataclasses.replace(r, series=dataclasses.replace(r.series, **gone))
    doc = _parse(to_html(r))
    assert doc.figures == ["fig-utilisation", "fig-leg_length", "fig-leg_speed", "fig-translational_cue"]
    assert "None." not in "".join(doc.text)  # it has warnings


def test_series_of_the_wrong_length_are_refused():
    r = make_result(failing=False)
    with pytest.raises(ShapeError, match="series.condition"):
        dataclasses.replace(r, series=dataclasses.replace(r.series, condition=np.zeros(5)))
    with pytest.raises(ShapeError, match="utilisation"):
        dataclasses.replace(r.series, utilisation={"bogus": np.zeros(5)})


def test_html_without_platform_or_series():
    r = make_result(failing=False, warnings=())
    r = dataclasses.replace(r, info=dataclasses.replace(r.info, platform=None), series=AuditSeries())
    doc = _parse(to_html(r))
    assert doc.images == []
    assert "No plots: the result holds no series." in "".join(doc.text)


def test_html_from_report_dict(failing):
    doc = _parse(to_html(json.loads(to_json(failing))))
    assert doc.images == [] and "limits-table" in doc.tables


def test_plot_lines_decimated_and_limits_drawn():
    r = make_result(failing=True, n=60_000)
    got = plots.figures(r, max_points=1000)
    assert [p.key for p in got][:3] == ["leg_length", "leg_speed", "leg_force"]
    for p in got:
        for ax in p.figure.axes:
            for line in ax.get_lines():
                assert len(line.get_xdata()) <= 1000 or len(line.get_xdata()) == 2
    speed = got[1].figure.axes[0]
    levels = sorted({float(ln.get_ydata()[0]) for ln in speed.get_lines() if ln.get_linestyle() == "--"})
    assert levels == [-0.02, 0.02]
    length = got[0].figure.axes[0]
    levels = sorted({round(float(ln.get_ydata()[0]), 9) for ln in length.get_lines() if len(ln.get_xdata()) == 2})
    assert levels == [0.3, 0.305, 0.595, 0.6]  # end stops and stroke limit with margin
    # Infinite force at the singular pose is drawn at the edge, not dropped.
    leg3 = got[2].figure.axes[0].get_lines()[2]
    assert np.nanmax(leg3.get_ydata()) == pytest.approx(4 * 90.0)


def test_decimate_keeps_every_peak():
    rng = np.random.default_rng(7)
    n = 100_003
    t = np.arange(n) * 0.001
    y = rng.normal(size=n)
    # One spike per bucket at most (buckets are ~100 samples): min/max
    # decimation keeps each bucket's extremes, so every spike must survive.
    spikes = rng.choice(n // 1000 - 1, size=25, replace=False) * 1000 + rng.integers(0, 998, 25)
    y[spikes] = 50.0 + np.arange(25)
    y[spikes[:5] + 1] = -60.0
    y[1000:1010] = np.nan
    td, yd = plots.decimate(t, y, 2000)
    assert len(td) <= 2000 and np.all(np.diff(td) > 0)
    assert set(t[spikes]) <= set(td) and np.sum(yd == -60.0) == 5
    assert np.nanmax(yd) == np.nanmax(y) and np.nanmin(yd) == np.nanmin(y)
    short = plots.decimate(t[:100], y[:100], 2000)
    assert short[0] is not None and len(short[0]) == 100


def test_write_reports(tmp_path, failing):
    paths = {k: tmp_path / f"report.{k}" for k in ("json", "markdown", "html", "junit")}
    written = reports.write_reports(failing, **paths)
    assert written == list(paths.values())
    assert json.loads(paths["json"].read_text())["verdict"] == "fail"
    assert paths["markdown"].read_text().startswith("## ")
    _parse(paths["html"].read_text(encoding="utf-8"))
    assert reports.write_reports(failing) == []


def test_write_reports_writes_nothing_if_a_render_fails(tmp_path):
    r = make_result(failing=False)
    log = Record("flight.tlog", details={"sources": {1, 2}})  # not JSON: the JSON renderer raises
    r = dataclasses.replace(r, info=dataclasses.replace(r.info, log=log))
    with pytest.raises(TypeError):
        reports.write_reports(r, markdown=tmp_path / "a.md", json=tmp_path / "a.json")
    assert list(tmp_path.iterdir()) == []


# --- fidelity ---------------------------------------------------------------


def _with_fidelity(r, suggested=True):
    """``r`` with a fidelity scored by the perception model on a known motion.

    The vehicle rolls and surges as sines (0.3 rad/s at 0.5 rad/s; 1.5 m/s^2 at 0.3 rad/s) over
    gravity; the platform gives half of each. The numbers the report must show are the ones
    :func:`perception.score` returns (independent of the renderer); the suggested scale's
    fidelity is the platform at a quarter.
    """
    import perception
    from auditor.audit.result import AuditFidelity

    t = np.asarray(r.t_s)
    vehicle = np.zeros((t.size, 6))
    vehicle[:, 0] = 0.3 * np.sin(0.5 * t)
    vehicle[:, 3] = 1.5 * np.sin(0.3 * t)
    vehicle[:, 5] = -perception.G
    half, quarter = vehicle * 0.5, vehicle * 0.25
    half[:, 5] = quarter[:, 5] = -perception.G
    params = perception.load_perception()
    scored = perception.score(t, vehicle, half, params)
    at = perception.score(t, vehicle, quarter, params).fidelity if suggested else None
    fid = AuditFidelity(params, np.array([0.0, 0.0, -0.05]), scored.fidelity, at, 0.25 if suggested else None,
                        scored.vehicle, scored.platform)  # fmt: skip
    return dataclasses.replace(r, fidelity=fid), scored


def _cells_match(row, channel: dict, k: float):
    """A fidelity table row against the report's numbers for its channel (4 significant figures)."""
    scaled = ("threshold", "rms_error", None, "peak_error")
    keys = ["threshold", "rms_error", "rms_error_thr", "peak_error", "correlation", "error_above_thr_pct",
            "false_cue_pct", "missing_cue_pct", "cues_felt_pct"]  # fmt: skip
    for cell, key in zip(row[2:], keys, strict=True):
        want = channel[key]
        if want is None:
            assert cell == "-", key
        else:
            assert float(cell) == pytest.approx(want * (k if key in scaled else 1.0), rel=5e-4, abs=1e-12), key


def test_html_fidelity_tables_are_the_results_numbers():
    r, _ = _with_fidelity(make_result(failing=False, n=3000))
    d = r.to_dict()["fidelity"]
    doc = _parse(to_html(r, plots=False))
    for table, fid in (("fidelity-table", d), ("fidelity-suggested-table", d["at_suggested"])):
        rows = doc.tables[table]
        assert [x[0] for x in rows[1:7]] == ["roll rate", "pitch rate", "yaw rate", "specific force x",
                                            "specific force y", "specific force z"]  # fmt: skip
        for row, key in zip(rows[1:7], ["roll_rate", "pitch_rate", "yaw_rate", "fx", "fy", "fz"], strict=True):
            _cells_match(row, fid["channels"][key], np.rad2deg(1.0) if key.endswith("_rate") else 1.0)
        total = rows[7]
        assert total[0] == "all six" and float(total[4]) == pytest.approx(fid["total_thr"], rel=5e-4)
        assert float(total[-1]) == pytest.approx(fid["cues_felt_pct"], rel=5e-4)
    # Benson's roll threshold, 2.04 deg/s, as the set gives it
    assert doc.tables["fidelity-table"][1][2] == "2.04"
    text = " ".join(doc.text)
    worst = max(d["channels"], key=lambda c: d["channels"][c]["rms_error_thr"])
    assert worst == "fx"  # the surge's error, 0.75 m/s^2 amplitude, is 12 thresholds; the roll's 4
    assert f"Fidelity at this scale: {d['cues_felt_pct']:.0f} % of the flight's cues felt" in text
    assert f"total_thr {d['total_thr']:.2f}" in text and "worst: specific force x" in text
    assert f"at the suggested 0.25: {d['at_suggested']['cues_felt_pct']:.0f} %" in text


def test_html_without_fidelity_or_suggested_scale():
    """A report without ``fidelity`` has no fidelity section nor perceived figure; one without a
    suggested scale says so instead of a second table."""
    r = make_result(failing=False, n=600)
    doc = _parse(to_html(r))
    assert "fidelity-table" not in doc.tables and "fig-perceived" not in doc.figures
    r, _ = _with_fidelity(r, suggested=False)
    doc = _parse(to_html(r))
    assert "fidelity-table" in doc.tables and "fidelity-suggested-table" not in doc.tables
    assert "No suggested scale: no fidelity at a suggested scale." in "".join(doc.text)
    assert doc.figures[-1] == "fig-perceived"


def test_perceived_figure_draws_the_perceived_signals_and_threshold_bands():
    """One axes per channel: the perceived vehicle and platform lines are the result's signals
    (rates in deg/s), and the grey band spans the threshold about the rest value: 0, and on fz the
    default set's otolith gain 0.4 times -9.80665 m/s^2 (docs/perception.md section 5)."""
    r, scored = _with_fidelity(make_result(failing=False, n=3000))
    (plot,) = [p for p in plots.figures(r) if p.key == "perceived"]
    axes = plot.figure.axes
    d = r.to_dict()["fidelity"]["channels"]
    for j, key in enumerate(["roll_rate", "pitch_rate", "yaw_rate", "fx", "fy", "fz"]):
        ax = axes[(j % 3) * 2 + j // 3]  # 3 x 2, rates in the left column
        k = np.rad2deg(1.0) if key.endswith("_rate") else 1.0
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        np.testing.assert_allclose(lines["perceived vehicle"].get_ydata(), scored.vehicle[:, j] * k, rtol=1e-12)
        np.testing.assert_allclose(lines["perceived platform"].get_ydata(), scored.platform[:, j] * k, rtol=1e-12)
        (band,) = [p for p in ax.patches if p.get_label() == "below the perception threshold"]
        lo, hi = band.get_y(), band.get_y() + band.get_height()  # a Rectangle in axes-x, data-y
        rest = -0.4 * 9.80665 if key == "fz" else 0.0
        thr = d[key]["threshold"]
        assert (lo, hi) == pytest.approx(((rest - thr) * k, (rest + thr) * k), rel=1e-12, abs=1e-15)
        assert f"{d[key]['rms_error_thr']:.2f} x threshold" in ax.get_title(loc="left")
