"""`auditor platform show`, `auditor demand` and `auditor sine` as a user runs them."""

import json

import numpy as np
import pandas as pd
import pytest
from _motion import random_motion

from auditor import __version__
from auditor.cli import main
from auditor.platform import inverse_dynamics, load_platform
from auditor.trajio import POSE, write_demand_csv


def test_platform_show_json_has_the_contract_keys(capsys):
    assert main(["platform", "show", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert np.array(d["base_joints"]).shape == (6, 3) and np.array(d["platform_joints"]).shape == (6, 3)
    assert d["home"] == {"x": 0.0, "y": 0.0, "z": -0.45, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}
    assert set(d["payload"]) == {"mass", "inertia", "cg"} and np.array(d["payload"]["inertia"]).shape == (3, 3)
    assert set(d["actuator"]) == {
        "min_length",
        "max_length",
        "max_speed",
        "max_force",
        "m1",
        "m2",
        "d1",
        "l2",
        "I1c",
        "I2c",
    }
    assert d["gravity"] == 9.80665


def test_platform_show_says_the_singularity_limit_the_audit_applies(capsys):
    """A file without limits.max_condition (the Rexroth one): `limits` keeps its null, `applied`
    gives the 10 x home value the audit uses, and says so; `check`'s singularity limit is it."""
    from auditor.audit.limits import limit_values

    rexroth = "samples/platforms/rexroth_emotion1500.toml"
    assert main(["platform", "show", rexroth, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    pf = load_platform(rexroth)
    assert d["limits"]["max_condition"] is None
    assert d["applied"]["max_condition"] == pytest.approx(10 * pf.home_condition, rel=1e-12)
    assert d["applied"]["max_condition"] == limit_values(pf)["singularity"].value
    assert d["applied"]["max_condition_source"].startswith("10 x the condition number at home")
    assert main(["platform", "show", rexroth]) == 0
    assert f"condition number at most {d['applied']['max_condition']:.4g}" in capsys.readouterr().out


def test_platform_show_text(capsys):
    assert main(["platform", "show"]) == 0
    out = capsys.readouterr().out
    assert "Yomchinda Table 1" in out and "0.3..0.6 m" in out


@pytest.mark.parametrize("model", ["paper", "exact"])
def test_demand_round_trip(tmp_path, capsys, model):
    pf = load_platform()
    demand, _ = random_motion(np.random.default_rng(7), np.linspace(0, 5, 101), pf.home)
    traj, legs = tmp_path / "traj.csv", tmp_path / "legs.csv"
    write_demand_csv(traj, demand)
    assert main(["demand", str(traj), "--out", str(legs), "--model", model]) == 0
    out = pd.read_csv(legs)
    assert list(out.columns[:19]) == ["t"] + [f"{p}{i}" for p in ("L", "Ldot", "F") for i in range(1, 7)]
    ref = inverse_dynamics(pf, demand, model)
    # the CSV keeps 9 significant digits
    np.testing.assert_allclose(out[[f"F{i}" for i in range(1, 7)]], ref.force, rtol=1e-7)
    np.testing.assert_allclose(out[[f"L{i}" for i in range(1, 7)]], ref.kinematics.length, rtol=1e-8)
    assert "101 samples" in capsys.readouterr().out


def test_demand_without_derivatives_differentiates_with_a_warning(tmp_path, capsys):
    pf = load_platform()
    t = np.linspace(0, 10, 1001)
    df = pd.DataFrame({"t": t, **dict(zip(POSE, np.tile(pf.home, (t.size, 1)).T))})
    df["x"] = 0.02 * np.sin(t)
    traj, legs = tmp_path / "traj.csv", tmp_path / "legs.csv"
    df.to_csv(traj, index=False)
    assert main(["demand", str(traj), "--out", str(legs)]) == 0
    err = capsys.readouterr().err
    assert "velocity computed by differences" in err and "acceleration computed by differences" in err


@pytest.mark.parametrize(
    "content, match",
    [
        ("t,x,y\n0,0,0\n", "lacks column"),
        ("t,x,y,z,roll,pitch,yaw\n0,0,0,-0.45,0,0,0\n0,0,0,-0.45,0,0,0\n", "does not increase"),
        ("t,x,y,z,roll,pitch,yaw\n0,a,0,-0.45,0,0,0\n1,0,0,-0.45,0,0,0\n", "not numbers"),
        ("", "not a TRAJ CSV"),
    ],
)
def test_demand_bad_input_is_one_line_and_exit_2(tmp_path, capsys, content, match):
    traj = tmp_path / "traj.csv"
    traj.write_text(content)
    assert main(["demand", str(traj), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err and "traj.csv" in err


def test_missing_files_and_bad_platform_exit_2(tmp_path, capsys):
    assert main(["demand", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o.csv")]) == 2
    assert "nope.csv: no such file" in capsys.readouterr().err
    bad = tmp_path / "p.toml"
    bad.write_text("[joints]\nfoo = 1\n")
    assert main(["platform", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "p.toml" in err
    assert main(["demand", "x.csv"]) == 2  # --out is required
    assert "required" in capsys.readouterr().err


def test_sine_prints_peaks_and_limits(tmp_path, capsys):
    png = tmp_path / "s.png"
    assert main(["sine", "--dof", "pitch", "--amplitude", "10deg", "--omega", "0.5", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "pitch: A1 = 10 deg" in out and "speed   0.02 m/s" in out
    assert png.stat().st_size > 10_000
    assert main(["sine", "--dof", "pitch", "--amplitude", "10cm", "--omega", "0.5"]) == 2
    assert "does not suit a rotation" in capsys.readouterr().err
    assert main(["sine", "--dof", "surge", "--amplitude", "0.1", "--omega", "-1"]) == 2


def test_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"auditor {__version__}"
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(c in out for c in ("check", "batch", "inspect", "envelope", "sine"))
    assert main([]) == 2  # a command is required
