"""The service under hostile uploads: each fails its own job and nothing else.

- the pathological files of the hostile-input issue, uploaded one after another,
  are each refused with check's one line (or audited), and the service keeps
  answering and auditing;
- an audit over the per-job memory limit, or the time limit, is an error that
  names the limit, while an audit on the other worker ends as it should;
- no name a client sends becomes a path: after uploads named ``../../x`` the
  data folder holds only names the service chose, and requests with ``..``
  in their path find nothing;
- API keys never reach the service's output, and without keys it will not
  listen beyond this machine.
"""

import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")
pytest.importorskip("httpx")
import _hostile as H  # noqa: E402
from _serve import free_port, start, stop, wait_up  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402

from auditor.serve.app import create_app  # noqa: E402
from auditor.serve.config import new_key  # noqa: E402
from auditor.serve.pool import Limits  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
MB = 1 << 20


def _post(c, name, data, wait=True, **form):
    return c.post("/api/audits", params={"wait": str(wait).lower()}, files={"log": (name, data)},
                  data={"suggest": "false", **form})  # fmt: skip


@pytest.fixture(scope="module")
def long_log(tmp_path_factory):
    from samples.long_log import shifted_copies

    return shifted_copies(SAMPLE, tmp_path_factory.mktemp("long") / "hour.tlog", 30).read_bytes()  # 60 minutes


@pytest.fixture(scope="module")
def three_hours(tmp_path_factory):
    from samples.long_log import shifted_copies

    return shifted_copies(SAMPLE, tmp_path_factory.mktemp("long") / "3h.tlog", 90).read_bytes()  # 132 MB


def test_pathological_uploads_fail_their_own_jobs_and_the_service_goes_on(tmp_path):
    ulog = H.corpus("ulg")
    cases = {
        "fe.tlog": H.ff_run(8 * MB),
        "a39580.bin": H.fmt_run(4 * MB),
        "random.tlog": H.random_bytes(4 * MB),
        "empty.tlog": b"",
        "cut.ulg": (ulog.prefix + b"".join(ulog.records))[:20],
        "flipped.tlog": H.flipped(SAMPLE.read_bytes(), 0.01),
        "nan.csv": H.csv_text([0.0, 0.02, 0.04], values=np.full((3, 9), np.nan)),
    }
    app = create_app(tmp_path / "data", workers=1, limits=Limits(memory_mb=2048, time_s=60))
    with TestClient(app) as c:
        for name, data in cases.items():
            r = _post(c, name, data)
            job = r.json()
            assert r.status_code in (200, 400), (name, r.text)
            if r.status_code == 400:
                assert job["exit_code"] == 2 and job["error"].startswith(name), (name, job["error"])
                assert "\n" not in job["error"]
            assert c.get("/healthz").json()["status"] == "ok"
        good = _post(c, "flight.tlog", SAMPLE.read_bytes()).json()
        assert good["status"] == "done" and good["verdict"] == "fail"
        counts = c.get("/healthz").json()["jobs"]
        assert counts["queued"] == counts["running"] == 0 and sum(counts.values()) == len(cases) + 1


def test_an_audit_over_the_memory_limit_fails_alone(tmp_path, three_hours):
    """120 MB an audit may add to its worker's address space: the sample fits (it adds about 70,
    and passes at 100), three hours do not (about 220: they pass at 200, fail at 150)."""
    app = create_app(tmp_path / "data", workers=2, limits=Limits(memory_mb=120, time_s=120))
    with TestClient(app) as c:
        big = _post(c, "3h.tlog", three_hours, wait=False).json()
        small = _post(c, "flight.tlog", SAMPLE.read_bytes(), wait=False).json()
        store = app.state.store
        end = time.monotonic() + 150
        while {store.get(big["id"]).status, store.get(small["id"]).status} - {"done", "error"}:
            assert time.monotonic() < end
            time.sleep(0.1)
        b, s = store.get(big["id"]), store.get(small["id"])
        assert b.status == "error" and "memory limit of 120 MB" in b.error, b
        assert s.status == "done" and s.attempts == 1, s
        again = _post(c, "flight.tlog", SAMPLE.read_bytes(), scale="0.5").json()  # the workers audit on
        assert again["status"] == "done"


def test_an_audit_over_the_time_limit_is_stopped(tmp_path, long_log):
    app = create_app(tmp_path / "data", workers=1, limits=Limits(memory_mb=0, time_s=1))
    with TestClient(app) as c:
        r = _post(c, "hour.tlog", long_log)
        assert r.status_code == 400 and "time limit of 1 s" in r.json()["error"]
        assert r.json()["seconds"] < 1 + 10 + 5  # the timer stops it; the kill after the grace is the backstop
        assert c.get("/healthz").json()["status"] == "ok"


#: What the data folder may hold: only names the service chose.
ALLOWED = re.compile(
    r"^(jobs\.sqlite3(-wal|-shm)?|blobs/[0-9a-f]{64}|configs/[0-9a-f]{64}\.toml"
    r"|results/[0-9a-f]{16}/(report\.json|report\.md|junit\.xml|report\.html|recording\.rrd|log\.(tlog|bin|ulg|csv)))$"
)


def test_no_client_name_becomes_a_path(tmp_path):
    """Seven uploads under hostile names, each audited (another scale each): the 4 s head of the sample,
    since what is tested is where the files go, not the audit."""
    data = tmp_path / "data"
    app = create_app(data, workers=1)
    evil = ["../../escape.tlog", "/etc/passwd", "..\\..\\win.tlog", "a/../../b.tlog", "\x00nul.tlog", "%2e%2e%2fx.tlog"]
    head = H.tlog_corpus(4.0).data()
    with TestClient(app) as c:
        ids = []
        for k, name in enumerate(evil):
            job = _post(c, name, head, scale=str(1 - k / 100)).json()
            assert job["status"] == "done", job
            ids.append(job["id"])
        up = c.post("/api/audits", params={"wait": "true"},
                    files={"log": ("../f.tlog", head), "platform": ("../../p.toml", H.platform_toml())},
                    data={"suggest": "false", "scale": "0.3"}).json()  # fmt: skip
        assert up["status"] == "done"
        assert c.get(f"/api/audits/{ids[0]}/report.html").status_code == 200  # drawn: the folder's last kind of file
        for path in (f"/api/audits/{ids[0]}/..%2F..%2Fjobs.sqlite3", f"/api/audits/{ids[0]}/..%2Freport.json",
                     "/api/audits/..%2Fjobs.sqlite3", "/viewer/..%2F..%2Fjobs.sqlite3", "/viewer/../jobs.sqlite3",
                     "/api/platforms/..%2F..%2Fjobs.sqlite3", f"/api/audits/{ids[0]}/log.tlog"):  # fmt: skip
            assert c.get(path).status_code == 404, path
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data"]  # nothing written beside the data folder
    files = [p.relative_to(data).as_posix() for p in data.rglob("*") if p.is_file() or p.is_symlink()]
    assert files and all(ALLOWED.match(f) for f in files), [f for f in files if not ALLOWED.match(f)]
    for link in data.glob("results/*/log.*"):
        assert link.resolve().parent == (data / "blobs").resolve()


def test_keys_never_reach_the_output_and_no_keys_means_this_machine_only(tmp_path, capsys, monkeypatch):
    refused = subprocess.run([sys.executable, "-m", "auditor", "serve", "--host", "0.0.0.0", "--data", str(tmp_path)],
                             cwd=ROOT, capture_output=True, text=True, timeout=60)  # fmt: skip
    assert refused.returncode == 2 and "this machine only" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    import socket

    with socket.socket() as taken:  # a port in use is an option's error (2), not a crash (3)
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = subprocess.run([sys.executable, "-m", "auditor", "serve", "--port", str(taken.getsockname()[1]),
                               "--data", str(tmp_path / "busy")], cwd=ROOT, capture_output=True, text=True,
                              timeout=60)  # fmt: skip
    assert busy.returncode == 2 and "cannot listen there" in busy.stderr, busy.stderr
    assert len(busy.stderr.strip().splitlines()) == 1

    import httpx

    secret, digest = new_key()
    (tmp_path / "lab.toml").write_text(f'[keys.ci]\nsha256 = "{digest}"\nscopes = ["write"]\n')
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = start(tmp_path / "data", port, "--config", str(tmp_path / "lab.toml"))
    try:
        wait_up(url, proc)
        files = {"log": ("flight.tlog", SAMPLE.read_bytes())}
        ok = httpx.post(f"{url}/api/audits", params={"wait": "true"}, files=files, data={"suggest": "false"},
                        headers={"Authorization": f"Bearer {secret}"}, timeout=60)  # fmt: skip
        assert ok.status_code == 200 and ok.json()["status"] == "done"
        wrong = httpx.get(f"{url}/api/audits", headers={"Authorization": f"Bearer {secret}x"}, timeout=10)
        assert wrong.status_code == 401
        listed = httpx.get(f"{url}/api/audits", headers={"Authorization": f"Bearer {secret}"}, timeout=10).json()
        assert listed["audits"][0]["submitted_by"] == "ci" and secret not in str(listed)
        rig = tmp_path / "rig.toml"
        rig.write_text(H.platform_toml(**{"payload.mass": 5.0}))
        # submit in this process (the command line's own main): the key from the environment only
        from auditor.cli import main

        cli = ["submit", str(SAMPLE), "--server", url, "--wait", "--no-suggest", "--platform", str(rig)]
        monkeypatch.setenv("AUDITOR_API_KEY", secret)
        capsys.readouterr()
        status = main(cli)
        out, err = capsys.readouterr()
        assert status == 1 and out.startswith("auditor check: FAIL"), err
        assert f"{url}/audits/" in err  # the link to the audit's page
        assert secret not in out + err
        monkeypatch.delenv("AUDITOR_API_KEY")
        status = main(cli)
        err = capsys.readouterr().err
        assert status == 2 and "401" in err and len(err.strip().splitlines()) == 1
    finally:
        stop(proc)
    out = proc.stdout.read().decode() + proc.stderr.read().decode()
    assert "1 API keys" in out and secret not in out and secret[:12] not in out
    assert secret not in (tmp_path / "data" / "jobs.sqlite3").read_bytes().decode("latin-1")
