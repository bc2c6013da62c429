"""The audit service over HTTP (FastAPI's TestClient, the real worker pool): upload, wait, the
report that `check --json` gives, the report files, deduplication, refusals and the size cap."""

import json
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")
import _hostile as H  # noqa: E402
from _serve import free_port, start, wait_up  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402

from auditor.serve.app import create_app  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    app = create_app(tmp_path_factory.mktemp("data"), workers=1, max_upload_mb=2)
    with TestClient(app) as c:
        yield c


def _but_name(report: dict) -> dict:
    """A report without the log's name, the one key an upload's label sets."""
    return {**report, "log": {k: v for k, v in report["log"].items() if k != "name"}}


def _main(capsys, *argv: str) -> tuple[int, str, str]:
    """``auditor ARGV`` in this process (the command line's own main): exit status, stdout, stderr."""
    from auditor.cli import main

    capsys.readouterr()
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def _drawn(client, url: str, seconds: float = 120.0):
    """GET a file the service draws on demand, asking again while it answers 202 (drawing: a request
    waits only the service's wait_s, which a loaded machine's drawing may outlast)."""
    import time

    end = time.monotonic() + seconds
    while (r := client.get(url)).status_code == 202 and time.monotonic() < end:
        time.sleep(float(r.headers.get("retry-after", "1")))
    return r


def _upload(client, data: bytes, name="flight.tlog", wait=True, **form):
    return client.post("/api/audits", params={"wait": str(wait).lower()}, files={"log": (name, data)}, data=form)


def test_an_upload_gives_the_report_check_gives(client, tmp_path, capsys):
    # a scale no other test of the module's service asks for: this upload is audited, never deduplicated
    r = _upload(client, SAMPLE.read_bytes(), name="../../etc/flight.tlog", suggest="false", scale="0.75")
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["status"] == "done" and job["verdict"] == "fail" and job["exit_code"] == 1
    assert job["delete_token"] and job["links"]["report_html"].endswith("/report.html")
    out = tmp_path / "r.json"
    assert _main(capsys, "check", str(SAMPLE), "--no-suggest", "--scale", "0.75", "-q", "--json", str(out))[0] == 1
    want = json.loads(out.read_text())
    got = job["report"]
    assert got["log"]["name"] == "../../etc/flight.tlog"  # a label: the file on disk is named by its hash
    for d in (got, want):
        d.pop("log")
    assert got == want
    for name, kind in (("report.html", "text/html"), ("report.md", "text/markdown"), ("junit.xml", "application/xml")):
        f = client.get(f"/api/audits/{job['id']}/{name}")
        assert f.status_code == 200 and f.headers["content-type"].startswith(kind) and len(f.content) > 500
    assert client.get(f"/api/audits/{job['id']}/../../jobs.sqlite3").status_code == 404


def test_with_optimal_gives_the_reference_check_gives(client, tmp_path, capsys):
    """``with_optimal=true``: the job's report holds fidelity.optimal as ``check --with-optimal`` gives it
    on the same log (a 4 s head: the solve costs about a minute per minute of flight); the same log
    without it is another job, not a duplicate."""
    log = H.tlog_corpus(4.0).write(tmp_path / "head.tlog")
    r = _upload(client, log.read_bytes(), suggest="false", scale="0.9", with_optimal="true")
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["status"] == "done", job
    out = tmp_path / "r.json"
    argv = ("check", str(log), "--no-suggest", "--scale", "0.9", "--with-optimal", "-q", "--json", str(out))
    assert _main(capsys, *argv)[0] in (0, 1)
    assert job["report"]["fidelity"]["optimal"] == json.loads(out.read_text())["fidelity"]["optimal"]
    plain = _upload(client, log.read_bytes(), suggest="false", scale="0.9").json()
    assert plain["id"] != job["id"] and "optimal" not in plain["report"]["fidelity"]


def test_the_same_log_and_configuration_is_deduplicated(client):
    first = _upload(client, SAMPLE.read_bytes(), suggest="false").json()
    again = _upload(client, SAMPLE.read_bytes(), name="other.tlog", suggest="false").json()
    assert again["id"] == first["id"] and again["deduplicated"] is True and "delete_token" not in again
    other = _upload(client, SAMPLE.read_bytes(), wait=False, suggest="false", scale="0.5")
    assert other.status_code == 202 and other.json()["id"] != first["id"]


def test_a_log_check_refuses_is_400_with_its_line(client):
    r = _upload(client, b"\x00" * 100, name="junk.tlog")
    assert r.status_code == 400
    assert r.json()["status"] == "error" and "no valid MAVLink frame" in r.json()["error"]
    assert _upload(client, SAMPLE.read_bytes(), cueing="no-such-preset").status_code == 400


def test_an_upload_over_the_cap_is_413(client):
    r = _upload(client, b"\xfe" * (4 << 20), wait=False)  # refused by its Content-Length, before it is read
    assert r.status_code == 413 and "cap" in r.json()["detail"]
    r = _upload(client, b"\xfe" * (5 << 19), wait=False)  # 2.5 MiB: within the framing's allowance, over the cap
    assert r.status_code == 413 and "over the cap of 2097152 bytes" in r.json()["detail"]
    blobs = client.app.state.store.blobs
    assert not [p for p in blobs.iterdir() if p.name.startswith(".")]  # no partial file left


def test_the_form_is_read_as_it_streams_and_checked(client):
    """The log part is written into its blob as it arrives (no spooled copy); every other part is
    small and named."""
    bad = client.post("/api/audits", files={"log": ("f.tlog", b"x")}, data={"scael": "0.5"})
    assert bad.status_code == 400 and bad.json()["detail"].startswith("unknown form field 'scael' (known: log,")
    twice = client.post("/api/audits", files=[("log", ("a.tlog", b"x")), ("log", ("b.tlog", b"y"))])
    assert twice.status_code == 400 and "given twice" in twice.json()["detail"]
    none = client.post("/api/audits", files={"scale": (None, "0.5")})  # multipart, without a log
    assert none.status_code == 400 and "file field `log`" in none.json()["detail"]
    raw = client.post("/api/audits", content=b"{}", headers={"content-type": "application/json"})
    assert raw.status_code == 400 and "multipart/form-data" in raw.json()["detail"]
    big = client.post("/api/audits", files={"log": ("f.tlog", b"x"), "platform": ("p.toml", b"#" * (2 << 20))})
    assert big.status_code == 400 and "'platform' is over" in big.json()["detail"]


def test_list_delete_health_and_metrics(client):
    job = _upload(client, SAMPLE.read_bytes(), suggest="false", scale="0.25").json()
    listed = client.get("/api/audits", params={"limit": 2}).json()["audits"]
    assert len(listed) <= 2 and listed[0]["created"] >= listed[-1]["created"]
    done = [a for a in client.get("/api/audits", params={"status": "done", "limit": 500}).json()["audits"]]
    assert done and all(a["summary"]["binding"] == "speed" and a["summary"]["violations"] > 0 for a in done)
    assert client.delete(f"/api/audits/{job['id']}").status_code == 403
    assert client.delete(f"/api/audits/{job['id']}", headers={"X-Delete-Token": job["delete_token"]}).status_code == 200
    assert client.get(f"/api/audits/{job['id']}").status_code == 404
    assert client.get("/healthz").json()["status"] == "ok"
    assert 'auditor_jobs{state="done"}' in client.get("/metrics").text


def test_a_real_server_keeps_its_jobs_across_a_restart(tmp_path):
    """`auditor serve` in a subprocess on a free port, over HTTP with httpx: a queued job is
    stopped with the server (SIGKILL), and done by the server started again on the same folder."""
    import httpx

    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = start(tmp_path / "data", port)
    try:
        wait_up(url, proc)
        files = {"log": ("flight.tlog", SAMPLE.read_bytes())}
        queued = httpx.post(f"{url}/api/audits", files=files, data={"suggest": "false"}, timeout=30).json()
        assert queued["status"] in ("queued", "running", "done")
    finally:
        proc.kill()
        proc.wait()
    proc = start(tmp_path / "data", port)
    try:
        wait_up(url, proc)
        import time

        end = time.monotonic() + 90
        while (job := httpx.get(f"{url}/api/audits/{queued['id']}", timeout=5).json())["status"] != "done":
            assert time.monotonic() < end, job
            time.sleep(0.3)
        assert job["verdict"] == "fail" and job["report"]["schema"] == "auditor.report/1"
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_submit_prints_checks_summary_and_exits_with_its_code(tmp_path, capsys):
    """`auditor submit LOG --server URL --wait` against a real server (a subprocess, over HTTP): the
    summary `check` prints, and its exit code (1: the sample fails); a file the service refuses exits
    2 with one line. submit and check run in-process, through the command line's main."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = start(tmp_path / "data", port)
    try:
        wait_up(url, proc)
        status, out, err = _main(capsys, "submit", str(SAMPLE), "--server", url, "--wait", "--no-suggest")
        local, local_out, _ = _main(capsys, "check", str(SAMPLE), "--no-suggest")
        assert status == local == 1, err
        assert out.splitlines()[0] == local_out.splitlines()[0]
        assert out.split("\nLimits")[1] == local_out.split("\nLimits")[1]  # all but the run lines
        junk = tmp_path / "junk.tlog"
        junk.write_bytes(b"\x00" * 100)
        status, _, err = _main(capsys, "submit", str(junk), "--server", url, "--wait")
        assert status == 2 and "no valid MAVLink frame" in err
        assert len(err.strip().splitlines()) == 1
        status, _, err = _main(capsys, "submit", str(SAMPLE), "--server", "http://127.0.0.1:9", "--wait")
        assert status == 2 and "cannot reach the service" in err
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_a_worker_killed_during_an_audit_gets_its_job_retried_once(tmp_path):
    """kill -9 of one worker process in the middle of an audit: the pool replaces that process and
    runs its job again (attempts 2), and the job ends done, not lost; the audit on the other worker
    is not touched (attempts 1), which a concurrent.futures pool could not promise."""
    import os
    import signal
    import time

    from samples.long_log import shifted_copies

    log = shifted_copies(SAMPLE, tmp_path / "long.tlog", 6)  # 12 minutes: an audit of a few seconds
    app = create_app(tmp_path / "data", workers=2)
    with TestClient(app) as c:
        job = _upload(c, log.read_bytes(), wait=False).json()
        other = _upload(c, log.read_bytes(), wait=False, scale="0.5").json()
        store, pool = app.state.store, app.state.runner.pool
        end = time.monotonic() + 60
        while {store.get(job["id"]).status, store.get(other["id"]).status} != {"running"}:
            assert time.monotonic() < end
            time.sleep(0.05)
        time.sleep(0.5)  # inside the audits
        (victim,) = [s.process.pid for s in pool._slots if s.job_id == job["id"]]
        os.kill(victim, signal.SIGKILL)
        end = time.monotonic() + 120
        while {(j := store.get(job["id"])).status, (o := store.get(other["id"])).status} - {"done", "error"}:
            assert time.monotonic() < end, (j, o)
            time.sleep(0.2)
        assert j.status == "done" and j.attempts == 2, j
        assert o.status == "done" and o.attempts == 1, o
        assert victim not in {s.process.pid for s in pool._slots} and pool.free() == 2


def test_a_dask_scheduler_runs_the_audits(tmp_path, client, dask_cluster):
    """--scheduler: the audits run on a Dask cluster (the tests' LocalCluster of two worker processes),
    with the same report as the local pool (the module's service); the HTML report is drawn there too."""
    app = create_app(tmp_path / "data", scheduler=dask_cluster.scheduler_address)
    with TestClient(app) as c:
        assert app.state.runner.pool.size == 2
        job = _upload(c, SAMPLE.read_bytes(), suggest="false").json()
        assert job["status"] == "done" and job["verdict"] == "fail", job
        again = _upload(client, SAMPLE.read_bytes(), suggest="false").json()
        # the module's service may have audited this log before, under another name (a label only)
        assert _but_name(job["report"]) == _but_name(again["report"])
        html = _drawn(c, f"/api/audits/{job['id']}/report.html")
        assert html.status_code == 200 and "auditor check: FAIL" in html.text
        assert "auditor_workers 2" in c.get("/metrics").text


def test_a_worker_is_replaced_after_a_drawing(tmp_path):
    """Every Rerun recording stream keeps its threads to the end of its process (rerun issue 2116):
    the worker that drew a recording is replaced, so that a long-lived service does not run out
    of threads and address space; the verdicts' workers live on. The 4 s head of the sample: what is
    tested is which process draws, not what."""
    app = create_app(tmp_path / "data", workers=1)
    with TestClient(app) as c:
        pool = app.state.runner.pool
        first = pool._slots[0].process.pid
        job = _upload(c, H.tlog_corpus(4.0).data(), suggest="false").json()
        assert job["status"] == "done", job
        assert pool._slots[0].process.pid == first  # a verdict: the same process
        assert c.get(f"/api/audits/{job['id']}/recording.rrd").status_code == 200
        assert pool._slots[0].process.pid != first
        assert app.state.store.get(job["id"]).artifacts == "done"
        assert c.get(f"/api/audits/{job['id']}/report.html").status_code == 200  # drawn once for both


def test_perception_by_name_or_upload_scores_the_fidelity_check_gives(client):
    """``perception`` as a form field: a shipped set's name or an uploaded TOML. The report's
    fidelity is the one ``auditor.check`` scores with that set (the reference, in this process),
    and the audit list's summary carries its total_thr, cues_felt_pct and worst channel."""
    import re

    from auditor import check

    want = json.loads(json.dumps(check(SAMPLE, perception="chalmers-benson", suggest=False).to_dict()["fidelity"]))
    r = _upload(client, SAMPLE.read_bytes(), suggest="false", perception="chalmers-benson")
    assert r.status_code == 200, r.text
    job = r.json()
    got = job["report"]["fidelity"]
    assert got == want
    assert client.app.state.store.get(job["id"]).config.perception.label == "chalmers-benson"
    default = _upload(client, SAMPLE.read_bytes(), suggest="false").json()
    assert default["id"] != job["id"]  # another set, another audit
    assert default["report"]["fidelity"]["total_thr"] != got["total_thr"]

    listed = {a["id"]: a for a in client.get("/api/audits", params={"status": "done", "limit": 500}).json()["audits"]}
    summary = listed[job["id"]]["summary"]
    worst = max(got["channels"], key=lambda k: got["channels"][k]["rms_error_thr"])
    assert summary["total_thr"] == got["total_thr"] and summary["cues_felt_pct"] == got["cues_felt_pct"]
    assert summary["worst_channel"] == worst

    # the same set uploaded as a file, without its name: the same numbers, named by its label (never a server path)
    text = (ROOT / "perception" / "sets" / "chalmers-benson.toml").read_text()
    unnamed = re.sub(r'(?m)^name = ".*"\n', "", text)
    assert unnamed != text
    files = {"log": ("flight.tlog", SAMPLE.read_bytes()), "perception": ("mine.toml", unnamed)}
    up = client.post("/api/audits", params={"wait": "true"}, data={"suggest": "false"}, files=files)
    assert up.status_code == 200, up.text
    fid = up.json()["report"]["fidelity"]
    assert fid["perception"]["name"].startswith("upload:") and "configs" not in fid["perception"]["name"]
    assert fid["channels"] == got["channels"] and fid["total_thr"] == got["total_thr"]


def test_a_perception_the_service_cannot_use_is_400_with_one_line(client):
    r = _upload(client, SAMPLE.read_bytes(), perception="no-such-set")
    assert r.status_code == 400
    assert "no registered perception named 'no-such-set'" in r.json()["detail"]
    assert "chalmers-benson" in r.json()["detail"]  # the names it takes
    bad = client.post("/api/audits", files={"log": ("f.tlog", SAMPLE.read_bytes()),
                                            "perception": ("p.toml", b"[canal]\ntau_l_s = -1\n")})  # fmt: skip
    assert bad.status_code == 400 and "\n" not in bad.json()["detail"]
    assert "upload:p.toml" in bad.json()["detail"]


def test_the_audit_list_page_shows_the_fidelity_and_offers_the_sets(client):
    """The web page's list shows each done audit's total_thr, cues felt and worst channel beside its
    verdict (the summary's numbers, from the report), and the form offers every shipped set."""
    from perception import perception_sets

    job = _upload(client, SAMPLE.read_bytes(), suggest="false", scale="0.5").json()
    fid = job["report"]["fidelity"]
    page = client.get("/")
    assert page.status_code == 200
    html = page.text
    row = html[html.index(f'href="/audits/{job["id"]}"') :].split("</tr>", 1)[0]
    assert f'<td class="num fidelity">{fid["total_thr"]:.2f}</td>' in row
    assert f"{fid['cues_felt_pct']:.0f} %" in row
    worst = max(fid["channels"], key=lambda k: fid["channels"][k]["rms_error_thr"])
    assert f"<td>{worst}</td>" in row
    form = html[html.index('<select name="perception">') :].split("</select>", 1)[0]
    assert [f"<option>{s}</option>" in form for s in perception_sets()] == [True] * len(perception_sets())
    detail = client.get(f"/audits/{job['id']}").text
    assert f"Fidelity: total_thr {fid['total_thr']:.2f}" in detail
