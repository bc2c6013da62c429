"""The Rerun recording, read back with rerun's own reader (``rerun.chunk``)."""

import dataclasses
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

rr = pytest.importorskip("rerun")

from auditor.audit.result import AuditInfo  # noqa: E402
from auditor.cli import main  # noqa: E402
from auditor.commands import view  # noqa: E402
from reports import blueprint as bp  # noqa: E402
from reports import recording  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "flight.tlog"

FULL_RATE = (
    "/flight/rpy_deg",
    "/flight/omega_body_deg_s",
    "/flight/f_body",
    "/cueing/p_base",
    "/cueing/rpy_platform_deg",
    "/platform/leg_length",
    "/platform/leg_speed",
    "/platform/leg_force",
    "/verdict/utilisation",
)


@pytest.fixture(scope="module")
def result():
    from auditor import check

    return check(SAMPLE, suggest=False)


@pytest.fixture(scope="module")
def rrd(result, tmp_path_factory):
    return recording.write_recording(result, tmp_path_factory.mktemp("rrd") / "flight.rrd")


@pytest.fixture(scope="module")
def store(rrd):
    """Entity path -> {"temporal": [RecordBatch], "static": [RecordBatch]}."""
    out = defaultdict(lambda: {"temporal": [], "static": []})
    for chunk in rr.chunk.RrdReader(rrd).stream():
        out[chunk.entity_path]["static" if chunk.is_static else "temporal"].append(chunk.to_record_batch())
    return dict(out)


def _column(store, entity, name):
    """(times in s, values) of one temporal component, in time order."""
    batches = store[entity]["temporal"]
    t = np.concatenate([b.column(bp.TIMELINE).cast(pa.int64()).to_numpy() for b in batches]) * 1e-9
    cells = [cell for b in batches for cell in b.column(name).to_pylist()]
    order = np.argsort(t, kind="stable")
    return t[order], [cells[i] for i in order]


def _scalars(store, entity):
    t, cells = _column(store, entity, "Scalars:scalars")
    return t, np.array(cells, dtype=float)


def _static(store, entity, name):
    for b in store[entity]["static"]:
        if name in b.schema.names:
            return b.column(name).to_pylist()[0]
    raise KeyError(f"{entity}: no static {name}")


def test_entity_paths(store):
    expected = set(FULL_RATE) | {
        "/platform/leg_length/limits",
        "/platform/leg_speed/limits",
        "/platform/leg_force/limits",
        "/verdict/utilisation/limit",
        "/verdict/violations",
        "/cueing/events",
        "/world",
        "/world/base",
        "/world/plate",
        "/world/legs",
        "/__properties/audit",
    }
    assert expected <= set(store)
    # every path is /stage/signal[/...] under the stages the design names
    stages = {p.split("/")[1] for p in store}
    assert stages <= {"flight", "cueing", "platform", "verdict", "world", "fidelity", "__properties"}
    assert {f"/fidelity/{c}/{k}" for c in bp.FIDELITY_CHANNELS for k in ("vehicle", "platform", "threshold")} <= set(
        store
    )


def test_full_rate_series_have_one_row_per_sample(store, result):
    for entity in FULL_RATE:
        t, v = _scalars(store, entity)
        assert t.shape == (result.samples,), entity
        np.testing.assert_allclose(t, result.t_s, atol=1e-9, err_msg=entity)  # ns clock


def test_series_are_the_results_numbers(store, result):
    _, length = _scalars(store, "/platform/leg_length")
    np.testing.assert_array_equal(length, result.series.leg_length)
    _, force = _scalars(store, "/platform/leg_force")
    np.testing.assert_array_equal(force, result.series.leg_force)
    _, rpy = _scalars(store, "/flight/rpy_deg")
    np.testing.assert_allclose(rpy, np.rad2deg(result.series.rpy), rtol=1e-12)
    _, util = _scalars(store, "/verdict/utilisation")
    names = _static(store, "/verdict/utilisation", "SeriesLines:names")
    k = names.index("speed")
    np.testing.assert_allclose(util[:, k], result.series.utilisation["speed"].max(axis=1), rtol=1e-12)


def test_limit_lines_are_the_platforms_limits(store, result):
    a = result.info.actuator
    margin = result.info.platform.details["limits"]["stroke_margin"]
    expected = {
        "/platform/leg_length/limits": (a["min_length"] + margin, a["max_length"] - margin),
        "/platform/leg_speed/limits": (-a["max_speed"], a["max_speed"]),
        "/platform/leg_force/limits": (-a["max_force"], a["max_force"]),
    }
    for entity, (lo, hi) in expected.items():
        t, v = _scalars(store, entity)
        np.testing.assert_allclose(t, [result.t_s[0], result.t_s[-1]], atol=1e-9)  # spans the flight
        np.testing.assert_array_equal(v, [[lo, hi], [lo, hi]], err_msg=entity)
    _, one = _scalars(store, "/verdict/utilisation/limit")
    np.testing.assert_array_equal(one.ravel(), [1.0, 1.0])


def test_one_text_entry_per_violation_interval(store, result):
    assert result.violations  # the sample flight fails
    t, text = _column(store, bp.VIOLATION_LOG, "TextLog:text")
    _, level = _column(store, bp.VIOLATION_LOG, "TextLog:level")
    assert len(text) == len(result.violations)
    vs = sorted(result.violations, key=lambda v: (v.t_peak, v.limit, v.leg or 0))
    np.testing.assert_allclose(t, [v.t_peak for v in vs], atol=1e-9)
    flat = lambda cells: [c[0] if isinstance(c, list) else c for c in cells]  # noqa: E731
    assert flat(level) == [recording.severity(v.utilisation) for v in vs]
    assert set(flat(level)) <= {"WARN", "ERROR", "CRITICAL"}
    worst = max(vs, key=lambda v: v.utilisation)
    assert f"leg {worst.leg} {worst.limit}" in flat(text)[vs.index(worst)]


def test_cue_events_are_logged(store, result):
    _, text = _column(store, bp.EVENT_LOG, "TextLog:text")
    assert len(text) == len(result.events)


def test_violation_markers_sit_on_violating_samples(store, result):
    u = result.series.utilisation["speed"]
    _, quantity = _scalars(store, "/platform/leg_speed")
    legs = {v.leg for v in result.violations if v.limit == "speed"}
    for leg in legs:
        t, v = _scalars(store, f"/platform/leg_speed/violations/leg{leg}")
        k = np.searchsorted(result.t_s, t - 1e-9)
        assert np.all(u[k, leg - 1] > 1.0)
        np.testing.assert_array_equal(v.ravel(), quantity[k, leg - 1])
        for viol in (x for x in result.violations if x.limit == "speed" and x.leg == leg):
            assert np.min(np.abs(t - viol.t_peak)) < 1e-6  # every interval's peak is marked


def test_3d_view_at_display_rate_with_violation_peaks(store, result):
    t, strips = _column(store, "/world/legs", "LineStrips3D:strips")
    idx = recording.display_indices(result.t_s, recording.DISPLAY_RATE_HZ, [v.t_peak for v in result.violations])
    np.testing.assert_allclose(t, result.t_s[idx], atol=1e-9)
    assert len(t) < result.samples / 3
    legs = np.array(strips[0], dtype=float)  # 6 legs of 2 points, in B
    np.testing.assert_allclose(legs[:, 0], result.info.platform.details["base_joints"], atol=1e-6)
    # the result holds no joints (144 B a sample): the recording recomputes them from the pose it shows, and
    # the legs it draws have the model's lengths
    for k in (0, len(idx) // 2, len(idx) - 1):
        legs = np.array(strips[k], dtype=float)
        np.testing.assert_allclose(np.linalg.norm(legs[:, 1] - legs[:, 0], axis=1),
                                   result.series.leg_length[idx[k]], atol=2e-6)  # fmt: skip
    assert np.all(legs[:, 1, 2] < 0)  # the platform is above the base: z down
    _, colours = _column(store, "/world/legs", "LineStrips3D:colors")
    over = recording.leg_utilisation(result)[idx] > 1.0
    red = np.array(colours, dtype=np.uint32) == int.from_bytes(bytes([*recording.OVER_LIMIT_RGB, 255]), "big")
    np.testing.assert_array_equal(red, over)
    xyz = _static(store, "/world", "ViewCoordinates:xyz")
    assert xyz == [[5, 3, 2]]  # Forward, Right, Down (rerun ViewDir values): B itself


def test_properties_and_blueprint(rrd, store, result):
    props = recording.read_properties(rrd)
    assert props["verdict"] == result.verdict
    assert props["platform"] == result.info.platform.name
    assert props["log"] == result.info.log.name == "flight.tlog"
    assert props["focus_t_s"] == pytest.approx(bp.focus(result)[0])
    reader = rr.chunk.RrdReader(rrd)
    (blueprint,) = reader.blueprints()
    paths = {c.entity_path for c in reader.stream(store=blueprint)}
    assert "/time_panel" in paths and "/viewport" in paths
    assert sum(p.startswith("/view/") and p.count("/") == 2 for p in paths) >= 5


def test_blueprint_focus_is_the_worst_violation(result):
    t, t0, t1 = bp.focus(result)
    worst = max(result.violations, key=lambda v: v.utilisation)
    assert (t, t0, t1) == (worst.t_peak, worst.t_start, worst.t_end)
    passing = dataclasses.replace(result, violations=(), verdict="pass")
    s = max(result.limits.values(), key=lambda s: s.utilisation)
    assert bp.focus(passing) == (s.t, s.t, s.t)


def test_rrd_verify_accepts_the_file(rrd):
    proc = subprocess.run(
        [view.viewer_executable(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr


def _content(path):
    """Every chunk's entity, staticness and columns (row ids aside), comparable across files; the
    recording's properties (its id and start time) left out."""
    out = defaultdict(list)
    for chunk in rr.chunk.RrdReader(path).stream():
        if str(chunk.entity_path) == "/__properties":
            continue
        b = chunk.to_record_batch()
        cols = {n: b.column(n).to_pylist() for n in b.schema.names if "rowid" not in n.lower()}
        out[(str(chunk.entity_path), chunk.is_static)].append(repr(sorted(cols.items())))
    return {k: sorted(v) for k, v in out.items()}


def test_the_console_check_records_without_pandas_and_the_same_content(rrd, tmp_path):
    """The console script's check keeps pyarrow from importing pandas (0.5 s; reports.recording's
    pandas_unseen) and records the same thing as the in-process writer, pandas loaded or not."""
    out = tmp_path / "console.rrd"
    prog = (
        "import atexit, sys\n"
        "atexit.register(lambda: print('pandas' in sys.modules))\n"
        "from auditor import cli\n"
        f"sys.argv = ['auditor', 'check', {str(SAMPLE)!r}, '--no-suggest', '-q', '--rrd', {str(out)!r}]\n"
        "cli.run()"
    )
    proc = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "False"
    got, want = _content(out), _content(rrd)
    assert got.keys() == want.keys() and len(got) > 50
    assert got == want


def test_pandas_unseen_hides_only_an_unloaded_pandas(monkeypatch):
    """Inside the block pandas cannot be imported (the test can fail: outside it, it can); with pandas
    loaded already the block changes nothing."""
    import importlib

    pd = pytest.importorskip("pandas")
    monkeypatch.delitem(sys.modules, "pandas")
    with recording.pandas_unseen(), pytest.raises(ModuleNotFoundError, match="not needed by this recording"):
        importlib.import_module("pandas")
    assert not any(isinstance(f, recording._NoPandas) for f in sys.meta_path)
    monkeypatch.setitem(sys.modules, "pandas", pd)
    with recording.pandas_unseen():
        assert importlib.import_module("pandas") is pd


def test_helpers():
    t = np.arange(0, 2.0, 0.02)
    idx = recording.display_indices(t, 10.0, keep=[0.34])
    assert idx[0] == 0 and idx[-1] == t.size - 1 and 17 in idx
    assert np.diff(t[idx][:4]) == pytest.approx([0.1, 0.1, 0.1])
    assert recording.display_indices(t, 100.0).size == t.size
    rgb = recording.leg_colours(np.array([[0.0, 0.5, 1.0, 1.01, np.inf, np.nan]]))
    assert tuple(rgb[0, 3]) == tuple(rgb[0, 4]) == recording.OVER_LIMIT_RGB
    assert tuple(rgb[0, 5]) == (128, 128, 128)
    assert [recording.severity(u) for u in (1.01, 1.5, 3.0)] == ["WARN", "ERROR", "CRITICAL"]
    assert view.has_display({"DISPLAY": ":0"}, "linux")
    assert view.has_display({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    assert not view.has_display({}, "linux")
    assert view.has_display({}, "darwin")


def test_cli_check_rrd_and_view_without_display(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out.rrd"
    assert main(["check", str(SAMPLE), "--no-suggest", "-q", "--rrd", str(out)]) == 1
    assert out.stat().st_size > 100_000
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    capsys.readouterr()
    assert main(["view", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert "no display" in line and f"rerun {out.resolve()}" in line and "\n" not in line
    assert main(["view", str(out), "--at", "999"]) == 0  # past the end: said, and still shown
    assert "--at 999 s is outside the recording, which spans 0 to 119.96 s" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "missing.rrd")]) == 2
    junk = tmp_path / "junk.rrd"
    junk.write_bytes(b"not an rrd")
    assert main(["view", str(junk)]) == 2
    assert "not a Rerun recording" in capsys.readouterr().err


def test_check_view_without_display_keeps_the_verdict(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.setattr("tempfile.gettempdir", lambda: str(tmp_path))
    assert main(["check", str(SAMPLE), "--no-suggest", "-q", "--view"]) == 1
    (written,) = tmp_path.glob("flight.*.auditor.rrd")  # a name of its own per run
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.startswith("auditor: no display here") and f"`rerun {written.resolve()}`" in last
    assert main(["check", str(SAMPLE), "--no-suggest", "-q", "--view"]) == 1
    assert len(list(tmp_path.glob("flight.*.auditor.rrd"))) == 2


def test_leg_plots_open_on_their_limits():
    """The leg plots' y axes are set from the actuator's limits (the 0.02 m/s speed limit
    vanished on an axis fitted to 0.4 m/s peaks, and the force plot had one tick), with room
    around them; a result without its platform lets the viewer fit the data."""
    from auditor import check
    from reports.blueprint import Y_LIMITS, _leg_ranges

    res = check(SAMPLE, suggest=False, series=False)
    r = _leg_ranges(res)
    assert r["speed"] == pytest.approx((-Y_LIMITS * 0.02, Y_LIMITS * 0.02))
    assert r["force"][0] < -90.0 and r["force"][1] > 90.0
    assert r["stroke"][0] < 0.3 and r["stroke"][1] > 0.6

    bare = dataclasses.replace(res, info=AuditInfo())
    assert _leg_ranges(bare) == {"stroke": None, "speed": None, "force": None}


def test_perceived_motion_is_the_results_and_the_band_its_threshold(store, result, rrd):
    """Each ``/fidelity/<channel>`` holds the result's perceived vehicle and platform (full rate;
    rates in deg/s) and the threshold band about what the model perceives at rest.

    Reference: the band's edges are the report's own ``threshold`` of the channel about the rest
    value, 0 on the rates and on fx, fy; on fz the otolith's DC gain K (the set's ``otolith.gain``,
    0.4 in the default set, docs/perception.md section 5) times the rest specific force -9.80665.
    The recording's properties carry the report's ``total_thr`` and ``cues_felt_pct``.
    """
    d = result.to_dict()["fidelity"]
    held = result.fidelity
    assert held.perceived_vehicle is not None  # the module's result keeps its series
    for j, key in enumerate(bp.FIDELITY_CHANNELS):
        k = np.rad2deg(1.0) if key.endswith("_rate") else 1.0
        for name, want in (("vehicle", held.perceived_vehicle), ("platform", held.perceived_platform)):
            t, got = _scalars(store, f"/fidelity/{key}/{name}")
            np.testing.assert_allclose(t, result.t_s, atol=1e-9)
            np.testing.assert_allclose(got.ravel(), want[:, j] * k, rtol=1e-12, err_msg=f"{key} {name}")
        thr = d["channels"][key]["threshold"]
        rest = -0.4 * 9.80665 if key == "fz" else 0.0
        t, band = _scalars(store, f"/fidelity/{key}/threshold")
        np.testing.assert_allclose(t, [result.t_s[0], result.t_s[-1]], atol=1e-9)
        np.testing.assert_allclose(band, [[(rest - thr) * k, (rest + thr) * k]] * 2, rtol=1e-12, err_msg=key)
    # the default set's rate thresholds are Benson's 2.04, 2.07, 1.5 deg/s: the band's half-width
    _, roll = _scalars(store, "/fidelity/roll_rate/threshold")
    assert roll[0, 1] == pytest.approx(2.04, rel=1e-12)
    props = recording.read_properties(rrd)
    assert props["total_thr"] == d["total_thr"]
    assert props["cues_felt_pct"] == d["cues_felt_pct"]
    worst = max(d["channels"], key=lambda c: d["channels"][c]["rms_error_thr"])
    assert props["worst_channel"] == worst


def test_blueprint_has_the_perceived_view_only_with_perceived_series(result):
    """The default blueprint's "perceived" tab has one plot per channel on ``/fidelity/<channel>``;
    a result without the perceived signals (an audit that keeps no series) gets none."""

    def origins(blueprint_result):
        views = []

        def walk(c):
            for child in getattr(c, "contents", None) or []:
                walk(child)
            if isinstance(c, rr.blueprint.TimeSeriesView):
                views.append(str(c.origin))

        walk(bp.build_blueprint(blueprint_result).root_container)
        return views

    assert {f"/fidelity/{c}" for c in bp.FIDELITY_CHANNELS} <= set(origins(result))
    bare = dataclasses.replace(
        result, fidelity=dataclasses.replace(result.fidelity, perceived_vehicle=None, perceived_platform=None)
    )
    assert not [o for o in origins(bare) if o.startswith("/fidelity")]


# --- the write path's own conversions, against rerun's and the former code's ---


def test_line_strips_are_the_array_rerun_builds():
    """``line_strips`` builds the 3D view's strips with numpy offsets; the reference is rerun's own
    converter (``LineStrip3DBatch`` of the float32 points, which loops over the strips in Python).
    Equal arrays of equal type: rerun then takes ours as it is (``BaseBatch`` keeps an array of its
    own type), so the recording holds the same cells."""
    rng = np.random.default_rng(28)
    for k, p in ((1, 2), (5, 7), (1000, 2), (333, 7)):
        points = rng.normal(scale=0.3, size=(k, p, 3))  # float64 in, float32 stored (rerun's Vec3D)
        ours = recording.line_strips(points)
        theirs = rr.components.LineStrip3DBatch(points.astype(np.float32)).as_arrow_array()
        assert ours.type == theirs.type == rr.components.LineStrip3DBatch._ARROW_DATATYPE
        assert ours.equals(theirs), (k, p)
        assert rr.components.LineStrip3DBatch(ours).as_arrow_array() is ours
    assert np.array_equal(
        np.array(recording.line_strips(np.float32([[[1, 2, 3], [4, 5, 6]]])).to_pylist()), [[[1, 2, 3], [4, 5, 6]]]
    )


def test_text_log_times_are_the_ns_rerun_makes_of_a_list():
    """``_times`` turns the text logs' times into ns for the whole array; rerun's reference, for a list
    of floats, is ``round(1e9 * t)`` one value at a time. Halves of a ns (rounded to even by both),
    an hour's worth of seconds and values just either side of a ns are the edge cases."""
    rng = np.random.default_rng(3)
    ts = [0.0, 0.5e-9, 1.5e-9, 2.5e-9, 3600.123456789, 3599.9999999995, 1e-9 - 1e-18, 12.34]
    ts += list(rng.uniform(0, 36_000, 2000))
    ours = recording._times(iter(ts)).as_arrow_array()
    theirs = rr.TimeColumn(bp.TIMELINE, duration=ts).as_arrow_array()
    assert ours.type == theirs.type
    assert ours.equals(theirs)
    assert recording._times(iter([])).as_arrow_array().equals(rr.TimeColumn(bp.TIMELINE, duration=[]).as_arrow_array())


def _markers_before(result, limit, shown):
    """The markers as the recording chose them before issue 28 (``np.union1d`` per leg): the
    reference for :func:`recording.violation_markers`' mask."""
    t = np.asarray(result.t_s, dtype=float)
    over = np.asarray(result.series.utilisation[limit]) > 1.0
    out = {}
    for leg in np.flatnonzero(over.any(axis=0)):
        vs = [v for v in result.violations if v.limit == limit and v.leg == leg + 1]
        ends = np.searchsorted(t, [x for v in vs for x in (v.t_start, v.t_peak, v.t_end)]).clip(0, t.size - 1)
        k = np.union1d(shown[over[shown, leg]], ends)
        out[int(leg) + 1] = k[over[k, leg]]
    return out


@pytest.mark.parametrize("rate", [0.5, recording.DISPLAY_RATE_HZ, 1000.0])
def test_violation_markers_are_the_former_choice(result, rate):
    shown = recording.display_indices(result.t_s, rate, [v.t_peak for v in result.violations])
    for limit in bp.LEG_PLOTS:
        ours, before = recording.violation_markers(result, limit, shown), _markers_before(result, limit, shown)
        assert ours.keys() == before.keys()
        for leg in ours:
            assert ours[leg].dtype == before[leg].dtype
            np.testing.assert_array_equal(ours[leg], before[leg], err_msg=f"{limit} leg {leg}")
    assert any(recording.violation_markers(result, limit, shown) for limit in bp.LEG_PLOTS)  # the sample fails


def test_leg_utilisation_at_the_shown_samples(result):
    idx = recording.display_indices(result.t_s, recording.DISPLAY_RATE_HZ)
    np.testing.assert_array_equal(recording.leg_utilisation(result, idx), recording.leg_utilisation(result)[idx])
