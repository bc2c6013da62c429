"""`auditor envelope`, `auditor check --envelope`, and the flight's demand spectrum."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from auditor.cli import main
from auditor.core.frames import matrices_from_rpy
from auditor.platform import load_platform
from auditor.platform.envelope import (
    envelope,
    flight_spectrum,
    pose_deviations,
    sinusoid_amplitudes,
)
from auditor.platform.sine import sine_demand
from reports.envelope import flight_envelope_summary

SAMPLE = Path(__file__).parents[1] / "samples" / "flight.tlog"


@pytest.fixture(scope="module")
def platform():
    return load_platform()


def test_envelope_command_writes_csv_json_plot(tmp_path, capsys, platform):
    out = {k: tmp_path / f"e.{k}" for k in ("csv", "json", "png")}
    argv = [
        "envelope",
        "--dof",
        "surge,roll",
        "--freq-min",
        "0.05",
        "--freq-max",
        "2",
        "--points",
        "4",
        "--csv",
        str(out["csv"]),
        "--json",
        str(out["json"]),
        "--plot",
        str(out["png"]),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "surge" in text and "roll" in text and "speed" in text
    d = json.loads(out["json"].read_text())
    ref = envelope(platform, ["surge", "roll"], np.geomspace(0.05, 2, 4))
    assert d["schema"] == "auditor.envelope/1" and list(d["dofs"]) == ["surge", "roll"]
    np.testing.assert_array_equal(d["dofs"]["roll"]["amplitude"], ref.curve("roll"))
    rows = list(csv.DictReader(out["csv"].open()))
    assert len(rows) == 8 and rows[4]["dof"] == "roll" and rows[4]["unit"] == "rad"
    assert out["png"].read_bytes()[:4] == b"\x89PNG"


def test_payload_mode(tmp_path, capsys):
    js, png = tmp_path / "p.json", tmp_path / "p.svg"
    argv = [
        "envelope",
        "--payload",
        "pitch",
        "--amplitude",
        "10deg",
        "--points",
        "3",
        "--json",
        str(js),
        "--plot",
        str(png),
    ]
    assert main(argv) == 1  # 10 deg of pitch up to 10 Hz: the 4 kg payload fails at the top of the band
    out = capsys.readouterr().out
    assert "heaviest payload" in out and out.splitlines()[-1].startswith("FAIL: the file's 4 kg payload fails at")
    d = json.loads(js.read_text())
    assert d["schema"] == "auditor.payload/1" and d["amplitude"] == pytest.approx(np.deg2rad(10))
    assert len(d["mass_kg"]) == 3 and png.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize(
    "args, match",
    [
        (["--dof", "twist"], "DOFs"),
        (["--plot", "out.txt"], "png"),
        (["--payload", "surge"], "--amplitude"),
        (["--amplitude", "1cm"], "--payload"),
        (["--payload", "roll", "--amplitude", "3cm"], "unit"),
        (["--freq-min", "0"], "freq-min"),
        (["--about", "1,2"], "--about"),
    ],
)
def test_bad_options_exit_2_with_one_line(args, match, capsys):
    assert main(["envelope", *args]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_check_envelope_bad_suffix_fails_before_auditing(capsys):
    assert main(["check", str(SAMPLE), "--envelope", "x.txt"]) == 2
    assert ".json, .png" in capsys.readouterr().err


def test_check_envelope_json(tmp_path, capsys, platform):
    out = tmp_path / "fe.json"
    assert main(["check", str(SAMPLE), "--no-suggest", "--envelope", str(out)]) == 1
    assert "envelope: the flight's demand exceeds" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["schema"] == "auditor.flight-envelope/1"
    assert max(d["frequency_hz"]) <= 12.5  # a quarter of the 50 Hz rate
    roll = d["dofs"]["roll"]
    assert any(roll["exceeds"]) and len(roll["demand"]) == len(d["frequency_hz"])
    for r, dem, env in zip(roll["ratio"], roll["demand"], roll["envelope"]):
        assert r == pytest.approx(dem / env, rel=1e-12)


# ---- the demand spectrum -------------------------------------------------------------


def test_sinusoid_amplitude_reads_a_sinusoids_amplitude():
    t = np.arange(0, 100, 0.02)
    x = np.stack(
        [
            0.2 + 0.01 * np.cos(2 * np.pi * 0.5 * t + 0.4),  # offset + steady sinusoid
            np.where((t > 40) & (t < 46), 0.03 * np.sin(2 * np.pi * t), 0.0),  # a 6-cycle burst at 1 Hz
        ],
        axis=1,
    )
    amp, spans = sinusoid_amplitudes(t, x, [0.125, 0.5, 1.0, 2.0, 20.0], cycles=4)
    assert amp[1, 0] == pytest.approx(0.01, rel=1e-6)
    assert amp[2, 1] == pytest.approx(0.03, rel=1e-3)
    assert amp[0, 0] < 1e-6 and amp[3, 0] < 1e-6  # no leakage of the offset or the 0.5 Hz line
    assert np.isnan(amp[4]).all() and spans[4] == 0  # above a quarter of the sample rate
    np.testing.assert_allclose(spans[:4], 4, rtol=1e-9)


def test_rotation_about_the_cg_reads_as_rotation_only(platform):
    d = sine_demand(platform, "pitch", 0.2, 1.0, samples=101)
    dev = pose_deviations(platform, d.p_base, d.rpy)
    np.testing.assert_allclose(dev[:, [0, 1, 2, 3, 5]], 0, atol=1e-15)
    np.testing.assert_allclose(dev[:, 4], 0.2 * np.cos(np.linspace(0, 2 * np.pi, 101)), atol=1e-15)


def test_a_sinusoid_twice_the_envelope_is_flagged_at_its_frequency(platform):
    f0 = 0.5
    env = envelope(platform, "all", [0.125, 0.25, 0.5, 1.0, 2.0])
    a = 2 * env.curve("pitch")[2]
    w = 2 * np.pi * f0
    t = np.arange(0, 40, 0.02)
    one = sine_demand(platform, "pitch", a, w, samples=3)  # for the home pose only
    rpy = np.zeros((t.size, 3))
    rpy[:, 1] = a * np.cos(w * t)

    c = platform.payload.cg
    c_home = one.p_base[0] + matrices_from_rpy(one.rpy[:1])[0] @ c
    p = c_home - np.einsum("nij,j->ni", matrices_from_rpy(rpy), c)
    spec = flight_spectrum(platform, t, p, rpy, env)
    i = spec.dofs.index("pitch")
    assert spec.ratio[i, 2] == pytest.approx(2.0, rel=1e-6)
    assert list(np.nonzero(spec.exceeds.any(axis=0))[0]) == [2]
    assert "pitch 0.5-0.5 Hz" in flight_envelope_summary(spec)


def test_payload_verdict_passes_a_motion_the_payload_can_make(capsys):
    """A small slow motion: the file's 4 kg payload is carried at every frequency, exit 0; the
    written files are the same either way (a FAIL still writes them, as check's does)."""
    argv = ["envelope", "--payload", "surge", "--amplitude", "0.005", "--points", "4", "--freq-max", "0.1"]
    assert main(argv) == 0
    assert capsys.readouterr().out.splitlines()[-1] == (
        "PASS: the file's 4 kg payload can be carried at every frequency, 0.01 to 0.1 Hz"
    )
