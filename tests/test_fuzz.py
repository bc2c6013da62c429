"""Fuzzing: hostile and odd logs never crash, never blow up, never pass silently.

Property-based (hypothesis) fuzzing of every reader (``read_flight``,
``inspect_log``) and of ``check`` / ``inspect`` through ``auditor.cli.main``,
on random bytes and on truncations, byte flips, inserted garbage and
duplicated or reordered records of valid tlog, DataFlash, ULog and CSV files
(``tests/_hostile.py``), plus every hostile case of issue 13 as an explicit
seed.

What every run must satisfy:

- a reader returns a FlightSeries or raises LogFormatError naming the file;
  the command line exits 0, 1 or 2, prints no traceback, and on exit 2 prints
  exactly one stderr line, ``auditor: error: ...``, naming the file or the
  option (numpy/scipy warnings count as stderr lines; on exit 0/1 every
  stderr line is an ``auditor: warning:``); exit 2 leaves no report behind;
- damage is said: a file whose records were cut or corrupted and that is
  still read carries a warning with ``skipped`` / ``truncat`` / ``corrupt``
  (or ``not decoded``, for a frame whose id a flip changed); a tlog,
  DataFlash or ULog file truncated after T s of flight is read up to about
  T s;
- time is not invented: records duplicated, reordered or corrupted in place
  never make the series longer than the clean file's (plus a tolerance);
- memory is bounded. In-process, two guards: tracemalloc's peak per reader
  call stays under ``16 MB + 64 x the input size`` (a clean read needs about
  6 x), and every call runs under ``RLIMIT_AS`` = the process's current
  address space + 1 GiB, so a runaway allocation is a MemoryError (a failed
  example) instead of a killed test run. tracemalloc sees numpy's buffers, so
  the first guard is proportional and deterministic; the second catches what
  tracemalloc cannot (C allocations outside numpy). The section-2 patterns
  (1-3 MB) run in forked children of one server process
  (``tests/_hostile.py serve``) under ``RLIMIT_AS`` = 2 GiB or the address
  space of a normal audit + 1 GiB, whichever is larger (measured first, in
  ``test_normal_run_fits_the_limit``); each reports exit code, stderr, peak
  RSS (``ru_maxrss``) and CPU time (not wall time: the machines are shared),
  and must stay under 1 GB peak RSS and 15 s of CPU, and under its share of
  them (size / 50 MB, above a small audit, plus 64 MB and 2 s of slack).

Profiles: the tests here run by default with a short, reproducible hypothesis
profile (``derandomize=True``, no example database, 25 examples per
property; under a minute on two cores while everything passes: a failing
property costs more, as hypothesis shrinks it). The long profile (thousands
of examples) is behind the ``fuzz_long`` marker, deselected by default::

    pytest -m fuzz_long tests/test_fuzz.py       # the long profile only
    python benchmarks/bench_fuzz.py --examples 5000

(pytest keeps the last ``-m``, so ``-m fuzz_long`` replaces the default
``-m "not fuzz_long"`` of pyproject.toml.)
"""

import contextlib
import functools
import io
import json
import os
import re
import resource
import subprocess
import sys
import time
import tracemalloc
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
import _hostile as H  # noqa: E402
from hypothesis import HealthCheck, Phase, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from auditor.cli import main  # noqa: E402
from auditor.core.errors import LogFormatError  # noqa: E402
from auditor.logs import inspect_log, read_flight  # noqa: E402
from auditor.logs.dataflash import scan_dataflash  # noqa: E402

KINDS = ("tlog", "bin", "ulg", "csv")
GIB = 1 << 30
# "not decoded": a flipped id makes a frame of an id the dialect lacks, which cannot be CRC-checked
DAMAGE_WORDS = re.compile(r"skipped|truncat|corrupt|not decoded", re.I)
ORDER_WORDS = re.compile(r"step|order|stale|sort|dropped|duplicate|reset|outlier", re.I)
IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)

_COMMON = dict(deadline=None, database=None, derandomize=True, print_blob=True,
               phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target, Phase.shrink],
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.function_scoped_fixture])  # fmt: skip
SHORT = settings(max_examples=int(os.environ.get("AUDITOR_FUZZ_EXAMPLES", "25")), **_COMMON)
LONG = settings(max_examples=int(os.environ.get("AUDITOR_FUZZ_LONG_EXAMPLES", "2000")), **_COMMON)


# --------------------------------------------------------------------------- cases


@dataclass(frozen=True)
class Case:
    """One fuzzed file: its bytes, its suffix, and what the readers owe it.

    Attributes
    ----------
    kind : str
        Suffix without the dot (``tlog``, ``bin``, ``ulg``, ``csv``, ``dat``).
    data : bytes
    what : str
        The mutations, in words (shown when a property fails).
    damaged : bool
        A record was cut or corrupted in a way the format can detect: a
        series read from it must carry a damage warning.
    time_bound_s : float or None
        The series may not be longer than this (None: no bound).
    min_duration_s : float or None
        A pure truncation that left this much flight: the series must be
        read and last at least this long.
    """

    kind: str
    data: bytes = field(repr=False)
    what: str = ""
    damaged: bool = False
    time_bound_s: float | None = None
    min_duration_s: float | None = None

    def __repr__(self):
        return f"Case({self.kind}, {len(self.data)} bytes: {self.what})"

    def write(self, folder: Path, stem: str = "fuzz") -> Path:
        p = folder / f"{stem}.{self.kind}"
        p.write_bytes(self.data)
        return p


def _record_times(c: H.Corpus) -> np.ndarray:
    """Per record, the flight time it carries (s from the series start; nan for records with no clock)."""
    if c.kind == "tlog":
        t = np.array([H.receive_s(r) for r in c.records])
        return t - t[0] - 0.02
    if c.kind == "csv":
        return np.array([i["t"] for i in c.record_info])
    if c.kind == "bin":
        return np.array([int.from_bytes(r[3:11], "little") * 1e-6 - 31.0 for r in c.records])
    return np.array([int.from_bytes(r[5:13], "little") * 1e-6 - 31.0 for r in c.records])  # ULog D: size,type,id,ts


def _flip_detectable(c: H.Corpus, records, pos: int) -> bool:
    """Whether a changed byte at ``pos`` of ``prefix + records`` must be noticed by the reader."""
    if c.kind not in ("tlog", "bin"):
        return False  # ULog has no checksum; a CSV digit can change silently
    ends = np.cumsum([len(c.prefix)] + [len(r) for r in records])
    starts = ends - np.array([len(c.prefix)] + [len(r) for r in records])
    i = int(np.searchsorted(ends, pos, side="right"))
    if i == 0:  # in the prefix: only DataFlash has one (FMT, PARM, MSG records, 89 bytes for FMT)
        return False
    off = pos - int(starts[i])
    if c.kind == "tlog":
        return off >= H.STAMP_LEN  # the MAVLink CRC covers everything but the stamp
    return off < 2  # DataFlash: a broken A3 95 header loses the record; payload bytes are unchecked


@st.composite
def mutated(draw, kinds=KINDS):
    """A valid corpus file with a record-level and/or a byte-level mutation."""
    kind = draw(st.sampled_from(kinds))
    c = H.corpus(kind)
    recs = list(c.records)
    n = len(recs)
    what = [kind]
    rec_op = draw(st.sampled_from(["none", "none", "duplicate", "move", "swap", "shuffle"]))
    if rec_op == "duplicate":
        i = draw(st.integers(0, n - 1))
        k = draw(st.integers(1, min(80, n - i)))
        j = draw(st.integers(0, n))
        recs[j:j] = recs[i : i + k]
        what.append(f"records {i}..{i + k} duplicated at {j}")
    elif rec_op == "move":
        i = draw(st.integers(0, n - 1))
        k = draw(st.integers(1, min(80, n - i)))
        block = recs[i : i + k]
        del recs[i : i + k]
        j = draw(st.integers(0, len(recs)))
        recs[j:j] = block
        what.append(f"records {i}..{i + k} moved to {j}")
    elif rec_op == "swap":
        i, j = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
        recs[i], recs[j] = recs[j], recs[i]
        what.append(f"records {i} and {j} swapped")
    elif rec_op == "shuffle":
        i = draw(st.integers(0, n - 2))
        k = draw(st.integers(2, min(400, n - i)))
        perm = draw(st.permutations(range(k)))
        recs[i : i + k] = [recs[i + p] for p in perm]
        what.append(f"records {i}..{i + k} shuffled")
    data = c.with_records(recs)
    ends = np.cumsum([len(c.prefix)] + [len(r) for r in recs])
    damaged, min_dur = False, None
    byte_op = draw(st.sampled_from(["none", "truncate", "truncate", "flip", "flip", "insert"]))
    if rec_op == "none" and byte_op == "none":
        byte_op = "truncate"
    flipped_time = False
    if byte_op == "truncate":
        cut = draw(st.integers(0, len(data) - 1))
        data = data[:cut]
        whole = int(np.count_nonzero(ends[1:] <= cut)) if cut >= ends[0] else -1
        damaged = kind != "csv" and cut not in ends and cut > 0
        what.append(f"cut at {cut} of {len(c.data())} bytes")
        if rec_op == "none" and whole > 0 and kind != "csv":  # a CSV's partial last row may be refused outright
            t = _record_times(c)[:whole]
            t = t[np.isfinite(t)]
            left = float(t.max()) if t.size else 0.0
            if left > 1.5:
                min_dur = left - 0.5  # the slowest source (ATT at 10 Hz) may end a little earlier
    elif byte_op == "flip":
        k = draw(st.integers(1, 4))
        pos = draw(st.lists(st.integers(0, len(data) - 1), min_size=k, max_size=k, unique=True))
        xor = draw(st.lists(st.integers(1, 255), min_size=k, max_size=k))
        a = bytearray(data)
        for p, x in zip(pos, xor):
            a[p] ^= x
        data = bytes(a)
        damaged = any(_flip_detectable(c, recs, p) for p in pos)
        flipped_time = kind == "csv"
        what.append(f"bytes {pos} xor {xor}")
    elif byte_op == "insert":
        j = draw(st.integers(0, len(recs)))
        junk = draw(st.binary(min_size=1, max_size=64))
        at = int(ends[j]) if j < len(ends) else len(data)
        data = data[:at] + junk + data[at:]
        damaged = kind == "tlog" or (kind == "bin" and b"\xa3\x95" not in junk and b"\xa3" not in junk[-1:])
        what.append(f"{len(junk)} junk bytes inserted at {at}")
    bound = None if flipped_time else c.duration_s + max(1.0, 0.1 * c.duration_s)
    return Case(kind, data, "; ".join(what), damaged=damaged, time_bound_s=bound, min_duration_s=min_dur)


MAGICS = {"": b"", "ulog": H.ULOG_MAGIC + b"\x01", "fmt": b"\xa3\x95\x80", "csv": b"t,roll,pitch,yaw,p,q,r,fx,fy,fz\n",
          "mav1": b"\xfe", "mav2": b"\xfd"}  # fmt: skip


@st.composite
def random_files(draw):
    """Random bytes, optionally behind a format's magic, under any suffix."""
    kind = draw(st.sampled_from(KINDS + ("dat",)))
    magic = draw(st.sampled_from(sorted(MAGICS)))
    body = draw(st.binary(min_size=0, max_size=3000))
    return Case(kind, MAGICS[magic] + body, f"{len(body)} random bytes behind magic {magic!r} named .{kind}")


# --------------------------------------------------------------------------- guards


@contextlib.contextmanager
def address_space_limit(margin: int = GIB):
    """RLIMIT_AS (soft) = this process's current address space + ``margin``, restored after."""
    vm = 0
    for ln in Path("/proc/self/status").read_text().splitlines():
        if ln.startswith("VmSize:"):
            vm = int(ln.split()[1]) * 1024
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    want = vm + margin
    if hard != resource.RLIM_INFINITY:
        want = min(want, hard)
    resource.setrlimit(resource.RLIMIT_AS, (want, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def read_bound(nbytes: int) -> int:
    """Largest tracemalloc peak a reader call may reach on an input of ``nbytes``."""
    return 16_000_000 + 64 * nbytes


@dataclass
class Read:
    series: object = None
    error: Exception | None = None
    peak: int = 0
    cpu_s: float = 0.0


def guarded(fn, path: Path) -> Read:
    """Call ``fn(path)`` under both memory guards; return what happened (any exception kept)."""
    out = Read()
    sink = io.StringIO()
    tracemalloc.start()
    t0 = time.process_time()
    try:
        with address_space_limit(), contextlib.redirect_stdout(sink), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out.series = fn(path)
    except Exception as e:  # kept and judged by the caller
        out.error = e
    finally:
        out.cpu_s = time.process_time() - t0
        out.peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return out


def assert_reader_contract(case: Case, path: Path, r: Read, what: str):
    """The properties every reader call must satisfy (see the module docstring)."""
    ctx = f"{what} on {case.what}"
    if r.error is not None:
        assert isinstance(r.error, LogFormatError), f"{ctx}: raised {type(r.error).__name__}: {r.error}"
        assert path.name in str(r.error), f"{ctx}: error does not name the file: {r.error}"
    assert r.peak <= read_bound(len(case.data)), f"{ctx}: tracemalloc peak {r.peak / 1e6:.1f} MB"
    assert r.cpu_s < 15, f"{ctx}: took {r.cpu_s:.1f} s of CPU"


def assert_series_contract(case: Case, s, ctx: str):
    t = s.t_s
    assert t.shape[0] >= 2, f"{ctx}: a series of {t.shape[0]} sample(s) was returned, not refused"
    assert np.all(np.diff(t) > 0), f"{ctx}: time not strictly increasing"
    for name in ("rpy", "omega_body", "f_body"):
        assert np.all(np.isfinite(getattr(s, name))), f"{ctx}: non-finite {name}"
    if case.damaged:
        assert any(DAMAGE_WORDS.search(w) for w in s.warnings), f"{ctx}: damaged but no damage warning: {s.warnings}"
    if case.time_bound_s is not None:
        assert t[-1] <= case.time_bound_s, f"{ctx}: series lasts {t[-1]:.6g} s, the file holds {case.time_bound_s} s"
    if case.min_duration_s is not None:
        assert t[-1] >= case.min_duration_s, f"{ctx}: read {t[-1]:.2f} s of {case.min_duration_s + 0.5:.2f} s"


@dataclass
class Run:
    code: int
    stdout: str
    stderr: list
    exc: str | None
    cpu_s: float


@functools.cache
def _rerun_started() -> None:
    """Start rerun's runtime in this process, outside any address-space limit.

    A process's first recording spawns rerun's threads, and their stacks and malloc arenas reserve
    about 2.6 GB of address space (not memory) once: under a limit set from the address space
    before it, the spawn fails (EAGAIN) or not depending on whether an earlier test in the same
    worker recorded. Started here, every ``--rrd`` run is limited the same way, whatever ran first.
    """
    import rerun as rr

    rec = rr.RecordingStream("auditor-fuzz-warm-up", send_properties=False)
    stream = rr.binary_stream(rec)
    rec.log("x", rr.Scalars(0.0))
    stream.read(flush=True)
    rec.disconnect()


def run_cli(argv) -> Run:
    """``auditor.cli.main(argv)`` in-process, as a user sees it: exit code, stdout, stderr lines."""
    if "--rrd" in argv:
        _rerun_started()
    out, err = io.StringIO(), io.StringIO()
    exc = None
    t0 = time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with address_space_limit(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = int(main(argv))
            except BaseException as e:  # the console script would print a traceback and exit 1
                code, exc = 1, f"{type(e).__name__}: {e}"
    cpu = time.process_time() - t0
    lines = err.getvalue().splitlines()
    lines += [f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}" for w in caught
              if not issubclass(w.category, IGNORED_WARNINGS)]  # fmt: skip
    if exc:
        lines.append(f"Traceback (most recent call last): ... {exc}")
    return Run(code, out.getvalue(), lines, exc, cpu)


#: One error line: ``auditor: error: ...``, or argparse's ``auditor COMMAND: error: ...`` for an option.
ERROR_LINE = re.compile(r"auditor( [a-z]+)*: error: ")


def assert_cli_contract(run: Run, ctx: str, names=()):
    """Exit 0/1/2, no traceback, exit 2 = one ``auditor: error:`` line naming one of ``names``."""
    err = "\n".join(run.stderr)
    assert run.exc is None, f"{ctx}: uncaught {run.exc}"
    assert "Traceback" not in err, f"{ctx}: traceback on stderr"
    assert run.code in (0, 1, 2), f"{ctx}: exit {run.code}; stderr: {err[:500]}"
    if run.code == 2:
        assert len(run.stderr) == 1, f"{ctx}: exit 2 with {len(run.stderr)} stderr lines: {run.stderr[:6]}"
        assert ERROR_LINE.match(run.stderr[0]), f"{ctx}: {run.stderr[0]}"
        if names:
            assert any(n in run.stderr[0] for n in names), f"{ctx}: error names none of {names}: {run.stderr[0]}"
    else:
        bad = [ln for ln in run.stderr if not ln.startswith("auditor: warning:")]
        assert not bad, f"{ctx}: exit {run.code} with stray stderr lines: {bad[:4]}"
    assert run.cpu_s < 30, f"{ctx}: took {run.cpu_s:.1f} s of CPU"


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


# --------------------------------------------------------------------------- the corpus itself


@pytest.mark.parametrize("kind", KINDS)
def test_corpus_is_valid_and_clean(kind, work):
    """Each clean corpus file reads with no warning but the known slow-ATT note, and checks with exit 0 or 1."""
    c = H.corpus(kind)
    p = work / f"clean.{kind}"
    p.write_bytes(c.data())
    s = read_flight(p)
    assert abs(s.t_s[-1] - c.duration_s) < 0.1
    assert not [w for w in s.warnings if DAMAGE_WORDS.search(w) or ORDER_WORDS.search(w)]
    run = run_cli(["check", str(p), "--no-suggest", "-q"])
    assert_cli_contract(run, f"clean {kind}")
    assert run.code in (0, 1)


def test_tlog_split_is_exact():
    assert b"".join(H.sample_records()) == H.SAMPLE.read_bytes()
    assert all(H.tlog_msgid(r) in (0, 1, 2, 27, 30, 33, 74, 116) for r in H.sample_records())


def test_bin_and_ulog_corpora_read_by_the_reference_parsers(work):
    from pymavlink.DFReader import DFReader_binary
    from pyulog import ULog

    p = work / "ref.bin"
    p.write_bytes(H.bin_corpus().data())
    df, n = DFReader_binary(str(p)), {}
    while (m := df.recv_msg()) is not None:
        n[m.get_type()] = n.get(m.get_type(), 0) + 1
    assert n["IMU"] == H.bin_corpus().samples and n["ATT"] == (n["IMU"] + 4) // 5
    q = work / "ref.ulg"
    q.write_bytes(H.ulg_corpus().data())
    counts = {d.name: d.data["timestamp"].shape[0] for d in ULog(str(q)).data_list}
    assert set(counts.values()) == {H.ulg_corpus().samples} and len(counts) == 3


# --------------------------------------------------------------------------- readers


def _reader_property(case, work):
    path = case.write(work)
    for fn in (read_flight, inspect_log):
        r = guarded(fn, path)
        assert_reader_contract(case, path, r, fn.__name__)
        if fn is read_flight and r.series is not None:
            assert_series_contract(case, r.series, f"read_flight on {case.what}")
        if fn is read_flight and r.series is None and case.min_duration_s is not None:
            pytest.fail(f"read_flight on {case.what}: refused a log with {case.min_duration_s + 0.5:.1f} s intact: "
                        f"{r.error}")  # fmt: skip
        if fn is inspect_log and r.series is not None:
            json.dumps(r.series.to_dict())


@SHORT
@given(case=mutated())
def test_readers_on_mutated_logs(case, work):
    _reader_property(case, work)


@SHORT
@given(case=random_files())
@example(case=Case("ulg", H.ULOG_MAGIC + b"\x01" + bytes(12), "20-byte ULog"))
@example(case=Case("tlog", H.ff_run(4000), "0xFE run"))
@example(case=Case("bin", H.fmt_run(4000), "A3 95 80 run"))
@example(case=Case("csv", b"t,roll,pitch,yaw,p,q,r,fx,fy,fz\n", "header-only CSV"))
def test_readers_on_random_bytes(case, work):
    _reader_property(case, work)


# --------------------------------------------------------------------------- the command line


def _check_property(case, work, suggest=False):
    path = case.write(work, "cli")
    report = work / "cli-report.json"
    report.unlink(missing_ok=True)
    argv = ["check", str(path), "-q", "--json", str(report)] + ([] if suggest else ["--no-suggest"])
    run = run_cli(argv)
    ctx = f"check on {case.what}"
    assert_cli_contract(run, ctx, names=(path.name,))
    if run.code == 2:
        assert not report.exists(), f"{ctx}: exit 2 left {report.name} behind"
    else:
        assert report.exists(), f"{ctx}: exit {run.code} without the JSON report"
        if case.damaged:
            assert any(DAMAGE_WORDS.search(ln) for ln in run.stderr), f"{ctx}: damaged, no warning: {run.stderr}"
        d = json.loads(report.read_text())
        if case.time_bound_s is not None:
            dur = float(d.get("duration_s", d.get("flight", {}).get("duration_s", 0.0)) or 0.0)
            assert dur <= case.time_bound_s, f"{ctx}: report claims {dur} s"
    return run


@SHORT
@given(case=mutated())
def test_check_on_mutated_logs(case, work):
    _check_property(case, work)


@settings(SHORT, max_examples=max(3, SHORT.max_examples // 8))
@given(case=mutated())
def test_check_with_suggest_on_mutated_logs(case, work):
    _check_property(case, work, suggest=True)


@SHORT
@given(case=random_files())
def test_check_on_random_bytes(case, work):
    _check_property(case, work)


@SHORT
@given(case=st.one_of(mutated(), random_files()))
def test_inspect_json_on_any_file(case, work):
    """``inspect --json`` prints one JSON document whatever the file (pyulog's prints included)."""
    path = case.write(work, "insp")
    run = run_cli(["inspect", str(path), "--json"])
    ctx = f"inspect --json on {case.what}"
    assert_cli_contract(run, ctx, names=(path.name,))
    if run.code == 0:
        try:
            json.loads(run.stdout)
        except ValueError as e:
            pytest.fail(f"{ctx}: stdout is not JSON ({e}): {run.stdout[:200]!r}")


# --------------------------------------------------------------------------- the long profile


def _long(fn, strategy):
    return pytest.mark.fuzz_long(LONG(given(case=strategy)(fn)))


test_long_readers_on_mutated_logs = _long(_reader_property, mutated())
test_long_readers_on_random_bytes = _long(_reader_property, random_files())
test_long_check_on_mutated_logs = _long(_check_property, mutated())
test_long_check_on_random_bytes = _long(_check_property, random_files())


# --------------------------------------------------------------------------- seeds: issue 13, section 1 (time base)


def _tlog_restamped(select, shift_s):
    """The tlog corpus with the vehicle clock of the clocked records ``select(i, rec)`` moved by ``shift_s(boot_s)``."""
    out = []
    for i, r in enumerate(H.tlog_corpus().records):
        b = H.tlog_boot_s(r)
        out.append(H.tlog_restamp(r, shift_s(b)) if b is not None and select(i, r) else r)
    return out


def _with_receive(rec: bytes, receive_s: float) -> bytes:
    return int(round(receive_s * 1e6)).to_bytes(8, "big") + rec[H.STAMP_LEN :]


def s1_reboot_tlog():
    """A reboot half way: the vehicle clock restarts at 0.5 s; the receive clock runs on."""
    c = H.tlog_corpus()
    t0 = H.receive_s(c.records[0])
    mid = next(H.tlog_boot_s(r) for r in c.records if H.receive_s(r) - t0 > c.duration_s / 2 and H.tlog_boot_s(r))
    return b"".join(_tlog_restamped(lambda i, r: H.receive_s(r) - t0 > c.duration_s / 2, lambda b: b - mid + 0.5))


def s1_stale_burst_tlog():
    """1.4 s of frames received again, late (after the frame of 4.4 s): stale duplicates, not a reboot."""
    recs = list(H.tlog_corpus().records)
    t0 = H.receive_s(recs[0])
    burst = [r for r in recs if 3.0 <= H.receive_s(r) - t0 < 4.4]
    j = next(i for i, r in enumerate(recs) if H.receive_s(r) - t0 >= 4.4)
    at = H.receive_s(recs[j])
    recs[j + 1 : j + 1] = [_with_receive(r, at + 1e-4 * k) for k, r in enumerate(burst)]
    return b"".join(recs)


def s1_absurd_stamp_tlog():
    """One CRC-valid ATTITUDE frame at about 4 s stamped 4e6 s ahead."""
    c = H.tlog_corpus()
    t0 = H.receive_s(c.records[0])
    k = next(i for i, r in enumerate(c.records) if H.tlog_msgid(r) == H.ATTITUDE and H.receive_s(r) - t0 > 4.0)
    return b"".join(_tlog_restamped(lambda i, r: i == k, lambda b: b + 4e6))


def _bin_retimed(fn):
    c = H.bin_corpus()
    out = []
    for i, r in enumerate(c.records):
        us = int.from_bytes(r[3:11], "little")
        out.append(r[:3] + int(fn(i, us)).to_bytes(8, "little") + r[11:])
    return c.with_records(out)


def s1_absurd_stamp_bin():
    """One IMU record at about 4 s with TimeUS 4e6 s ahead."""
    k = next(i for i, r in enumerate(H.bin_corpus().records) if r[2] == 36 and int.from_bytes(r[3:11], "little") > 35e6)
    return _bin_retimed(lambda i, us: us + 4e12 if i == k else us)


def s1_reboot_bin():
    """TimeUS restarts at 0.5 s half way through the DataFlash log."""
    n = len(H.bin_corpus().records)
    mid = int.from_bytes(H.bin_corpus().records[n // 2][3:11], "little")
    return _bin_retimed(lambda i, us: us - mid + 500_000 if i >= n // 2 else us)


def s1_imu_half_tlog():
    """RAW_IMU and SCALED_IMU2 only in the second half (an IMU stream that starts half way)."""
    c = H.tlog_corpus()
    t0 = H.receive_s(c.records[0])
    return b"".join(
        r
        for r in c.records
        if H.tlog_msgid(r) not in (H.RAW_IMU, H.SCALED_IMU2) or H.receive_s(r) - t0 > c.duration_s / 2
    )


def s1_receive_clock_half_speed_tlog():
    """Receive stamps that run at 0.5 s/s (a ground station clock that is off); the vehicle clock is fine."""
    c = H.tlog_corpus()
    t0 = H.receive_s(c.records[0])
    return b"".join(_with_receive(r, t0 + 0.5 * (H.receive_s(r) - t0)) for r in c.records)


def s1_slow_receive_clock_imu_half_tlog():
    """Receive stamps at 0.2 s/s and an IMU that starts half way: the streams' receive-minus-vehicle medians differ."""
    recs = H.split_tlog(s1_imu_half_tlog())
    t0 = H.receive_s(recs[0])
    return b"".join(_with_receive(r, t0 + 0.2 * (H.receive_s(r) - t0)) for r in recs)


def s1_shuffled_csv():
    c = H.csv_corpus()
    perm = np.random.default_rng(5).permutation(len(c.records))
    return c.with_records([c.records[i] for i in perm])


S1 = {
    # id: (kind, builder, expectations)
    "reboot-tlog": ("tlog", s1_reboot_tlog, dict(words=r"reset|reboot", resets=1, span=(-1.0, 1.0))),
    "stale-burst-tlog": (
        "tlog",
        s1_stale_burst_tlog,
        dict(words=r"stale|dropped|step", span=(-0.02, 0.02), no_gap=True, equal_clean=1e-9),
    ),
    "absurd-stamp-tlog": (
        "tlog",
        s1_absurd_stamp_tlog,
        dict(words=r"outlier|dropped|absurd|stale|step", span=(-0.021, 0.021), equal_clean=0.05),
    ),
    "absurd-stamp-bin": (
        "bin",
        s1_absurd_stamp_bin,
        dict(words=r"outlier|dropped|absurd|stale|step", span=(-0.1, 0.1), equal_clean=0.05),
    ),
    "reboot-bin": ("bin", s1_reboot_bin, dict(words=r"reset|reboot", resets=1, span=(-1.0, 1.0))),
    "imu-half-tlog": ("tlog", s1_imu_half_tlog, dict(span_half=True)),
    "receive-clock-half-speed-tlog": (
        "tlog",
        s1_receive_clock_half_speed_tlog,
        dict(span=(-0.02, 0.02), equal_clean=1e-9),
    ),
    "slow-receive-clock-imu-half-tlog": (
        "tlog",
        s1_slow_receive_clock_imu_half_tlog,
        dict(span_half=True, equal_to=s1_imu_half_tlog),
    ),
    "shuffled-csv": (
        "csv",
        s1_shuffled_csv,
        dict(words=r"sort|order", span=(-0.02, 0.02), equal_clean=1e-9, may_refuse=True),
    ),
}


REAL_BIN = H.SHARED_LOGS / "copter_real_motorfail_ac321.BIN"


def _real_bin_absurd_att(raw: bytes) -> bytes:
    """The real motor-failure log with one ATT record half way stamped 4e6 s ahead (TimeMS, uint32 ms)."""
    log = scan_dataflash(np.frombuffer(raw, dtype=np.uint8), REAL_BIN.name)
    att = log.by_name("ATT")
    starts = log.start[log.type == att.type]
    k = int(starts[starts.shape[0] // 2])
    ms = int.from_bytes(raw[k + 3 : k + 7], "little")
    return raw[: k + 3] + (ms + 4_000_000_000).to_bytes(4, "little") + raw[k + 7 :]


def test_seed_section1_absurd_stamp_real_dataflash(work):
    """Issue 13 section 1: one absurd ATT stamp in the real motor-failure log; the 108 degree roll stays."""
    if not REAL_BIN.exists():
        pytest.skip("../shared/logs is absent")
    raw = REAL_BIN.read_bytes()
    path = work / "absurd-real.BIN"
    path.write_bytes(_real_bin_absurd_att(raw))
    clean = read_flight(REAL_BIN)
    case = Case("bin", path.read_bytes(), "real motor-failure BIN, one ATT stamped +4e6 s",
                time_bound_s=float(clean.t_s[-1]) + 0.2)  # fmt: skip
    r = guarded(read_flight, path)
    assert_reader_contract(case, path, r, "read_flight")
    assert r.series is not None, f"{case.what}: refused: {r.error}"
    assert_series_contract(case, r.series, case.what)
    roll = float(np.degrees(np.abs(r.series.rpy[:, 0]).max()))
    assert roll > 100, f"{case.what}: largest roll {roll:.1f} deg; the motor failure's 108 deg disappeared"
    assert any(re.search(r"outlier|dropped|absurd|stale|step", w, re.I) for w in r.series.warnings), (
        f"{case.what}: no warning about the dropped stamp: {r.series.warnings}"
    )


@pytest.mark.parametrize("fraction", [0.01, 0.001])
@pytest.mark.parametrize("flip_seed", [1, 2, 3, 4])
def test_seed_real_dataflash_flipped(flip_seed, fraction, work):
    """Issue 13 sections 1-2: the real DataFlash log with 1 % / 0.1 % of its bytes flipped (corrupt TimeMS values)."""
    if not REAL_BIN.exists():
        pytest.skip("../shared/logs is absent")
    clean = read_flight(REAL_BIN)
    path = work / f"flipped-{flip_seed}-{fraction}.BIN"
    path.write_bytes(H.flipped(REAL_BIN.read_bytes(), fraction, seed=flip_seed))
    case = Case("bin", path.read_bytes(), f"real motor-failure BIN, {fraction:.1%} of bytes flipped (seed {flip_seed})",
                damaged=True, time_bound_s=float(clean.t_s[-1]) * 1.1)  # fmt: skip
    r = guarded(read_flight, path)
    assert_reader_contract(case, path, r, "read_flight")
    if r.series is not None:
        assert_series_contract(case, r.series, case.what)


@pytest.mark.parametrize("seed", sorted(S1))
def test_seed_section1_time_base(seed, work):
    """Issue 13 section 1: the same vehicle stamp is the same t; stale, absurd and reordered samples invent no time."""
    kind, build, exp = S1[seed]
    case = Case(kind, build(), seed)
    path = case.write(work, seed)
    clean = read_flight(_clean(work, kind))
    r = guarded(read_flight, path)
    assert_reader_contract(case, path, r, "read_flight")
    run = run_cli(["check", str(path), "--no-suggest", "-q"])
    assert_cli_contract(run, f"check on {seed}", names=(path.name,))
    if r.series is None:
        assert exp.get("may_refuse"), f"{seed}: refused: {r.error}"
        assert run.code == 2
        return
    s = r.series
    assert_series_contract(case, s, seed)
    if "words" in exp:
        found = any(re.search(exp["words"], w, re.I) for w in s.warnings)
        assert found, f"{seed}: no warning ~{exp['words']}: {s.warnings}"
    if "span" in exp:
        lo, hi = exp["span"]
        d = s.t_s[-1] - clean.t_s[-1]
        assert lo <= d <= hi, f"{seed}: series lasts {s.t_s[-1]:.3f} s, the clean file {clean.t_s[-1]:.3f} s"
    if exp.get("span_half"):
        assert abs(s.t_s[-1] - clean.t_s[-1] / 2) < 0.5, f"{seed}: series lasts {s.t_s[-1]:.3f} s"
    if exp.get("no_gap"):
        assert not [w for w in s.warnings if "gap" in w], f"{seed}: a gap was invented: {s.warnings}"
    if "equal_clean" in exp:
        assert len(s) == len(clean), f"{seed}: {len(s)} samples, the clean file {len(clean)}"
        err = float(np.max(np.abs(s.rpy - clean.rpy)))
        assert err <= exp["equal_clean"], f"{seed}: attitude differs from the clean file's by {err:.3g} rad"
        ferr = float(np.max(np.abs(s.f_body - clean.f_body)))
        assert ferr <= 50 * exp["equal_clean"] + 1e-9, f"{seed}: specific force differs by {ferr:.3g} m/s^2"
    if "equal_to" in exp:  # the same vehicle clock as another seed: the same series
        ref_path = work / f"{seed}-ref.{kind}"
        ref_path.write_bytes(exp["equal_to"]())
        ref = read_flight(ref_path)
        assert len(s) == len(ref), f"{seed}: {len(s)} samples, with a normal receive clock {len(ref)}"
        ferr = float(np.max(np.abs(s.f_body - ref.f_body)))
        assert ferr <= 1e-9, f"{seed}: specific force differs from the normal-receive-clock read by {ferr:.3g} m/s^2"
        aerr = float(np.max(np.abs(s.rpy - ref.rpy)))
        assert aerr <= 1e-9, f"{seed}: attitude differs from the normal-receive-clock read by {aerr:.3g} rad"
    if "resets" in exp:
        ins = guarded(inspect_log, path).series
        assert ins is not None and ins.clock.get("resets") == exp["resets"], (
            f"{seed}: inspect counts {ins.clock.get('resets') if ins else None} reset(s), expected {exp['resets']}"
        )


def _clean(work: Path, kind: str) -> Path:
    p = work / f"clean-ref.{kind}"
    if not p.exists():
        p.write_bytes(H.corpus(kind).data())
    return p


# --------------------------------------------------------------------------- seeds: section 3 (one honest line)


def _csv_times(t):
    c = H.csv_corpus()
    rows = [r.split(b",", 1)[1] for r in c.records[: len(t)]]
    return c.prefix + b"".join(f"{x:.12g},".encode() + row for x, row in zip(t, rows))


def s3_files():
    c = H.csv_corpus()
    t = np.array([i["t"] for i in c.record_info])
    dup = c.prefix.rstrip(b"\n") + b",roll\n" + b"".join(r.rstrip(b"\n") + b",0.5\n" for r in c.records)
    return {
        "header-only.csv": c.prefix,
        "two-rows.csv": c.prefix + b"".join(c.records[:2]),
        "t-x-1e6.csv": _csv_times(t * 1e6),
        "dt-1e-9.csv": _csv_times(np.arange(len(t)) * 1e-9),
        "duplicated-column.csv": dup,
        "ulog-20-bytes.ulg": H.ulg_corpus().data()[:20],
        "ulog-cut-at-a-third.ulg": H.ulg_corpus().data()[: len(H.ulg_corpus().data()) // 3],
        "empty.tlog": b"",
        "notes.tlog": b"these are notes, not a flight log\n" * 50,
    }


S3_EXPECT = {
    "header-only.csv": dict(code=2),
    "two-rows.csv": dict(code=(0, 1, 2)),
    "t-x-1e6.csv": dict(code=(0, 1, 2)),
    "dt-1e-9.csv": dict(code=2),
    "duplicated-column.csv": dict(code=2, words=r"roll"),
    "ulog-20-bytes.ulg": dict(code=2, words=r"truncat"),
    "ulog-cut-at-a-third.ulg": dict(code=(0, 1), warn=r"truncat"),
    "empty.tlog": dict(code=2, words=r"empty"),
    "notes.tlog": dict(code=2),
}


@pytest.mark.parametrize("name", sorted(S3_EXPECT))
def test_seed_section3_log_files(name, work):
    """Issue 13 section 3 files: exit 2 is one line naming the file; ``inspect`` says when ``check`` refuses."""
    path = work / name
    path.write_bytes(s3_files()[name])
    exp = S3_EXPECT[name]
    run = run_cli(["check", str(path), "--no-suggest", "-q"])
    ctx = f"check on {name}"
    assert_cli_contract(run, ctx, names=(name,))
    codes = exp["code"] if isinstance(exp["code"], tuple) else (exp["code"],)
    assert run.code in codes, f"{ctx}: exit {run.code}, expected {codes}: {run.stderr[:2]}"
    if "words" in exp and run.code == 2:
        assert re.search(exp["words"], run.stderr[0], re.I), f"{ctx}: {run.stderr[0]}"
    if "warn" in exp and run.code != 2:
        assert any(re.search(exp["warn"], ln, re.I) for ln in run.stderr), f"{ctx}: no ~{exp['warn']} warning"
    r = guarded(read_flight, path)
    assert_reader_contract(Case(path.suffix[1:], s3_files()[name], name), path, r, "read_flight")
    if run.code == 2:
        ins = run_cli(["inspect", str(path)])
        assert_cli_contract(ins, f"inspect on {name}", names=(name,))
        assert ins.code == 2 or "error:" in ins.stdout, f"inspect on {name}: check refuses it, inspect does not say so"


def test_seed_ulog_flipped_data_inspect_json(work):
    """pyulog's prints on damaged data must not break ``inspect --json`` (own ULog, and the real ones when present)."""
    sources = [("own", H.ulg_corpus().data())] + [(p.name, p.read_bytes()) for p in H.shared_ulogs()]
    for label, raw in sources:
        bad = raw[: len(raw) // 2] + H.flipped(raw[len(raw) // 2 :], 0.002, seed=3)
        path = work / f"flipped-{label}.ulg"
        path.write_bytes(bad)
        run = run_cli(["inspect", str(path), "--json"])
        assert_cli_contract(run, f"inspect --json on flipped {label}", names=(path.name,))
        if run.code == 0:
            json.loads(run.stdout)


def test_seed_real_ulog_cut_at_a_third(work):
    """A real ULog cut at a third gets a truncation warning like the other formats."""
    if not H.shared_ulogs():
        pytest.skip("../shared/logs is absent")
    for p in H.shared_ulogs():
        raw = p.read_bytes()
        path = work / f"third-{p.name}"
        path.write_bytes(raw[: len(raw) // 3])
        r = guarded(read_flight, path)
        case = Case("ulg", raw[: len(raw) // 3], f"{p.name} cut at a third", damaged=True)
        assert_reader_contract(case, path, r, "read_flight")
        assert r.series is not None, f"{p.name} cut at a third: refused: {r.error}"
        assert_series_contract(case, r.series, case.what)


def _with_platform(name, **over):
    """An argv builder: ``check`` on the log with a platform file that sets ``over``."""

    def build(work, log):
        p = work / name
        p.write_text(H.platform_toml(**over))
        return ["check", log, "--no-suggest", "-q", "--platform", str(p)]

    return build


S3_OPTIONS = {
    # id: (argv builder(work, log), names the error line must contain one of)
    "platform-mass-1e20": (_with_platform("mass.toml", **{"payload.mass": 10**20}), ("mass.toml",)),
    "platform-base-radius-1e308": (_with_platform("radius.toml", **{"joints.base_radius": "1e308"}), ("radius.toml",)),
    "scale-1e308": (lambda w, log: ["check", log, "--no-suggest", "-q", "--scale", "1e308"], ("--scale",)),
    "export-rate-1e9": (lambda w, log: ["export", log, "--out", str(w / "e.csv"), "--rate", "1e9"], ("--rate",)),
    "export-rate-1e-6": (lambda w, log: ["export", log, "--out", str(w / "e.csv"), "--rate", "1e-6"], ("--rate",)),
    "rrd-dev-full": (lambda w, log: ["check", log, "--no-suggest", "-q", "--rrd", "/dev/full"], ("/dev/full",)),
    "rrd-into-a-folder": (lambda w, log: ["check", log, "--no-suggest", "-q", "--rrd", str(w)], ("fuzz",)),
    "json-dev-full": (lambda w, log: ["check", log, "--no-suggest", "-q", "--json", "/dev/full"], ("/dev/full",)),
}


@pytest.mark.parametrize("seed", sorted(S3_OPTIONS))
def test_seed_section3_options(seed, work):
    """Issue 13 section 3 options and outputs: one line naming the file or option, exit 2, no traceback."""
    log = str(_clean(work, "tlog"))
    build, names = S3_OPTIONS[seed]
    run = run_cli(build(work, log))
    assert_cli_contract(run, seed, names=names)
    assert run.code == 2, f"{seed}: exit {run.code}"


# --------------------------------------------------------------------------- seeds: section 4 (no half files)


def test_seed_section4_outputs_checked_before_the_audit(work):
    """``--html`` into a missing folder is refused before the audit, and no other report of the run is left."""
    out = work / "s4"
    out.mkdir(exist_ok=True)
    js = out / "r.json"
    js.unlink(missing_ok=True)
    run = run_cli(["check", str(H.SAMPLE), "-q", "--json", str(js), "--html", str(out / "missing" / "r.html")])
    assert_cli_contract(run, "check --html missing/r.html", names=("missing",))
    assert run.code == 2
    assert not run.stdout.strip(), f"the audit ran before the output was checked: {run.stdout.strip()}"
    assert not js.exists(), "exit 2 left r.json behind"


def test_seed_section4_failed_write_leaves_nothing(work):
    """A write that fails (``--rrd`` to a folder) after the JSON report leaves no JSON report behind."""
    out = work / "s4b"
    out.mkdir(exist_ok=True)
    js = out / "r.json"
    js.unlink(missing_ok=True)
    run = run_cli(["check", str(_clean(work, "tlog")), "--no-suggest", "-q", "--json", str(js), "--rrd", str(out)])
    assert_cli_contract(run, "check --json r.json --rrd <folder>", names=(out.name,))
    assert run.code == 2 and not js.exists(), f"exit {run.code}; r.json left: {js.exists()}"


# --------------------------------------------------------------------------- seeds: section 2 (bounded resources)

RSS_LIMIT_KB = 1_000_000  # 1 GB peak RSS for any input up to 50 MB
CPU_LIMIT_S = 15.0  # and 15 s (of CPU time here: wall time on a shared machine is noise)
#: Memory per audited sample of ``check`` on this 100k-row CSV, above a small audit: a guard against
#: growth (it measures about 670 B, most of it what any audit pays once at this length). Issue 13's
#: 300 B a sample on long flights is held by tests/test_audit_memory.py on 600,000 samples.
MAX_B_PER_SAMPLE = 800


class Server:
    """One ``tests/_hostile.py serve`` process; ``run(argv)`` forks a child per case (see _hostile.serve)."""

    def __init__(self):
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(H.ROOT), str(H.ROOT / "tests")]))
        self.proc = subprocess.Popen([sys.executable, str(Path(H.__file__)), "serve"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, env=env, cwd=str(H.ROOT))  # fmt: skip
        self.as_limit = None

    def run(self, argv, as_limit=None, timeout=60.0) -> dict:
        self.proc.stdin.write(json.dumps({"argv": argv, "as_limit": as_limit, "timeout": timeout}) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)
        self.proc.stdout.close()


@pytest.fixture(scope="module")
def server(work):
    s = Server()
    normal = s.run(["check", str(H.SAMPLE), "--no-suggest", "-q"])
    assert normal["code"] in (0, 1) and normal["vmpeak_kb"], normal
    s.normal = normal
    s.as_limit = max(2 * GIB, normal["vmpeak_kb"] * 1024 + GIB)
    small = work / "small.csv"
    small.write_bytes(H.csv_corpus().data())
    s.baseline = s.run(["check", str(small), "--no-suggest", "-q"], as_limit=s.as_limit)
    yield s
    s.close()


def test_normal_run_fits_the_limit(server):
    """The limit the section-2 cases run under leaves a normal audit of the sample room to spare."""
    n = server.normal
    again = server.run(["check", str(H.SAMPLE), "--no-suggest", "-q"], as_limit=server.as_limit)
    assert again["code"] == n["code"] and again["maxrss_kb"] < RSS_LIMIT_KB, again


def _s2_gap_bin():
    """4 s of flight, then 4 s more 1e6 s later: a gap that must cost nothing."""
    c = H.bin_corpus()
    n = len(c.records)
    return c.with_records(
        [r if i < n // 2 else r[:3] + (int.from_bytes(r[3:11], "little") + 10**12).to_bytes(8, "little") + r[11:]
         for i, r in enumerate(c.records)])  # fmt: skip


S2 = {
    # id: (file name, builder, check options, samples the file holds or None)
    "flipped-1pct-bin": ("flipped.bin", lambda: H.flipped(H.long_bin(600), 0.01), ["--no-suggest"], None),
    "flipped-1pct-bin-suggest": ("flipped-s.bin", lambda: H.flipped(H.long_bin(300), 0.01, seed=2), [], None),
    "0xfe-run-tlog": ("fe.tlog", lambda: H.ff_run(2_000_000), ["--no-suggest"], None),
    "a3-95-80-run-bin": ("fmt.bin", lambda: H.fmt_run(1_500_000), ["--no-suggest"], None),
    "random-bytes-tlog": ("random.tlog", lambda: H.random_bytes(2_000_000), ["--no-suggest"], None),
    "long-csv-100k-rows": ("long.csv", lambda: H.long_csv_rows(100_000), ["--no-suggest"], 100_000),
    "gap-1e6-s-bin": ("gap.bin", _s2_gap_bin, ["--no-suggest"], None),
    "flipped-1pct-real-bin": (
        "flipped-real.BIN",
        lambda: H.flipped(REAL_BIN.read_bytes(), 0.01, seed=2),
        ["--no-suggest"],
        None,
    ),
}


@pytest.mark.parametrize("seed", sorted(S2))
def test_seed_section2_bounded_resources(seed, server, work):
    """Issue 13 section 2, scaled down: audited or refused cleanly under RLIMIT_AS, < 1 GB RSS, < 15 s, no kill."""
    name, build, opts, samples = S2[seed]
    if "real" in seed and not REAL_BIN.exists():
        pytest.skip("../shared/logs is absent")
    path = work / name
    if not path.exists():
        path.write_bytes(build())
    res = server.run(["check", str(path), "-q", *opts], as_limit=server.as_limit, timeout=3 * CPU_LIMIT_S)
    first = (res["stderr"].splitlines() or [""])[0]
    ctx = (f"{seed} ({path.stat().st_size} bytes): exit {res['code']}, {res['maxrss_kb'] / 1e3:.0f} MB RSS, "
           f"{res['cpu_s']:.1f} s CPU, stderr: {first[:200]}")  # fmt: skip
    assert not res["timed_out"], f"{ctx}: killed after {3 * CPU_LIMIT_S} s"
    assert "Traceback" not in res["stderr"], f"{ctx}: traceback: {res['stderr'][-400:]}"
    assert res["code"] in (0, 1, 2), ctx
    err = res["stderr"].splitlines()
    if res["code"] == 2:
        assert len(err) == 1 and err[0].startswith("auditor: error:") and name in err[0], ctx
    else:
        assert all(ln.startswith("auditor: warning:") for ln in err), ctx
    assert res["maxrss_kb"] < RSS_LIMIT_KB, ctx
    assert res["cpu_s"] < CPU_LIMIT_S, ctx
    # the 1 GB / 15 s targets are for 50 MB: a scaled-down file gets its share, above a small audit
    share = path.stat().st_size / 50e6
    rss_kb = server.baseline["maxrss_kb"] + share * RSS_LIMIT_KB + 64_000
    assert res["maxrss_kb"] < rss_kb, f"{ctx}: above {rss_kb / 1e3:.0f} MB, this file's share of 1 GB"
    if not samples:
        # A hostile file is refused or read in its share of the time. A genuinely long flight is not
        # held to it yet: its audit costs about 25 us of CPU a sample (the model's 6x6 solves and SVDs),
        # so the densest 50 MB CSV takes 20-23 s; benchmarks/bench_memory.py measures it.
        cpu = server.baseline["cpu_s"] + share * CPU_LIMIT_S + 2.0
        assert res["cpu_s"] < cpu, f"{ctx}: above {cpu:.1f} s of CPU, this file's share of 15 s"
    if seed.startswith("random"):
        assert "system" not in first, f"{ctx}: random bytes blamed on a MAVLink system"
    if seed.startswith("flipped") and res["code"] in (0, 1):
        assert DAMAGE_WORDS.search(res["stderr"]), f"{ctx}: damaged, read, and no damage warning"
    if samples:
        per = (res["maxrss_kb"] - server.baseline["maxrss_kb"]) * 1024 / samples
        assert per <= MAX_B_PER_SAMPLE + 16e6 / samples, f"{ctx}: {per:.0f} B per audited sample above a small audit"


def test_seed_dev_zero(server):
    """/dev/zero never ends: refused with one line naming it (not "empty file"), within the limits."""
    res = server.run(["check", "/dev/zero", "--no-suggest", "-q"], as_limit=server.as_limit, timeout=3 * CPU_LIMIT_S)
    first = (res["stderr"].splitlines() or [""])[0]
    ctx = f"/dev/zero: exit {res['code']}, {res['maxrss_kb'] / 1e3:.0f} MB RSS, {res['cpu_s']:.1f} s CPU, {first[:200]}"
    assert not res["timed_out"] and "Traceback" not in res["stderr"], ctx
    assert res["code"] == 2 and first.startswith("auditor: error:") and "/dev/zero" in first, ctx
    assert "empty file" not in first, ctx
    assert res["maxrss_kb"] < RSS_LIMIT_KB and res["cpu_s"] < CPU_LIMIT_S, ctx


def test_seed_stderr_of_a_real_process(server, work):
    """Through a real child's stderr (not the in-process capture): exit 2 on a header-only CSV is one line."""
    path = work / "header-only-sub.csv"
    path.write_bytes(H.csv_corpus().prefix)
    res = server.run(["check", str(path), "--no-suggest", "-q"], as_limit=server.as_limit)
    err = res["stderr"].splitlines()
    assert res["code"] == 2 and len(err) == 1 and err[0].startswith("auditor: error:"), res["stderr"][:600]
