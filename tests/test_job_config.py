"""The service's job as typed data: :class:`JobConfig` and :class:`ConfigFile` check themselves when
made, keep the stored form the service has always written, and :class:`JobStatus` is the one set of
job states; ``--model`` everywhere offers the model's :data:`MODELS`; the service's file goes through
the core's ``check_number``."""

import argparse
import dataclasses
import hashlib
import json
import math
import re
from pathlib import Path

import pytest

pytest.importorskip("fastapi")

from auditor.cli import build_parser  # noqa: E402
from auditor.core.errors import ConfigError  # noqa: E402
from auditor.core.models import MODELS  # noqa: E402
from auditor.platform import dynamics  # noqa: E402
from auditor.serve.config import load_serve_config  # noqa: E402
from auditor.serve.job import ConfigFile, JobConfig, JobStatus, Phase, Task  # noqa: E402
from auditor.serve.store import ARTIFACT_STATES, STATUSES, JobStore  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHA = hashlib.sha256(b"a platform TOML").hexdigest()
PRESET = ConfigFile(load="attitude-replay", label="attitude-replay")  # a cueing preset

#: A configuration row exactly as the service stored it before JobConfig (the JSON the
#: f-string comprehension of serve/app.py wrote: platform, cueing and perception, each with its
#: hash and label, then scale, model, suggest), for a registered platform, a preset and the
#: default perception.
STORED = {"platform": None, "platform_sha256": SHA, "platform_label": "rig-a", "cueing": "attitude-replay",
          "cueing_sha256": None, "cueing_label": "attitude-replay", "perception": None, "perception_sha256": None,
          "perception_label": "default", "scale": 0.5, "model": "exact", "suggest": False}  # fmt: skip


def test_the_stored_form_is_the_one_the_service_always_wrote():
    """to_dict gives the row above key for key and in its order (the dedup rows, the job list's
    ``config`` in the API), and from_dict reads it back to an equal configuration."""
    config = JobConfig(ConfigFile(sha256=SHA, label="rig-a"), PRESET, ConfigFile(), scale=0.5, model="exact",
                       suggest=False)  # fmt: skip
    assert list(config.to_dict().items()) == list(STORED.items())
    assert json.dumps(config.to_dict()) == json.dumps(STORED)
    assert JobConfig.from_dict(STORED) == config
    assert JobConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config


def test_with_optimal_is_stored_only_when_set():
    """A job with the optimal cueing's reference stores ``with_optimal: true`` after the row's keys;
    without it the row is the one above, so the dedup rows of before the field still match."""
    config = JobConfig.from_dict({**STORED, "with_optimal": True})
    assert config.with_optimal and config.to_dict() == {**STORED, "with_optimal": True}
    assert JobConfig.from_dict(STORED).with_optimal is False


def test_a_row_from_before_perception_reads_with_the_default_set():
    """Rows of a data folder from before the perception fields (issue 27) lack their three keys."""
    old = {k: v for k, v in STORED.items() if not k.startswith("perception")}
    assert JobConfig.from_dict(old).perception == ConfigFile()


@pytest.mark.parametrize("row, words", [
    ({**STORED, "scael": 1.0}, "no key 'scael'"),
    ({**STORED, "scale": 0.0}, "`scale` must be > 0, got 0"),
    ({**STORED, "scale": -1}, "`scale` must be > 0, got -1"),
    ({**STORED, "scale": math.nan}, "`scale` must be a finite number"),
    ({**STORED, "scale": "1"}, "`scale` must be a finite number, got '1'"),
    ({**STORED, "scale": True}, "`scale` must be a finite number, got True"),
    ({**STORED, "model": "Paper"}, "`model` must be one of paper, exact, got 'Paper'"),
    ({**STORED, "suggest": "yes"}, "`suggest` must be true or false"),
    ({**STORED, "with_optimal": 1}, "`with_optimal` must be true or false"),
    ({**STORED, "platform_sha256": SHA.upper()}, "`sha256` of a job's file must be a SHA-256"),
    ({**STORED, "platform": "x.toml"}, "a stored TOML or a built-in, not both"),
    ({**STORED, "cueing": 3}, "`load` of a job's file must be a non-empty string"),
])  # fmt: skip
def test_a_bad_configuration_is_refused_when_made_naming_the_field(row, words):
    with pytest.raises(ConfigError) as e:
        JobConfig.from_dict(row)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_fields_are_read_only_and_checked_again_by_replace():
    config = JobConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.scale = 2.0  # type: ignore[misc]
    with pytest.raises(ConfigError, match="`scale` must be > 0"):
        dataclasses.replace(config, scale=-0.5)
    with pytest.raises(ConfigError, match="`platform` must be a ConfigFile"):
        JobConfig(platform="rig-a")  # type: ignore[arg-type]


def test_a_stored_toml_is_read_from_where_the_runner_located_it_never_the_default(tmp_path):
    """located() gives each stored TOML the path the store keeps it at; a stored TOML left
    unlocated is a bug (RuntimeError, exit 3), not the default platform in its place. The path is
    not part of the configuration (not stored, not compared)."""
    config = JobConfig.from_dict(STORED)
    with pytest.raises(RuntimeError, match="not located"):
        _ = config.platform.source
    store = JobStore(tmp_path / "data")
    try:
        located = config.located(store.config_path)
    finally:
        store.close()
    assert located.platform.source == str(tmp_path / "data" / "configs" / f"{SHA}.toml")
    assert located.cueing.source == "attitude-replay" and located.perception.source is None
    assert located == config and located.to_dict() == STORED
    with pytest.raises(ConfigError, match="only a stored TOML has a path"):
        ConfigFile(load="attitude-replay", label="attitude-replay", path="/tmp/x.toml")


def test_a_task_checks_its_phase_and_log_hash():
    assert Task(JobConfig(), "a.tlog", SHA, "artifacts").phase is Phase.ARTIFACTS
    with pytest.raises(ConfigError, match="`phase` must be one of verdict, artifacts"):
        Task(JobConfig(), "a.tlog", SHA, "draw")
    with pytest.raises(ConfigError, match="`log_sha256` must be a SHA-256"):
        Task(JobConfig(), "a.tlog", "../../etc/passwd")
    with pytest.raises(ConfigError, match="`config` must be a JobConfig"):
        Task(STORED)  # type: ignore[arg-type]


def test_job_status_is_the_stores_states_and_a_job_reads_back_typed(tmp_path):
    """The store's states are JobStatus's values (its SQL writes the same words); a job read back
    has a JobStatus and a JobConfig, and its to_dict (the API's list rows) the plain strings and the
    stored form, as before."""
    assert STATUSES == ("queued", "running", "done", "error") == tuple(JobStatus)
    assert (None, *STATUSES) == ARTIFACT_STATES
    store = JobStore(tmp_path / "data")
    try:
        sha, _ = store.put_log([b"\xfe" * 64])
        job, _, _ = store.submit(sha, "a.tlog", JobConfig.from_dict(STORED), "k1", "rig-a")
        assert job.status is JobStatus.QUEUED and isinstance(job.config, JobConfig)
        store.claim()
        store.finish(job.id, "pass", 0)
        store.request_artifacts(job.id)
        done = store.get(job.id)
        assert done.status is JobStatus.DONE and done.artifacts is JobStatus.QUEUED
        row = done.to_dict()
        assert type(row["status"]) is str and type(row["artifacts"]) is str and row["config"] == STORED
        assert json.loads(json.dumps(row))["status"] == "done"
    finally:
        store.close()


def _model_options(parser: argparse.ArgumentParser):
    """Every ``--model`` action of every command: (command, its choices)."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for action in p._actions:
            if "--model" in action.option_strings:
                yield name, action.choices


def test_every_model_choice_is_the_models_own_list():
    """The eight commands with ``--model``, the service's form schema and the model agree: one
    list, defined once (auditor.core.models, re-exported by the model), and nowhere in the
    package is it spelt out again."""
    from auditor.serve.app import _SUBMIT_DOC

    assert dynamics.MODELS is MODELS
    found = dict(_model_options(build_parser()))
    assert set(found) == {"check", "batch", "replay", "emulate", "demand", "sine", "envelope", "submit"}
    assert all(choices is MODELS for choices in found.values()), found
    schema = _SUBMIT_DOC["requestBody"]["content"]["multipart/form-data"]["schema"]["properties"]["model"]
    assert schema["enum"] == list(MODELS) and schema["default"] == MODELS[0]
    spelt = re.compile(r"""\(\s*["']paper["']\s*,\s*["']exact["']\s*\)|\[\s*["']paper["']\s*,\s*["']exact["']\s*\]""")
    again = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "auditor").rglob("*.py"))
             if spelt.search(p.read_text(encoding="utf-8")) and p.name != "models.py"]  # fmt: skip
    assert not again, again


def test_the_form_is_checked_by_job_config_before_any_toml_is_stored(tmp_path):
    """A form's scale or model the JobConfig refuses is one line (the API answers it 400), and an
    uploaded TOML with it is not stored."""
    from auditor.serve.app import _resolve_form
    from auditor.serve.upload import SmallFile

    store = JobStore(tmp_path / "data")
    try:
        for form, words in (({"scale": "nan"}, "`scale` must be a finite number"),
                            ({"scale": "-2"}, "`scale` must be > 0, got -2"),
                            ({"model": "exactly"}, "`model` must be one of paper, exact")):  # fmt: skip
            with pytest.raises(ConfigError, match=re.escape(words)):
                _resolve_form(store, {**form, "platform": SmallFile("rig.toml", b"not even TOML")})
        assert not list(store.configs.iterdir())
        config, label, key = _resolve_form(store, {"cueing": "attitude-replay", "scale": "0.5", "suggest": "false"})
        assert config == JobConfig(cueing=PRESET, scale=0.5, suggest=False)
        assert label == "default" and re.fullmatch("[0-9a-f]{64}", key)
    finally:
        store.close()


@pytest.mark.parametrize("text, words", [
    ("[service]\nworkers = 2.5\n", "`service.workers` must be an integer, got 2.5"),
    ("[service]\nworkers = true\n", "`service.workers` must be an integer, got True"),
    ("[service]\nworkers = 300\n", "`service.workers` must be <= 256, got 300"),
    ("[service]\nmax_upload_mb = 0\n", "`service.max_upload_mb` must be > 0, got 0"),
    ("[service]\nmax_upload_mb = nan\n", "`service.max_upload_mb` must be a finite number, got nan"),
    ("[service]\nwait_s = inf\n", "`service.wait_s` must be a finite number, got inf"),
    ('[service]\nwait_s = "60"\n', "`service.wait_s` must be a finite number, got '60'"),
    ("[limits]\njob_time_s = 1e9\n", "`limits.job_time_s` must be <= 604800, got 1e+09"),
])  # fmt: skip
def test_the_service_files_numbers_go_through_check_number(tmp_path, text, words):
    """Before, serve/config had its own ``_number``; now the core's validator, named ``table.key``
    as the platform and cueing files' keys are."""
    path = tmp_path / "lab.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_serve_config(path)
    assert words in str(e.value) and str(path) in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("argv, message", [
    (["serve", "--port", "99999"], "argument --port: expected a port in [0, 65535], got 99999"),
    (["serve", "--workers", "0"], "argument --workers: expected a number of workers in [1, 256], got 0"),
    (["serve", "--workers", "2.5"], "argument --workers: invalid int value: '2.5'"),
    (["serve", "--max-upload-mb", "nan"], "argument --max-upload-mb: expected a finite number, got 'nan'"),
    (["serve", "--max-upload-mb", "0"], "argument --max-upload-mb: expected a size in MiB in (0, "),
])  # fmt: skip
def test_the_services_numeric_options_are_checked_as_the_line_is_parsed(capsys, argv, message):
    """As replay's, emulate's and submit's: the shared bounded types, with the config file's ranges,
    refused before the data folder or a socket is touched (before, they were checked after the
    config file was read, ``--port`` only when the address was tried)."""
    from auditor.cli import main

    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
