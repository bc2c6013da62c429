"""Hostile bytes: the CLI refuses or audits them in bounded memory, with one line, never a traceback.

Each case runs ``python -m auditor check FILE --no-suggest`` (and ``inspect``
for some) in a subprocess under ``resource.setrlimit``:

- ``RLIMIT_AS`` = 1 GiB of address space. A normal audit of the 0.7 MB sample
  passes under 0.75 GiB (numpy, scipy and pymavlink's dialect reserve most of
  that), while the old readers built arrays many times the file's size
  (one int64 per candidate byte, and 89-byte rows per chance FMT header):
  under this limit they died with a MemoryError traceback (exit 1) on the
  8 MiB of 0xFE and the 12 MiB of ``A3 95 80`` used here (measured; their
  full-size versions took 6.3 GB and 3.2 GB);
- ``RLIMIT_CPU`` = 60 s, so a Python loop over chance records (the old FMT
  parse of ``A3 95 80`` took 35 s of CPU at 12 MiB) is a kill, not a slow pass.

A MemoryError or a kill fails the test, as does a second stderr line. The
full-size patterns are in ``benchmarks/bench_hostile.py``.
"""

import importlib.util
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auditor.core.errors import LogFormatError
from auditor.logs.dataflash import FORMAT_CHARS, DataflashFormat, _plausible_fmt, _text
from auditor.logs.tlog import BLOCK_BYTES, STAMP_LEN, read_tlog_frames, scan_tlog
from auditor.logs.tlog_reader import open_tlog

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "logs"
AS_LIMIT = 1 << 30
CPU_LIMIT_S = 60
MB = 1 << 20

_spec = importlib.util.spec_from_file_location("bench_hostile", ROOT / "benchmarks" / "bench_hostile.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _limits():
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_LIMIT_S, CPU_LIMIT_S))


def cli(*args):
    """Run the auditor CLI under the limits; (exit code, stdout, stderr lines)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run(
        [sys.executable, "-m", "auditor", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        preexec_fn=_limits,
        timeout=120,
    )
    return p.returncode, p.stdout, p.stderr.strip().splitlines()


def assert_refused(args, *words):
    rc, _, err = cli(*args)
    assert rc == 2, (rc, err[-5:])
    assert len(err) == 1, err[:5]
    assert err[0].startswith("auditor: error: ") and "Traceback" not in err[0]
    for w in words:
        assert w in err[0], err[0]
    return err[0]


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    files = bench.write_patterns(folder, 4.0, ["random.tlog"])
    files["fe.tlog"] = folder / "fe.tlog"
    files["fe.tlog"].write_bytes(b"\xfe" * (8 * MB))
    files["a39580.bin"] = folder / "a39580.bin"
    files["a39580.bin"].write_bytes(b"\xa3\x95\x80" * (4 * MB))
    return files


def test_a_run_of_0xfe_is_refused_within_the_limits(hostile):
    line = assert_refused(["check", hostile["fe.tlog"], "--no-suggest"], "fe.tlog", "no valid MAVLink frame")
    assert "not checked" in line  # says why so many candidates were left


def test_repeated_fmt_headers_are_refused_within_the_limits(hostile):
    assert_refused(["inspect", hostile["a39580.bin"]], "a39580.bin", "no DataFlash data records", "FMT record(s)")


def test_random_bytes_are_not_a_vehicle(hostile, tmp_path):
    """Random bytes hold a few chance CRC matches (about one per 65536
    candidates); isolated valid frames, chained to no other record, are not a
    vehicle's log. Three real ATTITUDE records planted in random bytes stand
    for them here."""

    fr = read_tlog_frames(ROOT / "samples" / "flight.tlog")
    att = np.flatnonzero(fr.msgid == 30)[:3]
    junk = np.frombuffer(hostile["random.tlog"].read_bytes(), np.uint8)
    parts, at = [], 0
    for i in att:
        s, e = fr.start[i] - STAMP_LEN, fr.start[i] + fr.hdr[i] + fr.plen[i] + 2
        parts += [junk[at : at + 100_000], fr.data[s:e]]
        at += 100_000
    parts.append(junk[at:])
    p = tmp_path / "planted.tlog"
    np.concatenate(parts).tofile(p)
    line = assert_refused(["check", p, "--no-suggest"], "planted.tlog", "holds no MAVLink telemetry log")
    assert "3 CRC-valid frame(s)" in line and "system" not in line

    with pytest.raises(LogFormatError, match="MAVLink") as e:  # in-process: the CLI path is the one above
        open_tlog(hostile["random.tlog"])
    assert "system" not in str(e.value)


def test_dev_zero_is_not_a_regular_file():
    assert_refused(["inspect", "/dev/zero"], "/dev/zero: not a regular file")


def test_a_20_byte_ulog_is_truncated(tmp_path):
    p = tmp_path / "tiny.ulg"
    # the ULog file header (magic, version, start time), then the first 4 bytes of a 40-byte flag-bits message
    p.write_bytes(b"ULog\x01\x12\x35\x01" + (1000).to_bytes(8, "little") + b"\x28\x00B\x00")
    assert_refused(["check", p, "--no-suggest"], "tiny.ulg", "truncated")


def test_dataflash_parse_of_flipped_bytes_is_bounded(tmp_path):
    """The reader's share of the 1 % flipped DataFlash case: records and streams
    come out bounded, with damaged records dropped and counted (the corrupt
    stamps are the time base's to drop; the CLI case below covers both)."""
    p = tmp_path / "flipped.bin"
    p.write_bytes(bench.flip(bench.dataflash_log(seconds=120.0), 0.01, start=267))
    code = (
        "import sys; from auditor.logs.dataflash import read_dataflash, dataflash_streams, damage_warnings\n"
        "from auditor.logs.sanity import implausible_warnings\n"
        "log = read_dataflash(sys.argv[1]); d = {}; s = dataflash_streams(log, d)\n"
        "notes = damage_warnings(log) + implausible_warnings(d)\n"
        "print(len(log), log.skipped_bytes, s['attitude'].t_s.shape[0]); print(*notes, sep='\\n')"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, env=env,
                       preexec_fn=_limits, timeout=120)  # fmt: skip
    assert r.returncode == 0 and not r.stderr, r.stderr[-2000:]
    n, skipped, n_att = map(int, r.stdout.splitlines()[0].split())
    assert n > 0.8 * 2 * 6000 and 0 < skipped < 0.2 * p.stat().st_size and n_att > 0.8 * 6000
    assert any("skipped" in w for w in r.stdout.splitlines()[1:])


def test_flipped_dataflash_audits_within_the_limits(tmp_path):
    p = tmp_path / "flipped.bin"
    p.write_bytes(bench.flip(bench.dataflash_log(seconds=120.0), 0.01, start=267))
    rc, _, err = cli("check", p, "--no-suggest")
    assert rc in (0, 1) and not any("Traceback" in e for e in err), err[-5:]
    assert any("dropped as physically implausible" in e and "ATT records" in e for e in err), err


@pytest.mark.skipif(not (SHARED / "quad_real_auavx21_px4.ulg").is_file(), reason="../shared/logs is absent")
def test_a_ulog_cut_at_a_third_warns_of_truncation(tmp_path):
    raw = (SHARED / "quad_real_auavx21_px4.ulg").read_bytes()
    p = tmp_path / "cut.ulg"
    p.write_bytes(raw[: len(raw) // 3])
    rc, out, err = cli("inspect", p, "--json")
    assert rc == 0, err[-5:]
    warns = json.loads(out)["warnings"]
    assert any("truncated" in w for w in warns), warns


@pytest.mark.skipif(not (SHARED / "quad_real_auavx21_px4.ulg").is_file(), reason="../shared/logs is absent")
def test_pyulog_prints_become_warnings_and_inspect_json_stays_json(tmp_path):
    """pyulog prints to stdout on damage; the reader captures it as warnings."""
    raw = (SHARED / "quad_real_auavx21_px4.ulg").read_bytes()
    p = tmp_path / "flipped.ulg"
    p.write_bytes(bench.flip(raw, 0.01, start=len(raw) // 4))
    rc, out, err = cli("inspect", p, "--json")
    assert rc in (0, 2) and not err, err[-5:]
    warns = json.loads(out)["warnings"]
    assert any(w.startswith("pyulog: ") for w in warns) and len(warns) < 20, warns
    assert sum("dropped as physically implausible" in w for w in warns) == 1, warns


def test_vectorised_fmt_check_equals_building_the_layout():
    """The vectorised FMT checks accept exactly the rows whose layout builds,
    on rows mutated from valid ones (duplicate column names aside, which only
    the Python build can see)."""

    rng = np.random.default_rng(3)
    base = np.frombuffer(bench.dataflash_log(seconds=0.02)[: 3 * 89], np.uint8).reshape(3, 89)
    rows = np.repeat(base, 700, axis=0).copy()
    for r in rows[3:]:
        k = rng.integers(1, 4)
        r[rng.integers(4, 89, k)] = rng.choice(np.frombuffer(b"\0,ABfQBIhH a\xff", np.uint8), k)
    got = _plausible_fmt(rows)
    want, dup = np.zeros(got.shape, bool), np.zeros(got.shape, bool)
    for i, r in enumerate(rows):
        fmt, cols = _text(bytes(r[9:25])), _text(bytes(r[25:89]))
        columns = tuple(x for x in cols.split(",") if x) if cols else ()
        ok = len(columns) == len(fmt) and all(ch in FORMAT_CHARS for ch in fmt)
        dup[i] = len(set(columns)) < len(columns)
        if ok and not dup[i]:
            ok = DataflashFormat(1, "X", int(r[4]), fmt, columns).dtype.itemsize == int(r[4]) - 3
        want[i] = ok
    np.testing.assert_array_equal(got[~dup], want[~dup])
    assert 100 < np.count_nonzero(got) < rows.shape[0] - 100  # both kinds were tried


def test_dense_marker_blocks_leave_real_records_intact():
    """A run of 0xFE inside a real tlog costs only its own candidates: every
    record outside it is read, the run is counted as skipped and unchecked."""

    data = np.fromfile(ROOT / "samples" / "flight.tlog", np.uint8)
    clean = scan_tlog(data, "flight.tlog")
    ends = clean.start + clean.hdr + clean.plen + 2 + np.where(clean.signed, 13, 0)
    k = int(clean.start[len(clean) // 2]) - STAMP_LEN  # a record boundary
    run = np.full(BLOCK_BYTES + 12345, 0xFE, np.uint8)
    got = scan_tlog(np.concatenate((data[:k], run, data[k:])), "run.tlog")
    want = np.concatenate((clean.start[ends <= k], clean.start[clean.start - STAMP_LEN >= k] + run.size))
    assert np.setdiff1d(want, got.start).size == 0
    assert got.skipped_bytes >= run.size and got.unchecked_candidates > run.size // 2
    assert got.chained >= len(clean) - 2
