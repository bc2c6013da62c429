"""Terminal summary and Markdown: verdict, a row per limit, caps, warnings."""

import json
import re

import pytest
from _reports import WARNINGS

from reports import formatting as fmt
from reports import to_json, to_markdown, to_text
from reports.markdown import esc

# --- terminal --------------------------------------------------------------


def test_text_verdict_limits_and_warnings(failing):
    text = to_text(failing)
    lines = text.splitlines()
    assert lines[0].startswith("auditor check: FAIL")
    for name, s in failing.limits.items():
        row = next(ln for ln in lines if ln.split()[:1] == [name] and "FAIL" in ln)
        assert fmt.percent(s.utilisation if s.utilisation != float("inf") else None) in row
        assert f"{s.t:.3f}" in row
    assert "inf N" in text  # the unbounded force at the singular pose
    for w in WARNINGS:  # wrapped, so compare word sequences
        assert " ".join(w.split()) in " ".join(text.replace("!", " ").split())


def test_text_is_ascii_and_fits_100_columns(failing):
    r = failing.to_dict()
    r["warnings"] = r["warnings"] + ["tilt limit 30\u00b0, f = 9.8 m/s\u00b2 \u2013 " * 8]
    r["log"] = {"name": "x" * 150, "source": "/very/long/path/" * 10}
    text = to_text(r)
    assert text.isascii()
    assert max(len(ln) for ln in text.splitlines()) <= 100
    assert "30 deg" in text and "m/s^2" in text


def test_text_caps_violations_with_a_count(failing):
    n = len(failing.violations)
    assert n > 20
    text = to_text(failing, max_violations=5)
    assert f"Violations ({n}: the worst of each limit, then worst first)" in text
    m = re.search(r"\.\.\. and (\d+) more violations \((.*)\)", text)
    assert m and int(m.group(1)) == n - 5
    assert sum(int(p.split()[1]) for p in m.group(2).split(", ")) == n - 5
    # The worst one is listed first: the unbounded force.
    section = text.split("Violations (")[1].splitlines()
    assert section[3].split()[:2] == ["force", "3"] and "inf" in section[3]


def test_text_suggested_scale(failing, passing):
    assert "Suggested scale: 0.417 (pass --scale 0.417)" in to_text(failing)
    assert "Suggested scale: 1 - the cue passes at full scale" in to_text(passing)
    r = failing.to_dict()
    r["suggested_scale"]["overall"] = None
    assert "Suggested scale: none" in to_text(r)


def test_text_passing(passing):
    text = to_text(passing)
    assert text.startswith("auditor check: PASS - every limit holds")
    assert "Violations" not in text
    assert "FAIL" not in text


def test_text_without_warnings(passing):
    r = passing.to_dict()
    r["warnings"] = []
    assert "Warnings: none" in to_text(r)


def test_scale_is_never_rounded_up():
    for k in (0.41796875, 0.9999999, 0.123456789, 1 / 3, 2 / 3, 0.01, 1.0):
        s = fmt.scale(k)
        assert float(s) <= k and float(s) > 0.99 * k
    assert fmt.scale(2 / 3) == "0.666" and fmt.scale(0.418) == "0.418" and fmt.scale(1.0) == "1"
    assert fmt.scale(None) == "none"


def test_renderers_reject_other_types():
    with pytest.raises(TypeError, match="AuditResult"):
        to_text([1, 2])


# --- markdown --------------------------------------------------------------


def _md_table(text, header):
    lines = text.splitlines()
    i = lines.index(header)
    assert set(lines[i + 1].replace("|", "").replace(":", "").replace("-", "")) <= {" ", ""}
    rows = []
    for ln in lines[i + 2 :]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", ln)[1:-1]])
    return rows


LIMITS_HEADER = "| limit | worst | limit | utilisation | leg | t [s] |"


def test_markdown_limits_table(failing):
    text = to_markdown(failing)
    assert text.startswith("## \u274c auditor check: **FAIL**")
    rows = _md_table(text, LIMITS_HEADER)
    assert [r[0] for r in rows] == list(failing.limits)
    for row in rows:
        s = failing.limits[row[0]]
        assert len(row) == 6
        assert row[4] == fmt.leg(s.leg) and row[5] == f"{s.t:.3f}"
        assert "\u274c" in row[3]  # every limit of this flight fails
    assert rows[2][1] == "inf N"


def test_markdown_passing(passing):
    text = to_markdown(passing)
    assert text.startswith("## \u2705 auditor check: **PASS**")
    rows = _md_table(text, LIMITS_HEADER)
    assert [r[0] for r in rows] == ["stroke", "speed", "force", "singularity"]
    assert not any("\u274c" in c for r in rows for c in r)
    assert "No violations." in text


def test_markdown_violations_capped(failing):
    n = len(failing.violations)
    text = to_markdown(failing, max_violations=7)
    header = next(ln for ln in text.splitlines() if ln.startswith("| limit | leg |"))
    rows = _md_table(text, header)
    assert len(rows) == 7
    assert f"and {n - 7} more violations" in text


def test_markdown_warnings_are_a_list_and_escaped(failing):
    text = to_markdown(failing)
    items = [ln for ln in text.splitlines() if ln.startswith("- \u26a0")]
    assert len(items) == len(WARNINGS)
    # "|" and "<" in a warning neither break a table nor inject HTML.
    assert "\\| &lt;see events&gt;" in items[2]
    assert "<see" not in text


def test_markdown_from_json_equals_from_result(failing):
    assert to_markdown(json.loads(to_json(failing))) == to_markdown(failing)


def test_md_escape():
    assert esc("a|b*c_d`e[f]<g>") == "a\\|b\\*c\\_d\\`e\\[f\\]&lt;g&gt;"
    assert esc("two\nlines") == "two lines"


def test_every_failed_limit_shows_in_a_short_listing():
    """The sample's 20 worst violations are all speed; its stroke failure must still be listed
    (the worst of each limit comes first), in the text and the Markdown reports."""
    from auditor import check
    from reports import to_markdown

    res = check("samples/flight.tlog", suggest=False)
    failed = {v.limit for v in res.violations}
    assert failed == {"speed", "stroke"}
    worst20 = sorted(res.violations, key=lambda v: -v.utilisation)[:20]
    assert {v.limit for v in worst20} == {"speed"}  # what a plain worst-first listing would show
    text = to_text(res, max_violations=3).split("Violations (")[1].splitlines()[3:5]
    assert {row.split()[0] for row in text} == failed
    md = [ln for ln in to_markdown(res, max_violations=2).splitlines() if ln.startswith("| ") and "|" in ln[2:]]
    rows = [ln.split("|")[1].strip() for ln in md if ln.split("|")[1].strip() in failed]
    assert set(rows[-2:]) == failed
