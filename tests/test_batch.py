"""`auditor batch`: planning, the table, resumption, errors, local vs Dask, the summary.

The library is three copies of the sample flight made distinct by one
appended STATUSTEXT frame (which the audit ignores), a corrupt log, and two
platforms: 4 logs x 2 platforms = 8 rows, 6 audits.
"""

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from auditor.batch import COLUMNS, read_table, run_batch, run_job
from auditor.batch.plan import Job, find_logs, load_configs
from auditor.cli import main
from auditor.core.recorder import Recorder

ROOT = Path(__file__).parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
TABLE1 = str(ROOT / "samples" / "platforms" / "table1.toml")
REXROTH = str(ROOT / "samples" / "platforms" / "rexroth_emotion1500.toml")
PLATFORMS = [TABLE1, REXROTH]


def tagged_copy(path: Path, k: int) -> Path:
    """The sample flight plus one ground-station STATUSTEXT: new bytes, same audit."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    src = SAMPLE.read_bytes()
    link = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    frame = bytes(mavlink.MAVLink_statustext_message(6, f"copy {k}".encode()).pack(link))
    path.write_bytes(src + src[:8] + frame)
    return path


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    d = tmp_path_factory.mktemp("library")
    (d / "sub").mkdir()
    tagged_copy(d / "a.tlog", 1)
    tagged_copy(d / "b.tlog", 2)
    tagged_copy(d / "sub" / "c.TLOG", 3)
    rng = np.random.default_rng(9)
    (d / "sub" / "corrupt.tlog").write_bytes(rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
    (d / "notes.txt").write_text("not a log")
    return d


@pytest.fixture(scope="module")
def local_table(library, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "results.parquet"
    run = run_batch([library], PLATFORMS, out=out, suggest=False, workers=2)
    return run, out


def _comparable(df):
    return df.drop(columns=["audit_s"])


def test_find_logs_recurses_by_extension_and_skips_the_rest(library):
    logs = find_logs([library, library / "a.tlog"], exclude=[library / "b.tlog"])
    names = [Path(p).relative_to(library).as_posix() for p in logs]
    assert names == ["a.tlog", "sub/c.TLOG", "sub/corrupt.tlog"]


def test_one_row_per_combination_with_fixed_columns(local_table):
    run, out = local_table
    t = run.table
    assert list(t.columns) == list(COLUMNS)
    assert {k: str(v) for k, v in t.dtypes.items()} == {k: v for k, v in COLUMNS.items()}
    assert len(t) == 8 and run.audited == 8 and run.reused == 0
    assert set(zip(t.log.map(lambda p: Path(p).name), t.platform, strict=True)) == {
        (n, p) for n in ("a.tlog", "b.tlog", "c.TLOG", "corrupt.tlog") for p in PLATFORMS
    }
    assert list(t.log) == sorted(t.log)  # sorted, not in completion order
    assert read_table(out).equals(t)


def test_rows_hold_the_check_result(local_table):
    """Every good row equals `auditor check` of that log and platform."""
    from auditor import check

    t = local_table[0].table
    for platform in PLATFORMS:
        d = check(SAMPLE, platform, suggest=False).to_dict()
        rows = t[(t.platform == platform) & (t.verdict != "error")]
        assert len(rows) == 3 and (rows.verdict == d["verdict"]).all()
        for limit, s in d["limits"].items():
            assert (rows[f"{limit}_utilisation"] == s["utilisation"]).all()
            assert (rows[f"{limit}_t"] == s["t"]).all()
        assert (rows.n_violations == len(d["violations"])).all()
        assert (rows.warnings == json.dumps(d["warnings"])).all()
        binding = max(d["limits"], key=lambda k: d["limits"][k]["utilisation"])
        assert (rows.binding_limit == binding).all()
        assert rows.suggested_scale.isna().all() and not rows.suggest.any()
        # the fidelity beside the verdict: the report's own numbers, the worst channel its largest rms_error_thr
        fid = d["fidelity"]
        worst = max(fid["channels"], key=lambda k: fid["channels"][k]["rms_error_thr"])
        assert (rows.total_thr == fid["total_thr"]).all() and (rows.cues_felt_pct == fid["cues_felt_pct"]).all()
        assert (rows.worst_channel == worst).all()
        assert (rows.worst_channel_thr == fid["channels"][worst]["rms_error_thr"]).all()
        assert rows.suggested_total_thr.isna().all() and fid["at_suggested"] is None  # no search, no scale
        assert (rows.perception == "default").all() and (rows.perception_name == fid["perception"]["name"]).all()


def test_a_corrupt_log_is_an_error_row_among_good_ones(local_table):
    run, _ = local_table
    t = run.table
    bad = t[t.log.str.endswith("corrupt.tlog")]
    assert len(bad) == 2 and (bad.verdict == "error").all()
    assert (bad.error_type == "LogFormatError").all()
    assert bad.error.str.contains("no valid MAVLink frame").all()
    assert bad.stroke_utilisation.isna().all() and bad.samples.isna().all()
    assert (t[t.verdict != "error"].error == "").all()
    assert run.counts == {"pass": 0, "fail": 6, "error": 2}
    assert int(run.status) == 1


def test_local_and_dask_local_cluster_give_the_same_table(library, local_table, tmp_path, dask_cluster):
    out = tmp_path / "dask.csv"
    run = run_batch([library], PLATFORMS, out=out, suggest=False, scheduler=dask_cluster.scheduler_address)
    local = local_table[0].table
    pd.testing.assert_frame_equal(_comparable(run.table), _comparable(local))
    pd.testing.assert_frame_equal(_comparable(read_table(out)), _comparable(local))


def test_in_process_run_gives_the_same_table(library, local_table):
    run = run_batch([library], PLATFORMS, suggest=False, workers=1)
    pd.testing.assert_frame_equal(_comparable(run.table), _comparable(local_table[0].table))


def test_resumption_skips_finished_rows_and_force_audits_again(library, tmp_path):
    out = tmp_path / "r.csv"
    first = run_batch([library / "a.tlog", library / "sub"], [TABLE1], out=out, suggest=False, workers=1)
    assert first.audited == 3 and first.reused == 0

    calls = []
    again = run_batch(
        [library / "a.tlog", library / "sub"],
        [TABLE1],
        out=out,
        suggest=False,
        workers=1,
        recorder=Recorder(lambda u: calls.append((u.done, u.total, dict(u.counts)))),
    )
    assert again.audited == 0 and again.reused == 3
    assert calls == [(0, 0, {"pass": 0, "fail": 0, "error": 0})]
    pd.testing.assert_frame_equal(again.table, first.table)  # audit_s kept from the first run

    # a new log and a new platform: only the new combinations are audited
    grown = run_batch([library], PLATFORMS, out=out, suggest=False, workers=1)
    assert grown.audited == 5 and grown.reused == 3 and len(grown.table) == 8

    # a subset drops the rows of the logs no longer named
    subset = run_batch([library / "a.tlog"], [TABLE1], out=out, suggest=False, workers=1)
    assert subset.audited == 0 and subset.reused == 1 and subset.dropped == 7
    assert len(read_table(out)) == 1

    forced = run_batch([library / "a.tlog"], [TABLE1], out=out, suggest=False, workers=1, force=True)
    assert forced.audited == 1 and forced.reused == 0
    assert (forced.table.audit_s != subset.table.audit_s).all()


def test_rows_whose_worker_died_or_log_was_unreadable_are_retried(tmp_path):
    from auditor.batch import write_table

    log = tagged_copy(tmp_path / "a.tlog", 1)
    out = tmp_path / "r.csv"
    first = run_batch([log], [REXROTH, TABLE1], out=out, suggest=False, workers=1)
    t = first.table.copy()
    t.loc[0, ["verdict", "error_type"]] = ["error", "WorkerError"]
    t.loc[1, ["verdict", "error_type"]] = ["error", "PermissionError"]
    write_table(t, out)
    again = run_batch([log], [REXROTH, TABLE1], out=out, suggest=False, workers=1)
    assert again.audited == 2 and (again.table.verdict == "fail").all()
    t = again.table.copy()
    t.loc[0, ["verdict", "error_type"]] = ["error", "LogFormatError"]
    write_table(t, out)
    kept = run_batch([log], [REXROTH, TABLE1], out=out, suggest=False, workers=1)
    assert kept.audited == 0 and kept.table.verdict[0] == "error"


def test_identical_content_at_two_paths_is_two_rows_and_one_audit(tmp_path):
    for name in ("x.tlog", "y.tlog"):
        (tmp_path / name).write_bytes(SAMPLE.read_bytes())
    run = run_batch([tmp_path], [REXROTH], suggest=False, workers=1)
    t = run.table
    assert run.audited == 1 and len(t) == 2 and t.log_sha256.nunique() == 1
    assert list(t.log.map(lambda p: Path(p).name)) == ["x.tlog", "y.tlog"]
    assert t.drop(columns=["log", "log_mtime_ns"]).iloc[0].equals(t.drop(columns=["log", "log_mtime_ns"]).iloc[1])


def test_an_edited_log_is_audited_again(tmp_path):
    log = tagged_copy(tmp_path / "a.tlog", 1)
    out = tmp_path / "r.parquet"
    first = run_batch([log], [REXROTH], out=out, suggest=False, workers=1)
    tagged_copy(log, 2)
    second = run_batch([log], [REXROTH], out=out, suggest=False, workers=1)
    assert second.audited == 1 and second.reused == 0 and second.dropped == 0
    assert second.table.log_sha256[0] != first.table.log_sha256[0]


def test_config_hash_follows_content_not_path(tmp_path):
    copy = tmp_path / "same.toml"
    copy.write_text(Path(REXROTH).read_text())
    a, b = load_configs([REXROTH, copy], [None])
    assert a.hash == b.hash and a.platform_label != b.platform_label
    (c,) = load_configs([REXROTH], [None], scale=0.5)
    (d,) = load_configs([REXROTH], ["reid-nahon-1986"])
    (e,) = load_configs([REXROTH], [None], suggest=False)
    (f,) = load_configs([REXROTH], [None], perception="chalmers-benson")
    assert len({a.hash, c.hash, d.hash, e.hash, f.hash}) == 5
    # the default set named or as a file of the same content is the default: one hash
    from perception import DEFAULT_SET

    shipped = ROOT / "perception" / "sets" / f"{DEFAULT_SET}.toml"
    (g,) = load_configs([REXROTH], [None], perception=DEFAULT_SET)
    assert g.hash == a.hash and g.perception_label == DEFAULT_SET
    (h,) = load_configs([REXROTH], [None], perception=shipped)
    assert h.hash == a.hash and h.perception.name == g.perception.name


def test_run_job_never_raises(tmp_path):
    (config,) = load_configs([None], [None], suggest=False)
    missing = run_job(Job(str(tmp_path / "gone.tlog"), "0" * 64, config))
    assert missing["verdict"] == "error" and missing["error_type"] == "FileNotFoundError"
    log = tagged_copy(tmp_path / "a.tlog", 1)
    changed = run_job(Job(str(log), "0" * 64, config))
    assert changed["verdict"] == "error" and changed["error_type"] == "LogChanged"


def test_suggest_gives_the_suggested_scale(tmp_path):
    from auditor import check

    run = run_batch([SAMPLE], [REXROTH], out=tmp_path / "s.csv", workers=1)
    row = run.table.iloc[0]
    result = check(SAMPLE, REXROTH)
    k = result.suggested_scale
    assert row.suggest and row.suggested_scale == k.overall
    assert np.isnan(row.suggested_translational) == (k.translational is None)
    assert read_table(tmp_path / "s.csv").equals(run.table)
    at = result.to_dict()["fidelity"]["at_suggested"]
    assert at["scale"] == k.overall
    assert row.suggested_total_thr == at["total_thr"] and row.suggested_cues_felt_pct == at["cues_felt_pct"]


def test_cli_perception_scores_every_row_with_that_set(tmp_path, capsys):
    """``batch --perception chalmers-benson``: each row's fidelity is that set's, as the audit scores it
    (the reference is :func:`auditor.audit.audit` with the set's parameters), not the default's;
    the summaries show the row's total_thr and worst channel."""
    from auditor.audit import audit
    from auditor.logs import read_flight
    from auditor.platform import load_platform
    from cueing import load_cueing
    from perception import load_perception

    out = tmp_path / "r.csv"
    argv = ["batch", str(SAMPLE), "--perception", "chalmers-benson", "--no-suggest", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 1
    (row,) = read_table(out).to_dict("records")
    params = load_perception("chalmers-benson")
    want = audit(read_flight(SAMPLE), load_platform(), load_cueing(), perception=params, suggest=False, series=False)
    fid = want.to_dict()["fidelity"]
    default = audit(read_flight(SAMPLE), load_platform(), load_cueing(), suggest=False, series=False)
    assert row["perception"] == "chalmers-benson" and row["perception_name"] == params.name
    assert row["total_thr"] == fid["total_thr"] != default.to_dict()["fidelity"]["total_thr"]
    assert row["cues_felt_pct"] == fid["cues_felt_pct"]
    worst = max(fid["channels"], key=lambda k: fid["channels"][k]["rms_error_thr"])
    assert row["worst_channel"] == worst
    md = (tmp_path / "r.summary.md").read_text()
    label = {"roll_rate": "roll rate", "pitch_rate": "pitch rate", "yaw_rate": "yaw rate", "fx": "specific force x",
             "fy": "specific force y", "fz": "specific force z"}[worst]  # fmt: skip
    assert f"| {fid['total_thr']:.2f} | {fid['cues_felt_pct']:.0f}% | {label} |" in md
    assert f"Perception set: {params.name}." in md
    html = (tmp_path / "r.summary.html").read_text()
    assert f'<td class="num">{fid["total_thr"]:.2f}</td>' in html and f"<td>{label}</td>" in html
    capsys.readouterr()


# --- the command ----------------------------------------------------------------------------


def test_cli_writes_table_and_summaries_and_exits_1_on_fail(library, tmp_path, capsys):
    out = tmp_path / "results.csv"
    argv = ["batch", str(library), "--platform", TABLE1, "--platform", REXROTH, "--out", str(out)]
    argv += ["--no-suggest", "--workers", "2"]
    code = main(argv)
    assert code == 1
    std = capsys.readouterr()
    assert std.out.startswith(
        "FAIL: 8 combinations (4 logs x 2 configurations): 0 pass, 6 fail, 2 error; pass rate 0.0%"
    )
    assert std.err.count("error row:") == 2 and "Traceback" not in std.err
    assert len(read_table(out)) == 8

    md = (tmp_path / "results.summary.md").read_text()
    assert "pass rate 0.0%" in md and "| speed | 6 |" in md
    assert "corrupt.tlog" in md and "LogFormatError" in md
    html = (tmp_path / "results.summary.html").read_text()
    assert "pass rate 0.0%" in html and '<table id="worst-table">' in html

    # a re-run audits nothing
    assert main(argv) == 1
    assert "audited 0, reused 8" in capsys.readouterr().out


def test_cli_exit_0_when_every_row_passes(tmp_path, capsys):
    md, html = tmp_path / "s.md", tmp_path / "s.html"
    code = main(
        [
            "batch",
            str(SAMPLE),
            "--platform",
            REXROTH,
            "--scale",
            "0.3",
            "--no-suggest",
            "--out",
            str(tmp_path / "r.parquet"),
            "--summary-md",
            str(md),
            "--summary-html",
            str(html),
            "--workers",
            "1",
        ]
    )
    assert code == 0
    assert capsys.readouterr().out.startswith("PASS: 1 combination (1 log x 1 configuration)")
    assert "pass rate 100.0%" in md.read_text()
    from html.parser import HTMLParser

    HTMLParser().feed(html.read_text())  # parses
    assert re.search(r"<th>pass rate</th><td>100\.0%</td>", html.read_text())


def test_cli_exit_2_when_no_row_could_be_audited(library, tmp_path, capsys):
    code = main(["batch", str(library / "sub" / "corrupt.tlog"), "--out", str(tmp_path / "r.csv"), "--workers", "1"])
    assert code == 2
    assert capsys.readouterr().out.startswith("ERROR: 1 combination")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "r.txt"], "must be .parquet or .csv"),
        (["--platform", "nope.toml"], "--platform nope.toml: No such file"),
        (["--cueing", "no-such-preset"], "no cueing file or preset"),
        (["--perception", "no-such-set"], "no perception file or set named 'no-such-set'"),
        (["--scale", "0"], "--scale: expected a cue scale K with 0 < K <= 1000"),
        (["--workers", "0"], "--workers must be at least 1"),
        (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers sets the local pool"),
    ],
)
def test_cli_exit_2_before_auditing(tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    log = tagged_copy(tmp_path / "a.tlog", 1)
    argv = ["batch", str(log), *args]
    if "--out" not in args:
        argv += ["--out", "r.csv"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "r.csv").exists()


def test_an_unreachable_scheduler_fails_before_the_table_is_touched(tmp_path):
    from auditor.core.errors import ConfigError

    out = tmp_path / "r.csv"
    with pytest.raises(ConfigError, match="--scheduler tcp://127.0.0.1:1: cannot connect"):
        run_batch([SAMPLE], out=out, scheduler="tcp://127.0.0.1:1", connect_timeout=0.5)
    assert not out.exists()


def test_cli_no_logs_and_a_foreign_table_exit_2(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["batch", str(tmp_path / "empty"), "--out", str(tmp_path / "r.csv")]) == 2
    assert "no logs found" in capsys.readouterr().err
    foreign = tmp_path / "other.csv"
    foreign.write_text("a,b\n1,2\n")
    assert main(["batch", str(SAMPLE), "--out", str(foreign)]) == 2
    assert "not an auditor batch results table" in capsys.readouterr().err
    assert foreign.read_text() == "a,b\n1,2\n"


def test_progress_line_counts():
    import io

    from auditor.core.recorder import ProgressLine

    buf = io.StringIO()
    rec = Recorder(ProgressLine(buf))
    rec.step(0, 4, {"pass": 0, "fail": 0, "error": 0})
    rec.step(4, 4, {"pass": 2, "fail": 1, "error": 1})
    rec.listener.close()
    last = buf.getvalue().split("\r\x1b[K")[-1]
    assert last.startswith("[" + "#" * ProgressLine.WIDTH + "] 4/4  pass 2  fail 1  error 1")
    assert last.endswith("\n")  # the bar stays on the terminal


def test_cli_with_optimal_fills_the_reference_column_and_keys_it(tmp_path, capsys):
    """``batch --with-optimal``: each row's ``optimal_total_thr`` is the report's ``fidelity.optimal``
    (the reference is check --with-optimal, in this process, on the same log); without the option the
    column is NaN and the configuration hash differs, so a resumed table audits it again."""
    import _hostile as H

    from auditor.run import RunConfig, run_check

    log = H.tlog_corpus(4.0).write(tmp_path / "head.tlog")
    out = tmp_path / "t.csv"
    assert main(["batch", str(log), "--out", str(out), "--workers", "1", "--no-suggest", "--with-optimal", "-q"]) in (
        0,
        1,
    )
    row = read_table(out).iloc[0]
    d = run_check(log, RunConfig(suggest=False, series=False, with_optimal=True)).result.to_dict()
    assert row.with_optimal and row.optimal_total_thr == d["fidelity"]["optimal"]["total_thr"]
    plain = run_batch([log], out=tmp_path / "p.csv", workers=1, suggest=False).table.iloc[0]
    assert not plain.with_optimal and np.isnan(plain.optimal_total_thr) and plain.config_hash != row.config_hash
