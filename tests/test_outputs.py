"""Writes that never leave half a file: checked first, temporary name, rename all."""

import os
from pathlib import Path

import pytest
from test_cli_errors import flight_csv

import auditor.audit
from auditor.batch import frame, write_table
from auditor.cli import main
from auditor.core.errors import OutputError
from auditor.outputs import OutputSet, check_output_path


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    return flight_csv(tmp_path_factory.mktemp("flight") / "flight.csv")


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# --- the module -------------------------------------------------------------------


def test_written_together_and_renamed(tmp_path):
    with OutputSet() as out:
        a = out.add(tmp_path / "a.json", "--json")
        b = out.add(tmp_path / "b.html", "--html")
        assert a.tmp.parent == tmp_path and a.tmp.name.startswith(".a.json.") and a.tmp.suffix == ".json"
        a.write_text("{}")
        b.write_text("<html>")
        assert listing(tmp_path) == sorted([a.tmp.name, b.tmp.name])  # nothing in place before the commit
        out.commit()
    assert listing(tmp_path) == ["a.json", "b.html"]
    assert (tmp_path / "a.json").read_text() == "{}"


def test_a_failure_leaves_nothing(tmp_path):
    (tmp_path / "keep.json").write_text("old")
    with pytest.raises(RuntimeError), OutputSet() as out:
        out.add(tmp_path / "keep.json", "--json").write_text("new")
        out.add(tmp_path / "b.md", "--markdown").write_text("half")
        raise RuntimeError("renderer failed")
    assert listing(tmp_path) == ["keep.json"] and (tmp_path / "keep.json").read_text() == "old"


def test_an_output_never_written_is_an_error(tmp_path):
    with pytest.raises(OutputError, match="--junit .*was not written"), OutputSet() as out:
        out.add(tmp_path / "a.json", "--json").write_text("{}")
        out.add(tmp_path / "j.xml", "--junit")
        out.commit()
    assert listing(tmp_path) == []


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda d: d, "is a folder, not a file"),
        (lambda d: d / "missing" / "x.json", "does not exist"),
        (lambda d: d / "file" / "x.json", "is a file, not a folder"),
        (lambda d: Path("/proc/auditor-x.json"), "cannot create a file in /proc"),
        (lambda d: "", "empty file name"),
    ],
)
def test_unwritable_paths_are_refused_naming_the_option(tmp_path, make, match):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match=match) as e:
        check_output_path(make(tmp_path), "--json")
    assert str(e.value).startswith("--json")


def test_same_file_twice(tmp_path):
    with pytest.raises(OutputError, match="--html .* the same file as --json"), OutputSet() as out:
        out.add(tmp_path / "r", "--json")
        out.add(tmp_path / "." / "r", "--html")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_special_file_is_written_in_place_and_a_full_device_named():
    with pytest.raises(OutputError, match="--out /dev/full: cannot write: no space left"), OutputSet() as out:
        o = out.add("/dev/full", "--out")
        assert o.direct and o.tmp == Path("/dev/full")
        o.write_text("x" * 100_000)
    assert os.path.exists("/dev/full") and not os.path.isfile("/dev/full")  # never replaced by a rename


def test_write_reports_renderer_that_raises_leaves_nothing(tmp_path, failing, monkeypatch):
    import reports

    def broken(result, **kwargs):
        raise ValueError("cannot render")

    monkeypatch.setattr(reports, "to_junit", broken)
    with pytest.raises(ValueError):
        reports.write_reports(failing, json=tmp_path / "r.json", markdown=tmp_path / "r.md", junit=tmp_path / "r.xml")
    assert listing(tmp_path) == []


def test_write_table_names_the_file(tmp_path):
    (tmp_path / "r.csv").mkdir()
    with pytest.raises(OutputError, match="--out .*r.csv: is a folder"):
        write_table(frame([{"log": "a", "verdict": "pass"}]), tmp_path / "r.csv")


# --- through the command line ---------------------------------------------------------


def test_outputs_are_checked_before_the_audit(log, tmp_path, capsys, monkeypatch):
    called = []
    monkeypatch.setattr(auditor, "check", lambda *a, **k: called.append(1))
    for option, path in [
        ("--html", tmp_path / "missing" / "r.html"),
        ("--json", tmp_path),
        ("--junit", log / "r.xml"),
        ("--envelope", tmp_path / "missing" / "e.png"),
        ("--rrd", tmp_path / "missing" / "r.rrd"),
    ]:
        assert main(["check", str(log), option, str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and option in err and str(path) in err
    assert not called


@pytest.mark.parametrize(
    "argv",
    [
        ["export", "{log}", "--out", "{bad}"],
        ["cue", "{log}", "--out", "{bad}"],
        ["batch", "{log}", "--out", "{bad}"],
        ["envelope", "--points", "2", "--json", "{bad}"],
        ["sine", "--dof", "heave", "--amplitude", "1cm", "--omega", "1", "--plot", "{bad}"],
    ],
)
def test_every_command_checks_its_outputs_first(log, tmp_path, capsys, argv):
    bad = tmp_path / "missing" / "x.csv"
    assert main([a.format(log=log, bad=bad) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err and "does not exist" in err


def test_a_renderer_that_raises_leaves_no_file_of_the_run(log, tmp_path, capsys, monkeypatch):
    import reports

    def broken(result, **kwargs):
        raise ValueError("cannot render")

    monkeypatch.setattr(reports, "to_html", broken)
    argv = ["check", str(log), "--no-suggest", "--json", str(tmp_path / "r.json"), "--html", str(tmp_path / "r.html")]
    assert main(argv + ["--rrd", str(tmp_path / "r.rrd")]) == 3
    assert capsys.readouterr().err.count("\n") == 1
    assert listing(tmp_path) == []


def test_a_full_disk_while_writing_the_recording(log, tmp_path, capsys, monkeypatch):
    """Rerun's bytes half written when the disk fills: exit 2 naming --rrd, nothing left."""
    import errno

    from reports import recording  # lazy: rerun takes seconds to load, and only this test needs it

    def half(result, path, *args):
        Path(path).write_bytes(b"RRF2" + bytes(1000))
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(recording, "_save", half)
    rrd = tmp_path / "r.rrd"
    argv = ["check", str(log), "--no-suggest", "--json", str(tmp_path / "r.json"), "--rrd", str(rrd)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"auditor: error: --rrd {rrd}: cannot write: no space left on the device\n"
    assert listing(tmp_path) == []


def test_a_successful_check_writes_every_file_and_no_temporary(log, tmp_path, capsys):
    names = {"--json": "r.json", "--markdown": "r.md", "--junit": "r.xml", "--rrd": "r.rrd", "--envelope": "e.json"}
    argv = ["check", str(log), "--no-suggest"] + [x for k, v in names.items() for x in (k, str(tmp_path / v))]
    assert main(argv) in (0, 1)
    assert listing(tmp_path) == sorted(names.values())
    assert all((tmp_path / v).stat().st_size > 0 for v in names.values())


def test_a_long_file_name_still_gets_a_temporary_name(tmp_path):
    name = "r" * 240 + ".json"
    with OutputSet() as out:
        out.add(tmp_path / name, "--json").write_text("{}")
        out.commit()
    assert listing(tmp_path) == [name]


def test_a_symlink_target_keeps_the_link(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    (tmp_path / "link.json").symlink_to(real)
    with OutputSet() as out:
        out.add(tmp_path / "link.json", "--json").write_text("new")
        out.commit()
    assert (tmp_path / "link.json").is_symlink() and real.read_text() == "new"


def test_json_to_stdout_redirected_to_a_file(log, tmp_path):
    """``--json /dev/stdout > out.txt``: written in place, appended, never renamed over out.txt."""
    import subprocess
    import sys

    if not os.path.exists("/dev/stdout"):
        pytest.skip("no /dev/stdout")
    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "out.txt"
    with open(out, "w") as f:
        r = subprocess.run(
            [sys.executable, "-m", "auditor", "check", str(log), "--no-suggest", "-q", "--json", "/dev/stdout"],
            stdout=f, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(root)}, timeout=120,
        )  # fmt: skip
    assert r.returncode in (0, 1), r.stderr
    text = out.read_text()
    assert '"schema": "auditor.report/1"' in text and "auditor check: " in text
