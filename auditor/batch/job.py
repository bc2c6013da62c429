"""One audit of the batch, as a function that never raises.

:func:`run_job` is what the executors ship to worker processes and Dask
workers: a plain top-level function of a picklable :class:`~auditor.batch.plan.Job`
returning a plain dict, one row of the results table.
"""

import builtins
import json
import math
import time

from auditor.audit.result import LIMIT_NAMES
from auditor.core.recorder import Recorder
from auditor.failures import classify
from auditor.run import LastStage, RunConfig, run_check
from auditor.status import ExitStatus
from auditor.version import __version__
from reports.fidelity import worst_channel

#: ``error_type`` of a row whose worker died.
WORKER_ERROR = "WorkerError"

#: ``error_type`` of a row whose audit raised an unexpected exception: a bug
#: in auditor, not a property of the flight. A batch with such a row exits 3,
#: never 1 (:func:`~auditor.batch.runner.batch_status`); the message names the
#: exception's class.
INTERNAL_ERROR = "InternalError"

#: ``error_type`` of rows a re-run audits again, as their cause may be
#: passing: a lost worker, or an OS error reading the log (permissions, a
#: network file system). Any other error is a property of the log's bytes
#: and the configuration, and is kept like a verdict.
RETRIED = frozenset(
    {WORKER_ERROR} | {name for name, c in vars(builtins).items() if isinstance(c, type) and issubclass(c, OSError)}
)


def scenario_columns(log, config) -> dict:
    """The columns that name the scenario (log file and configuration).

    Parameters
    ----------
    log : LogFile
    config : Config
    """
    return {
        "log": log.path,
        "log_sha256": log.sha256,
        "log_bytes": log.size if log.sha256 else None,
        "log_mtime_ns": log.mtime_ns if log.sha256 else None,
        "platform": config.platform_label,
        "platform_name": config.platform.name,
        "cueing": config.cueing_label,
        "cueing_name": config.cueing.name,
        "perception": config.perception_label,
        "perception_name": config.perception.name if config.perception is not None else "",
        "model": config.model,
        "scale": config.scale,
        "suggest": config.suggest,
        "with_optimal": config.with_optimal,
        "config_hash": config.hash,
    }


def error_row(error_type: str, message: str, audit_s: float = math.nan) -> dict:
    """The outcome columns of a scenario that could not be audited."""
    return {
        "verdict": "error",
        "error_type": error_type,
        "error": message,
        "warnings": "[]",
        "n_warnings": 0,
        "audit_s": audit_s,
        "auditor_version": __version__,
    }


def outcome_columns(report: dict) -> dict:
    """The outcome columns of a finished audit, from its JSON report.

    Parameters
    ----------
    report : dict
        ``AuditResult.to_dict()`` (schema ``auditor.report/1``).

    Returns
    -------
    dict
        Verdict, per-limit utilisation/leg/time, the binding limit, the
        suggested scales, violation and warning counts, and the fidelity
        (:func:`fidelity_columns`).
    """
    limits = report["limits"]
    row = {"verdict": report["verdict"]}
    util = {}
    for name in LIMIT_NAMES:
        s = limits.get(name)
        if s is None:
            continue
        u = math.inf if s["utilisation"] is None else float(s["utilisation"])
        util[name] = u
        row[f"{name}_utilisation"] = u
        row[f"{name}_leg"] = s["leg"]
        row[f"{name}_t"] = s["t"]
    binding = max(util, key=lambda k: util[k]) if util else ""
    violated = {v["limit"] for v in report["violations"]}
    scale = report["suggested_scale"]
    row.update(
        binding_limit=binding,
        worst_utilisation=util.get(binding, math.nan),
        violated_limits=",".join(k for k in LIMIT_NAMES if k in violated),
        n_violations=len(report["violations"]),
        suggested_scale=_opt(scale["overall"]),
        suggested_translational=_opt(scale["translational"]),
        suggested_rotational=_opt(scale["rotational"]),
        samples=report["samples"],
        flight_s=report["duration_s"],
        n_warnings=len(report["warnings"]),
        warnings=json.dumps(list(report["warnings"])),
        error_type="",
        error="",
        auditor_version=report.get("auditor_version", ""),
    )
    row.update(fidelity_columns(report.get("fidelity")))
    return row


def fidelity_columns(fidelity: dict | None) -> dict:
    """The fidelity columns of a row, from a report's ``fidelity`` (None: NaN and "").

    ``total_thr`` and ``cues_felt_pct`` (%) at the audited scale, the
    worst channel (:func:`reports.fidelity.worst_channel`) and its ``rms_error_thr``, and
    ``total_thr`` and ``cues_felt_pct`` at the suggested scale (NaN when
    there is none), and the optimal cueing's ``total_thr`` (``fidelity.optimal``,
    NaN without ``--with-optimal``).
    """
    fid = fidelity or {}
    at = fid.get("at_suggested") or {}
    worst = worst_channel(fid)
    return {
        "total_thr": _opt(fid.get("total_thr")),
        "cues_felt_pct": _opt(fid.get("cues_felt_pct")),
        "worst_channel": worst,
        "worst_channel_thr": _opt(fid["channels"][worst]["rms_error_thr"]) if worst else math.nan,
        "suggested_total_thr": _opt(at.get("total_thr")),
        "suggested_cues_felt_pct": _opt(at.get("cues_felt_pct")),
        "optimal_total_thr": _opt((fid.get("optimal") or {}).get("total_thr")),
    }


def _opt(x) -> float:
    return math.nan if x is None else float(x)


def run_job(job) -> dict:
    """Audit one job and return its row; never raises.

    Parameters
    ----------
    job : Job
        The log path and hash, and the resolved configuration.

    Returns
    -------
    row : dict
        The outcome columns of :data:`auditor.batch.table.COLUMNS`
        (``verdict`` "pass", "fail" or "error") plus ``log``, ``log_sha256``
        and ``config_hash`` of the job. A log that cannot be audited gives
        ``error_type`` (the exception's class) and ``error``, the line
        :func:`auditor.failures.classify` gives it (``check``'s, without
        its ``auditor: error:``); so does an unexpected exception, which is
        a bug in auditor: its ``error_type`` is :data:`INTERNAL_ERROR` and its
        message names the exception. A log whose bytes changed since the
        batch was planned is an error too (``LogChanged``), since the row's
        key would not describe what was audited.
    """
    t0 = time.perf_counter()
    key = {"log": job.log, "log_sha256": job.log_sha256, "config_hash": job.config.hash}
    stages = LastStage()
    try:
        c = job.config
        config = RunConfig(c.platform, c.cueing, c.perception, scale=c.scale, model=c.model, suggest=c.suggest,
                           series=False, with_optimal=c.with_optimal)  # a row reads no per-sample series  # fmt: skip
        outcome = run_check(job.log, config, recorder=Recorder(stages), sha256=job.log_sha256)
        report = outcome.result.to_dict()
        # Python warnings (numpy's RuntimeWarning) join the row's warnings, as `check` prints
        # them; a worker process never writes them to stderr
        report["warnings"] = list(report["warnings"]) + outcome.warning_lines()
        row = outcome_columns(report)
    except Exception as e:  # a bad log is its row; a bug too (exit 3), and the batch goes on
        status, line = classify(e, name=job.log, stage=stages.stage)
        row = error_row(INTERNAL_ERROR if status == ExitStatus.INTERNAL else type(e).__name__, line)
    row["audit_s"] = time.perf_counter() - t0
    return {**key, **row}
