"""docs/reading-an-audit.md quotes the sample's audit: its numbers are those `check` gives today."""

from pathlib import Path

from auditor import check
from reports import to_text

ROOT = Path(__file__).resolve().parents[1]


def test_the_worked_example_is_the_sample_audit():
    doc = (ROOT / "docs" / "reading-an-audit.md").read_text()
    res = check(ROOT / "samples" / "flight.tlog")
    text = to_text(res)
    first = text.splitlines()[0]
    assert first in doc  # the verdict line, as printed
    s = res.suggested_scale
    assert f"Suggested scale: {s.overall:.3g} (pass --scale {s.overall:.3g})" in doc
    held = sum(e["held"] for e in res.events)
    assert (
        f"Cue events ({len(res.events)})" in doc and f"{held} events\nare held and {len(res.events) - held} bent" in doc
    )
    lim = res.limits
    assert f"{lim['speed'].worst:.3f} m/s against 0.02 m/s: {100 * lim['speed'].utilisation:.0f} %" in doc
    assert f"{lim['stroke'].worst:.3f} m against 0.15 m: {100 * lim['stroke'].utilisation:.0f} %" in doc
    for row in text.splitlines():  # the two violation rows quoted
        if row.startswith(("  speed     4     75.340", "  stroke    5      6.780")):
            assert row.rstrip() in doc
    assert check(ROOT / "samples" / "flight.tlog", scale=float(f"{s.overall:.3g}"), suggest=False).passed
