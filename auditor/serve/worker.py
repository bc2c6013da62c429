"""One audit of the service, as a worker process runs it: ``check``, then its reports on disk.

:func:`run_audit` is what the service's pool calls, in one of two phases:

- **verdict**: audit the stored log as ``auditor check`` would, with the
  job's configuration, and write the JSON, Markdown and JUnit reports into
  the job's result folder: what a CI job waits for;
- **artifacts**, when someone first asks for the HTML report or the
  recording: audit the log again, check that the audit is the verdict's to
  the last digit (its JSON report equal to the stored one; the pipeline is
  deterministic), and draw the HTML report and the Rerun recording. The
  plots of the HTML report take several times as long as the audit itself,
  and most uploads (CI jobs) never open them.

It never raises for a log: a log or option ``check`` refuses is an error
with its one-line message (exit 2), a bug an internal error (exit 3).
"""

from pathlib import Path

from auditor.serve.job import Phase, Task

#: The report files of a finished job, in its result folder (the verdict phase's).
REPORTS = {"json": "report.json", "markdown": "report.md", "junit": "junit.xml"}

#: The files the artifacts phase draws: the HTML report and the recording (``check --html --rrd``).
HTML, RECORDING = "report.html", "recording.rrd"


def run_audit(log_path: str, out_dir: str, task: Task) -> dict:
    """Audit ``log_path`` as ``task`` says and write the reports into ``out_dir``.

    Parameters
    ----------
    log_path : str
        The stored log (a blob).
    out_dir : str
        The job's result folder (created).
    task : Task
        The job's configuration (its stored TOMLs located), what the reports
        call the log, its SHA-256 and the phase.

    Returns
    -------
    dict
        ``{"verdict": "pass"|"fail", "exit_code": 0|1}``, or ``{"error":
        line, "exit_code": 2|3, "error_type": the exception's class}``, the
        line and code :func:`auditor.failures.classify` gives (``check``'s).
    """
    import dataclasses
    import json

    import reports
    from auditor.core.recorder import Recorder
    from auditor.failures import classify
    from auditor.platform import load_platform
    from auditor.run import LastStage, RunConfig, run_check
    from perception import load_perception

    # the reports and errors name the log as the client did; only server-chosen names touch the disk
    config = task.config
    name = task.log_name or Path(log_path).name
    out, path = Path(out_dir), Path(log_path)
    stages = LastStage()
    try:
        out.mkdir(parents=True, exist_ok=True)
        path = _with_extension(path, name, out)
        platform = load_platform(config.platform.source)
        if config.platform.source is not None:  # its name on the service, not its blob's path
            platform = dataclasses.replace(platform, source=config.platform.label)
        perception = load_perception(config.perception.source)
        if config.perception.sha256 is not None and perception.name == config.perception.source:
            # an uploaded file without a name of its own: named by its label, never by the blob's path
            perception = dataclasses.replace(perception, name=config.perception.label)
        artifacts = task.phase == Phase.ARTIFACTS
        run = RunConfig(
            platform,
            config.cueing.source,
            perception,
            scale=config.scale,
            model=config.model,
            suggest=config.suggest,
            with_optimal=config.with_optimal and not artifacts,  # the plots and recording do not show it
            series=artifacts,  # only the plots and the recording read the per-sample series
        )
        outcome = run_check(path, run, recorder=Recorder(stages), name=name, sha256=task.log_sha256)
        outcome.rewarn()  # to the service's own stderr, as any warning of a worker
        result = outcome.result
        if not artifacts:
            reports.write_reports(result, **{k: out / file for k, file in REPORTS.items()})
            summary = headline(json.loads((out / REPORTS["json"]).read_text()))
        elif json.loads(reports.to_json(result)) != json.loads((out / REPORTS["json"]).read_text()):
            return {"error": "internal error: the audit run again to draw its report differs from its verdict's",
                    "exit_code": 3}  # fmt: skip
        else:
            reports.write_reports(result, html=out / HTML)
            from reports.recording import write_recording

            write_recording(result, out / RECORDING, activate=True)  # opened in the web viewer (see its doc)
    except Exception as e:  # a log or option check refuses (2), or a bug (3): the job says so, the service goes on
        status, line = classify(e, name=name, stage=stages.stage)
        # the link's and the blob's paths, then names (a reader's message names the file it opened)
        for server_name in dict.fromkeys((str(path), str(log_path), path.name, Path(log_path).name)):
            line = line.replace(server_name, name)
        return {"error": line, "exit_code": int(status), "error_type": type(e).__name__}
    done = {"verdict": result.verdict.value, "exit_code": 0 if result.passed else 1}
    return done if artifacts else {**done, "summary": summary}


def headline(report: dict) -> dict:
    """What the audit list shows of a report: the violations, the binding limit (the one used the
    most, as a fraction of itself: over 1 it is exceeded), the suggested scale, and the fidelity at
    the scale audited (``total_thr``, ``cues_felt_pct`` and the worst channel, as ``batch``'s columns;
    None where the report has no fidelity)."""
    from reports.fidelity import worst_channel

    limits = report.get("limits") or {}
    worst = max(limits, key=lambda k: limits[k].get("utilisation") or 0.0, default=None)
    fid = report.get("fidelity") or {}
    return {
        "violations": len(report.get("violations") or []),
        "binding": worst,
        "utilisation": None if worst is None else limits[worst].get("utilisation"),
        "suggested_scale": (report.get("suggested_scale") or {}).get("overall"),
        "total_thr": fid.get("total_thr"),
        "cues_felt_pct": fid.get("cues_felt_pct"),
        "worst_channel": worst_channel(fid) or None,
    }


#: The name of the link to the blob that gives a reader the client's extension (in the result folder).
_LINK = "log"


def _with_extension(blob: Path, name: str, out: Path) -> Path:
    """The blob, under a link that ends as the client's name did when that is a log extension.

    Readers recognise most formats by their bytes and fall back on the extension
    (a file with no magic bytes is taken for a tlog unless it ends in ``.bin``...);
    the blob's own name is its hash. The link's name is the service's choice: only
    the extension comes from the client, and only one of the known ones.
    """
    from auditor.logs.sniff import EXTENSIONS

    ext = Path(name).suffix.lower()
    if ext not in EXTENSIONS:
        return blob
    link = out / f"{_LINK}{ext}"
    if not link.is_symlink():
        link.symlink_to(blob)
    return link
