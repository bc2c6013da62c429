"""The service's web page: the list, the upload form, an audit's page, its report, the recording in
Rerun's web viewer served by the service, and the login of a service with API keys.

The pages are tested in process (TestClient) and in a real browser: Playwright drives the system's
Chromium against ``auditor serve`` in a subprocess, uploads the sample through the form, waits for
the verdict and opens the report. The browser test skips cleanly where Playwright or Chromium is
missing. Screenshots go to pytest's temporary folder.
"""

import re
import shutil
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")
from _serve import free_port, start, stop, wait_up  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402

from auditor.serve.app import create_app  # noqa: E402
from auditor.serve.config import Key, ServeConfig, new_key  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
#: Chromium as root in a container, with no network: no sandbox, no background connections
ARGS = ["--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]  # fmt: skip


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(tmp_path_factory.mktemp("data"), workers=1)
    with TestClient(app) as c:
        yield c


def _upload_form(c, data: bytes, name="flight.tlog", **form):
    return c.post("/upload", files={"log": (name, data)}, data={"suggest": "false", **form}, follow_redirects=False)


def _done(c, job_id):
    import time

    end = time.monotonic() + 60
    while (job := c.get(f"/api/audits/{job_id}").json())["status"] not in ("done", "error"):
        assert time.monotonic() < end
        time.sleep(0.1)
    return job


def test_the_form_uploads_and_the_audit_page_shows_the_verdict(client):
    page = client.get("/")
    assert page.status_code == 200 and 'id="upload"' in page.text and 'enctype="multipart/form-data"' in page.text
    r = _upload_form(client, SAMPLE.read_bytes())
    assert r.status_code == 303 and re.fullmatch(r"/audits/[0-9a-f]{16}", r.headers["location"])
    job_id = r.headers["location"].rsplit("/", 1)[1]
    _done(client, job_id)
    audit = client.get(f"/audits/{job_id}").text
    assert 'id="verdict">fail<' in audit and "FAIL: violations: 305 speed, 7 stroke" in audit
    assert f'src="/api/audits/{job_id}/report.html"' in audit and 'http-equiv="refresh"' not in audit
    listed = client.get("/", params={"verdict": "fail"}).text
    assert f'href="/audits/{job_id}"' in listed and 'class="badge fail"' in listed
    assert "<td>speed 2055 %</td>" in listed and '<td class="num">312</td>' in listed  # from the report's limits
    assert f'href="/audits/{job_id}"' not in client.get("/", params={"verdict": "pass"}).text


def test_a_refused_upload_shows_the_reason_on_the_page(client):
    r = _upload_form(client, b"\x00" * 100, name="junk.tlog")
    job_id = r.headers["location"].rsplit("/", 1)[1]
    _done(client, job_id)
    page = client.get(f"/audits/{job_id}").text
    assert 'id="refusal"' in page and "junk.tlog: no valid MAVLink frame" in page
    bad = _upload_form(client, SAMPLE.read_bytes(), scale="-1")
    assert bad.status_code == 400 and 'id="refusal"' in bad.text and "`scale` must be &gt; 0, got -1" in bad.text


def test_the_recording_opens_in_the_web_viewer_the_service_serves(client):
    job_id = _upload_form(client, SAMPLE.read_bytes(), scale="0.5").headers["location"].rsplit("/", 1)[1]
    _done(client, job_id)
    view = client.get(f"/audits/{job_id}/view", follow_redirects=False)
    assert view.status_code == 303 and view.headers["location"].startswith("/viewer/index.html?url=http")
    assert f"api%2Faudits%2F{job_id}%2Frecording.rrd" in view.headers["location"]
    index = client.get("/viewer/index.html")
    assert index.status_code == 200 and "re_viewer_bg.wasm" in index.text
    wasm = client.get("/viewer/re_viewer_bg.wasm")
    assert wasm.headers["content-type"] == "application/wasm" and wasm.content[:4] == b"\x00asm"
    rrd = client.get(f"/api/audits/{job_id}/recording.rrd")
    assert rrd.status_code == 200 and rrd.content[:4] == b"RRF2" and len(rrd.content) > 100_000
    assert client.get("/viewer/jobs.sqlite3").status_code == 404


def test_a_service_with_keys_asks_the_browser_for_one(tmp_path):
    secret, digest = new_key()
    config = ServeConfig(keys=(Key("lab", digest, frozenset({"read", "write"})),))
    with TestClient(create_app(tmp_path / "data", config, workers=1)) as c:
        r = c.get("/", follow_redirects=False)
        assert r.status_code == 303 and r.headers["location"] == "/login?next=%2F"
        assert c.post("/login", data={"key": "nope", "next": "/"}).status_code == 401
        ok = c.post("/login", data={"key": secret, "next": "https://elsewhere.example/"}, follow_redirects=False)
        assert ok.status_code == 303 and ok.headers["location"] == "/"  # no open redirect
        assert "httponly" in ok.headers["set-cookie"].lower() and "samesite=strict" in ok.headers["set-cookie"].lower()
        assert c.get("/").status_code == 200 and c.get("/api/audits").status_code == 200  # the cookie, kept


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_in_a_browser_upload_wait_for_the_verdict_open_the_report(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    exe = _chromium()
    if exe is None:
        pytest.skip("no system Chromium (apt-get install chromium)")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = start(tmp_path / "data", port)
    try:
        wait_up(url, proc)
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=exe, args=ARGS, headless=True)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(url + "/")
            page.set_input_files("#upload input[name=log]", str(SAMPLE))
            page.select_option("#upload select[name=suggest]", "false")
            page.click("#upload button[type=submit]")
            page.wait_for_url(re.compile(r".*/audits/[0-9a-f]{16}$"))
            page.wait_for_selector("#verdict.fail", timeout=90_000)  # the page reloads itself until the audit ends
            assert page.locator("#headline").inner_text().startswith("FAIL: violations:")
            page.screenshot(path=str(tmp_path / "audit.png"))
            frame = page.frame_locator("#report")
            assert frame.locator("#verdict h1").inner_text(timeout=90_000).startswith("auditor check: FAIL")
            page.click("#file-report-html")
            page.wait_for_url(re.compile(r".*/api/audits/[0-9a-f]{16}/report\.html$"))
            assert page.locator("#verdict h1").inner_text().startswith("auditor check: FAIL")
            page.goto(url + "/?verdict=fail")
            assert page.locator("#audits tbody tr").count() == 1
            page.screenshot(path=str(tmp_path / "list.png"))
            assert errors == []
            browser.close()
    finally:
        stop(proc)
