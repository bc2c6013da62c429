"""Violation.limit, Violation.channel and SuggestedScale.status are StrEnums, checked when made.

The references are independent of the enums: the strings the JSON report wrote
before the enums (written out here by hand, as docs/reports.md lists them) and
the report schema (reports/schema/report-1.schema.json), read as plain JSON.
"""

import json
import pickle
from pathlib import Path

import pytest

from auditor.audit.result import Channel, LimitName, ScaleStatus, SuggestedScale, Violation
from auditor.core.errors import ShapeError
from auditor.core.limits import LIMIT_NAMES, LIMIT_UNITS

ROOT = Path(__file__).parents[1]
SCHEMAS = ROOT / "reports" / "schema"
REPORT_SCHEMA = SCHEMAS / "report-1.schema.json"

# The report's strings before the enums (auditor.report/1): these must not change.
LIMITS = ("stroke", "speed", "force", "singularity", "base_joint_angle", "platform_joint_angle")
CHANNELS = ("translation", "tilt", "rotation")
STATUSES = ("found", "not_searched", "fails_at_home", "none_above_floor")


def _violation(**kw) -> Violation:
    args = dict(limit="speed", leg=2, t_start=1.0, t_end=1.5, t_peak=1.25, peak=0.3, limit_value=0.25)
    return Violation(**(args | kw))


def test_the_members_are_the_reports_strings_in_order():
    assert tuple(m.value for m in LimitName) == LIMITS == LIMIT_NAMES
    assert set(LimitName) == set(LIMIT_UNITS)
    assert tuple(m.value for m in Channel) == CHANNELS
    assert tuple(m.value for m in ScaleStatus) == STATUSES


@pytest.mark.parametrize("limit", LIMITS)
def test_every_limit_round_trips_to_the_same_json(limit):
    """A Violation made from the string keeps a LimitName; its to_dict holds a plain str (what
    json, pickle and repr saw before), and its JSON is the text written from the strings."""
    v = _violation(limit=limit, leg=None if limit == "singularity" else 3)
    assert type(v.limit) is LimitName and v.limit == limit and f"{v.limit}" == limit
    d = v.to_dict()
    assert type(d["limit"]) is str and d["limit"] == limit
    want = (
        f'{{"limit": "{limit}", "leg": {"null" if limit == "singularity" else 3}, "t_start": 1.0, "t_end": 1.5, '
        '"t_peak": 1.25, "peak": 0.3, "limit_value": 0.25, "utilisation": 1.2, "channel": null, "channel_shares": {}}'
    )
    assert json.dumps(d) == want
    again = Violation(**{k: d[k] for k in d if k != "utilisation"})
    assert again == v and again.to_dict() == d
    assert pickle.loads(pickle.dumps(v)) == v


@pytest.mark.parametrize("channel", CHANNELS)
def test_every_channel_round_trips_to_the_same_json(channel):
    shares = {c: (0.5 if c == channel else 0.25) for c in CHANNELS}
    v = _violation(channel=channel, channel_shares=shares)
    assert type(v.channel) is Channel and v.channel == channel
    assert all(type(k) is Channel for k in v.channel_shares) and v.channel_shares == shares
    d = v.to_dict()
    assert type(d["channel"]) is str and all(type(k) is str for k in d["channel_shares"])
    text = json.dumps(d)
    assert f'"channel": "{channel}"' in text
    assert '"channel_shares": {' + ", ".join(f'"{c}": {shares[c]}' for c in CHANNELS) + "}" in text
    assert _violation(channel=None).to_dict()["channel"] is None


@pytest.mark.parametrize("status", STATUSES)
def test_every_status_round_trips_to_the_same_json(status):
    s = SuggestedScale(None if status != "found" else 0.5, status=status)
    assert type(s.status) is ScaleStatus and s.status == status
    d = s.to_dict()
    assert type(d["status"]) is str
    assert json.dumps(d) == (
        f'{{"status": "{status}", "overall": {"0.5" if status == "found" else "null"}, '
        '"translational": null, "rotational": null, "evaluations": 0, "notes": []}'
    )
    assert SuggestedScale(None).status is ScaleStatus.FOUND


@pytest.mark.parametrize(
    "make, field, allowed",
    [
        (lambda: _violation(limit="strok"), "Violation.limit", LIMITS),
        (lambda: _violation(limit="Stroke"), "Violation.limit", LIMITS),
        (lambda: _violation(limit=None), "Violation.limit", LIMITS),
        (lambda: _violation(channel="tilts"), "Violation.channel", CHANNELS),
        (lambda: _violation(channel=""), "Violation.channel", CHANNELS),
        (lambda: _violation(channel_shares={"pitch": 1.0}), "Violation.channel_shares", CHANNELS),
        (lambda: SuggestedScale(None, status="not searched"), "SuggestedScale.status", STATUSES),
        (lambda: SuggestedScale(None, status="FOUND"), "SuggestedScale.status", STATUSES),
    ],
)
def test_a_misspelt_value_is_refused_naming_the_field_and_the_values(make, field, allowed):
    """ShapeError is a ValueError and an AuditorError: the command line's exit 2, one line."""
    with pytest.raises(ShapeError) as e:
        make()
    assert isinstance(e.value, ValueError)
    msg = str(e.value)
    assert f"for `{field}`" in msg and "\n" not in msg
    assert all(repr(a) in msg for a in allowed)


def _enums(node):
    """Every `enum` list anywhere in a JSON schema."""
    if isinstance(node, dict):
        if isinstance(node.get("enum"), list):
            yield node["enum"]
        for v in node.values():
            yield from _enums(v)
    elif isinstance(node, list):
        for v in node:
            yield from _enums(v)


def test_the_report_schema_lists_exactly_the_members():
    """Fails if a value is added to the enum or to the schema alone."""
    schema = json.loads(REPORT_SCHEMA.read_text())
    defs = schema["$defs"]
    assert defs["limitName"]["enum"] == [m.value for m in LimitName]
    assert defs["violation"]["properties"]["limit"] == {"$ref": "#/$defs/limitName"}
    assert defs["violation"]["properties"]["channel"]["enum"] == [*(m.value for m in Channel), None]
    assert defs["violation"]["properties"]["channel_shares"]["propertyNames"]["enum"] == [m.value for m in Channel]
    assert defs["suggestedScale"]["properties"]["status"]["enum"] == [m.value for m in ScaleStatus]


def test_no_schema_lists_part_of_an_enum():
    """Any enum list in any schema that shares a value with one of these enums holds all of
    them and nothing else (null aside): a value cannot be added on one side only."""
    kinds = [{m.value for m in k} for k in (LimitName, Channel, ScaleStatus)]
    seen = 0
    for path in sorted(SCHEMAS.glob("*.json")):
        for values in _enums(json.loads(path.read_text())):
            got = {v for v in values if v is not None}
            for want in kinds:
                if got & want:
                    assert got == want, f"{path.name}: {sorted(got)} against {sorted(want)}"
                    seen += 1
    assert seen == 4  # limitName, a violation's channel and its channel_shares' keys, the scale's status


def test_the_reports_doc_names_every_channel_and_status():
    text = (ROOT / "docs" / "reports.md").read_text()
    assert all(f"`{v}`" in text for v in CHANNELS + STATUSES)


def test_an_audit_makes_the_enums():
    """The producers (auditor/audit/) make members, not strings; the report's JSON holds only
    plain strings, which the schema accepts."""
    import jsonschema

    from auditor import check

    res = check(ROOT / "samples" / "flight.tlog", suggest=False, series=False)
    assert res.violations and res.suggested_scale.status is ScaleStatus.NOT_SEARCHED
    assert all(type(v.limit) is LimitName for v in res.violations)
    assert {type(v.channel) for v in res.violations} <= {Channel, type(None)}
    assert any(v.channel is not None for v in res.violations)
    assert all(type(k) is Channel for v in res.violations for k in v.channel_shares)
    d = res.to_dict()
    jsonschema.validate(d, json.loads(REPORT_SCHEMA.read_text()))
    assert all(type(v["limit"]) is str for v in d["violations"]) and type(d["suggested_scale"]["status"]) is str
    assert json.loads(json.dumps(d)) == d
