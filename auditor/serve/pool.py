"""Where the service's audits run: its own worker processes, or a Dask cluster.

Both pools have one interface, which the :class:`~auditor.serve.runner.Runner`
drives from one thread: :meth:`free` slots, :meth:`submit` a job to a free
slot, :meth:`wait` for what happened (a list of :class:`Event`), :meth:`wake`
a waiting runner from another thread, :meth:`stop`.

:class:`ProcessPool` keeps one process per slot, each forked from a fork
server that has imported the pipeline, and talks to each over its own pipe,
so it knows which process runs which job. That is what makes the limits
per job:

- **memory**: each worker's address space is capped (``RLIMIT_AS``) at what
  it holds at rest plus the limit, so an audit that wants more gets a
  ``MemoryError`` (or its process dies, if the allocation that fails is in
  compiled code) and its job an error that names the limit;
- **time**: a timer in the worker interrupts an audit at the limit; one
  stuck in compiled code past a grace period has its process killed;
- **a worker that dies** (``kill -9``, the kernel's OOM killer) is replaced,
  and only its own job is affected: it is retried once, then an error
  (:meth:`~auditor.serve.store.JobStore.worker_died`). A process pool of
  :mod:`concurrent.futures` fails every running job when one worker dies,
  which is why this pool is not one.

:class:`DaskPool` sends each job to a Dask distributed scheduler. Its workers
must see the service's data folder at the same path (a shared file system),
as ``auditor batch``'s Dask workers must see the logs. Dask's own worker
memory limit (the nanny) stands for the memory limit; a job over the time
limit is reported as such and released, though Dask cannot interrupt a task
that is already running.
"""

import contextlib
import os
import queue
import resource
import signal
import socket
import time
from dataclasses import dataclass
from multiprocessing.connection import wait as wait_any

from auditor.batch.execute import pool_context
from auditor.serve.job import Phase, Task

#: Seconds a worker is given past the time limit to stop by itself before it is killed.
GRACE_S = 10.0


@dataclass(frozen=True)
class Event:
    """What happened to a job: ``outcome`` is :func:`~auditor.serve.worker.run_audit`'s dict, or
    None when the worker died (``reason`` says how)."""

    job_id: str
    outcome: dict | None
    reason: str = ""
    seconds: float = 0.0


@dataclass(frozen=True)
class Limits:
    """Per-job limits: ``memory_mb`` of address space an audit may add to its worker's at rest (0:
    none), ``time_s`` of wall time for an audit (0: none)."""

    memory_mb: float = 4096.0
    time_s: float = 600.0


class _JobTimeLimit(BaseException):
    """Raised in a worker by its timer; a BaseException so that no ``except Exception`` in the
    pipeline swallows it."""


def _on_alarm(signum, frame):
    raise _JobTimeLimit()


def _worker_main(conn, limits: Limits) -> None:
    """A worker process: audits the jobs its pipe sends until the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the service stops its workers itself
    signal.signal(signal.SIGALRM, _on_alarm)
    import auditor.serve.warmup  # noqa: F401  (done in the fork server, unless it started without it)
    from auditor.core.memory import limit_arenas
    from auditor.serve.worker import run_audit

    limit_arenas(1)  # as MALLOC_ARENA_MAX=1, for a fork server started without it (see ProcessPool)
    if limits.memory_mb > 0:  # what an audit may add to the address space this worker has at rest
        cap = int(_vm_mb("VmSize") * (1 << 20) + limits.memory_mb * (1 << 20))
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        resource.setrlimit(resource.RLIMIT_AS, (cap if hard == resource.RLIM_INFINITY else min(cap, hard), hard))

    while True:
        try:
            job_id, log, out_dir, task = conn.recv()
        except (EOFError, OSError):
            return
        try:
            if limits.time_s > 0:
                signal.setitimer(signal.ITIMER_REAL, limits.time_s)
            outcome = run_audit(log, out_dir, task)
        except _JobTimeLimit:
            outcome = {"error": _over_time(limits), "exit_code": 2}
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        if outcome.get("error_type") == "MemoryError" and limits.memory_mb > 0:
            outcome["error"] = f"the audit went over the service's memory limit of {limits.memory_mb:g} MB a job"
        if "limit of" in outcome.get("error", "") or outcome.get("exit_code") == 3 or task.phase == Phase.ARTIFACTS:
            # Replaced after: an audit stopped at a limit or by a bug (it may leave threads or locks
            # behind), and a drawing, since every Rerun recording stream a process opens keeps its
            # threads to the end of the process (rerun issue 2116: about 25 MB of address space each).
            outcome["restart"] = True
        conn.send((job_id, outcome))


def _over_time(limits: Limits, pid: int | str = "self") -> str:
    """The time limit's message; it says so when the worker had also reached its memory limit, which
    can leave an audit's threads waiting on each other until the timer stops them."""
    text = f"the audit went over the service's time limit of {limits.time_s:g} s a job"
    cap = _address_cap_mb(pid)
    if limits.memory_mb > 0 and cap and _vm_mb("VmPeak", pid) >= cap - 0.1 * limits.memory_mb:
        text += f", after reaching its memory limit of {limits.memory_mb:g} MB (most likely out of memory)"
    return text


def _death(code: int | None, limits: Limits) -> str:
    """How a worker died, from its exit code (negative: the signal)."""
    if code is None or code >= 0:
        return f"exit code {code}"
    name = signal.Signals(-code).name if -code in signal.Signals._value2member_map_ else f"signal {-code}"
    if name == "SIGABRT" and limits.memory_mb > 0:  # compiled code (LLVM, C++) aborts when it cannot allocate
        return f"killed by {name}: most likely over the service's memory limit of {limits.memory_mb:g} MB a job"
    return f"killed by {name}"


def _address_cap_mb(pid: int | str = "self") -> float:
    """A process's address-space limit (``RLIMIT_AS``), MB, from /proc; 0 for none or no /proc."""
    try:
        with open(f"/proc/{pid}/limits") as fh:
            for line in fh:
                if line.startswith("Max address space"):
                    soft = line.split()[3]
                    return 0.0 if soft == "unlimited" else int(soft) / (1 << 20)
    except OSError:
        pass
    return 0.0


def _vm_mb(field: str, pid: int | str = "self") -> float:
    """A process's address space now (``VmSize``) or at its peak (``VmPeak``), MB; 0 where /proc has none."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


class _Slot:
    def __init__(self, ctx, limits: Limits):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, limits), daemon=True, name="auditor-worker")
        self.process.start()
        child.close()
        self.job_id: str | None = None
        self.started = 0.0


class ProcessPool:
    """``workers`` processes on this machine, each with the per-job :class:`Limits`."""

    def __init__(self, workers: int = 2, limits: Limits | None = None):
        self.limits = limits or Limits()
        # One malloc arena: glibc gives each thread that allocates an arena of 64 MB of address space,
        # which would make the memory limit (on address space) count threads rather than data.
        # Read by the fork server when it starts; it makes no measurable difference to speed.
        os.environ.setdefault("MALLOC_ARENA_MAX", "1")
        self._ctx = pool_context(extra_preload=["auditor.serve.warmup"])  # workers forked warm
        self._slots = [_Slot(self._ctx, self.limits) for _ in range(max(int(workers), 1))]
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)

    @property
    def size(self) -> int:
        return len(self._slots)

    def free(self) -> int:
        return sum(s.job_id is None for s in self._slots)

    def running(self) -> list[str]:
        return [s.job_id for s in self._slots if s.job_id is not None]

    def submit(self, job_id: str, log: str, out_dir: str, task: Task) -> None:
        slot = next(s for s in self._slots if s.job_id is None)
        slot.job_id, slot.started = job_id, time.monotonic()
        with contextlib.suppress(OSError):  # a dead worker: wait() finds its process gone and reports the job
            slot.conn.send((job_id, log, out_dir, task))

    def wake(self) -> None:
        with contextlib.suppress(OSError):  # a wake already pending (BlockingIOError), or the pool stopped
            self._wake_w.send(b"!")

    def wait(self, timeout: float) -> list[Event]:
        """Block until a job ends, a worker dies, a time limit passes, :meth:`wake` or ``timeout`` s."""
        busy = [s for s in self._slots if s.job_id is not None]
        if self.limits.time_s > 0 and busy:
            end = min(s.started for s in busy) + self.limits.time_s + GRACE_S
            timeout = max(min(timeout, end - time.monotonic()), 0.0)
        ready = set(wait_any([self._wake_r, *(s.conn for s in busy), *(s.process.sentinel for s in busy)], timeout))
        if self._wake_r in ready:
            with contextlib.suppress(OSError):  # drain the wakes (BlockingIOError once empty)
                while self._wake_r.recv(4096):
                    pass
        events = []
        for i, slot in enumerate(self._slots):
            if slot.job_id is not None:
                events += self._check(i, slot, ready)
        return events

    def _check(self, i: int, slot: "_Slot", ready: set) -> list[Event]:
        """What happened to the job of a busy slot: its answer, its worker's death, or its time limit."""
        seconds = time.monotonic() - slot.started
        job_id = slot.job_id or ""
        if slot.conn in ready:
            try:
                answered, outcome = slot.conn.recv()
            except (EOFError, OSError):
                pass  # it died as it answered: the sentinel below says so
            else:
                slot.job_id = None
                if outcome.pop("restart", False):
                    self._replace(i)
                return [Event(answered, outcome, seconds=seconds)]
        if not slot.process.is_alive() or slot.process.sentinel in ready:
            slot.process.join(1)
            code = slot.process.exitcode
            how = _death(code, self.limits)
            self._replace(i)
            return [Event(job_id, None, f"the worker process died ({how})", seconds)]
        if self.limits.time_s > 0 and seconds > self.limits.time_s + GRACE_S:
            error = _over_time(self.limits, slot.process.pid)  # read before the kill
            slot.process.kill()
            self._replace(i)
            return [Event(job_id, {"error": error, "exit_code": 2}, seconds=seconds)]
        return []

    def stop(self) -> list[str]:
        """Stop every worker now; returns the jobs they were running (for the store to queue again)."""
        left = self.running()
        for slot in self._slots:
            slot.conn.close()
        for slot in self._slots:
            slot.process.join(0.5)
            if slot.process.is_alive():
                slot.process.kill()
                slot.process.join(5)
        self._wake_r.close()
        self._wake_w.close()
        return left

    def _replace(self, i: int) -> None:
        old = self._slots[i]
        old.conn.close()
        old.process.join(5)
        self._slots[i] = _Slot(self._ctx, self.limits)


class DaskPool:
    """Jobs on a Dask distributed cluster (``scheduler``: an address or a scheduler file).

    Its slots are the cluster's threads when it connects; the time limit is
    reported, not enforced (see the module doc).
    """

    def __init__(self, scheduler: str, limits: Limits | None = None, connect_timeout: float = 10.0):
        from auditor.batch.execute import _client

        self.limits = limits or Limits()
        self._client = _client(scheduler, connect_timeout)
        threads = sum(w.get("nthreads", 1) for w in self._client.scheduler_info()["workers"].values())
        self.size = max(threads, 1)
        self._futures: dict[str, tuple[object, float]] = {}
        self._done: queue.Queue = queue.Queue()

    def free(self) -> int:
        return self.size - len(self._futures)

    def running(self) -> list[str]:
        return list(self._futures)

    def submit(self, job_id: str, log: str, out_dir: str, task: Task) -> None:
        from auditor.serve.worker import run_audit

        fut = self._client.submit(run_audit, log, out_dir, task, pure=False, key=f"audit-{job_id}")
        self._futures[job_id] = (fut, time.monotonic())
        fut.add_done_callback(lambda f, j=job_id: self._done.put(j))

    def wake(self) -> None:
        self._done.put(None)

    def wait(self, timeout: float) -> list[Event]:
        ids = []
        try:
            ids.append(self._done.get(timeout=timeout))
            while True:
                ids.append(self._done.get_nowait())
        except queue.Empty:
            pass
        events = []
        for job_id in ids:
            if job_id not in self._futures:
                continue
            fut, t0 = self._futures.pop(job_id)
            seconds = time.monotonic() - t0
            try:
                events.append(Event(job_id, fut.result(), seconds=seconds))  # type: ignore[attr-defined]
            except Exception as e:  # KilledWorker, a lost connection: the worker died
                events.append(Event(job_id, None, f"the Dask worker was lost ({type(e).__name__}: {e})", seconds))
        if self.limits.time_s > 0:
            now = time.monotonic()
            for job_id, (fut, t0) in list(self._futures.items()):
                if now - t0 > self.limits.time_s + GRACE_S:
                    del self._futures[job_id]
                    fut.release()  # type: ignore[attr-defined]
                    error = f"the audit went over the service's time limit of {self.limits.time_s:g} s a job"
                    events.append(Event(job_id, {"error": error, "exit_code": 2}, seconds=now - t0))
        return events

    def stop(self) -> list[str]:
        left = self.running()
        for fut, _ in self._futures.values():
            fut.cancel()  # type: ignore[attr-defined]
        self._client.close()
        return left


def new_pool(workers: int = 2, scheduler: str | None = None, limits: Limits | None = None):
    """A :class:`DaskPool` when ``scheduler`` is given, else a :class:`ProcessPool` of ``workers``."""
    if scheduler:
        return DaskPool(scheduler, limits)
    return ProcessPool(workers, limits)
