"""The audit service's store: jobs survive a restart, a dead worker gets one retry, the same log
and configuration is one job, uploads are capped and only server-chosen names reach the disk."""

import dataclasses
import hashlib

import pytest

from auditor.serve.job import JobConfig
from auditor.serve.store import MAX_ATTEMPTS, JobStore, UploadTooLarge

CONFIG = JobConfig()


@pytest.fixture
def store(tmp_path):
    s = JobStore(tmp_path / "data", max_upload_bytes=1000)
    yield s
    s.close()


def _log(store, data=b"\xfe" * 100):
    return store.put_log([data[:40], data[40:]])


def test_uploads_are_stored_by_content_and_capped(store, tmp_path):
    sha, size = _log(store)
    assert size == 100 and sha == hashlib.sha256(b"\xfe" * 100).hexdigest()
    assert store.blob_path(sha).read_bytes() == b"\xfe" * 100
    with pytest.raises(UploadTooLarge):
        store.put_log([b"x" * 600, b"x" * 600])
    assert sorted(p.name for p in store.blobs.iterdir()) == [sha]  # no partial file left
    for evil in ("../../etc/passwd", "x" * 64, sha.upper(), sha + "/.."):
        with pytest.raises(ValueError):
            store.blob_path(evil)


def test_the_same_log_and_configuration_is_one_job(store):
    sha, _ = _log(store)
    job, token, created = store.submit(sha, "../../flight.tlog", CONFIG, "c1", platform="table1")
    assert created and token and job.status == "queued" and job.log_name == "../../flight.tlog"
    again, token2, created2 = store.submit(sha, "renamed.tlog", CONFIG, "c1")
    assert again.id == job.id and not created2 and token2 is None
    other, _, created3 = store.submit(sha, "flight.tlog", dataclasses.replace(CONFIG, scale=0.5), "c2")
    assert created3 and other.id != job.id
    assert all(p.name == sha for p in store.blobs.iterdir())  # the client's name never became a path


def test_queue_order_finish_and_fail(store):
    sha, _ = _log(store)
    a, _, _ = store.submit(sha, "a", CONFIG, "c1")
    b, _, _ = store.submit(sha, "b", CONFIG, "c2")
    first = store.claim()
    assert first.id == a.id and first.status == "running" and first.attempts == 1
    assert store.claim().id == b.id and store.claim() is None
    store.finish(a.id, "fail", 1)
    store.fail(b.id, "flight: no valid MAVLink frame", 2)
    assert store.get(a.id).verdict == "fail" and store.get(a.id).finished is not None
    assert store.get(b.id).status == "error" and store.get(b.id).exit_code == 2
    assert store.counts() == {"queued": 0, "running": 0, "done": 1, "error": 1}


def test_jobs_survive_a_restart_and_a_dead_worker_gets_one_retry(tmp_path):
    data = tmp_path / "data"
    s = JobStore(data)
    sha, _ = s.put_log([b"log bytes"])
    job, _, _ = s.submit(sha, "x", CONFIG, "c1")
    s.submit(sha, "y", CONFIG, "c2")
    assert s.claim().id == job.id  # running when the service stops
    s.close()

    s = JobStore(data)  # the service starts again
    assert s.recover() == 1
    back = s.get(job.id)
    assert back.status == "queued" and back.attempts == 1
    assert s.list(log_sha256=sha) and s.counts()["queued"] == 2
    again = s.claim()
    assert again.id == job.id and again.attempts == MAX_ATTEMPTS
    dead = s.worker_died(job.id, "killed by signal 9")
    assert dead.status == "error" and "died 2 times" in dead.error and "signal 9" in dead.error
    assert dead.exit_code == 3
    s.close()


def test_list_is_newest_first_filtered_and_paginated(store):
    sha, _ = _log(store)
    ids = [store.submit(sha, f"l{i}", CONFIG, f"c{i}", platform="p" if i % 2 else "q")[0].id for i in range(5)]
    assert [j.id for j in store.list()] == ids[::-1]
    assert [j.id for j in store.list(limit=2, offset=1)] == ids[::-1][1:3]
    assert {j.platform for j in store.list(platform="p")} == {"p"}
    store.claim()
    store.finish(ids[0], "pass", 0)
    assert [j.id for j in store.list(verdict="pass")] == [ids[0]]


def test_delete_needs_the_token_and_frees_an_unused_blob(store):
    sha, _ = _log(store)
    a, token_a, _ = store.submit(sha, "a", CONFIG, "c1")
    b, token_b, _ = store.submit(sha, "b", CONFIG, "c2")
    assert not store.delete(a.id, "wrong") and not store.delete(a.id, None)
    assert store.delete(a.id, token_a) and store.get(a.id) is None
    assert store.blob_path(sha).exists()  # b still uses the log
    assert store.delete(b.id, None, admin=True)
    assert not store.blob_path(sha).exists() and not store.delete(b.id, token_b)


def test_blobs_no_job_uses_are_swept_once_old(store):
    used, _ = _log(store)
    store.submit(used, "a", CONFIG, "c1")
    orphan, _ = _log(store, b"\x01" * 50)  # a refused form's log
    assert store.sweep(older_than_s=3600) == 0  # young: it may be an upload on its way to its job
    assert store.sweep(older_than_s=-1) == 1
    assert store.blob_path(used).exists() and not store.blob_path(orphan).exists()
