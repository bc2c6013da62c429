"""Compiling the kernels ahead (auditor.ahead): the child's warm-ups compile exactly the signatures
a check calls, the waits end when the child says so or stops, and a deferred read is the numpy read.

A warm-up that compiled other signatures than the check's would leave the check compiling in the
process after all (slower, never wrong); these tests make such a drift fail here instead.
"""

import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from auditor import ahead

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"


def _spy(monkeypatch, name):
    """Replace set ``name``'s kernels in their module by wrappers that record the numba types of each
    call's arguments (the signature numba compiles and caches for it), then call the kernel."""
    import importlib

    module, kernels = ahead.SETS[name]
    mod = importlib.import_module(module)
    seen: dict[str, set] = {k: set() for k in kernels}
    for k in kernels:
        real = getattr(mod, k)

        def wrapper(*args, _real=real, _k=k):
            seen[_k].add(tuple(numba.typeof(a) for a in args))
            return _real(*args)

        monkeypatch.setattr(mod, k, wrapper)
    return seen


def test_the_dynamics_warm_up_compiles_the_signatures_an_audit_calls(monkeypatch):
    """An audit of a long flight (here a short one made to take the long flight's kernels) calls the
    model's dynamics kernel with no argument types the warm-up did not compile."""
    from auditor.audit import audit, evaluator
    from auditor.core.series import FlightSeries
    from auditor.platform import load_platform
    from cueing import load_cueing

    seen = _spy(monkeypatch, "dynamics")
    ahead._warm_dynamics()
    warm = {k: set(v) for k, v in seen.items()}
    for v in seen.values():
        v.clear()
    monkeypatch.setattr(evaluator, "COMPILED_FROM_SAMPLES", 100)
    t = np.arange(0.0, 8.0, 0.02)
    wave = np.sin(2 * np.pi * 0.5 * t)[:, None]
    f_body = np.column_stack([2.0 * wave[:, 0], 0.5 * wave[:, 0], np.full(t.size, -9.80665)])
    flight = FlightSeries(t, 0.1 * wave * np.ones(3), 0.3 * wave * np.ones(3), f_body)
    audit(flight, load_platform(), load_cueing())  # fails at full scale: the search and the attribution run too
    assert all(seen[k] for k in seen), seen  # the audit did take the compiled kernels
    for k in seen:
        assert seen[k] <= warm[k], (k, seen[k] - warm[k])


def test_the_reader_warm_up_compiles_the_signatures_a_long_read_calls(monkeypatch):
    """A large tlog's read (in windows, as from 16 MiB on; here the sample in small windows) calls the
    reader's kernels with no argument types the warm-up, a walk of the file's head, did not compile."""
    from auditor.logs.tlog import BLOCK_BYTES, read_tlog_columns
    from auditor.logs.tlog_series import FIELDS

    seen = _spy(monkeypatch, "reader")
    ahead._warm_reader(str(SAMPLE))
    warm = {k: set(v) for k, v in seen.items()}
    for v in seen.values():
        v.clear()
    read_tlog_columns(SAMPLE, FIELDS, compiled=True, window=BLOCK_BYTES)
    assert all(seen[k] for k in seen), seen
    for k in seen:
        assert seen[k] <= warm[k], (k, seen[k] - warm[k])


def test_cached_reads_numbas_index():
    """A set is cached when every kernel's index has an entry for this CPU; a missing index is not."""
    ahead._warm_dynamics()  # compiled (or loaded) here, so in the cache
    assert ahead.cached("dynamics")
    d = ahead._dispatchers("dynamics")[0]
    path = d._cache._cache_file._index_path
    try:
        d._cache._cache_file._index_path = path + ".absent"
        assert not ahead.cached("dynamics")
    finally:
        d._cache._cache_file._index_path = path
    with pytest.raises(KeyError):
        ahead._dispatchers("nothing")
    assert not ahead.cached("nothing")


def _child(monkeypatch, code, pending=("dynamics",)):
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    monkeypatch.setattr(ahead, "_child", ahead._Child(proc, set(pending)))
    return proc


def test_wait_returns_when_the_child_says_the_set_is_done(monkeypatch):
    """The dynamics' wait ends on the child's line, while the child goes on (to the reader's kernels)."""
    code = "import time; print('dynamics', flush=True); time.sleep(120)"
    proc = _child(monkeypatch, code, ("dynamics", "reader"))
    try:
        ahead.wait("dynamics", timeout_s=60)
        assert "dynamics" in ahead._child.done and "reader" not in ahead._child.done
        assert proc.poll() is None  # not waited for: still running
        ahead.wait("dynamics")  # done: returns at once
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()


def test_wait_returns_when_the_child_stops_without_a_word(monkeypatch):
    """A child that fails before its line: the wait ends at its exit, and the caller compiles."""
    proc = _child(monkeypatch, "raise SystemExit(3)")
    ahead.wait("dynamics", timeout_s=60)
    assert ahead._child.done == {"dynamics"}
    proc.wait()
    proc.stdout.close()


def test_a_wait_that_times_out_is_not_waited_again(monkeypatch):
    """A child that says nothing within the wait: the wait gives up once, and every later call (one per
    chunk of the model) returns at once."""
    proc = _child(monkeypatch, "import time; time.sleep(120)")
    try:
        ahead.wait("dynamics", timeout_s=0.2)
        assert "dynamics" in ahead._child.done and proc.poll() is None
        ahead.wait("dynamics", timeout_s=60)  # returns at once: given up
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()


def test_no_child_no_wait(monkeypatch):
    monkeypatch.setattr(ahead, "_child", None)
    ahead.wait("dynamics", timeout_s=60)  # returns at once


def test_deferred_starts_one_child_for_what_is_missing(monkeypatch, tmp_path):
    """Reader's kernels not cached: one child is started for the missing sets (the model's dynamics first), with the
    log's path, and the reader is told to read with numpy; a second read does not start another."""
    started = []

    class FakePopen:
        def __init__(self, argv, **kw):
            started.append(argv)
            self.stdout = None

    monkeypatch.setattr(ahead, "_child", None)
    monkeypatch.setattr(ahead, "cached", lambda name: False)
    monkeypatch.setattr(ahead.subprocess, "Popen", FakePopen)
    monkeypatch.delenv(ahead.ENV, raising=False)
    log = tmp_path / "x.tlog"
    assert ahead.deferred(log) and ahead.deferred(log)
    assert started == [[sys.executable, "-m", "auditor.ahead", str(log), "dynamics", "reader"]]


def test_deferred_is_off_when_cached_or_turned_off(monkeypatch, tmp_path):
    monkeypatch.setattr(ahead, "_child", None)
    monkeypatch.setattr(ahead, "cached", lambda name: True)
    assert not ahead.deferred(tmp_path / "x.tlog")
    monkeypatch.setattr(ahead, "cached", lambda name: False)
    monkeypatch.setenv(ahead.ENV, "0")
    assert not ahead.deferred(tmp_path / "x.tlog")
    assert ahead._child is None


def test_a_deferred_read_is_the_numpy_read(monkeypatch):
    """While the child compiles, a read that would take the kernels takes the numpy path instead."""
    from auditor.core import precompile
    from auditor.logs import tlog

    monkeypatch.setattr(precompile, "_deferred", lambda path: True)
    assert tlog._fast_module(tlog.COMPILED_FROM_BYTES, None, SAMPLE) is None
    assert tlog._fast_module(tlog.COMPILED_FROM_BYTES, True, SAMPLE) is not None  # asked for: kernels
    monkeypatch.setattr(precompile, "_deferred", lambda path: False)
    assert tlog._fast_module(tlog.COMPILED_FROM_BYTES, None, SAMPLE) is not None
    monkeypatch.setattr(precompile, "_deferred", None)  # a program that did not enable it
    assert tlog._fast_module(tlog.COMPILED_FROM_BYTES, None, SAMPLE) is not None


def test_the_command_line_enables_it_and_a_library_does_not(monkeypatch, tmp_path, capsys):
    """`auditor COMMAND` installs the hooks, but not `replay` and `emulate` (they stream to a rig in real
    time: no child beside them); importing auditor alone leaves them unset."""
    from auditor.cli import main
    from auditor.core import precompile

    monkeypatch.setattr(precompile, "_wait", None)
    monkeypatch.setattr(precompile, "_deferred", None)
    import auditor.logs  # noqa: F401

    assert precompile._wait is None and precompile._deferred is None
    argv = ["replay", str(tmp_path / "absent.tlog"), "--dry-run", "--to", f"csv://{tmp_path / 'f.csv'}"]
    assert main(argv) == 2  # the run refuses the log; a command that drives a rig: not enabled
    assert precompile._wait is None and precompile._deferred is None
    assert main(["platform", "show"]) == 0
    capsys.readouterr()
    assert precompile._wait is ahead.wait and precompile._deferred is ahead.deferred


def test_the_child_compiles_nothing_it_finds_cached(tmp_path):
    """The child itself, run on sets the cache holds: it writes each set's name and exits 0."""
    ahead._warm_dynamics()
    p = subprocess.run(
        [sys.executable, "-m", "auditor.ahead", str(SAMPLE), "dynamics"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert p.returncode == 0 and p.stdout.split() == ["dynamics"], p
