"""The JSON report and its schema: valid reports validate, broken ones do not."""

import copy
import json
import math

import jsonschema
import numpy as np
import pytest

import reports
from auditor.audit.result import LIMIT_NAMES, SCHEMA
from reports.jsonout import jsonable, to_json


@pytest.fixture(scope="module")
def validator():
    schema = reports.load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_schema_is_package_data():
    path = reports.schema_path()
    assert path.name == "report-1.schema.json" and path.is_file()
    schema = reports.load_schema()
    assert schema["properties"]["schema"]["const"] == SCHEMA
    assert set(schema["properties"]["limits"]["properties"]) == set(LIMIT_NAMES)


@pytest.mark.parametrize("kind", ["failing", "passing"])
def test_json_validates(kind, validator, request):
    result = request.getfixturevalue(kind)
    text = to_json(result)
    data = json.loads(text)
    validator.validate(data)
    assert data["verdict"] == ("fail" if kind == "failing" else "pass")
    assert data == json.loads(
        json.dumps(result.to_dict(), allow_nan=True).replace("Infinity", "null").replace("NaN", "null")
    )


def test_json_has_no_nan_or_infinity(failing):
    text = to_json(failing)
    assert "Infinity" not in text and "NaN" not in text
    data = json.loads(text)
    # The singular pose makes the worst force unbounded: null, as the schema says.
    assert math.isinf(failing.limits["force"].worst)
    assert data["limits"]["force"]["worst"] is None
    assert data["limits"]["force"]["utilisation"] is None
    assert any(v["peak"] is None for v in data["violations"] if v["limit"] == "force")


def test_json_key_order_is_stable(failing):
    data = json.loads(to_json(failing))
    assert list(data)[:6] == ["schema", "verdict", "model", "scale", "samples", "duration_s"]
    assert to_json(failing) == to_json(failing)
    assert to_json(failing).endswith("}\n")
    assert "\n" not in to_json(failing, indent=None).rstrip("\n")


def test_json_carries_warnings_and_events(failing):
    data = json.loads(to_json(failing))
    assert data["warnings"] == list(failing.warnings)
    assert [e["kind"] for e in data["events"]] == ["limiter", "tilt_rate"]
    assert data["platform"]["actuator"]["max_speed"] == 0.02


def test_jsonable_converts_numpy_and_nonfinite():
    x = {"a": np.float64("nan"), "b": np.array([1.0, np.inf]), "c": np.int64(3), "d": (np.bool_(True), -np.inf), 4: "x"}
    assert jsonable(x) == {"a": None, "b": [1.0, None], "c": 3, "d": [True, None], "4": "x"}
    with pytest.raises(TypeError, match="set"):
        jsonable({"s": {1, 2}})
    # the plain leaves taken inline, in dicts and in lists alike: Python floats checked, the rest kept
    y = {"f": float("inf"), "g": [float("nan"), 2.5, None, False, "s", 7], "h": {"i": -float("inf"), "j": True}}
    assert jsonable(y) == {"f": None, "g": [None, 2.5, None, False, "s", 7], "h": {"i": None, "j": True}}
    with pytest.raises(TypeError, match="set"):
        jsonable([1.0, {2}])


def test_json_from_report_dict_equals_from_result(failing):
    assert to_json(json.loads(to_json(failing))) == to_json(failing)


def _broken(data):
    """Ways to break a report, each of which the schema must reject."""

    def drop(*path):
        def f(d):
            for k in path[:-1]:
                d = d[k]
            del d[path[-1]]

        return f

    def set_(value, *path):
        def f(d):
            for k in path[:-1]:
                d = d[k]
            d[path[-1]] = value

        return f

    return {
        "wrong schema": set_("auditor.report/2", "schema"),
        "verdict maybe": set_("maybe", "verdict"),
        "model unknown": set_("approximate", "model"),
        "samples float": set_(12.5, "samples"),
        "no limits": drop("limits"),
        "no stroke": drop("limits", "stroke"),
        "no force": drop("limits", "force"),
        "unknown limit": set_(dict(data["limits"]["speed"]), "limits", "sped"),
        "leg 7": set_(7, "limits", "speed", "leg"),
        "leg 0 in violation": set_(0, "violations", 0, "leg"),
        "worst as string": set_("0.1", "limits", "stroke", "worst"),
        "violation limit unknown": set_("torque", "violations", 0, "limit"),
        "violation without t_peak": drop("violations", 0, "t_peak"),
        "scale 0": set_(0.0, "suggested_scale", "overall"),
        "scale above 1": set_(1.5, "suggested_scale", "overall"),
        "no overall": drop("suggested_scale", "overall"),
        "warning not a string": set_([{"text": "x"}], "warnings"),
        "no warnings": drop("warnings"),
        "event without kind": drop("events", 0, "kind"),
        "version not a string": set_(1, "auditor_version"),
        "channel unknown": set_("yaw", "violations", 0, "channel"),
    }


def test_broken_reports_do_not_validate(failing, validator):
    data = json.loads(to_json(failing))
    validator.validate(data)
    for name, breaker in _broken(data).items():
        d = copy.deepcopy(data)
        breaker(d)
        assert not validator.is_valid(d), f"schema accepted a report with {name}"


def test_optional_limits_and_nulls_validate(passing, validator):
    data = json.loads(to_json(passing))
    del data["limits"]["singularity"]
    data["limits"]["base_joint_angle"] = {
        "worst": 12.0,
        "limit": None,
        "utilisation": None,
        "leg": 2,
        "t": 1.0,
        "unit": "deg",
    }
    data["suggested_scale"].update(overall=None, translational=None, rotational=None)
    validator.validate(data)


def test_pipeline_report_validates_and_renders(validator):
    """The audit's own result (sample flight) fits the schema and every renderer."""
    from pathlib import Path

    from auditor import check

    log = Path(__file__).resolve().parents[1] / "samples" / "flight.tlog"
    if not log.is_file():
        pytest.skip("samples/flight.tlog is not in this checkout")
    result = check(log, suggest=False)
    validator.validate(json.loads(to_json(result)))
    for render in (reports.to_text, reports.to_markdown, reports.to_junit):
        assert render(result)
    assert reports.to_html(result, plots=False).startswith("<!DOCTYPE html>")
