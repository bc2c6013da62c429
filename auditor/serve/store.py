"""The audit service's job and result store: SQLite in a data folder, blobs named by content.

It holds what the service must never lose:

- **jobs**, one row each in ``jobs.sqlite3`` (WAL mode, so readers never wait
  for the writer): the uploaded log's SHA-256 and name, the resolved
  configuration and its hash (:func:`auditor.batch.plan.config_hash`, the key
  ``batch`` resumes by), the status (``queued``, ``running``, ``done``,
  ``error``), the verdict and exit code, the attempts, the audit's time and a
  summary of its report, the state of its drawings (HTML report and
  recording), who submitted it, and the SHA-256 of a delete token (the token
  itself is never stored);
- **registered platforms and cueings**: a name, the SHA-256 of its TOML, and
  where it came from (the config file, or an admin over the API);
- **blobs**: uploaded logs in ``blobs/`` and TOMLs in ``configs/``, each named
  by the SHA-256 of its bytes. Only these server-chosen names ever touch the
  file system; a client's file name is kept as a label in the database,
  never used as a path.

Deduplication: the same log bytes with the same configuration hash is the
same job, whatever it is called. Recovery: :meth:`JobStore.recover`, run at
start, puts jobs left ``running`` by a stopped service back in the queue; a
job whose worker died twice (:data:`MAX_ATTEMPTS`) becomes an error that says
so.
"""

import contextlib
import hashlib
import json
import os
import secrets
import sqlite3
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from auditor.serve.job import JobConfig, JobStatus

#: A job is tried at most this many times: a worker that dies during an audit (killed, out of
#: memory) gets its job retried once, then the job is an error with the reason.
MAX_ATTEMPTS = 2

#: The job states (:class:`~auditor.serve.job.JobStatus`), in the order the list and ``/metrics`` show them.
STATUSES = tuple(s.value for s in JobStatus)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    created REAL NOT NULL,
    status TEXT NOT NULL,
    log_sha256 TEXT NOT NULL,
    log_name TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    config TEXT NOT NULL,
    platform TEXT NOT NULL,
    verdict TEXT,
    exit_code INTEGER,
    error TEXT,
    attempts INTEGER NOT NULL DEFAULT 0,
    delete_token_sha256 TEXT NOT NULL,
    finished REAL,
    seconds REAL,
    submitted_by TEXT,
    artifacts TEXT,
    artifacts_error TEXT,
    summary TEXT
);
CREATE UNIQUE INDEX IF NOT EXISTS jobs_key ON jobs (log_sha256, config_hash);
CREATE INDEX IF NOT EXISTS jobs_created ON jobs (created);
CREATE TABLE IF NOT EXISTS registry (
    kind TEXT NOT NULL,
    name TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    created REAL NOT NULL,
    origin TEXT NOT NULL,
    PRIMARY KEY (kind, name)
);
"""

#: Columns added to ``jobs`` after its first version, with their type: opened on an older data
#: folder, the store adds them.
_ADDED = {"seconds": "REAL", "submitted_by": "TEXT", "artifacts": "TEXT", "artifacts_error": "TEXT", "summary": "TEXT"}

#: States of a job's drawn files (the HTML report and the recording), drawn when first asked for:
#: None until someone asks, then a job's four.
ARTIFACT_STATES = (None, *JobStatus)

#: Upper bounds (s) of the audit-duration histogram of ``/metrics``.
DURATION_BUCKETS = (0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600)


class UploadTooLarge(Exception):
    """An upload over the store's size cap (the service answers 413)."""


@dataclass(frozen=True)
class Job:
    """One audit as the store holds it (see the module doc for the fields)."""

    id: str
    created: float
    status: JobStatus
    log_sha256: str
    log_name: str
    config_hash: str
    config: JobConfig
    platform: str
    verdict: str | None
    exit_code: int | None
    error: str | None
    attempts: int
    finished: float | None
    seconds: float | None = None
    submitted_by: str | None = None
    artifacts: JobStatus | None = None
    artifacts_error: str | None = None
    summary: dict | None = None

    def to_dict(self) -> dict:
        """JSON-ready, without the delete token's hash (``config`` in its stored form, the states as strings)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["status"] = self.status.value
        out["artifacts"] = None if self.artifacts is None else self.artifacts.value
        return {**out, "config": self.config.to_dict()}


class JobStore:
    """Jobs and blobs in ``data_dir`` (created if missing).

    Parameters
    ----------
    data_dir : str or Path
    max_upload_bytes : int
        :meth:`put_log` refuses more than this (:class:`UploadTooLarge`).

    Safe to share between the threads of one process (one connection, one lock);
    several processes may open the same folder (SQLite's WAL and its locks).
    """

    def __init__(self, data_dir, max_upload_bytes: int = 512 << 20):
        self.root = Path(data_dir)
        self.blobs = self.root / "blobs"
        self.blobs.mkdir(parents=True, exist_ok=True)
        self.max_upload_bytes = int(max_upload_bytes)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.root / "jobs.sqlite3", check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA busy_timeout=10000")
        self._db.executescript(_SCHEMA)
        have = {r["name"] for r in self._db.execute("PRAGMA table_info(jobs)")}
        for column, kind in _ADDED.items():
            if column not in have:
                self._db.execute(f"ALTER TABLE jobs ADD COLUMN {column} {kind}")
        self.configs = self.root / "configs"
        self.configs.mkdir(exist_ok=True)

    def close(self) -> None:
        self._db.close()

    # --- blobs ---------------------------------------------------------------

    def put_log(self, chunks) -> tuple[str, int]:
        """Store an upload from an iterable of byte chunks; returns (sha256, size) (see :meth:`log_writer`)."""
        writer = self.log_writer()
        try:
            for chunk in chunks:
                writer.write(chunk)
        except BaseException:
            writer.abort()
            raise
        return writer.commit()

    def log_writer(self) -> "LogWriter":
        """A writer for one upload, fed as it streams in (:class:`LogWriter`)."""
        return LogWriter(self.blobs, self.max_upload_bytes)

    def blob_path(self, sha256: str) -> Path:
        """Where the blob of ``sha256`` lies; refuses anything that is not a SHA-256 in hex."""
        if len(sha256) != 64 or any(c not in "0123456789abcdef" for c in sha256):
            raise ValueError(f"not a SHA-256: {sha256!r}")
        return self.blobs / sha256

    def put_config(self, data: bytes) -> str:
        """Store a platform or cueing TOML (already validated) in ``configs/``; returns its SHA-256."""
        digest = hashlib.sha256(data).hexdigest()
        path = self.config_path(digest)
        if not path.exists():
            fd, tmp = tempfile.mkstemp(dir=self.configs, prefix=".config-", suffix=".part")
            with os.fdopen(fd, "wb") as out:
                out.write(data)
            os.replace(tmp, path)
        return digest

    def config_path(self, sha256: str) -> Path:
        """Where the TOML of ``sha256`` lies (``configs/<sha256>.toml``); refuses a name that is not a hash."""
        self.blob_path(sha256)
        return self.configs / f"{sha256}.toml"

    # --- registered platforms and cueings ------------------------------------

    def register(self, kind: str, name: str, sha256: str, origin: str, replace: bool = False) -> bool:
        """Name the stored TOML ``sha256`` as a ``kind`` ("platform" or "cueing"); False when the
        name is taken and ``replace`` is not set."""
        self.config_path(sha256)
        verb = "INSERT OR REPLACE" if replace else "INSERT OR IGNORE"
        with self._lock:
            cur = self._db.execute(
                f"{verb} INTO registry (kind, name, sha256, created, origin) VALUES (?, ?, ?, ?, ?)",
                (kind, name, sha256, time.time(), origin),
            )
        return cur.rowcount == 1

    def registered(self, kind: str) -> list[dict]:
        """The registered ``kind``s, by name: ``{"name", "sha256", "created", "origin"}`` each."""
        with self._lock:
            rows = self._db.execute(
                "SELECT name, sha256, created, origin FROM registry WHERE kind = ? ORDER BY name", (kind,)
            ).fetchall()
        return [dict(r) for r in rows]

    def lookup(self, kind: str, name: str) -> str | None:
        """The SHA-256 of the TOML registered as ``name``, or None."""
        with self._lock:
            row = self._db.execute("SELECT sha256 FROM registry WHERE kind = ? AND name = ?", (kind, name)).fetchone()
        return None if row is None else row["sha256"]

    # --- jobs ----------------------------------------------------------------

    def submit(
        self,
        log_sha256: str,
        log_name: str,
        config: JobConfig,
        config_hash: str,
        platform: str = "",
        by: str | None = None,
    ):
        """A job for this log and configuration: ``(job, delete_token, created)``.

        The same log bytes with the same configuration hash returns the job already
        stored (``created`` False, no token: only the first submitter holds one).
        """
        self.blob_path(log_sha256)  # a valid hash, whose blob the caller stored
        token = secrets.token_urlsafe(24)
        job_id = secrets.token_hex(8)
        with self._lock:
            cur = self._db.execute(
                "INSERT OR IGNORE INTO jobs (id, created, status, log_sha256, log_name, config_hash, config, "
                "platform, delete_token_sha256, submitted_by) VALUES (?, ?, 'queued', ?, ?, ?, ?, ?, ?, ?)",
                (job_id, time.time(), log_sha256, str(log_name), config_hash, json.dumps(config.to_dict()), platform,
                 _sha(token), by),
            )  # fmt: skip
            created = cur.rowcount == 1
            row = self._db.execute(
                "SELECT * FROM jobs WHERE log_sha256 = ? AND config_hash = ?", (log_sha256, config_hash)
            ).fetchone()
        return _job(row), (token if created else None), created

    def claim(self) -> Job | None:
        """The oldest queued job, marked running (one more attempt); None when the queue is empty."""
        with self._immediate():
            row = self._db.execute("SELECT id FROM jobs WHERE status = 'queued' ORDER BY created LIMIT 1").fetchone()
            if row is not None:
                self._db.execute(
                    "UPDATE jobs SET status = 'running', attempts = attempts + 1 WHERE id = ?", (row["id"],)
                )
        return None if row is None else self.get(row["id"])

    @contextlib.contextmanager
    def _immediate(self):
        """One write transaction, taken at once (``BEGIN IMMEDIATE``): a claim is never shared."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    def request_artifacts(self, job_id: str) -> Job | None:
        """Ask for a done job's HTML report and recording to be drawn (again, after an error)."""
        with self._lock:
            self._db.execute(
                "UPDATE jobs SET artifacts = 'queued', artifacts_error = NULL "
                "WHERE id = ? AND status = 'done' AND (artifacts IS NULL OR artifacts = 'error')",
                (job_id,),
            )
        return self.get(job_id)

    def claim_artifacts(self) -> Job | None:
        """The oldest job whose drawings were asked for, marked running; None when there is none."""
        with self._immediate():
            row = self._db.execute(
                "SELECT id FROM jobs WHERE artifacts = 'queued' AND status = 'done' ORDER BY created LIMIT 1"
            ).fetchone()
            if row is not None:
                self._db.execute("UPDATE jobs SET artifacts = 'running' WHERE id = ?", (row["id"],))
        return None if row is None else self.get(row["id"])

    def artifacts_done(self, job_id: str, error: str | None = None) -> None:
        """Record the drawing's end: done, or an error that says why (asking again retries it)."""
        self._set(job_id, artifacts=JobStatus.ERROR if error else JobStatus.DONE, artifacts_error=error)

    def finish(
        self, job_id: str, verdict: str, exit_code: int, seconds: float | None = None, summary: dict | None = None
    ) -> None:
        """Record a finished audit (``verdict`` "pass" or "fail", the exit code ``check`` gives, how
        long it ran in its worker, and the list's summary of its report)."""
        self._set(job_id, status=JobStatus.DONE, verdict=verdict, exit_code=int(exit_code), error=None, seconds=seconds,
                  summary=None if summary is None else json.dumps(summary))  # fmt: skip

    def fail(self, job_id: str, error: str, exit_code: int = 2, seconds: float | None = None) -> None:
        """Record an audit that could not be made (a refused log or a limit: exit 2; a bug: 3)."""
        self._set(job_id, status=JobStatus.ERROR, verdict=None, exit_code=int(exit_code), error=str(error),
                  seconds=seconds)  # fmt: skip

    def requeue(self, job_id: str) -> None:
        """A running job the service stopped: back in the queue, the attempt not counted."""
        with self._lock:
            self._db.execute(
                "UPDATE jobs SET status = 'queued', attempts = MAX(attempts - 1, 0) "
                "WHERE id = ? AND status = 'running'",
                (job_id,),
            )

    def worker_died(self, job_id: str, reason: str) -> Job:
        """A worker died during the job: back in the queue, or an error after :data:`MAX_ATTEMPTS`."""
        job = self.get(job_id)
        if job is None:
            raise KeyError(job_id)
        if job.attempts >= MAX_ATTEMPTS:
            self.fail(job_id, f"the worker died {job.attempts} times during this audit; last: {reason}", 3)
        else:
            self._set(job_id, status=JobStatus.QUEUED, finished=None)
        return self.get(job_id)  # type: ignore[return-value]

    def sweep(self, older_than_s: float = 3600.0) -> int:
        """Remove the blobs no job uses (a refused form whose log had already streamed in, an upload
        cut off by a stop) once they are ``older_than_s`` old; returns how many."""
        with self._lock:
            used = {r["log_sha256"] for r in self._db.execute("SELECT DISTINCT log_sha256 FROM jobs")}
        now, removed = time.time(), 0
        for path in self.blobs.iterdir():
            with contextlib.suppress(FileNotFoundError):
                if path.name not in used and now - path.stat().st_mtime > older_than_s:
                    path.unlink()
                    removed += 1
        return removed

    def recover(self) -> int:
        """At start: jobs a stopped service left running count as a died worker; returns how many."""
        with self._lock:
            ids = [r["id"] for r in self._db.execute("SELECT id FROM jobs WHERE status = 'running'")]
            self._db.execute("UPDATE jobs SET artifacts = 'queued' WHERE artifacts = 'running'")
        for job_id in ids:
            self.worker_died(job_id, "the service stopped while it ran")
        return len(ids)

    def durations(self) -> tuple[list[int], int, float]:
        """The audit-duration histogram: counts at or under each of :data:`DURATION_BUCKETS` (cumulative),
        the number of timed audits and the sum of their seconds."""
        cases = ", ".join(f"SUM(seconds <= {b})" for b in DURATION_BUCKETS)
        with self._lock:
            row = self._db.execute(
                f"SELECT {cases}, COUNT(seconds), TOTAL(seconds) FROM jobs WHERE seconds IS NOT NULL"
            ).fetchone()
        values = list(row)
        return [int(v or 0) for v in values[:-2]], int(values[-2]), float(values[-1])

    def get(self, job_id: str) -> Job | None:
        with self._lock:
            row = self._db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else _job(row)

    def list(self, *, verdict=None, status=None, platform=None, log_sha256=None, since=None, until=None,
             limit: int = 50, offset: int = 0):  # fmt: skip
        """Jobs newest first, filtered by verdict, status, platform, log hash and creation time
        (``since`` <= created < ``until``, s since the epoch)."""
        where, args = [], []
        for column, value in (("verdict", verdict), ("status", status), ("platform", platform),
                              ("log_sha256", log_sha256)):  # fmt: skip
            if value is not None:
                where.append(f"{column} = ?")
                args.append(value)
        if since is not None:
            where.append("created >= ?")
            args.append(float(since))
        if until is not None:
            where.append("created < ?")
            args.append(float(until))
        sql = "SELECT * FROM jobs" + (" WHERE " + " AND ".join(where) if where else "")
        sql += " ORDER BY created DESC, id LIMIT ? OFFSET ?"
        with self._lock:
            rows = self._db.execute(sql, (*args, int(limit), int(offset))).fetchall()
        return [_job(r) for r in rows]

    def counts(self) -> dict[str, int]:
        """Jobs by status (every status present, zero or more)."""
        with self._lock:
            rows = self._db.execute("SELECT status, COUNT(*) AS n FROM jobs GROUP BY status").fetchall()
        return {**dict.fromkeys(STATUSES, 0), **{r["status"]: r["n"] for r in rows}}

    def delete(self, job_id: str, token: str | None, admin: bool = False) -> bool:
        """Delete a job given its delete token (or as an admin); False when refused or absent.

        The log's blob goes too when no other job (another configuration) still uses it.
        """
        with self._lock:
            row = self._db.execute(
                "SELECT delete_token_sha256, log_sha256 FROM jobs WHERE id = ?", (job_id,)
            ).fetchone()
            if row is None:
                return False
            ok = admin or (token is not None and secrets.compare_digest(row["delete_token_sha256"], _sha(token)))
            if not ok:
                return False
            self._db.execute("DELETE FROM jobs WHERE id = ?", (job_id,))
            used = self._db.execute("SELECT 1 FROM jobs WHERE log_sha256 = ? LIMIT 1", (row["log_sha256"],)).fetchone()
        if used is None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.blob_path(row["log_sha256"]))
        return True

    def _set(self, job_id: str, **fields) -> None:
        if fields.get("status") in (JobStatus.DONE, JobStatus.ERROR):
            fields["finished"] = time.time()
        cols = ", ".join(f"{k} = ?" for k in fields)
        with self._lock:
            self._db.execute(f"UPDATE jobs SET {cols} WHERE id = ?", (*fields.values(), job_id))


class LogWriter:
    """One upload on its way into ``blobs/``: hashed as it is written, under a temporary name.

    :meth:`commit` renames it to its SHA-256, so a partial upload never has a
    blob's name; :meth:`abort` (or a :meth:`write` over the cap, which raises
    :class:`UploadTooLarge`) removes it.
    """

    def __init__(self, folder: Path, max_bytes: int):
        self.folder, self.max_bytes, self.size = folder, max_bytes, 0
        self._hash = hashlib.sha256()
        fd, self._tmp = tempfile.mkstemp(dir=folder, prefix=".upload-", suffix=".part")
        self._out = os.fdopen(fd, "wb")

    def write(self, chunk: bytes) -> None:
        self.size += len(chunk)
        if self.size > self.max_bytes:
            self.abort()
            raise UploadTooLarge(f"the upload is over the cap of {self.max_bytes} bytes")
        self._hash.update(chunk)
        self._out.write(chunk)

    def commit(self) -> tuple[str, int]:
        """The stored upload's (sha256, size)."""
        self._out.close()
        digest = self._hash.hexdigest()
        os.replace(self._tmp, self.folder / digest)
        return digest, self.size

    def abort(self) -> None:
        self._out.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self._tmp)


def _sha(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def _job(row) -> Job:
    d = dict(row)
    d.pop("delete_token_sha256")
    d["config"] = JobConfig.from_dict(json.loads(d["config"]))
    d["summary"] = json.loads(d["summary"]) if d.get("summary") else None
    d["status"] = JobStatus(d["status"])
    d["artifacts"] = JobStatus(d["artifacts"]) if d.get("artifacts") else None
    return Job(**d)
