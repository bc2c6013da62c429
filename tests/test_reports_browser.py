"""The HTML report in a real browser: the first screen a test engineer sees.

Playwright drives the system's Chromium (Debian's ``chromium`` package; Playwright
cannot download its own browser here). The test skips cleanly where either is
missing. A screenshot of the sample's report goes to pytest's temporary folder.
"""

import shutil
from pathlib import Path

import pytest

from auditor import check
from reports import to_html

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "flight.tlog"
VIEWPORT = {"width": 1400, "height": 900}
#: Chromium as root in a container, with no network: no sandbox, no background connections
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]  # fmt: skip


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    sync_api = pytest.importorskip("playwright.sync_api")
    exe = _chromium()
    if exe is None:
        pytest.skip("no system Chromium (apt-get install chromium)")
    path = tmp_path_factory.mktemp("browser") / "report.html"
    path.write_text(to_html(check(SAMPLE)))
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=ARGS, headless=True)
        pg = browser.new_page(viewport=VIEWPORT)
        errors: list[str] = []
        pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(path.as_uri())
        pg.screenshot(path=str(path.with_suffix(".png")))
        yield pg, errors
        browser.close()


def _inside_first_screen(box) -> bool:
    return box is not None and box["y"] >= 0 and box["y"] + box["height"] <= VIEWPORT["height"]


def test_verdict_scale_utilisation_and_grid_fill_the_first_screen(page):
    pg, errors = page
    for selector in ("#verdict", "#fig-utilisation img", "#grid"):
        assert _inside_first_screen(pg.locator(selector).bounding_box()), selector
    assert pg.locator("#verdict h1").inner_text().startswith("auditor check: FAIL")
    assert "pass --scale 0.0471" in pg.locator("#verdict").inner_text()
    # the utilisation plot is drawn, not a broken image
    assert pg.locator("#fig-utilisation img").evaluate("img => img.complete && img.naturalWidth > 500")
    assert errors == []


def test_tables_are_folded_below_the_plots(page):
    pg, _ = page
    figures = pg.locator("#figures").bounding_box()
    violations = pg.locator("#violations").bounding_box()
    assert figures is not None and violations is not None and violations["y"] > figures["y"]
    assert pg.locator("#violations details").get_attribute("open") is None  # folded
    assert pg.locator("#violations-table").is_hidden()
    pg.locator("#violations summary").click()
    assert pg.locator("#violations-table").is_visible()
