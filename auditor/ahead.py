"""Compiling the kernels ahead: the first long check on an empty numba cache, on two cores.

The command line turns this on (:func:`enable`, hooks of :mod:`auditor.core.precompile`), except for
``replay`` and ``emulate``, which stream to a rig in real time; a program that imports auditor starts no
process unless it calls :func:`enable` too.

A long flight is read and modelled with numba kernels (``cache=True``). On an empty cache, a
process compiles them as it first calls them: about 9-10 s of CPU, most of it on the critical path
of the first check after an install (the model's kernels 4.3 s, the reader's 4.5 s, the cueing's
1.3 s). Compilation is Python under the GIL, so a thread cannot overlap it with the check; a
process can.

So when a long tlog is read and the reader's or the model's kernels are not in the cache, one
child process (``python -m auditor.ahead``, at low priority) compiles them into the cache:
the model's dynamics first, then the reader's. Meanwhile:

- the reader reads with its numpy path, which gives the same frames bit for bit
  (``tests/test_tlog_speedpaths.py``), so what the cache holds never changes a result;
- the model, whose kernels differ from its numpy path in the last digits and so are chosen by the
  flight's length alone, compiles its kinematics kernel itself (1.1 s, called first), then waits for
  the child's dynamics kernel (:func:`wait`; 3.2 s to compile) and loads it from the cache; if the
  child fails, it compiles it itself, as it would have.

The child goes on after the check returns, to put the reader's kernels in the cache for the next
read. One child at a time compiles into a cache (a lock held for its life). ``AUDITOR_COMPILE_AHEAD=0``
turns this off: each process then compiles what it calls, as before. Nothing here touches a
result; every failure falls back to compiling in the process.

The sets below name the kernels each warm-up compiles, with one signature each (the one the check
calls them with): ``tests/test_ahead.py`` holds the warm-ups to the signatures a check uses.
"""

import contextlib
import hashlib
import importlib
import os
import select
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

__all__ = ["ENV", "SETS", "cached", "deferred", "enable", "wait"]

#: ``AUDITOR_COMPILE_AHEAD=0`` compiles in the process that calls a kernel, as numba does by default.
ENV = "AUDITOR_COMPILE_AHEAD"
#: Each set: the module of its kernels, and the kernels its warm-up compiles (with those they call).
SETS: dict[str, tuple[str, tuple[str, ...]]] = {
    "dynamics": ("auditor.platform._compiled", ("dynamics",)),
    "reader": (
        "auditor.logs._fast",
        ("_block_candidates", "_headers", "_chain", "_frame_fields", "_records_in", "_by_id"),
    ),
}
#: The order the child compiles them in: the model's dynamics is waited for (the check compiles the
#: model's kinematics itself meanwhile, 1.1 s, which it calls first), the reader's are for the next read.
ORDER = ("dynamics", "reader")
#: Bytes of the log the reader's warm-up reads: every kernel of the walk and the decode, on a few windows.
PREFIX_BYTES = 4 << 20
#: Longest wait for the child's dynamics kernel, s; then the process compiles it itself.
WAIT_S = 120.0


@dataclass
class _Child:
    proc: subprocess.Popen
    pending: set[str]
    done: set[str] = field(default_factory=set)


_child: _Child | None = None
_reading = threading.Lock()  # the model's chunks run on threads: one of them reads the child's lines


def enable() -> None:
    """Let the model and the reader of this process use a child compiling ahead (the command line's
    choice; ``AUDITOR_COMPILE_AHEAD=0`` still turns it off)."""
    from auditor.core import precompile

    precompile.install(wait, deferred)


def _dispatchers(name: str) -> list:
    module, kernels = SETS[name]
    mod = importlib.import_module(module)
    return [getattr(mod, k) for k in kernels]


def cached(name: str) -> bool:
    """Whether numba's cache holds set ``name``'s kernels for this machine (each kernel's index fresh
    and with an entry for this CPU). False when it cannot tell."""
    try:
        from numba.core.registry import cpu_target

        magic = cpu_target.target_context.codegen().magic_tuple()
        for d in _dispatchers(name):
            index = d._cache._cache_file._load_index()  # numba 0.68's cache layout; pinned in pyproject
            if not any(key[1] == magic for key in index):
                return False
        return True
    except Exception:
        return False


def _lock_path() -> str:
    """The lock of one cache: a name from the model's cache directory, in the temporary directory."""
    d = _dispatchers("dynamics")[0]
    where = hashlib.sha256(os.fsencode(d._cache.cache_path)).hexdigest()[:16]
    return os.path.join(tempfile.gettempdir(), f"auditor-compile-ahead-{where}.lock")


def _enabled() -> bool:
    """Not turned off by :data:`ENV`, and on a system with fcntl's locks (POSIX)."""
    if os.environ.get(ENV, "1") == "0":
        return False
    try:
        import fcntl  # noqa: F401
    except ImportError:  # pragma: no cover - not POSIX
        return False
    return True


def deferred(path: str | os.PathLike[str]) -> bool:
    """True when the reader should read ``path`` with its numpy path: its kernels are not cached, and
    a child compiles them (started here, with the model's if those are missing too). False when they
    are cached, or when no child can compile them (then the caller compiles them, as it would have)."""
    global _child
    if not _enabled():
        return False
    if _child is not None:
        return "reader" in _child.pending and "reader" not in _child.done
    missing = [s for s in ORDER if not cached(s)]
    if "reader" not in missing:
        return False
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "auditor.ahead", os.fspath(path), *missing],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            close_fds=True,
        )
    except OSError:
        return False
    _child = _Child(proc, set(missing))
    return True


def wait(name: str, timeout_s: float = WAIT_S) -> None:
    """Return once the child has compiled set ``name`` (at once if no child compiles it), or has
    stopped, or after ``timeout_s``: the caller then loads the kernels from the cache, or compiles
    them if they are not there."""
    c = _child
    if c is None or name not in c.pending or name in c.done or c.proc.stdout is None:
        return
    with _reading:
        _wait(c, name, timeout_s)


def _wait(c: _Child, name: str, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    out = c.proc.stdout
    assert out is not None
    while name not in c.done:
        left = end - time.monotonic()
        if left <= 0 or not select.select([out], [], [], left)[0]:
            c.done.add(name)  # given up: the next call compiles in the process, without waiting again
            return
        line = out.readline()
        if not line:  # the child stopped
            c.done |= c.pending
            return
        c.done.add(line.decode("ascii", "replace").strip())


def _warm_dynamics() -> None:
    """The model's dynamics kernel, with the signatures the audit calls it with (a frozen demand's views;
    its kinematics by the numpy path, whose arrays are the kernel's in type and layout)."""
    import numpy as np

    from auditor.core.demand import PlatformDemand
    from auditor.core.models import MODELS
    from auditor.platform import inverse_dynamics, inverse_kinematics, load_platform

    pf = load_platform()
    n = 128
    t = np.arange(n, dtype=np.float64) * 0.02
    home = np.asarray(pf.home, dtype=float)
    wave: np.ndarray = 0.01 * np.sin(t)[:, None] * np.ones(3)
    d = PlatformDemand(t, home[:3] + wave, home[3:] + wave, wave, wave, wave, wave)
    kin = inverse_kinematics(pf, d)
    for model in MODELS:
        inverse_dynamics(pf, kin, model, condition=True, compiled=True)
        inverse_dynamics(pf, kin, model, certify_below=1e3, compiled=True)


def _warm_reader(path: str) -> None:
    """The reader's kernels: the walk and the decode of the first :data:`PREFIX_BYTES` of ``path``."""
    import numpy as np

    from auditor.logs.tlog import decode_many, scan_tlog
    from auditor.logs.tlog_series import FIELDS

    buf = np.zeros(PREFIX_BYTES + 16, dtype=np.uint8)
    with open(path, "rb") as fh:
        n = fh.readinto(buf[:PREFIX_BYTES].data)
    frames = scan_tlog(buf[:n], os.path.basename(path), padded=buf[: n + 16], compiled=True)
    decode_many(frames, FIELDS, compiled=True)


def main(argv: list[str]) -> int:
    """The child: compile each set named after the log's path that the cache does not hold yet, in
    order, writing each one's name to stdout once it is in the cache (or given up)."""
    import fcntl

    path, names = argv[0], argv[1:]
    with contextlib.suppress(OSError):  # best effort: below the check that waits for it
        os.nice(10)
    with open(_lock_path(), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another child compiling into this cache: its work, then ours
        for name in names:
            if not cached(name):
                # a failure: the caller compiles what is missing; nothing else is at stake
                with contextlib.suppress(Exception):
                    _warm_dynamics() if name == "dynamics" else _warm_reader(path)
            try:
                sys.stdout.write(name + "\n")
                sys.stdout.flush()
            except (BrokenPipeError, OSError):  # the check has returned: go on for the next one
                pass
    return 0


if __name__ == "__main__":  # pragma: no cover - run as the child
    sys.exit(main(sys.argv[1:]))
