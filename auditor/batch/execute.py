"""Where the audits run: in this process, a process pool, or a Dask cluster.

Each executor takes the list of jobs and yields one row per job as it
finishes (completion order, not job order). None of them raises for a
job: :func:`~auditor.batch.job.run_job` turns a bad log into an error row,
and a worker that dies (a crash, out of memory, a lost Dask worker)
becomes an error row with ``error_type`` :data:`~auditor.batch.job.WORKER_ERROR`.
"""

import multiprocessing as mp
import os
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from auditor.batch.job import WORKER_ERROR, error_row, run_job
from auditor.core.errors import ConfigError


def default_workers() -> int:
    """Cores this process may use (the CPU affinity where the OS has one).

    Returns
    -------
    int
        At least 1.
    """
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def execute(
    jobs, *, workers: int | None = None, scheduler: str | None = None, connect_timeout: float = 10.0
) -> Iterator[dict]:
    """Run every job; an iterator of rows, each as its job finishes.

    Options are checked and the scheduler is connected to before this
    returns, so a bad option or an unreachable cluster raises here, before
    any job runs; the jobs run as the iterator is consumed.

    Parameters
    ----------
    jobs : sequence of Job
        The audits to run, each a log against a configuration.
    workers : int, optional
        Local processes (default :func:`default_workers`); 1 runs the jobs
        one after another in this process. Not used with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``), or
        the path of a scheduler file (``.json``): run the jobs there.
    connect_timeout : float
        Seconds to wait for the scheduler.

    Returns
    -------
    rows : iterator of dict
        :func:`run_job`'s row, plus ``log``, ``log_sha256`` and
        ``config_hash`` of the job.

    Raises
    ------
    ConfigError
        ``workers`` below 1, dask.distributed not installed, or the
        scheduler cannot be reached.
    """
    jobs = list(jobs)
    if scheduler is not None:
        if not jobs:
            return iter(())
        return _dask(jobs, _client(scheduler, connect_timeout))
    n = default_workers() if workers is None else int(workers)
    if n < 1:
        raise ConfigError(f"--workers must be at least 1, got {n}")
    if n == 1 or len(jobs) <= 1:
        return map(run_job, jobs)
    return _processes(jobs, min(n, len(jobs)))


def _lost(job, e) -> dict:
    key = {"log": job.log, "log_sha256": job.log_sha256, "config_hash": job.config.hash}
    return {**key, **error_row(WORKER_ERROR, f"the worker auditing {job.log} was lost ({type(e).__name__}: {e})")}


#: Modules the fork server imports once, so that each worker starts with them.
PRELOAD = ["auditor.batch.job", "auditor.audit.pipeline", "auditor.logs", "cueing"]


def pool_context(extra_preload=()):
    """forkserver with the pipeline (and ``extra_preload``) preloaded where there is one, else spawn.

    Not fork: forking a process that holds threads (a Dask client, a test
    runner's) can deadlock the child, and Python 3.14 stops defaulting to
    it. The fork server imports the pipeline once and forks each worker
    from that, which also makes a pool start faster than plain fork,
    where every worker imports it again (about 1 s against 3 s for two
    workers, measured on two cores). The fork server is one per process:
    the preload list that counts is the one set when it first starts.
    """
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload([*PRELOAD, *extra_preload])
        return ctx
    return mp.get_context("spawn")


def _processes(jobs, n: int) -> Iterator[dict]:
    pool = ProcessPoolExecutor(max_workers=n, mp_context=pool_context())
    try:
        futures = {pool.submit(run_job, job): job for job in jobs}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as e:  # BrokenProcessPool: a worker died
                yield _lost(futures[fut], e)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _client(scheduler: str, timeout: float):
    try:  # optional (the batch extra), and about 1 s to import: only for --scheduler
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install 'auditor[batch]'") from None
    try:
        if scheduler.endswith(".json") and os.path.isfile(scheduler):
            return Client(scheduler_file=scheduler, timeout=f"{timeout}s")
        return Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError) as e:
        raise ConfigError(f"--scheduler {scheduler}: cannot connect ({e})") from None


def _dask(jobs, client) -> Iterator[dict]:
    from distributed import as_completed as completed  # see _client

    try:
        futures = client.map(run_job, jobs, pure=False)
        owner = {f.key: job for f, job in zip(futures, jobs, strict=True)}
        for fut in completed(futures):
            try:
                yield fut.result()
            except Exception as e:  # KilledWorker, a lost connection
                yield _lost(owner[fut.key], e)
            fut.release()
    finally:
        client.close()
