"""`auditor check` end to end: the pipeline, the verdict, the scale, the exit codes."""

import json
from pathlib import Path

import numpy as np
import pytest

from auditor import check
from auditor.cli import main
from auditor.core.series import FlightSeries

ROOT = Path(__file__).parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
G = 9.80665


@pytest.fixture(scope="module")
def sample_result():
    return check(SAMPLE)


def test_sample_numbers_equal_the_stages_called_directly(sample_result):
    """read_flight -> washout -> inverse_dynamics by hand gives the report's worst cases."""
    import cueing
    from auditor.logs import read_flight
    from auditor.platform import inverse_dynamics, load_platform

    pf = load_platform()
    flight = read_flight(SAMPLE)
    cue = cueing.washout(flight, cueing.load_cueing(), home=pf.home, cg_platform=pf.payload.cg)
    loads = inverse_dynamics(pf, cue.demand, "paper")
    kin = loads.kinematics
    d = sample_result.to_dict()
    assert d["samples"] == len(flight) and d["verdict"] == "fail"
    speed = np.abs(kin.speed)
    i, leg = np.unravel_index(np.argmax(speed), speed.shape)
    assert d["limits"]["speed"]["worst"] == speed[i, leg]
    assert d["limits"]["speed"]["leg"] == leg + 1 and d["limits"]["speed"]["t"] == flight.t_s[i]
    assert d["limits"]["force"]["worst"] == np.abs(loads.force).max()
    excursion = np.abs(kin.length - 0.45).max()
    assert d["limits"]["stroke"]["worst"] == pytest.approx(excursion, rel=1e-15)
    assert d["limits"]["speed"]["utilisation"] == speed.max() / 0.02


def test_json_report_validates_against_the_schema(tmp_path, capsys):
    import jsonschema

    import reports

    out = tmp_path / "r.json"
    assert main(["check", str(SAMPLE), "--json", str(out), "--no-suggest"]) == 1
    d = json.loads(out.read_text())
    jsonschema.validate(d, reports.load_schema())
    assert d["schema"] == "auditor.report/1" and d["verdict"] == "fail"
    assert "FAIL" in capsys.readouterr().out.upper()


def test_suggested_scale_is_tight_and_passes_with_scale(sample_result, capsys):
    k = sample_result.suggested_scale.overall
    assert 0 < k < 1
    assert check(SAMPLE, scale=k, suggest=False).verdict == "pass"
    assert check(SAMPLE, scale=1.01 * k, suggest=False).verdict == "fail"
    assert main(["check", str(SAMPLE), "--scale", repr(k), "--no-suggest", "-q"]) == 0


def _yaw_pulse_flight(t_pulse=20.0):
    """Hover, then a 1 s pulse of yaw rate 0.8 rad/s at t_pulse.

    Pure yaw about the platform's central axis changes every leg at the
    same |speed| (Table 1 is three-fold symmetric), so all six legs exceed
    the 0.02 m/s limit together, at the pulse, from the rotation channel.
    """
    fs = 50.0
    t = np.arange(0, 40, 1 / fs)
    r = np.where((t >= t_pulse) & (t < t_pulse + 1.0), 0.8, 0.0)
    yaw = np.cumsum(r) / fs
    zeros = np.zeros_like(t)
    rpy = np.stack([zeros, zeros, yaw], 1)
    omega = np.stack([zeros, zeros, r], 1)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    return FlightSeries(t, rpy, omega, f, name="yaw pulse")


def test_constructed_violation_is_reported_at_its_leg_limit_and_time():
    """The pulse's onset at 20 s and its end at 21 s (the washed-out rate
    steps back) violate the speed limit; nothing else does."""
    res = check(_yaw_pulse_flight(), suggest=False)
    assert {v.limit for v in res.violations} == {"speed"}
    assert all(v.channel == "rotation" for v in res.violations)
    onset = [v for v in res.violations if v.t_start == 20.0]
    assert sorted(v.leg for v in onset) == [1, 2, 3, 4, 5, 6]
    assert all(v.t_end < 20.1 for v in onset)
    assert {v.t_start for v in res.violations} == {20.0, 21.0}
    # three-fold symmetry: legs 1, 3, 5 alike and 2, 4, 6 alike
    peak = {v.leg: v.peak for v in onset}
    assert peak[1] == pytest.approx(peak[3], rel=1e-12) == pytest.approx(peak[5], rel=1e-12)
    assert peak[2] == pytest.approx(peak[4], rel=1e-12) == pytest.approx(peak[6], rel=1e-12)


def test_all_report_files_are_written(tmp_path):
    paths = {
        k: tmp_path / f"r.{ext}"
        for k, ext in (("json", "json"), ("markdown", "md"), ("html", "html"), ("junit", "xml"))
    }
    args = ["check", str(SAMPLE), "--no-suggest"] + [a for k, p in paths.items() for a in (f"--{k}", str(p))]
    assert main(args) == 1
    for p in paths.values():
        assert p.stat().st_size > 200


@pytest.mark.parametrize(
    "args, match",
    [
        (["check", "nope.tlog"], "nope.tlog"),
        (["check", str(SAMPLE), "--scale", "-1"], "--scale"),
        (["check", str(SAMPLE), "--scale", "abc"], "invalid float"),
        (["check", str(SAMPLE), "--model", "fast"], "invalid choice"),
        (["check", str(SAMPLE), "--platform", "missing.toml"], "missing.toml"),
        (["check", str(SAMPLE), "--cueing", "missing.toml"], "missing.toml"),
        (["check", str(SAMPLE), "--rrd", "/nonexistent-dir/x.rrd"], "/nonexistent-dir"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, match, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err and "Traceback" not in err


def test_unreadable_log_and_bad_config_files(tmp_path, capsys):
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 100)
    assert main(["check", str(junk)]) == 2
    bad = tmp_path / "cue.toml"
    bad.write_text("[tilt]\nlp_cutoff_hz = -1\n")
    assert main(["check", str(SAMPLE), "--cueing", str(bad)]) == 2
    pf = tmp_path / "pf.toml"
    pf.write_text("[joints]\nbase_radius = 0\n")
    assert main(["check", str(SAMPLE), "--platform", str(pf)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and all(line.startswith("auditor: error:") for line in err)


def test_full_size_platform_passes_where_table1_fails():
    """The same flight at the same cue scale: the full-size sample platform
    holds it, Table 1's 0.02 m/s actuators do not."""
    big = ROOT / "samples" / "platforms" / "rexroth_emotion1500.toml"
    assert check(SAMPLE, big, scale=0.3, suggest=False).verdict == "pass"
    assert check(SAMPLE, scale=0.3, suggest=False).verdict == "fail"


def test_binary_config_files_exit_2_with_one_line(tmp_path, capsys):
    junk = tmp_path / "junk.toml"
    junk.write_bytes(bytes(range(256)) * 4)
    for opt in ("--platform", "--cueing"):
        assert main(["check", str(SAMPLE), opt, str(junk), "--no-suggest"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "junk.toml" in err and "not UTF-8 text" in err


def test_cue_then_demand_is_the_front_half_of_check(tmp_path, sample_result):
    """The contract: `auditor cue` piped into `auditor demand` gives the legs
    `check` audits (to the 9 significant digits of the CSV files)."""
    import pandas as pd

    traj, legs = tmp_path / "traj.csv", tmp_path / "legs.csv"
    assert main(["cue", str(SAMPLE), "--out", str(traj)]) == 0
    assert main(["demand", str(traj), "--out", str(legs)]) == 0
    out = pd.read_csv(legs)
    s = sample_result.series
    np.testing.assert_allclose(out[[f"L{i}" for i in range(1, 7)]], s.leg_length, rtol=1e-8)
    np.testing.assert_allclose(out[[f"Ldot{i}" for i in range(1, 7)]], s.leg_speed, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(out[[f"F{i}" for i in range(1, 7)]], s.leg_force, rtol=1e-6, atol=1e-6)


def test_suggested_scale_status_tells_the_null_cases_apart(sample_result, tmp_path, capsys):
    """status: found (the sample), not_searched (--no-suggest), fails_at_home (a payload the
    legs cannot hold even at rest): `overall` is null in the last two, for different reasons."""
    assert sample_result.suggested_scale.status == "found"
    lean = check(SAMPLE, suggest=False)
    assert lean.suggested_scale.to_dict()["status"] == "not_searched" and lean.suggested_scale.overall is None
    assert main(["check", str(SAMPLE), "--no-suggest"]) == 1
    out = capsys.readouterr().out
    assert "Suggested scale: not searched - the search was not run (--no-suggest)" in out
    assert "no cue scale" not in out
    heavy = tmp_path / "heavy.toml"
    text = (ROOT / "samples" / "platforms" / "table1.toml").read_text()
    heavy.write_text(text.replace("mass = 4.0", "mass = 400.0", 1))
    res = check(SAMPLE, heavy)
    assert res.suggested_scale.status == "fails_at_home" and res.suggested_scale.overall is None
    assert main(["check", str(SAMPLE), "--platform", str(heavy)]) == 1
    assert "no cue scale in (0, 1] passes: the platform exceeds a limit at home" in capsys.readouterr().out


def test_stroke_says_which_end_the_leg_went_to(sample_result):
    """The stroke summary's worst is an excursion from mid-stroke; its leg_length, rebuilt from
    the cue channels at that sample, is mid-stroke plus or minus it, to round-off."""
    s = sample_result.limits["stroke"]
    mid = 0.5 * (0.3 + 0.6)
    assert s.leg_length is not None and abs(abs(s.leg_length - mid) - s.worst) < 1e-12
    assert s.to_dict()["leg_length"] == s.leg_length and "leg_length" not in sample_result.limits["speed"].to_dict()
