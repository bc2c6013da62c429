"""Cueing TOML: defaults, presets, errors naming the key, and the commands."""

import json

import numpy as np
import pandas as pd
import pytest

from auditor import cli
from auditor.core.errors import ConfigError
from auditor.core.series import FlightSeries
from cueing import CueingParams, load_cueing, params_from_dict, presets


@pytest.fixture
def main():
    return cli.main


def test_defaults_and_presets_load():
    assert load_cueing() == CueingParams()
    names = presets()
    assert {"reid-nahon-1986", "attitude-replay"} <= set(names)
    for name in names:
        p = load_cueing(name)
        assert p.source and p.name
    assert load_cueing("reid-nahon-1986").tilt.rate_limit_deg_s == 3.0


@pytest.mark.parametrize(
    "data,key",
    [
        ({"tilt": {"rate_limit": 3.0}}, "tilt.rate_limit"),
        ({"translaton": {}}, "translaton"),
        ({"translation": {"hp_cutoff_hz": -0.4}}, "translation.hp_cutoff_hz"),
        ({"translation": {"return_cutoff_hz": 0.0}}, "translation.return_cutoff_hz"),
        ({"rotation": {"order": 3}}, "rotation.order"),
        ({"tilt": {"angle_limit_deg": 95.0}}, "tilt.angle_limit_deg"),
        ({"tilt": {"enabled": 1}}, "tilt.enabled"),
        ({"limits": {"linear_fraction": 1.0}}, "limits.linear_fraction"),
        ({"scale": {"body_rate": [1.0, 2.0]}}, "scale.body_rate"),
        ({"mode": "predictive"}, "mode"),
    ],
)
def test_bad_values_name_the_key(data, key):
    with pytest.raises(ConfigError, match=f"`{key}`"):
        params_from_dict(data, "c.toml")


def test_scalar_broadcasts_to_axes_and_scale_multiplies_gains():
    p = params_from_dict({"scale": {"specific_force": 0.3}})
    assert p.scale.specific_force == (0.3, 0.3, 0.3)
    q = p.scaled(2.0)
    assert q.scale.specific_force == (0.6, 0.6, 0.6) and q.scale.body_rate == (1.0, 1.0, 1.0)
    with pytest.raises(ConfigError, match="--scale"):
        p.scaled(0.0)


def test_bad_file_and_missing_preset(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[tilt\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_cueing(f)
    with pytest.raises(ConfigError, match="no cueing file or preset"):
        load_cueing("no-such-preset")


def test_cueing_show_round_trips(main, tmp_path, capsys):
    assert main(["cueing", "show", "reid-nahon-1986"]) == 0
    text = capsys.readouterr().out
    f = tmp_path / "c.toml"
    f.write_text(text)
    assert load_cueing(f) == load_cueing("reid-nahon-1986")
    assert main(["cueing", "show", str(f), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["schema"] == "auditor.cueing/1"
    assert data["tilt"]["rate_limit_deg_s"] == 3.0


def test_cueing_show_bad_key_is_exit_2(main, tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[tilt]\nrate_limit = 3\n")
    assert main(["cueing", "show", str(f)]) == 2
    err = capsys.readouterr().err
    assert "tilt.rate_limit" in err and len(err.strip().splitlines()) == 1


def _flight(n=500):
    t = np.arange(n) * 0.02
    f = np.tile([0.0, 0.0, -9.80665], (n, 1))
    f[t > 2.0, 0] = 1.0
    z = np.zeros((n, 3))
    return FlightSeries(t, z, z, f, name="synthetic")


def test_cue_command_writes_traj(main, monkeypatch, tmp_path, capsys):
    """The command with read_flight stubbed (the log reader is another branch)."""
    import auditor.logs

    monkeypatch.setattr(auditor.logs, "read_flight", lambda path: _flight(), raising=False)
    out = tmp_path / "traj.csv"
    assert main(["cue", "flight.csv", "--out", str(out), "--scale", "0.5"]) == 0
    from auditor.trajio import read_demand_csv

    demand, warnings = read_demand_csv(out)
    assert warnings == [] and len(demand) == 500  # every derivative column is there
    df = pd.read_csv(out)
    assert list(df.columns[:7]) == ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    assert {"vx", "ax", "roll_rate", "yaw_acc"} <= set(df.columns) and len(df) == 500
    assert df["z"].iloc[0] == pytest.approx(-0.45)
    assert df["pitch"].iloc[-1] > 0  # forward specific force pitches nose-up
    assert "cue clipped" in capsys.readouterr().out
    assert main(["cue", "flight.csv", "--out", str(out), "--scale", "-1"]) == 2


def test_cue_command_on_a_flight_csv(main, tmp_path):
    """End to end through auditor.logs.read_flight (passes once it is merged)."""
    logs = pytest.importorskip("auditor.logs")
    if not hasattr(logs, "read_flight"):
        pytest.skip("auditor.logs.read_flight not merged yet")
    fl = _flight()
    src = tmp_path / "flight.csv"
    cols = np.column_stack([fl.t_s, fl.rpy, fl.omega_body, fl.f_body])
    pd.DataFrame(cols, columns=["t", "roll", "pitch", "yaw", "p", "q", "r", "fx", "fy", "fz"]).to_csv(src, index=False)
    out = tmp_path / "traj.csv"
    assert main(["cue", str(src), "--out", str(out)]) == 0
    assert len(pd.read_csv(out)) == 500
