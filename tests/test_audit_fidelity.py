"""The audit's fidelity (issue 27, "In every report"): what the pilot still feels, in every report.

The perception model itself (filters, metrics) is tested in test_perception.py; these test how the audit
feeds it (which motion, at which point, at which scale, on which clock) and what the reports make of it.
"""

import json
import re
from pathlib import Path

import numpy as np
import pytest

import perception
from auditor import check
from auditor.audit import audit
from auditor.audit.fidelity import head_point, platform_part, vehicle_input
from auditor.cli import main
from auditor.core.demand import PlatformDemand
from auditor.core.errors import ConfigError
from auditor.core.series import FlightSeries
from auditor.logs import read_flight
from auditor.platform import load_platform
from auditor.platform.config import platform_from_dict
from cueing import load_cueing

ROOT = Path(__file__).parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
SCHEMA = ROOT / "reports" / "schema" / "report-1.schema.json"
G = 9.80665
CHANNELS = ("roll_rate", "pitch_rate", "yaw_rate", "fx", "fy", "fz")


@pytest.fixture(scope="module")
def sample():
    """The sample audited with every default (it fails; its suggested scale is below 1)."""
    return check(SAMPLE, series=True)


@pytest.fixture(scope="module")
def flight():
    return read_flight(SAMPLE)


def _rest_flight(seconds=20.0, rate_hz=50.0) -> FlightSeries:
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    z = np.zeros((t.size, 3))
    return FlightSeries(t, z, z, np.tile([0.0, 0.0, -G], (t.size, 1)), name="at rest")


def test_vehicle_at_rest_and_platform_at_rest_read_the_same_and_no_error():
    """A level vehicle at rest reads (0, 0, 0) rad/s and (0, 0, -g) m/s^2; the washout of no motion
    holds the platform at home, level, at rest, whose head reads f = R^T (0 - g_B) = (0, 0, -g) too
    (docs/perception.md). Through the same model both perceive the rest reading: zero on the rates and
    fx, fy, and K (-g) on fz with K the otolith's DC gain (0.4 in the default set). So every error is 0,
    there is no cue on any channel, and none is false or missing."""
    result = audit(_rest_flight(), load_platform(), load_cueing(), series=True)
    fid = result.fidelity
    rest = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.4 * G])
    np.testing.assert_allclose(fid.perceived_vehicle, np.broadcast_to(rest, fid.perceived_vehicle.shape), atol=1e-9)
    np.testing.assert_allclose(fid.perceived_platform, fid.perceived_vehicle, atol=1e-9)
    d = result.to_dict()["fidelity"]
    for k in CHANNELS:
        c = d["channels"][k]
        assert c["rms_error"] < 1e-9 and c["peak_error"] < 1e-9
        assert c["cues_felt_pct"] is None and c["correlation"] is None
        assert c["false_cue_pct"] == c["missing_cue_pct"] == c["error_above_thr_pct"] == 0.0
    assert d["total_thr"] < 1e-6 and d["cues_felt_pct"] is None
    assert d["at_suggested"]["scale"] == 1.0  # it passes at full scale: the suggested scale is the one audited
    assert d["at_suggested"]["total_thr"] == d["total_thr"]


def test_platform_specific_force_at_the_head_in_a_pure_roll_is_the_closed_form():
    """P rolls about its x axis through its origin (fixed), phi = A sin(w t), head h = (hx, hy, hz) in P.
    Then omega_P = (phi', 0, 0), alpha_P = (phi'', 0, 0) and, in P,

        a_head = alpha x h + omega x (omega x h) = (0, -phi'' hz - phi'^2 hy, phi'' hy - phi'^2 hz)

    (tangential, then centripetal terms), gravity in P is R^T (0, 0, g) = (0, g sin phi, g cos phi) for
    R = Rx(phi), so the head's specific force is

        f = (0, -phi'' hz - phi'^2 hy - g sin phi, phi'' hy - phi'^2 hz - g cos phi).
    """
    t = np.linspace(0.0, 3.0, 301)
    A, w = 0.3, 2.5
    phi, dphi, ddphi = A * np.sin(w * t), A * w * np.cos(w * t), -A * w * w * np.sin(w * t)
    z = np.zeros_like(t)
    rpy, rate, acc = np.stack([phi, z, z], 1), np.stack([dphi, z, z], 1), np.stack([ddphi, z, z], 1)
    home = np.tile([0.0, 0.0, -0.7], (t.size, 1))
    zero = np.zeros((t.size, 3))
    demand = PlatformDemand(t, home, rpy, zero, rate, zero, acc)
    hx, hy, hz = 0.2, -0.15, -0.6
    got = platform_part(demand, np.array([hx, hy, hz]))
    want = np.stack(
        [
            dphi,
            z,
            z,
            z,
            -ddphi * hz - dphi**2 * hy - G * np.sin(phi),
            ddphi * hy - dphi**2 * hz - G * np.cos(phi),
        ],
        1,
    )
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_the_audit_scores_the_cue_it_audited(flight):
    """An independent route: the one-shot washout of the whole flight (not the audit's cue blocks), its
    demand's platform channels at the payload CG, the flight's channels, and perception.score give the
    report's fidelity to round-off; the run at the suggested scale equals an audit run at that scale."""
    import cueing

    pf, params = load_platform(), load_cueing()
    felt = perception.load_perception()
    result = audit(flight, pf, params, series=True)
    cue = cueing.washout(flight, params, home=pf.home, cg_platform=pf.payload.cg)
    d = cue.demand
    platform = perception.platform_channels(d.rpy, d.rpy_rate, d.rpy_acc, d.a_base, pf.payload.cg)
    vehicle = np.concatenate([flight.omega_body, flight.f_body], axis=1)
    scored = perception.score(flight.t_s, vehicle, platform, felt, flight.segments)
    np.testing.assert_allclose(result.fidelity.perceived_platform, scored.platform, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.fidelity.perceived_vehicle, scored.vehicle, rtol=0, atol=1e-12)
    got, want = result.fidelity.fidelity.to_dict(), scored.fidelity.to_dict()
    for k in CHANNELS:
        for m, w in want["channels"][k].items():
            g = got["channels"][k][m]
            assert (g is None) == (w is None) and (w is None or g == pytest.approx(w, rel=1e-9, abs=1e-12)), (k, m)
    assert got["total_thr"] == pytest.approx(want["total_thr"], rel=1e-9)
    assert got["cues_felt_pct"] == pytest.approx(want["cues_felt_pct"], rel=1e-12)
    s = result.suggested_scale.overall
    assert s is not None and s < 1.0
    at_s = audit(flight, pf, params, scale=s, suggest=False).fidelity.fidelity.to_dict()
    assert result.fidelity.to_dict()["at_suggested"] == {"scale": s, **at_s}
    assert result.fidelity.at_suggested.total_thr != result.fidelity.fidelity.total_thr


@pytest.mark.parametrize("chunk", [7, 1 << 16])
def test_chunked_channel_metrics_equal_perception_fidelity(monkeypatch, chunk):
    """The audit's per-channel metrics summed over chunks of samples (auditor.audit.fidelity.score, memory
    bounded on a long flight) are perception.fidelity's on the whole arrays: the same counts exactly,
    the sums to round-off. Random perceived signals about the rest reading, with a constant channel
    (correlation None), one with no vehicle cue (cues_felt None) and samples of opposite sign."""
    import auditor.audit.fidelity as af

    monkeypatch.setattr(af, "CHUNK", chunk)
    params = perception.load_perception()
    thr, rest = np.array(params.thresholds.si), perception.rest_perceived(params)
    rng = np.random.default_rng(7)
    n = 1000
    v = rest + rng.normal(size=(n, 6)) * 3 * thr
    p = rest + 0.6 * (v - rest) + rng.normal(size=(n, 6)) * thr
    v[:, 1] = rest[1] + 0.5 * thr[1] * np.sin(np.arange(n) / 50)  # below threshold: no vehicle cue
    p[:, 2] = rest[2]  # the platform never moves on yaw: constant
    want = perception.fidelity(v, p, thr, rest)
    got = [af.channel_fidelity(v[:, j], p[:, j], float(thr[j]), float(rest[j])) for j in range(6)]
    for j, (name, w) in enumerate(want.channels):
        g = got[j][0]
        for key in ("error_above_thr_pct", "false_cue_pct", "missing_cue_pct", "cues_felt_pct", "peak_error"):
            assert getattr(g, key) == getattr(w, key), (name, key)
        for key in ("rms_error", "rms_error_thr", "correlation"):
            a, b = getattr(g, key), getattr(w, key)
            assert (a is None) == (b is None) and (a is None or a == pytest.approx(b, rel=1e-12, abs=1e-15))
    assert got[1][0].cues_felt_pct is None and got[2][0].correlation is None
    assert got[0][0].false_cue_pct > 0 and got[0][0].cues_felt_pct > 0


def test_vehicle_moved_to_the_reference_point_as_the_cueing_moves_it(flight):
    """With reference.offset_body_m = r the vehicle's specific force is f + alpha x r + omega x (omega x r),
    the same numbers the cueing's own moved_specific_force gives (its implementation, not perception's)."""
    from dataclasses import replace

    from cueing.result import moved_specific_force, sample_rate

    base = load_cueing()
    r = (0.8, -0.3, 0.4)
    params = replace(base, reference=replace(base.reference, offset_body_m=r))
    got = vehicle_input(flight, params)
    assert len(flight.segments) == 1  # one segment: the cueing's layout is the whole series
    want = moved_specific_force(flight, r, sample_rate(flight))
    np.testing.assert_allclose(got[:, 3:], want, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got[:, :3], flight.omega_body)
    assert not np.allclose(got[:, 3:], flight.f_body)


def test_report_json_validates_and_at_suggested_is_null_without_a_suggested_scale(sample, flight, tmp_path):
    """Both with a suggested scale and with none searched (--no-suggest: at_suggested null)."""
    import jsonschema

    schema = json.loads(SCHEMA.read_text())
    d = json.loads(json.dumps(sample.to_dict()))
    jsonschema.validate(d, schema)
    assert d["fidelity"]["at_suggested"]["scale"] == d["suggested_scale"]["overall"]
    out = tmp_path / "r.json"
    assert main(["check", str(SAMPLE), "--json", str(out), "--no-suggest", "-q"]) == 1
    plain = json.loads(out.read_text())
    jsonschema.validate(plain, schema)
    assert plain["fidelity"]["at_suggested"] is None
    assert plain["fidelity"]["channels"] == d["fidelity"]["channels"]
    fid = d["fidelity"]
    assert fid["total_thr"] == pytest.approx(np.mean([fid["channels"][k]["rms_error_thr"] for k in CHANNELS]))
    assert fid["perception"]["name"] == perception.load_perception().name
    assert fid["head_point"] == list(load_platform().payload.cg)
    bad = json.loads(json.dumps(d))
    bad["fidelity"]["channels"]["fz"]["cues_felt_pct"] = 130.0
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
    old = {k: v for k, v in d.items() if k != "fidelity"}
    jsonschema.validate(old, schema)  # a report written before the key still validates


def test_perception_option_changes_the_numbers_and_a_bad_set_exits_2(tmp_path, capsys):
    """The second set (other canal and otolith constants, same thresholds) scores the same cue
    differently; an unknown set or an unreadable file is one error line and exit 2."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["check", str(SAMPLE), "--json", str(a), "--no-suggest", "-q"]) == 1
    assert main(["check", str(SAMPLE), "--json", str(b), "--no-suggest", "-q", "--perception", "chalmers-benson"]) == 1
    fa, fb = json.loads(a.read_text())["fidelity"], json.loads(b.read_text())["fidelity"]
    assert fb["perception"]["name"] != fa["perception"]["name"]
    assert fb["total_thr"] != fa["total_thr"]
    for k in CHANNELS:
        assert fb["channels"][k]["threshold"] == fa["channels"][k]["threshold"]  # Benson's in both
    capsys.readouterr()
    junk = tmp_path / "junk.toml"
    junk.write_text("[canal]\ntau_l_s = -1\n")
    for arg in ("no-such-set", str(junk)):
        assert main(["check", str(SAMPLE), "--perception", arg]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("auditor: error:") and "Traceback" not in err
    with pytest.raises(ConfigError):
        check(SAMPLE, perception="no-such-set")


def test_head_point_from_the_platform_file(tmp_path, flight):
    """head_point (m, in P) is read, validated, kept in to_dict, and moves where the specific force is
    taken: the rates are the same at every point of the rigid platform, the specific force is not."""
    import tomllib

    table1 = tomllib.loads((ROOT / "auditor" / "platform" / "table1.toml").read_text())
    pf = platform_from_dict({**table1, "head_point": [0.3, 0.0, -1.0]})
    np.testing.assert_array_equal(head_point(pf), [0.3, 0.0, -1.0])
    assert pf.to_dict()["head_point"] == [0.3, 0.0, -1.0]
    assert "head_point" not in load_platform().to_dict()
    np.testing.assert_array_equal(head_point(load_platform()), load_platform().payload.cg)
    for bad in ([0.1, 0.2], "up", [0.0, 0.0, float("nan")], [0.0, 0.0, 1e6]):
        with pytest.raises(ConfigError, match="head_point"):
            platform_from_dict({**table1, "head_point": bad})
    params = load_cueing()
    here = audit(flight, pf, params, suggest=False).to_dict()["fidelity"]
    cg = audit(flight, load_platform(), params, suggest=False).to_dict()["fidelity"]
    assert here["head_point"] == [0.3, 0.0, -1.0]
    for k in CHANNELS[:3]:
        assert here["channels"][k] == cg["channels"][k]
    assert here["channels"]["fx"]["rms_error"] != cg["channels"]["fx"]["rms_error"]


def test_terminal_markdown_and_junit_say_the_reports_numbers(sample):
    """The terminal line's percentages are the report's (cues felt at this scale and at the suggested
    one, and 100 - cues felt on the channel of largest rms_error_thr); Markdown has a row per channel at
    each scale; JUnit has every number as a property, equal to the JSON's."""
    import xml.etree.ElementTree as ET

    import reports

    d = sample.to_dict()
    fid = d["fidelity"]
    text = reports.to_text(sample)
    line = " ".join(text.split("Fidelity: ", 1)[1].split("\n  a cue")[0].split())
    worst = max(CHANNELS, key=lambda k: fid["channels"][k]["rms_error_thr"])
    felt = re.match(r"the pilot feels ([\d.]+) % of the flight's motion cues at this scale, ([\d.]+) % at", line)
    assert felt, line
    assert float(felt[1]) == pytest.approx(fid["cues_felt_pct"], abs=0.5)
    assert float(felt[2]) == pytest.approx(fid["at_suggested"]["cues_felt_pct"], rel=0.05)
    label = worst.replace("_", " ")
    missed = re.search(rf"worst: {label}, ([\d.]+) % of its cues not felt", line)
    assert missed, line
    assert float(missed[1]) == pytest.approx(100 - fid["channels"][worst]["cues_felt_pct"], abs=0.5)
    assert all(len(x) <= 100 for x in text.splitlines())

    md = reports.to_markdown(sample)
    section = md.split("### Fidelity", 1)[1].split("###", 1)[0]
    assert section.count("| roll rate |") == 2 and section.count("| specific force z |") == 2

    root = ET.fromstring(reports.to_junit(sample))
    props = {p.get("name"): p.get("value") for p in root.iter("property")}
    assert float(props["fidelity.total_thr"]) == fid["total_thr"]
    assert float(props["fidelity.at_suggested.scale"]) == fid["at_suggested"]["scale"]
    rest = ET.fromstring(reports.to_junit(audit(_rest_flight(), load_platform(), load_cueing())))
    rest_props = {p.get("name"): p.get("value") for p in rest.iter("property")}
    assert rest_props["fidelity.cues_felt_pct"] == rest_props["fidelity.fz.correlation"] == "null"
    for k in CHANNELS:
        for m, v in fid["channels"][k].items():
            got = props[f"fidelity.{k}.{m}"]
            assert (got == "null") if v is None else float(got) == v
