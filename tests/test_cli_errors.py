"""Exit codes and the one line on stderr: 2 for unusable input or option, 3 for a bug.

Each case runs through ``auditor.cli.main([...])``; a few also as real
subprocesses, for the exit code end to end.
"""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import auditor.audit
import auditor.logs
from auditor.batch import batch_status, frame
from auditor.cli import main
from auditor.core.errors import ConfigError, FilterDesignError
from auditor.status import ExitStatus
from cueing import CueingParams, filters

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "samples" / "platforms" / "table1.toml"


def flight_csv(path: Path, dt: float = 0.02, seconds: float = 20.0) -> Path:
    """A small export-format flight: gentle roll and surge, level at rest otherwise."""
    t = np.arange(int(round(seconds / dt))) * dt
    w = 2 * np.pi * 0.2
    roll = 0.02 * np.sin(w * t)
    p = 0.02 * w * np.cos(w * t)
    fx = 0.3 * np.sin(w * t)
    z = np.zeros_like(t)
    table = np.column_stack([t, roll, z, z, p, z, z, fx, z, z - 9.80665])
    np.savetxt(path, table, delimiter=",", header="t,roll,pitch,yaw,p,q,r,fx,fy,fz", comments="", fmt="%.12g")
    return path


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    return flight_csv(tmp_path_factory.mktemp("flight") / "flight.csv")


def one_line(capsys, code, argv, *names):
    """Run main(argv); assert the code, exactly one stderr line naming ``names``, no traceback."""
    assert main([str(a) for a in argv]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "Traceback" not in err and "Warning" not in err, err
    for n in names:
        assert str(n) in err, (n, err)
    return err


def platform_file(tmp_path, key: str, value: str) -> Path:
    text = TABLE1.read_text()
    lines = [f"{key} = {value}" if line.split("=")[0].strip() == key else line for line in text.splitlines()]
    assert lines != text.splitlines(), key
    p = tmp_path / "p.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


# --- 3: internal errors ---------------------------------------------------------


def _boom(*args, **kwargs):
    raise TypeError("unsupported operand")


def test_internal_error_exits_3_with_one_line(log, capsys, monkeypatch):
    monkeypatch.setattr(auditor, "check", _boom)
    err = one_line(capsys, 3, ["check", log])
    assert err == "auditor: internal error: TypeError: unsupported operand (--traceback for details)\n"
    assert ExitStatus.INTERNAL == 3


@pytest.mark.parametrize("where", ["before", "after"])
def test_traceback_flag_before_and_after_the_command(log, capsys, monkeypatch, where):
    monkeypatch.setattr(auditor, "check", _boom)
    argv = ["--traceback", "check", str(log)] if where == "before" else ["check", str(log), "--traceback"]
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "_boom" in err
    assert err.splitlines()[-1] == "auditor: internal error: TypeError: unsupported operand"


def test_traceback_flag_after_a_nested_command(capsys):
    assert main(["platform", "show", "--traceback", "/no/such.toml"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_memory_error_is_exit_2_naming_the_file_and_the_stage(log, capsys, monkeypatch):
    def oom(*args, recorder=None, **kwargs):
        recorder.say("reading the log")
        raise MemoryError("Unable to allocate 894. GiB for an array with shape (120000000000,)")

    monkeypatch.setattr(auditor, "check", oom)
    err = one_line(capsys, 2, ["check", log], log, "out of memory while reading the log", "894. GiB")
    assert err.startswith(f"auditor: error: {log}: out of memory")


def test_memory_error_in_another_command(log, capsys, monkeypatch):
    def oom(*args, **kwargs):
        raise MemoryError()

    monkeypatch.setattr(auditor.logs, "read_flight", oom)
    one_line(capsys, 2, ["export", log, "--out", log.parent / "x.csv"], log, "out of memory while reading the log")
    assert not (log.parent / "x.csv").exists()


# --- 3: tracebacks that become exit 2 --------------------------------------------


def test_platform_with_an_integer_mass_of_1e20(log, tmp_path, capsys):
    p = platform_file(tmp_path, "mass", str(10**20))
    one_line(capsys, 2, ["check", log, "--platform", p], p, "payload.mass")


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("base_radius", "1e308"),
        ("platform_radius", "1e300"),
        ("mass", "inf"),
        ("max_force", "nan"),
        ("min_length", str(10**400)),
        ("max_speed", "1e200"),
        ("cg", "[0.0, 0.0, 1e300]"),
    ],
)
def test_platform_values_beyond_any_platform_name_the_key(log, tmp_path, capsys, key, value):
    p = platform_file(tmp_path, key, value)
    one_line(capsys, 2, ["check", log, "--platform", p], p, key)


def test_cueing_values_beyond_any_tuning_name_the_key(log, tmp_path, capsys):
    c = tmp_path / "c.toml"
    c.write_text("[translation]\nhp_cutoff_hz = 1e308\n")
    one_line(capsys, 2, ["check", log, "--cueing", c], c, "translation.hp_cutoff_hz")
    c.write_text(f"[scale]\nspecific_force = {10**400}\n")
    one_line(capsys, 2, ["check", log, "--cueing", c], c, "scale.specific_force")


@pytest.mark.parametrize("rate", ["1e9", "1e-6", "0", "-5", "inf", "nan", "fast"])
def test_export_rate_is_range_checked(log, tmp_path, capsys, rate):
    out = tmp_path / "x.csv"
    one_line(capsys, 2, ["export", log, "--out", out, "--rate", rate], "--rate")
    assert not out.exists()


def test_export_rate_range_is_in_help(capsys):
    assert main(["export", "--help"]) == 0
    assert "1 to 10000 Hz" in capsys.readouterr().out


@pytest.mark.parametrize("scale", ["1e308", "inf", "nan", "0", "-1", "1001"])
def test_scale_is_range_checked(log, capsys, scale):
    one_line(capsys, 2, ["check", log, "--scale", scale], "--scale")


def test_large_scale_within_range_runs_clean(log, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any numpy warning would be a failure here
        assert main(["check", str(log), "--scale", "1000", "--no-suggest", "-q"]) in (0, 1)
    err = capsys.readouterr().err
    assert "Warning" not in err and "Traceback" not in err


def test_scale_bound_in_the_python_api():
    with pytest.raises(ConfigError, match="--scale"):
        CueingParams().scaled(1e308)


def test_filter_design_failure_names_the_filter_and_the_rate():
    with pytest.raises(FilterDesignError, match=r"second-order high-pass 0\.16 Hz.*1e\+09 Hz"):
        filters.highpass2(0.16, 1.0).sos(1e9)
    with pytest.raises(FilterDesignError, match="first-order high-pass"):
        filters.highpass3(0.4, 1.0, 0.04).integrated(2).sos(1e12)
    assert filters.highpass2(0.16, 1.0).sos(50.0).shape == (1, 6)  # an ordinary design is untouched


def test_csv_with_a_nanosecond_step_is_exit_2(tmp_path, capsys):
    """The CSV reader may refuse the rate first; either way one line, naming the file."""
    p = flight_csv(tmp_path / "ns.csv", dt=1e-9, seconds=2e-6)
    one_line(capsys, 2, ["check", p, "--no-suggest"], p.name)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
@pytest.mark.parametrize("option", ["--rrd", "--json", "--markdown", "--html", "--junit"])
def test_full_device_names_the_file(log, capsys, option):
    err = one_line(capsys, 2, ["check", log, "--no-suggest", option, "/dev/full"], option, "/dev/full")
    assert "no space left" in err


def test_rrd_to_a_folder(log, tmp_path, capsys):
    one_line(capsys, 2, ["check", log, "--rrd", tmp_path], "--rrd", tmp_path, "folder")


# --- 3: warnings never add lines to an exit 2 or 3 -------------------------------


def test_warnings_are_dropped_when_the_command_fails(log, capsys, monkeypatch):
    def warn_then_fail(*args, **kwargs):
        np.log(np.zeros(3))  # numpy's RuntimeWarning: divide by zero
        warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        raise ConfigError("x.toml: `a` is bad")

    monkeypatch.setattr(auditor, "check", warn_then_fail)
    err = one_line(capsys, 2, ["check", log], "x.toml")
    assert err == "auditor: error: x.toml: `a` is bad\n"


def test_warnings_of_a_finished_run_are_one_line_each(log, capsys, monkeypatch):
    real = auditor.check

    def warn_then_check(*args, **kwargs):
        for _ in range(3):
            warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(auditor, "check", warn_then_check)
    assert main(["check", str(log), "--no-suggest", "-q"]) in (0, 1)
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if "RuntimeWarning" in x]
    assert lines == [lines[0]] and lines[0].startswith("auditor: warning: RuntimeWarning: overflow encountered")


def test_header_only_csv_is_one_line(tmp_path, capsys):
    p = tmp_path / "h.csv"
    p.write_text("t,roll,pitch,yaw,p,q,r,fx,fy,fz\n")
    one_line(capsys, 2, ["check", p], p.name)


# --- 3: inspect says when check would refuse -------------------------------------


def test_inspect_says_check_would_refuse(tmp_path, capsys):
    import json

    p = tmp_path / "h.csv"
    p.write_text("t,roll,pitch,yaw,p,q,r,fx,fy,fz\n")
    assert main(["inspect", str(p)]) == 2
    cap = capsys.readouterr()
    assert cap.out.splitlines()[-1].startswith("check would refuse this file: ")
    assert cap.err.count("\n") == 1
    assert main(["inspect", "--json", str(p)]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert doc["check_refuses"] and p.name in doc["check_refuses"]


def test_inspect_of_a_good_file_has_no_refusal(log, capsys):
    import json

    assert main(["inspect", "--json", str(log)]) == 0
    assert json.loads(capsys.readouterr().out)["check_refuses"] is None


# --- 3: batch --------------------------------------------------------------------


def test_batch_internal_error_row_exits_3(log, tmp_path, capsys, monkeypatch):
    import pandas as pd

    import auditor.run

    monkeypatch.setattr(auditor.run, "audit", _boom)
    out = tmp_path / "r.csv"
    assert main(["batch", str(log), "--out", str(out), "--workers", "1", "--no-suggest", "-q"]) == 3
    t = pd.read_csv(out, keep_default_na=False)
    assert list(t.error_type) == ["InternalError"]
    assert "TypeError: unsupported operand" in t.error[0] and "internal error" in t.error[0]


def test_batch_status_internal_wins():
    rows = [
        {"log": "a", "platform": "p", "cueing": "c", "verdict": "pass", "error_type": ""},
        {"log": "b", "platform": "p", "cueing": "c", "verdict": "fail", "error_type": ""},
    ]
    assert batch_status(frame(rows)) == ExitStatus.FAIL
    rows.append({"log": "c", "platform": "p", "cueing": "c", "verdict": "error", "error_type": "InternalError"})
    assert batch_status(frame(rows)) == ExitStatus.INTERNAL


# --- end to end, as a CI job sees it ---------------------------------------------


def _cli(*args, code=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "auditor", *map(str, args)] if code is None else [sys.executable, "-c", code]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)


def test_subprocess_exit_codes(log, tmp_path):
    r = _cli("check", log, "--scale", "1e308")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--scale" in r.stderr
    p = platform_file(tmp_path, "mass", str(10**20))
    r = _cli("check", log, "--platform", p)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "payload.mass" in r.stderr
    code = (
        "import sys, auditor as a\n"
        "def boom(*x, **k): raise KeyError('k')\n"
        "a.check = boom\n"
        "from auditor.cli import main\n"
        f"sys.exit(main(['check', {str(log)!r}]))\n"
    )
    r = _cli(code=code)
    assert r.returncode == 3, r.stderr
    assert r.stderr == "auditor: internal error: KeyError: 'k' (--traceback for details)\n"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_subprocess_full_device(log):
    r = _cli("check", log, "--no-suggest", "--rrd", "/dev/full")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--rrd /dev/full" in r.stderr, r.stderr


def test_inspect_json_of_an_unreadable_file_is_still_a_document(tmp_path, capsys):
    import json

    p = tmp_path / "z.bin"
    p.write_bytes(bytes(1000))
    assert main(["inspect", "--json", str(p)]) == 2
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc["check_refuses"] == doc["error"] and p.name in doc["error"]
    assert cap.err.count("\n") == 1


def test_inspect_says_check_would_refuse_a_rate_the_washout_cannot_take(tmp_path, capsys):
    p = flight_csv(tmp_path / "ns.csv", dt=1e-9, seconds=2e-6)
    code = main(["inspect", str(p)])
    cap = capsys.readouterr()
    assert code == 2 and cap.err.count("\n") == 1 and p.name in cap.err
    assert "check would refuse this file: " in cap.out.splitlines()[-1]
