"""The service's queue runner: jobs from the store to the worker pool and back.

:class:`Runner` is a thread that claims queued jobs from the
:class:`~auditor.serve.store.JobStore` while the pool (:mod:`auditor.serve.pool`)
has a free slot, and records each outcome in the store: a finished audit,
an audit that could not be made (a refused log, a limit), or a worker that
died, whose job goes back to the queue once and then becomes an error that
says why (:meth:`JobStore.worker_died`). At :meth:`stop`, jobs still running
go back to the queue without counting the attempt.
"""

import sys
import threading
import traceback
from collections.abc import Callable
from pathlib import Path

from auditor.serve.job import Phase, Task
from auditor.serve.pool import Limits, new_pool
from auditor.serve.store import JobStore


class Runner:
    """Run the store's queue until :meth:`stop`.

    Parameters
    ----------
    store : JobStore
    workers : int
        Worker processes (and jobs at once) on this machine.
    scheduler : str, optional
        A Dask scheduler's address or scheduler file: run the audits there instead.
    limits : Limits, optional
        Per-job memory and time limits (default :class:`Limits`).
    poll_s : float
        The longest the runner sleeps between looks at the queue.
    """

    def __init__(
        self,
        store: JobStore,
        workers: int = 2,
        scheduler: str | None = None,
        limits: Limits | None = None,
        poll_s: float = 0.5,
    ):
        self.store, self.poll_s = store, poll_s
        self.pool = new_pool(workers, scheduler, limits)
        self._phase: dict[str, Phase] = {}  # the phase each running job is in (see auditor.serve.worker)
        #: Called with a job's id from the runner's thread each time the runner records its outcome.
        self.listeners: list[Callable[[str], None]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="auditor-serve-runner", daemon=True)

    def results_dir(self, job_id: str) -> Path:
        """The result folder of a job (its reports), under the store's data folder."""
        return self.store.root / "results" / job_id

    def start(self) -> "Runner":
        self.store.recover()
        self.store.sweep()
        self._thread.start()
        return self

    def wake(self) -> None:
        """A job was queued: look now rather than at the next poll."""
        self.pool.wake()

    def stop(self) -> None:
        """Stop the workers now; the jobs they ran go back to the queue for the next start."""
        self._stop.set()
        self.pool.wake()
        self._thread.join()
        for job_id in self.pool.stop():
            if self._phase.get(job_id) == Phase.ARTIFACTS:
                self.store.artifacts_done(job_id, "the service stopped while it drew them; ask again")
            else:
                self.store.requeue(job_id)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._step()
            except Exception:  # a bug here must not stop the service's queue: say it, go on
                traceback.print_exc(file=sys.stderr)
                self._stop.wait(self.poll_s)

    def _step(self) -> None:
        """Hand queued jobs to free workers, then record what the pool reports."""
        while self.pool.free() > 0:
            # drawings first: someone has the page open and waits; then the queue of verdicts
            phase, job = Phase.ARTIFACTS, self.store.claim_artifacts()
            if job is None:
                phase, job = Phase.VERDICT, self.store.claim()
            if job is None:
                break
            # the stored platform, cueing and perception TOMLs (by hash), as the paths the worker reads
            task = Task(job.config.located(self.store.config_path), job.log_name, job.log_sha256, phase)
            log = str(self.store.blob_path(job.log_sha256))
            self._phase[job.id] = phase
            self.pool.submit(job.id, log, str(self.results_dir(job.id)), task)
        for event in self.pool.wait(self.poll_s):
            if self._phase.pop(event.job_id, Phase.VERDICT) == Phase.ARTIFACTS:
                error = event.reason if event.outcome is None else event.outcome.get("error")
                self.store.artifacts_done(event.job_id, error)
            elif event.outcome is None:
                self.store.worker_died(event.job_id, event.reason)
            elif "error" in event.outcome:
                self.store.fail(event.job_id, event.outcome["error"], event.outcome["exit_code"], event.seconds)
            else:
                out = event.outcome
                self.store.finish(event.job_id, out["verdict"], out["exit_code"], event.seconds, out.get("summary"))
            for listener in self.listeners:
                listener(event.job_id)
