"""Outputs for shells and CI: `-` is stdout, `| head` ends the printing and not the command,
and a Markdown report appends to GitHub's step summary."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from auditor.cli import main
from auditor.core.errors import OutputError
from auditor.outputs import OutputSet

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"


def test_json_to_stdout_keeps_stdout_parseable(capsys):
    assert main(["check", str(SAMPLE), "--no-suggest", "--json", "-"]) == 1
    cap = capsys.readouterr()
    report = json.loads(cap.out)  # stdout holds the JSON alone
    assert report["verdict"] == "fail" and report["schema"] == "auditor.report/1"
    assert cap.err.startswith("auditor check: FAIL")  # the summary went to stderr


def test_export_to_stdout(capsys):
    assert main(["export", str(SAMPLE), "--out", "-"]) == 0
    cap = capsys.readouterr()
    lines = cap.out.splitlines()
    assert lines[0] == "t,roll,pitch,yaw,p,q,r,fx,fy,fz" and len(lines) == 6000
    assert "stdout: 5999 samples" in cap.err


def test_one_output_at_most_is_stdout(tmp_path):
    with OutputSet() as out:
        out.add("-", "--json")
        with pytest.raises(OutputError, match="stdout is already --json -"):
            out.add("-", "--markdown")


def test_stdout_gets_nothing_from_a_run_that_fails(capsys, tmp_path):
    # the JSON is held until every output is written: a bad second output writes none
    bad = tmp_path / "missing" / "r.md"
    assert main(["check", str(SAMPLE), "--no-suggest", "--json", "-", "--markdown", str(bad)]) == 2
    assert capsys.readouterr().out == ""


def _run(cmd: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env, cwd=ROOT)


@pytest.mark.parametrize(
    "command, reader, status",
    [
        ("export {log} --out -", "head -1", 0),  # 500 kB: more than a pipe holds, so the pipe breaks
        ("check {log} --no-suggest --json {tmp}/r.json", "true", 1),  # a reader gone before the first line
        ("envelope --csv {tmp}/e.csv", "true", 0),
    ],
)
def test_a_reader_that_leaves_early_ends_the_printing_not_the_command(tmp_path, command, reader, status):
    cmd = f"{sys.executable} -m auditor " + command.format(log=SAMPLE, tmp=tmp_path)
    r = _run(f"{cmd} | {reader}; exit ${{PIPESTATUS[0]}}")
    assert r.returncode == status, r.stderr
    assert len(r.stdout.splitlines()) == (1 if reader.startswith("head") else 0)
    assert "Broken pipe" not in r.stderr and "BrokenPipeError" not in r.stderr and "Traceback" not in r.stderr
    if "--json" in command:
        assert json.loads((tmp_path / "r.json").read_text())["verdict"] == "fail"  # written regardless
    if "--csv" in command:
        assert (tmp_path / "e.csv").read_text().startswith("dof,")


def test_markdown_appends_to_the_github_step_summary(tmp_path, monkeypatch):
    summary = tmp_path / "summary.md"
    summary.write_text("# earlier step\n")
    monkeypatch.setenv("GITHUB_STEP_SUMMARY", str(summary))
    assert main(["check", str(SAMPLE), "--no-suggest", "-q", "--markdown", str(summary)]) == 1
    text = summary.read_text()
    assert text.startswith("# earlier step\n") and "auditor check: **FAIL**" in text
    other = tmp_path / "other.md"
    other.write_text("old\n")
    assert main(["check", str(SAMPLE), "--no-suggest", "-q", "--markdown", str(other)]) == 1
    assert not other.read_text().startswith("old")  # any other file is replaced, as before
