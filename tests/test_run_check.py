"""One audit entry (:func:`auditor.run.run_check`) and one classification (:func:`auditor.failures.classify`).

- ``classify`` gives every exception family its documented status and line
  (docs/design.md, "One line per error"), written out here by hand;
- the command line, a batch job and a service job report the same failure
  with that same status and line: each is driven in-process on one log
  whose reading raises the exception (``cli.main(argv)``,
  ``batch.run_job``, ``serve.worker.run_audit``);
- ``run_check`` on a path and on a flight series gives ``auditor.check``'s
  report, and both equal the stages called by hand (read_flight, then
  audit, the SHA-256 from hashlib over the file's bytes);
- replay reads its log once, whatever audits it runs.
"""

import dataclasses
import hashlib
import json
import subprocess
import sys
import warnings
from pathlib import Path

import _hostile as H
import pytest

import auditor
import auditor.logs.flight
import auditor.run
from auditor.batch import run_job
from auditor.batch.plan import Job, load_configs
from auditor.cli import main
from auditor.core.errors import ConfigError, FilterDesignError, LogFormatError, OutputError, ShapeError
from auditor.failures import classify
from auditor.run import LogChanged, RunConfig, run_check
from auditor.serve.job import JobConfig, Task
from auditor.serve.worker import run_audit
from auditor.status import ExitStatus

ROOT = Path(__file__).resolve().parents[1]
STAGE = "reading the log"  # where every driven failure happens: the reader raises it


@pytest.fixture(scope="module")
def csv_log(tmp_path_factory):
    """The sample's first 4 s as an export CSV: quick to audit."""
    return H.csv_corpus(4.0).write(tmp_path_factory.mktemp("runcheck") / "flight.csv")


@pytest.fixture(scope="module")
def tlog(tmp_path_factory):
    return H.tlog_corpus(4.0).write(tmp_path_factory.mktemp("runcheck") / "short.tlog")


# (id, a fresh exception naming ``log``, the status, the line classify gives, by hand)
def _cases(log: str):
    big = "Unable to allocate 894. GiB for an array with shape (120000000000,)"
    return [
        ("LogFormatError", lambda: LogFormatError(f"{log}: no valid MAVLink frame\nsecond line"), 2,
         f"{log}: no valid MAVLink frame"),
        ("ConfigError", lambda: ConfigError("p.toml: `payload.mass` = 1e+20 is beyond any sane value"), 2,
         "p.toml: `payload.mass` = 1e+20 is beyond any sane value"),
        ("FilterDesignError", lambda: FilterDesignError("second-order high-pass 0.16 Hz at 1e+09 Hz"), 2,
         "second-order high-pass 0.16 Hz at 1e+09 Hz"),
        ("ShapeError", lambda: ShapeError("rpy: shape (3,), expected (n, 3)"), 2, "rpy: shape (3,), expected (n, 3)"),
        ("OutputError", lambda: OutputError("--json /x/r.json: folder /x does not exist"), 2,
         "--json /x/r.json: folder /x does not exist"),
        ("LogChanged", lambda: LogChanged(f"{log}: the file changed"), 2, f"{log}: the file changed"),
        ("FileNotFoundError", lambda: FileNotFoundError(2, "No such file or directory", log), 2,
         f"{log}: no such file"),
        ("IsADirectoryError", lambda: IsADirectoryError(21, "Is a directory", log), 2,
         f"{log}: is a directory, not a file"),
        ("PermissionError", lambda: PermissionError(13, "Permission denied", log), 2, f"{log}: permission denied"),
        ("OSError-EIO", lambda: OSError(5, "Input/output error", log), 2, f"{log}: Input/output error"),
        ("OSError-nofile", lambda: OSError(5, "Input/output error"), 2, "Input/output error"),
        ("UnicodeDecodeError", lambda: b"\xff\xfe".decode("utf-8"), 2,
         "an input is not UTF-8 text (invalid start byte at byte 0)"),
        ("MemoryError", lambda: MemoryError(big), 2, f"{log}: out of memory while {STAGE} ({big})"),
        ("MemoryError-bare", lambda: MemoryError(), 2, f"{log}: out of memory while {STAGE}"),
        ("TypeError", lambda: TypeError("unsupported operand"), 3, "internal error: TypeError: unsupported operand"),
        ("KeyError", lambda: KeyError("k"), 3, "internal error: KeyError: 'k'"),
        ("ZeroDivisionError", lambda: ZeroDivisionError(), 3, "internal error: ZeroDivisionError"),
    ]  # fmt: skip


def _made(factory):
    """The exception ``factory`` returns, or raises (a UnicodeDecodeError comes from a real decode)."""
    try:
        return factory()
    except Exception as e:
        return e


CASE_IDS = [c[0] for c in _cases("x")]


@pytest.mark.parametrize("which", CASE_IDS)
def test_classify_gives_each_family_its_status_and_line(which):
    (_, factory, status, line) = next(c for c in _cases("/logs/a.tlog") if c[0] == which)
    got = classify(_made(factory), name="/logs/a.tlog", stage=STAGE)
    assert got == (ExitStatus(status), line)
    assert "\n" not in got[1] and not got[1].startswith("auditor:")


def test_classify_without_context_and_outside_its_domain():
    """No name or stage: an out-of-memory line says only what it knows. Ctrl-C is no failure of the input."""
    assert classify(MemoryError()) == (ExitStatus.ERROR, "out of memory")
    assert classify(ConfigError("")) == (ExitStatus.ERROR, "ConfigError")  # never an empty line
    with pytest.raises(TypeError, match="KeyboardInterrupt"):
        classify(KeyboardInterrupt())


def _raising(monkeypatch, factory):
    """Every read of a log (through run_check) raises a fresh exception of ``factory``."""

    def read(*args, **kwargs):
        raise _made(factory)

    monkeypatch.setattr(auditor.run, "read_flight", read)


@pytest.mark.parametrize("which", CASE_IDS)
def test_the_cli_batch_and_serve_report_one_failure_alike(which, csv_log, tmp_path, monkeypatch, capsys):
    """The same exception, raised where each front end reads the log, is classify's status and line
    in each: the command line's stderr (with its prefix), a batch row's ``error`` and ``error_type``
    (InternalError for a bug), a service job's ``error`` and ``exit_code``."""
    log = str(csv_log)
    (_, factory, status, line) = next(c for c in _cases(log) if c[0] == which)
    _raising(monkeypatch, factory)
    exc_type = type(_made(factory)).__name__
    if which == "FilterDesignError":  # run_check says whose rate a filter cannot take (before, only check did)
        line = f"{log}: {line}"

    assert main(["check", log, "--no-suggest"]) == status
    err = capsys.readouterr().err
    cli_line = f"auditor: error: {line}" if status == 2 else f"auditor: {line} (--traceback for details)"
    assert err == cli_line + "\n"

    (config,) = load_configs([None], [None], suggest=False)
    sha = hashlib.sha256(csv_log.read_bytes()).hexdigest()
    row = run_job(Job(log, sha, config))
    assert row["verdict"] == "error" and row["error"] == line
    assert row["error_type"] == ("InternalError" if status == 3 else exc_type)

    blob = tmp_path / "stored"  # a service's blob: named by the store, the client's name is the log's
    blob.write_bytes(csv_log.read_bytes())
    job = run_audit(str(blob), str(tmp_path / "out"), Task(JobConfig(suggest=False), log, sha))
    assert job == {"error": line, "exit_code": status, "error_type": exc_type}


def test_ctrl_c_stops_the_cli_a_batch_job_and_a_service_job(csv_log, tmp_path, monkeypatch, capsys):
    """KeyboardInterrupt is no row and no job error: the command line exits 130, a batch job and a
    service job let it through (the batch stops; the service's own time limit, a BaseException too,
    reaches its pool the same way)."""
    _raising(monkeypatch, KeyboardInterrupt)
    assert main(["check", str(csv_log), "--no-suggest"]) == 130
    assert capsys.readouterr().err == "auditor: interrupted\n"
    (config,) = load_configs([None], [None], suggest=False)
    with pytest.raises(KeyboardInterrupt):
        run_job(Job(str(csv_log), hashlib.sha256(csv_log.read_bytes()).hexdigest(), config))
    with pytest.raises(KeyboardInterrupt):
        run_audit(str(csv_log), str(tmp_path / "out"), Task(JobConfig(suggest=False)))


def test_a_real_missing_file_is_one_line_in_all_three(tmp_path, capsys):
    """No monkeypatch: the reader's own FileNotFoundError."""
    gone = str(tmp_path / "gone.tlog")
    assert main(["check", gone]) == 2
    assert capsys.readouterr().err == f"auditor: error: {gone}: no such file\n"
    (config,) = load_configs([None], [None], suggest=False)
    row = run_job(Job(gone, "0" * 64, config))
    assert (row["error_type"], row["error"]) == ("FileNotFoundError", f"{gone}: no such file")
    job = run_audit(gone, str(tmp_path / "out"), Task(log_name="gone.tlog"))
    assert job["exit_code"] == 2 and job["error_type"] == "FileNotFoundError"
    assert job["error"].endswith("gone.tlog: no such file") and "\n" not in job["error"]


def test_a_log_that_changed_is_refused_before_it_is_read(csv_log, monkeypatch):
    reads = []
    monkeypatch.setattr(auditor.run, "read_flight", lambda *a, **k: reads.append(a))
    (config,) = load_configs([None], [None], suggest=False)
    row = run_job(Job(str(csv_log), "0" * 64, config))
    assert row["error_type"] == "LogChanged" and str(csv_log) in row["error"] and reads == []
    with pytest.raises(LogChanged, match="changed"):
        run_check(csv_log, RunConfig(suggest=False), sha256="0" * 64)


# --- the one entry -----------------------------------------------------------------


def _report(result) -> dict:
    return json.loads(json.dumps(result.to_dict()))


def test_run_check_on_a_path_is_check_and_the_stages_by_hand(tlog):
    """Reference: the stages called directly (read_flight, audit with the default platform, cueing
    and perception set), the SHA-256 of the file's bytes by hashlib, the log named by its path."""
    from auditor.audit import audit
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing
    from perception import load_perception

    outcome = run_check(tlog, RunConfig(suggest=False))
    sha = hashlib.sha256(tlog.read_bytes()).hexdigest()
    by_hand = audit(read_flight(tlog), load_platform(), load_cueing(), perception=load_perception(), suggest=False,
                    log_name=str(tlog), log_sha256=sha)  # fmt: skip
    assert _report(outcome.result) == _report(by_hand) == _report(auditor.check(tlog, suggest=False))
    assert outcome.sha256 == sha and outcome.log_name == tlog.name == outcome.result.to_dict()["log"]["name"]
    assert outcome.result.to_dict()["log"]["sha256"] == sha


def test_run_check_on_a_flight_series_is_check_on_it(tlog):
    from auditor.logs import read_flight

    flight = read_flight(tlog)
    config = RunConfig(scale=0.5, suggest=False, series=False)
    outcome = run_check(flight, config)
    assert _report(outcome.result) == _report(auditor.check(flight, scale=0.5, suggest=False, series=False))
    assert outcome.sha256 is None and "sha256" not in outcome.result.to_dict()["log"]
    assert outcome.flight is flight and outcome.result.series.leg_length is None
    # audited again from the flight read, named and hashed as the file: the path's report, bit for bit
    again = run_check(flight, config, sha256=run_check(tlog, config).sha256)
    assert _report(again.result) == _report(run_check(tlog, config).result)
    renamed = run_check(flight, config, name="client.tlog")
    assert renamed.log_name == "client.tlog" == renamed.result.to_dict()["log"]["name"]


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"scale": 0}, "--scale must be a number > 0, got 0"),
        ({"scale": float("nan")}, "--scale must be a number > 0"),
        ({"scale": True}, "--scale must be a number > 0, got True"),
        ({"scale": "1"}, "--scale must be a number > 0, got '1'"),
        ({"model": "papr"}, "expected model 'paper' or 'exact', got 'papr'"),
        ({"suggest": 1}, "`suggest` must be True or False"),
        ({"series": None}, "`series` must be True or False"),
        ({"system": 256}, "--system must be a MAVLink id from 0 to 255, got 256"),
        ({"component": -1}, "--component must be a MAVLink id from 0 to 255, got -1"),
        ({"system": 1.0}, "--system must be a MAVLink id"),
        ({"platform": "/no/such/platform.toml"}, "platform.toml"),
        ({"cueing": "no-such-preset"}, "no-such-preset"),
        ({"perception": "no-such-set"}, "no-such-set"),
    ],
)
def test_a_run_config_checks_itself_when_it_is_made(kwargs, words):
    with pytest.raises((ConfigError, OSError)) as info:
        RunConfig(**kwargs)
    assert words in str(info.value) or words in classify(info.value)[1]
    assert classify(info.value)[0] == ExitStatus.ERROR


def test_a_run_config_holds_what_it_resolved():
    from auditor.platform import Platform, load_platform
    from cueing import CueingParams, load_cueing
    from perception import PerceptionParams

    rexroth = ROOT / "samples" / "platforms" / "rexroth_emotion1500.toml"
    c = RunConfig(rexroth, "reid-nahon-1986", scale=2)
    assert isinstance(c.platform, Platform) and c.platform.to_dict() == load_platform(rexroth).to_dict()
    assert isinstance(c.cueing, CueingParams) and c.cueing.name == load_cueing("reid-nahon-1986").name
    assert isinstance(c.perception, PerceptionParams)
    assert c.scale == 2.0 and isinstance(c.scale, float)
    d = dataclasses.replace(c, scale=0.5)
    assert d.platform is c.platform and d.scale == 0.5
    with pytest.raises(ConfigError, match="--scale"):
        dataclasses.replace(c, scale=-1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.scale = 3.0


def test_python_warnings_are_held_by_the_outcome_and_check_shows_them(csv_log, monkeypatch, tmp_path):
    """A warning raised inside the audit: the outcome holds it (not shown); ``auditor.check`` issues
    it again to the caller's filters; a batch row lists it among its warnings."""
    real = auditor.run.audit

    def warn_then_audit(*args, **kwargs):
        warnings.warn("overflow encountered in multiply", RuntimeWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(auditor.run, "audit", warn_then_audit)
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        outcome = run_check(csv_log, RunConfig(suggest=False, series=False))
    assert shown == []
    assert [str(w.message) for w in outcome.warnings] == ["overflow encountered in multiply"]
    assert outcome.warning_lines() == ["RuntimeWarning: overflow encountered in multiply"]
    with pytest.warns(RuntimeWarning, match="overflow encountered in multiply"):
        auditor.check(csv_log, suggest=False, series=False)
    (config,) = load_configs([None], [None], suggest=False)
    row = run_job(Job(str(csv_log), outcome.sha256, config))
    assert "RuntimeWarning: overflow encountered in multiply" in json.loads(row["warnings"])


# --- replay reads its log once --------------------------------------------------------


@pytest.mark.parametrize(("scale", "code"), [("suggested", 0), ("1", 1)])
def test_replay_reads_the_log_once(tlog, tmp_path, monkeypatch, capsys, scale, code):
    """``--scale suggested`` audits twice (the search at 1, then the scale found), a failing audit
    twice (at the scale, then the search for the hint); before, each audit read the log again (2
    reads). Counted where every tlog series is read, whoever imported read_flight."""
    calls = []
    real = auditor.logs.flight.read_tlog_series

    def counted(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(auditor.logs.flight, "read_tlog_series", counted)
    audits = []
    real_run = auditor.run.run_check
    monkeypatch.setattr(auditor.run, "run_check", lambda *a, **k: audits.append(a[1]) or real_run(*a, **k))
    monkeypatch.chdir(tmp_path)
    assert main(["replay", str(tlog), "--to", "csv://f.csv", "--scale", scale, "--dry-run"]) == code
    capsys.readouterr()
    assert calls == [Path(tlog)]
    assert [a.suggest for a in audits] == ([True, False] if scale == "suggested" else [False, True])


# --- layers ---------------------------------------------------------------------------


def test_the_classification_loads_no_numpy_and_the_entry_no_front_end():
    """The command line imports classify at start-up (no numpy there: tests/test_startup.py); the
    entry sits on the audit and the readers, below every front end and the reports."""
    code = (
        "import json, sys\n"
        "import auditor.failures\n"
        "a = sorted(sys.modules)\n"
        "import auditor.run\n"
        "print(json.dumps([a, sorted(sys.modules)]))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    light, entry = json.loads(r.stdout.strip().splitlines()[-1])
    assert "numpy" not in light and "auditor.run" not in light
    assert "auditor.logs" in entry and "auditor.audit.pipeline" in entry  # the probe sees what loads
    front = ("auditor.cli", "auditor.commands", "auditor.batch", "auditor.serve", "auditor.replay", "reports")
    assert not [m for m in entry if m.startswith(front)]
