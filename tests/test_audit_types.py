"""The audit's typed results keep their promises: one Limit, a Verdict enum, a frozen, validated result."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _reports import make_result

from auditor.audit import limits as lim
from auditor.audit.result import AuditSeries, Verdict
from auditor.core.errors import ConfigError, ShapeError
from auditor.core.limits import LIMIT_NAMES, Limit, actuator_limits, platform_limits
from auditor.core.recorder import ProgressLine, Recorder, Update
from auditor.platform import load_platform
from cueing import CueingParams

ROOT = Path(__file__).parents[1]


# --- Limit ---------------------------------------------------------------------------


def test_one_limit_definition_for_the_audit_and_the_envelope():
    pf = load_platform()
    a, margin = pf.actuator, pf.limits.stroke_margin
    audit = lim.limit_values(pf)
    assert list(audit) == [k for k in LIMIT_NAMES if k in audit][:4] == ["stroke", "speed", "force", "singularity"]
    assert audit["stroke"].value == a.half_stroke - margin
    assert audit["stroke"].bounds == (a.min_length + margin, a.max_length - margin)
    assert audit["force"].bounds == (-a.max_force, a.max_force) and audit["force"].unit == "N"
    assert audit["singularity"].unit == "" and audit["speed"].unit == "m/s"
    # the envelope's limits are the audit's, not a copy of them
    assert actuator_limits(pf) == {k: audit[k] for k in ("stroke", "speed", "force")}


def test_limit_utilisation_and_validation():
    speed = Limit("speed", 0.5, (-0.5, 0.5))
    np.testing.assert_array_equal(speed.utilisation(np.array([0.25, 0.5, 1.0])), [0.5, 1.0, 2.0])
    assert speed.utilisation(0.1) == pytest.approx(0.2)
    with pytest.raises(ConfigError, match="unknown limit 'torque'"):
        Limit("torque", 1.0, (0.0, 1.0))
    with pytest.raises(ConfigError, match="must be > 0"):
        Limit("force", 0.0, (0.0, 0.0))
    with pytest.raises(ConfigError, match="bounds are empty"):
        Limit("stroke", 0.1, (0.6, 0.3))


def test_joint_limits_only_when_the_platform_sets_them():
    pf = load_platform()
    assert "base_joint_angle" not in platform_limits(pf, 100.0)
    limits = dataclasses.replace(pf.limits, base_joint_max_deg=30.0)
    got = platform_limits(dataclasses.replace(pf, limits=limits), 100.0)
    assert got["base_joint_angle"] == Limit("base_joint_angle", 30.0, (0.0, 30.0), "deg")
    assert "platform_joint_angle" not in got


# --- the result ----------------------------------------------------------------------


def test_verdict_is_an_enum_and_the_json_keeps_the_strings():
    failing, passing = make_result(failing=True), make_result(failing=False)
    assert failing.verdict is Verdict.FAIL and passing.verdict is Verdict.PASS
    assert passing.passed and not failing.passed
    d = failing.to_dict()
    assert type(d["verdict"]) is str and d["verdict"] == "fail"
    assert json.loads(json.dumps(d))["verdict"] == "fail"


def test_a_verdict_that_contradicts_the_violations_is_refused():
    r = make_result(failing=True)
    with pytest.raises(ShapeError, match="'pass' contradicts"):
        dataclasses.replace(r, verdict="pass")
    with pytest.raises(ShapeError, match="verdict 'pass' or 'fail'"):
        dataclasses.replace(r, verdict="maybe")
    ok = dataclasses.replace(r, verdict="pass", violations=())
    assert ok.verdict is Verdict.PASS


def test_the_result_is_frozen_and_its_arrays_read_only():
    r = make_result(failing=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.verdict = Verdict.PASS  # type: ignore[misc]
    for a in (r.t_s, r.series.leg_length, r.series.utilisation["speed"]):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0.0
    assert isinstance(r.violations, tuple) and isinstance(r.warnings, tuple)


def test_times_and_series_are_checked():
    r = make_result(failing=False)
    with pytest.raises(ShapeError, match="strictly increasing"):
        dataclasses.replace(r, t_s=r.t_s[::-1].copy())
    with pytest.raises(ShapeError, match=r"series.leg_speed"):
        dataclasses.replace(r, series=dataclasses.replace(r.series, leg_speed=np.zeros((r.samples, 5))))
    with pytest.raises(ShapeError, match="an AuditSeries"):
        dataclasses.replace(r, series={})


def test_series_utilisations_are_in_report_order():
    n = 4
    s = AuditSeries(utilisation={"singularity": np.ones(n), "stroke": np.ones((n, 6))})
    assert list(s.utilisation) == ["stroke", "singularity"]
    assert s and not AuditSeries()


# --- the recorder --------------------------------------------------------------------


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_recorder_times_stages_and_tells_its_listener():
    clock, seen = _Clock(), []
    rec = Recorder(seen.append, clock=clock)
    for dt in (0.5, 0.25):
        with rec.stage("cueing"):
            clock.t += dt
    with rec.stage("reading the log", announce="reading the log"):
        clock.t += 1.0
    rec.step(1, 3, {"pass": 1})
    assert rec.timings == {"cueing": 0.75, "reading the log": 1.0}
    assert seen == [Update("reading the log"), Update("auditing", 1, 3, {"pass": 1})]


def test_progress_line_is_silent_at_first_then_overwrites_itself():
    import io

    clock, buf = _Clock(), io.StringIO()
    line = ProgressLine(buf, quiet_s=1.0, clock=clock)
    line(Update("reading the log"))
    assert buf.getvalue() == ""
    clock.t = 3.0
    line(Update("cueing and model: 10 samples"))
    line.close()
    assert buf.getvalue() == "\r\x1b[Kauditor: cueing and model: 10 samples (3 s)\r\x1b[K"


# --- one way to scale a cue ----------------------------------------------------------


def test_scaled_per_channel():
    p = CueingParams()
    q = p.scaled(0.5, 0.0)
    assert q.scale.specific_force == tuple(0.5 * g for g in p.scale.specific_force)
    assert q.scale.body_rate == (0.0, 0.0, 0.0) and q.scale.attitude == (0.0, 0.0, 0.0)
    assert p.scaled(0.3) == p.scaled(0.3, 0.3)
    with pytest.raises(ConfigError, match="k_rotation"):
        p.scaled(1.0, -0.1)


# --- layers --------------------------------------------------------------------------


def test_the_audit_does_not_load_the_log_readers():
    code = "import sys, auditor.audit; print(sorted(m for m in sys.modules if m.startswith('auditor.logs')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
