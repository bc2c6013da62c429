"""A saved JSON report reads back into the typed result (``AuditResult.from_dict``) and renders the same.

References, independent of the code under test:

- what a report is: the ``auditor.report/1`` JSON Schema, applied by ``jsonschema`` (a report it
  refuses is refused, one it accepts is read);
- what a report renders as: the golden files of ``auditor check samples/flight.tlog``
  (tests/golden/check_flight.json and check_flight.txt, written together by one run), so the JSON
  read back must print the golden text;
- the contract ``from_dict(r.to_dict()).to_dict() == r.to_dict()``, for every result the tests make
  (the golden report, the results of tests/_reports.py, an audit of the sample flight) and for
  hypothesis' variations of them: a subset of the violations, other warnings and scales, and the
  keys added to report/1 after it was first written taken out (an older report), which then read
  as their documented defaults (``faithful`` from ``not_faithful``, a scale status unknown).
"""

import copy
import dataclasses
import json
import re
from pathlib import Path

import pytest
from _reports import make_result

import reports
from auditor import check
from auditor.audit.result import INFO_KEYS, OLDER_REPORT_DEFAULTS, AuditInfo, AuditResult, Record
from auditor.core.errors import ShapeError
from tests.test_golden import normalise

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
SAMPLE = ROOT / "samples" / "flight.tlog"

#: The keys added to report/1 after it was first written (a report from before lacks them), by place.
ADDED_LATER = ("faithful", "not_faithful", "boots", "fidelity", "suggested_scale.status",
               "limits.*.leg_length", "events.*.held", "gaps.*.cause", "gaps.*.quantities")  # fmt: skip


def _gappy():
    """A failing result with gaps (one a reboot), three boots and reasons it is not faithful."""
    return dataclasses.replace(
        make_result(failing=True),
        gaps=((10.0, 15.5), (30.0, 31.25), (40.0, 44.0)),
        gap_causes=({"cause": "reboot"}, {"cause": "no_samples", "quantities": ["attitude", "rates"]}, {}),
        boots=(
            {"boot": 1, "t_start_s": 0.0, "t_end_s": 10.0, "placed_by": "log start", "evidence": {}},
            {
                "boot": 2,
                "t_start_s": 15.5,
                "t_end_s": 59.98,
                "placed_by": "receive clock",
                "evidence": {"signs": ["lag jump", "step back"], "step_s": -0.5, "lag_jump_s": 3.5},
            },
            {
                "boot": 3,
                "t_start_s": None,
                "t_end_s": None,
                "placed_by": "one interval after the previous boot",
                "evidence": {"signs": ["step back"], "step_s": None, "lag_jump_s": None},
            },
        ),  # fmt: skip
        not_faithful=("attitude 9.8 Hz", "2 reboots", "3 gaps in the log"),
    )


@pytest.fixture(scope="module")
def audited():
    """An audit of the sample flight, no scale search (status not_searched), at scale 0.5."""
    return check(str(SAMPLE), suggest=False, series=False, scale=0.5)


def _golden() -> dict:
    return json.loads((GOLDEN / "check_flight.json").read_text())


def _bases() -> list[dict]:
    return [_golden(), make_result(failing=True).to_dict(), make_result(failing=False).to_dict(), _gappy().to_dict()]


BASES = _bases()


def _drop(report: dict, path: str) -> None:
    """Take the key at ``path`` ("a.b", "a.*.b": in every item or value of a) out of ``report``."""
    head, _, rest = path.partition(".")
    if not rest:
        report.pop(head, None)
        return
    inner = report.get(head)
    if rest.startswith("*."):
        items = inner.values() if isinstance(inner, dict) else inner or []
        for item in items:
            _drop(item, rest[2:])
    elif isinstance(inner, dict):
        _drop(inner, rest)


def _older(report: dict, paths=ADDED_LATER) -> dict:
    out = copy.deepcopy(report)
    for p in paths:
        _drop(out, p)
    return out


def _expected(report: dict) -> dict:
    """What ``from_dict(report).to_dict()`` holds, by the documented defaults: ``not_faithful`` (none
    when absent) and ``faithful`` read from it; every other key as given."""
    reasons = report.get("not_faithful", list(OLDER_REPORT_DEFAULTS["not_faithful"]))
    return {**report, "not_faithful": reasons, "faithful": not reasons}


# --- the contract ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["golden", "failing", "passing", "gappy"])
def test_round_trip_of_the_results_the_tests_make(name):
    d = BASES[["golden", "failing", "passing", "gappy"].index(name)]
    back = AuditResult.from_dict(d)
    assert back.to_dict() == d
    assert back.from_report and back.samples == d["samples"] and back.duration_s == d["duration_s"]


def test_round_trip_of_an_audit(audited):
    d = audited.to_dict()
    assert d["suggested_scale"]["status"] == "not_searched" and "fidelity" in d
    assert AuditResult.from_dict(d).to_dict() == d
    # the JSON text too: what `check --json` writes reads back to the same text
    text = reports.to_json(audited)
    assert reports.to_json(AuditResult.from_dict(json.loads(text))) == text


def test_the_saved_golden_report_prints_the_golden_text():
    """check_flight.json and check_flight.txt are one run's JSON and stdout (print adds a newline)."""
    text = reports.to_text(_golden()).replace(str(ROOT), "<root>") + "\n"
    assert normalise("a.txt", text) == normalise("a.txt", (GOLDEN / "check_flight.txt").read_text())


@pytest.mark.parametrize("render", [reports.to_text, reports.to_markdown, reports.to_junit])
def test_a_dict_renders_as_its_result(render, audited):
    assert render(audited.to_dict()) == render(audited)
    assert render(json.loads(reports.to_json(_gappy()))) == render(_gappy())


def test_html_from_a_dict_is_the_tables_of_the_result():
    """Without series the result's HTML is the dict's: the same tables; with a dict, no plots, and it says so."""
    r = dataclasses.replace(_gappy(), series=type(_gappy().series)())
    assert reports.to_html(r.to_dict(), plots=False) == reports.to_html(r, plots=False)
    assert "rendered from a report dict" in reports.to_html(r.to_dict())


def test_an_older_report_reads_with_the_documented_defaults():
    """A report from before the keys ADDED_LATER: faithful (no reason listed), status unknown, no boots,
    no fidelity; it renders as the current one where those keys say nothing more (a scale was found,
    no boot, no fidelity, nothing unfaithful: the failing result of tests/_reports.py)."""
    current = make_result(failing=True)
    old = _older(current.to_dict())
    assert "faithful" not in old and "status" not in old["suggested_scale"]
    back = AuditResult.from_dict(old)
    assert back.faithful and back.not_faithful == () and back.boots == () and back.fidelity is None
    assert back.suggested_scale.status is None and "status" not in back.to_dict()["suggested_scale"]
    for render in (reports.to_text, reports.to_markdown, reports.to_junit):
        assert render(old) == render(current)
    # the golden report without faithful, and without the status of the scale it found, renders as before
    golden = _golden()
    assert golden["suggested_scale"]["overall"] is not None and not golden["not_faithful"]
    assert reports.to_text(_older(golden, ("faithful", "suggested_scale.status"))) == reports.to_text(golden)


# --- hypothesis: variations of the reports the tests make ---------------------------------------


@st.composite
def report_variations(draw):
    """A base report with a subset of its violations (the verdict following), other warnings and
    scale, and some of the keys added later taken out."""
    d = copy.deepcopy(draw(st.sampled_from(BASES)))
    n = len(d["violations"])
    keep = sorted(draw(st.sets(st.integers(0, n - 1), max_size=min(n, 12)))) if n else []
    d["violations"] = [d["violations"][i] for i in keep]
    d["verdict"] = "fail" if keep else "pass"
    d["warnings"] = draw(st.lists(st.text(max_size=30), max_size=3))
    d["scale"] = draw(st.floats(min_value=1e-3, max_value=1.0, allow_nan=False))
    dropped = draw(st.sets(st.sampled_from(ADDED_LATER)))
    return _older(d, sorted(dropped)), bool(dropped)


@settings(max_examples=30, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
@given(report_variations())
def test_round_trip_property(case):
    d, dropped = case
    back = AuditResult.from_dict(d)
    again = back.to_dict()
    assert again == (_expected(d) if dropped else d)
    assert AuditResult.from_dict(again).to_dict() == again  # a fixed point
    assert reports.to_text(again) == reports.to_text(back)
    assert json.loads(reports.to_json(d)) == d  # a dict is written as it is, once it reads


# --- a misspelt key is an error, not a "?" in a table --------------------------------------------


def _rename(d: dict, path: list, new: str) -> dict:
    out = copy.deepcopy(d)
    inner = out
    for p in path[:-1]:
        inner = inner[p]
    inner[new] = inner.pop(path[-1])
    return out


@pytest.mark.parametrize(
    "path, new, where",
    [
        (["verdict"], "verdcit", "'verdict' is a required property"),
        (["model"], "modle", "'model' is a required property"),
        (["limits", "stroke", "worst"], "wrost", "limits.stroke"),
        (["violations", 0, "channel"], "chanel", "violations[0]"),
        (["suggested_scale", "overall"], "overal", "suggested_scale"),
        (["events", 0, "t_start"], "t_strat", "events[0]"),
        (["fidelity", "channels", "fx", "rms_error"], "rms_eror", "fidelity.channels.fx"),
    ],
)
def test_a_misspelt_key_is_refused_with_its_place(path, new, where):
    bad = _rename(_golden(), path, new)
    with pytest.raises(ShapeError, match="not an auditor.report/1 report") as e:
        AuditResult.from_dict(bad)
    assert where in str(e.value) and "\n" not in str(e.value)
    for render in (reports.to_text, reports.to_markdown, reports.to_junit, reports.to_html, reports.to_json):
        with pytest.raises(ShapeError):
            render(bad)


def test_a_misspelt_value_is_refused():
    bad = _golden()
    bad["violations"][3]["limit"] = "strok"
    with pytest.raises(ShapeError, match=r"'strok' is not one of .* at `violations\[3\].limit`"):
        AuditResult.from_dict(bad)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: d["limits"]["speed"].__setitem__("utilisation", 0.5), "utilisation.* not worst / limit"),
        (lambda d: d["violations"][0].__setitem__("utilisation", 9.0), "not peak / limit_value"),
        (lambda d: d.__setitem__("faithful", False), "`faithful` is False, but `not_faithful` is"),
        (lambda d: d.__setitem__("violations", []), "contradicts 0 violations"),
    ],
)
def test_parts_that_disagree_are_refused(change, match):
    """Schema-valid, but not what an audit can write: the utilisation is worst over limit (the
    schema cannot say so), ``faithful`` is ``not_faithful`` empty, a failing verdict has violations."""
    d = _golden()
    change(d)
    with pytest.raises(ShapeError, match=match):
        AuditResult.from_dict(d)


def test_not_a_report_at_all():
    with pytest.raises(ShapeError, match="expected an auditor.report/1 report .*got list"):
        AuditResult.from_dict([])
    with pytest.raises(ShapeError, match="'auditor.report/1' was expected, at `schema`"):
        AuditResult.from_dict({**_golden(), "schema": "auditor.report/2"})


# --- info: typed, it writes its four keys and nothing else ---------------------------------------


def test_info_is_typed_and_cannot_overwrite_a_report_key():
    r = make_result(failing=True)
    assert isinstance(r.info, AuditInfo) and isinstance(r.info.log, Record)
    assert r.info.log.name == "flight.tlog" and r.info.log.details == {"rate_hz": 50.0}
    assert r.info.actuator["max_speed"] == 0.02
    d = r.to_dict()
    assert [k for k in d if k in INFO_KEYS] == list(INFO_KEYS)
    assert list(d)[-len(INFO_KEYS) :] == list(INFO_KEYS)  # after every key of the report's own
    for key in ("verdict", "schema", "limits", "fidelity"):
        with pytest.raises(ShapeError, match=f"expected only {', '.join(INFO_KEYS)} in `info`, got '{key}'"):
            dataclasses.replace(r, info={"log": {"name": "x"}, key: "pass"})
    with pytest.raises(ShapeError, match="Record.details` holds 'name'"):
        Record("a", details={"name": "b"})
    with pytest.raises(ShapeError, match="for `info.log`"):
        AuditInfo(log=3)  # type: ignore[arg-type]


def test_an_audits_info_holds_what_it_used(audited):
    """The four keys an audit's info wrote before it was typed (docs/reports.md), now attributes."""
    info = audited.info
    assert info.log.name == "flight.tlog" and set(info.log.details) == {"sources", "sha256", "sample_rate_hz"}
    assert info.platform.source == "embedded default" and "base_joints" in info.platform.details
    assert info.cueing.details == {"mode": "classical"}
    assert info.auditor_version == audited.to_dict()["auditor_version"]


@pytest.mark.parametrize(
    "change, where",
    [
        (lambda d: d["violations"][0]["channel_shares"].__setitem__("heave", 0.5), "violations[0].channel_shares"),
        (lambda d: d["limits"]["stroke"].__setitem__("limit", 0), "limits.stroke.limit"),
        (lambda d: d["violations"][0].__setitem__("limit_value", -1.0), "violations[0].limit_value"),
    ],
)
def test_the_schema_refuses_what_no_result_can_hold(change, where):
    """The schema used to accept a share of a channel the washout does not have, and a limit of 0 or
    below, which no limit can be (``Limit`` refuses them): now it refuses them itself, so every file
    it accepts reads back."""
    d = _golden()
    change(d)
    with pytest.raises(ShapeError, match=f"not an auditor.report/1 report: .*at `{re.escape(where)}`"):
        AuditResult.from_dict(d)
