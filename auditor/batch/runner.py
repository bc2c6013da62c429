"""A whole batch: plan, skip what is done, audit the rest, keep the table.

Resumption: an audit is keyed by ``(log_sha256, config_hash)``. A row of an
earlier table with the same key is reused as it is (its outcome columns;
the scenario columns are this batch's), unless ``force``. Rows whose
worker was lost, or whose log could not be read (an OS error), are audited
again (:data:`~auditor.batch.job.RETRIED`). The table written always describes
exactly this batch: one row per log x platform x cueing; rows of the
earlier table for logs or configurations not in this batch are dropped
(and counted in :attr:`BatchRun.dropped`).

Checkpoints: the table is rewritten atomically every ``checkpoint_s``
seconds while audits finish, and once more at the end or on an
interruption (Ctrl-C), so an interrupted batch keeps what it finished.
"""

import time
from dataclasses import dataclass, field

from auditor.batch.execute import execute
from auditor.batch.job import INTERNAL_ERROR, RETRIED, error_row, scenario_columns
from auditor.batch.plan import Job, find_logs, hash_log, load_configs
from auditor.batch.table import COLUMNS, frame, read_table, table_format, write_table
from auditor.core.recorder import Recorder
from auditor.status import ExitStatus

#: The columns that name a scenario; the others are the audit's outcome.
SCENARIO_COLUMNS = (
    "log",
    "log_sha256",
    "log_bytes",
    "log_mtime_ns",
    "platform",
    "platform_name",
    "cueing",
    "cueing_name",
    "perception",
    "perception_name",
    "model",
    "scale",
    "suggest",
    "with_optimal",
    "config_hash",
)
OUTCOME_COLUMNS = tuple(k for k in COLUMNS if k not in SCENARIO_COLUMNS)


@dataclass
class BatchRun:
    """What a batch did.

    Attributes
    ----------
    table : pandas.DataFrame
        The results table (:data:`~auditor.batch.table.COLUMNS`).
    audited : int
        Audits run by this batch.
    reused : int
        Rows whose outcome came from the earlier table.
    dropped : int
        Rows of the earlier table for scenarios not in this batch.
    n_logs, n_configs : int
        Log files found, and platform x cueing configurations they were
        audited with.
    counts : dict of str to int
        This batch's audits by verdict: ``"pass"``, ``"fail"``, ``"error"``.
    """

    table: object
    audited: int = 0
    reused: int = 0
    dropped: int = 0
    n_logs: int = 0
    n_configs: int = 0
    counts: dict = field(default_factory=dict)

    @property
    def status(self) -> ExitStatus:
        """0 every row passes; 3 a row hit a bug; 2 no row could be audited; else 1."""
        return batch_status(self.table)


def batch_status(table) -> ExitStatus:
    """The exit status of a results table.

    INTERNAL when some row hit a bug in auditor (``error_type``
    :data:`~auditor.batch.job.INTERNAL_ERROR`), whatever the other rows say:
    a crash must not read as a failed flight, nor hide among failed ones.
    Else PASS when every row passes; ERROR when every row is an error
    (nothing could be audited, as ``auditor check`` exits 2 on a bad log);
    FAIL otherwise: some row fails, or some log could not be audited, so
    the library is not fully vetted.

    Parameters
    ----------
    table : pandas.DataFrame
        A results table (:data:`~auditor.batch.table.COLUMNS`).

    Returns
    -------
    ExitStatus
        What ``auditor batch`` exits with for it.
    """
    if len(table) and (table["error_type"] == INTERNAL_ERROR).any():
        return ExitStatus.INTERNAL
    v = table["verdict"]
    if len(v) and (v == "pass").all():
        return ExitStatus.PASS
    if not len(v) or (v == "error").all():
        return ExitStatus.ERROR
    return ExitStatus.FAIL


def run_batch(
    logs,
    platforms=None,
    cueings=None,
    *,
    out=None,
    model: str = "paper",
    scale: float = 1.0,
    suggest: bool = True,
    perception=None,
    with_optimal: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    recorder: Recorder | None = None,
    exclude=(),
    checkpoint_s: float = 5.0,
    connect_timeout: float = 10.0,
) -> BatchRun:
    """Audit every log x platform x cueing: the ``auditor batch`` command.

    Parameters
    ----------
    logs : sequence of str or Path
        Log files and directories (searched recursively, see
        :func:`~auditor.batch.plan.find_logs`).
    platforms : sequence of str, Path or None, optional
        Platform files; default the embedded Table 1 platform only.
    cueings : sequence of str, Path or None, optional
        Cueing files or preset names; default the built-in tuning only.
    out : str or Path, optional
        The results table (.parquet or .csv). Read first for resumption,
        then rewritten; None keeps the table in memory only.
    model : {"paper", "exact"}
        The dynamic model of every audit (:func:`auditor.audit.audit`).
    scale : float
        The scale factor every audit applies to the cue (1: full scale).
    suggest : bool
        Whether every audit searches for the largest scale that passes.
    perception : str or Path, optional
        The perception set (a shipped set's name or a TOML file) every
        audit's fidelity is scored with; default the default set.
    with_optimal : bool
        Whether every audit also solves the optimal cueing's reference (its
        ``optimal_total_thr`` column; ``check --with-optimal``).
    workers : int, optional
        Local worker processes (default: one per core; 1: in this process).
    scheduler : str, optional
        Dask distributed scheduler address or scheduler file.
    force : bool
        Audit everything again, ignoring the earlier table.
    recorder : Recorder, optional
        Told :meth:`~auditor.core.recorder.Recorder.step` ``(done, total,
        counts)`` before the first audit and after each, ``counts`` being
        the pass/fail/error tally of this batch's audits.
    exclude : sequence of paths
        Files never taken as logs (``out`` always is).
    checkpoint_s : float
        Seconds between checkpoint writes of ``out``.
    connect_timeout : float
        Seconds to wait for the Dask scheduler.

    Returns
    -------
    BatchRun
        The results table (this batch's rows and the reused ones) and the
        counts of what was audited, reused and dropped.

    Raises
    ------
    ConfigError
        Before any audit, and before ``out`` is touched: a bad platform,
        cueing or perception file, option, path, no logs, an ``out`` that is not a
        results table, no Dask, an unreachable scheduler.
    """
    if out is not None:
        table_format(out)
    configs = load_configs(
        platforms, cueings, model=model, scale=scale, suggest=suggest, perception=perception, with_optimal=with_optimal
    )
    paths = find_logs(logs, exclude=[p for p in (out, *exclude) if p is not None])
    old = None if out is None else read_table(out)
    known, done = _earlier(old, force)
    files = [hash_log(p, None if force else known) for p in paths]
    plan = _plan(files, configs, done)
    reused = sum(key in done for key, _ in plan.scenarios)
    dropped = 0 if old is None else _dropped(old, plan)

    rec = recorder if recorder is not None else Recorder()
    counts = {"pass": 0, "fail": 0, "error": 0}
    total, n = len(plan.jobs), 0
    rec.step(0, total, counts)
    rows = execute(list(plan.jobs.values()), workers=workers, scheduler=scheduler, connect_timeout=connect_timeout)
    last = time.monotonic()
    try:
        for row in rows:
            key = (row.pop("log_sha256"), row.pop("config_hash"))
            row.pop("log")
            done[key] = {k: row.get(k) for k in OUTCOME_COLUMNS}
            n += 1
            counts[row["verdict"]] += 1
            rec.step(n, total, counts)
            if out is not None and time.monotonic() - last > checkpoint_s:
                write_table(plan.table(done), out)
                last = time.monotonic()
    finally:
        result = plan.table(done)
        if out is not None:
            write_table(result, out)
    return BatchRun(
        result, audited=n, reused=reused, dropped=dropped, n_logs=len(files), n_configs=len(configs), counts=counts
    )


#: A scenario's key: (log_sha256, config_hash).
Key = tuple[str, str]


def _earlier(old, force: bool) -> tuple[dict[tuple[str, int, int], str], dict[Key, dict]]:
    """From an earlier table: the hash of each (log, bytes, mtime) seen, and the
    outcomes to reuse by key (none with ``force``; never a retried error)."""
    known: dict[tuple[str, int, int], str] = {}
    done: dict[Key, dict] = {}
    if old is None:
        return known, done
    ok = old["log_sha256"] != ""
    for r in old[ok & old["log_bytes"].notna()].itertuples(index=False):
        known[(r.log, int(r.log_bytes), int(r.log_mtime_ns))] = r.log_sha256
    if not force:
        keep = old[ok & ~old["error_type"].isin(RETRIED)]
        for rec in keep[["log_sha256", "config_hash", *OUTCOME_COLUMNS]].to_dict("records"):
            done.setdefault((rec.pop("log_sha256"), rec.pop("config_hash")), rec)
    return known, done


@dataclass
class _Plan:
    """This batch's rows: those fixed before any audit (unreadable logs), the
    scenarios by key, and the jobs to run (one per key not done)."""

    fixed: list[dict] = field(default_factory=list)
    scenarios: list[tuple[Key, dict]] = field(default_factory=list)
    jobs: dict[Key, Job] = field(default_factory=dict)

    def table(self, done: dict[Key, dict]):
        """The results table of every row with an outcome so far."""
        rows = self.fixed + [{**base, **done[key]} for key, base in self.scenarios if key in done]
        return frame(rows)


def _plan(files, configs, done: dict[Key, dict]) -> _Plan:
    plan = _Plan()
    for f in files:
        for c in configs:
            base = scenario_columns(f, c)
            if f.error:
                plan.fixed.append({**base, **error_row(f.error_type, f.error)})
                continue
            key = (f.sha256, c.hash)
            plan.scenarios.append((key, base))
            if key not in done and key not in plan.jobs:
                plan.jobs[key] = Job(f.path, f.sha256, c)
    return plan


def _dropped(old, plan: _Plan) -> int:
    """Rows of the earlier table for scenarios not in this batch."""
    mine = {(b["log"], b["platform"], b["cueing"]) for _, b in plan.scenarios}
    mine |= {(r["log"], r["platform"], r["cueing"]) for r in plan.fixed}
    theirs = zip(old["log"], old["platform"], old["cueing"], strict=True)
    return sum(s not in mine for s in theirs)
