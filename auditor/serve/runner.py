"""The service's queue runner: jobs from the store to a pool of worker processes and back.

:class:`Runner` is a thread that claims queued jobs from the
:class:`~auditor.serve.store.JobStore` and hands each to a process of the
local pool (the same fork-server pool ``auditor batch`` uses, so the
pipeline is imported once), at most one job per worker at a time. When an
audit ends, the store gets its outcome; when a worker dies (killed, out of
memory), the pool is rebuilt and the job goes back to the queue once, then
becomes an error that says why (:meth:`JobStore.worker_died`).
"""

import functools
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from auditor.batch.execute import pool_context
from auditor.serve.store import JobStore
from auditor.serve.worker import run_audit


class Runner:
    """Run the store's queue on ``workers`` processes until :meth:`stop`.

    Parameters
    ----------
    store : JobStore
    workers : int
        Processes (and jobs at once).
    poll_s : float
        How long an idle runner waits for :meth:`wake` before it looks again.
    """

    def __init__(self, store: JobStore, workers: int = 2, poll_s: float = 0.5):
        self.store, self.workers, self.poll_s = store, max(int(workers), 1), poll_s
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._running: dict[str, Future] = {}
        self._pool = self._new_pool()
        self._thread = threading.Thread(target=self._loop, name="auditor-serve-runner", daemon=True)

    def results_dir(self, job_id: str) -> Path:
        """The result folder of a job (its reports), under the store's data folder."""
        return self.store.root / "results" / job_id

    def start(self) -> "Runner":
        self.store.recover()
        self._thread.start()
        return self

    def wake(self) -> None:
        """A job was queued: look now rather than at the next poll."""
        self._wake.set()

    def stop(self) -> None:
        """Stop claiming jobs and wait for those running to end."""
        self._stop.set()
        self._wake.set()
        self._thread.join()
        self._pool.shutdown(wait=True, cancel_futures=False)

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=pool_context())

    def _loop(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                free = self.workers - len(self._running)
            job = self.store.claim() if free > 0 else None
            if job is None:
                self._wake.wait(self.poll_s)
                self._wake.clear()
                continue
            config = {**job.config, "log_name": job.log_name, "log_sha256": job.log_sha256}
            log = str(self.store.blob_path(job.log_sha256))
            try:
                fut = self._pool.submit(run_audit, log, str(self.results_dir(job.id)), config)
            except BrokenProcessPool:  # a worker died earlier: rebuild, and run this job again
                self._pool = self._new_pool()
                fut = self._pool.submit(run_audit, log, str(self.results_dir(job.id)), config)
            with self._lock:
                self._running[job.id] = fut
            fut.add_done_callback(functools.partial(self._done, job.id))

    def _done(self, job_id: str, fut: Future) -> None:
        with self._lock:
            self._running.pop(job_id, None)
        try:
            out = fut.result()
        except BrokenProcessPool as e:
            self.store.worker_died(job_id, f"the worker process died ({e or 'killed'})")
        except Exception as e:  # the pool itself failed: the job says so, the runner goes on
            self.store.fail(job_id, f"internal error: {type(e).__name__}: {e}", 3)
        else:
            if "error" in out:
                self.store.fail(job_id, out["error"], out["exit_code"])
            else:
                self.store.finish(job_id, out["verdict"], out["exit_code"])
        self._wake.set()
