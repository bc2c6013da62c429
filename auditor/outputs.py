"""Output files written all or nothing.

Every file a command writes (``--json``, ``--rrd``, ``export --out``, ...)
goes through an :class:`OutputSet`:

1. :meth:`OutputSet.add` checks each path before any work starts: its
   folder exists and is a folder, the path is not a folder, and a file can
   be created there (a probe file is created and removed at once);
2. the writers write to :attr:`Output.tmp`, a hidden name in the same
   folder that keeps the file's extension (``.report.json.1234-ab12.tmp.json``),
   inside :meth:`Output.writing`, which turns an OS error into an
   :class:`~auditor.core.errors.OutputError` naming the option and the file the
   user asked for;
3. :meth:`OutputSet.commit` renames them all into place (same folder, so
   each rename is atomic). Leaving the ``with`` block without a commit, on
   any error, removes every temporary file: a run that fails leaves no
   partial or zero-byte file behind.

A target that exists and is not a regular file (a named pipe,
``/dev/full``), or that is a link to a descriptor of the process
(``/dev/stdout``, even when it is redirected to a file), cannot be replaced
by a rename; it is written directly. A symbolic link to a file is followed:
the file is replaced, the link kept.

``-`` is standard output, as in Unix tools (``--json -``): the writer writes
a temporary file in the system's temporary folder, and :meth:`OutputSet.commit`
copies it to stdout, so nothing reaches stdout unless the whole run
succeeded. One output at most may be ``-``; the command then prints its
human summary on stderr (:attr:`OutputSet.human`), so stdout stays
parseable.
"""

import errno
import os
import secrets
import shutil
import stat
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from auditor.core.errors import OutputError


def _what(option: str | None, target: Path) -> str:
    return f"{option} {target}" if option else str(target)


def _reason(e: OSError) -> str:
    if e.errno == errno.ENOSPC:
        return "no space left on the device"
    if e.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "not writable (permission denied or read-only file system)"
    return e.strerror.lower() if e.strerror else str(e)


class Output:
    """One output file of an :class:`OutputSet`.

    Attributes
    ----------
    target : Path
        The file the user asked for.
    option : str or None
        The option that named it (``"--json"``), for messages.
    tmp : Path
        Where the writer writes: a temporary name beside ``target``, or
        ``target`` itself when it is a special file (a device, a pipe).
    direct : bool
        True when ``tmp`` is ``target`` (no rename).
    stdout : bool
        True for ``-``: ``tmp`` is copied to standard output on commit.
    """

    def __init__(self, target: Path, option: str | None, direct: bool, stdout: bool = False):
        self.target = target
        self.option = option
        self.direct = direct
        self.stdout = stdout
        if stdout:
            fd, name = tempfile.mkstemp(prefix=".auditor-stdout-", suffix=".tmp")
            os.close(fd)
            os.unlink(name)  # written by the writer; "was not written" stays detectable
            self.tmp = Path(name)
        elif direct:
            self.tmp = target
        else:
            token = f"{os.getpid()}-{secrets.token_hex(3)}"
            stem = target.name[:150]  # the temporary name must fit where the target's does (255 bytes)
            self.tmp = target.with_name(f".{stem}.{token}.tmp{target.suffix[:20]}")

    @property
    def label(self) -> str:
        """``--json out/report.json``: how messages name this file (``--json -`` for stdout)."""
        return _what(self.option, self.target)

    @contextmanager
    def writing(self):
        """Turn an OS error of the writer into an OutputError naming the target."""
        try:
            yield self.tmp
        except OutputError:
            raise
        except OSError as e:
            raise OutputError(f"{self.label}: cannot write: {_reason(e)}") from None

    def write_text(self, text: str, encoding: str = "utf-8", append: bool = False) -> None:
        """Write ``text`` to :attr:`tmp`; with ``append``, after what the target already holds
        (copied into the temporary file first, so the append lands whole or not at all)."""
        if append and not self.direct and not self.stdout and self.target.is_file():
            with self.writing():
                shutil.copyfile(self.target, self.tmp)
            with self.writing(), open(self.tmp, "a", encoding=encoding, newline="") as f:
                f.write(text)
            return
        stream = self._std_stream()
        if stream is not None:  # /dev/stdout: through sys.stdout, so the text printed after it stays in order
            with self.writing():
                stream.write(text)
                stream.flush()
            return
        with self.writing(), open(self.tmp, "w", encoding=encoding, newline="") as f:
            f.write(text)

    def _std_stream(self):
        """sys.stdout or sys.stderr when this direct target is the same file, else None."""
        if not self.direct:
            return None
        try:
            st = os.stat(self.tmp)
        except OSError:
            return None
        for stream in (sys.stdout, sys.stderr):
            try:
                fs = os.fstat(stream.fileno())
            except (OSError, AttributeError, ValueError):  # pytest's capture has no descriptor
                continue
            if (fs.st_dev, fs.st_ino) == (st.st_dev, st.st_ino):
                return stream
        return None

    def write_bytes(self, data: bytes) -> None:
        """Write ``data`` to :attr:`tmp`."""
        with self.writing(), open(self.tmp, "wb") as f:
            f.write(data)


def check_output_path(path, option: str | None = None) -> tuple[Path, bool]:
    """Check that ``path`` can be written, before any work is done.

    Parameters
    ----------
    path : str or path-like
    option : str, optional
        The option that named it, for the message.

    Returns
    -------
    path : Path
    direct : bool
        True when the target is an existing special file (device, pipe),
        written in place rather than through a temporary file.

    Raises
    ------
    OutputError
        Empty path, a folder as target, a missing folder or a path through
        a file, or a folder where no file can be created.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError(f"{option or 'output'}: empty file name")
    p = Path(text)
    if p.is_symlink():
        hop = os.path.join(os.path.dirname(os.path.abspath(p)), os.readlink(p))
        if any(os.path.abspath(x).startswith(("/proc/", "/dev/")) for x in (p, hop)) and p.exists():
            return p, True  # /dev/stdout, /dev/fd/N: the process's own descriptors, written in place
        p = Path(os.path.realpath(p))  # the file it points to; a rename would replace the link itself
    what = _what(option, p)
    st = _stat_target(p, what)
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{what}: is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            return p, True
    _probe_folder(p, what)
    return p, False


def _stat_target(p: Path, what: str) -> os.stat_result | None:
    """The target's status, or None when it does not exist yet (its folder may)."""
    try:
        return p.stat()
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        raise OutputError(f"{what}: a part of the path is a file, not a folder") from None
    except OSError as e:
        raise OutputError(f"{what}: cannot write: {_reason(e)}") from None


def _probe_folder(p: Path, what: str) -> None:
    """Fail unless a new file can be created beside ``p`` (a probe file, created and removed)."""
    parent = p.parent
    if not parent.exists():
        raise OutputError(f"{what}: folder {parent} does not exist")
    if not parent.is_dir():
        raise OutputError(f"{what}: {parent} is not a folder")
    probe = parent / f".{p.name[:150]}.{os.getpid()}-{secrets.token_hex(3)}.probe"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as e:
        raise OutputError(f"{what}: cannot create a file in {parent}: {_reason(e)}") from None
    os.close(fd)
    os.unlink(probe)


class OutputSet:
    """Files written together: checked first, renamed into place together.

    >>> with OutputSet() as out:                                   # doctest: +SKIP
    ...     js = out.add("report.json", "--json")
    ...     audit = run_the_audit()
    ...     js.write_text(render(audit))
    ...     out.commit()

    Raises :class:`~auditor.core.errors.OutputError` from :meth:`add` for a path
    that cannot be written, and from :meth:`commit` when a rename fails
    (the files not yet renamed are removed then).
    """

    def __init__(self) -> None:
        self._outputs: list[Output] = []
        self.committed = False

    @property
    def human(self):
        """Where a command prints its human summary: stderr when an output is ``-`` (stdout), else stdout."""
        return sys.stderr if any(o.stdout for o in self._outputs) else sys.stdout

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if not self.committed:
            self.discard()
        return False

    def add(self, path, option: str | None = None) -> Output:
        """Check ``path`` and register it; returns its :class:`Output`.

        The same file named twice (by two options) is refused: one would
        silently overwrite the other. ``-`` is standard output (module doc),
        for one output at most.
        """
        if os.fspath(path) == "-":
            for o in self._outputs:
                if o.stdout:
                    raise OutputError(f"{_what(option, Path('-'))}: stdout is already {o.label}")
            out = Output(Path("-"), option, direct=False, stdout=True)
            self._outputs.append(out)
            return out
        target, direct = check_output_path(path, option)
        for o in self._outputs:
            if not direct and _same(o.target, target):
                raise OutputError(f"{_what(option, target)}: the same file as {o.label}")
        out = Output(target, option, direct)
        self._outputs.append(out)
        return out

    def discard(self) -> None:
        """Remove every temporary file (never a target)."""
        for o in self._outputs:
            if not o.direct:
                try:
                    os.unlink(o.tmp)
                except FileNotFoundError:
                    pass
                except OSError:  # best effort: the error being raised matters more
                    pass

    def commit(self) -> list[Path]:
        """Rename every written file into place; returns the targets.

        An output whose temporary file was never written is an error (a
        writer that skipped its file would otherwise look like success).
        """
        for o in self._outputs:
            if not o.direct and not o.tmp.exists():
                raise OutputError(f"{o.label}: was not written")
        # the files first, stdout last: stdout gets nothing from a run whose files could not land
        for o in sorted((o for o in self._outputs if not o.direct), key=lambda o: o.stdout):
            try:
                if o.stdout:
                    _to_stdout(o.tmp)
                    os.unlink(o.tmp)
                else:
                    os.replace(o.tmp, o.target)
            except OSError as e:
                raise OutputError(f"{o.label}: cannot write: {_reason(e)}") from None
        self.committed = True
        return [o.target for o in self._outputs]


def is_step_summary(path) -> bool:
    """Whether ``path`` is the job summary of a GitHub Actions step (``$GITHUB_STEP_SUMMARY``),
    which a report appends to: other steps' summaries are there already."""
    summary = os.environ.get("GITHUB_STEP_SUMMARY")
    if not summary or os.fspath(path) == "-":
        return False
    return _same(Path(summary), Path(path))


def _to_stdout(path: Path) -> None:
    """Copy a file's bytes to standard output, after what was printed to it before.

    A reader that leaves early (``| head``) is not an error: the rest is dropped.
    """
    try:
        sys.stdout.flush()
        buffer = getattr(sys.stdout, "buffer", None)
        with open(path, "rb") as f:
            if buffer is not None:
                shutil.copyfileobj(f, buffer)
                buffer.flush()
            else:  # a text stream without bytes (pytest's capture): the outputs are UTF-8 text or binary
                sys.stdout.write(f.read().decode("utf-8", errors="replace"))
                sys.stdout.flush()
    except BrokenPipeError:
        silence_stdout()


class PipeSafe:
    """A text stream that stops writing, quietly, once its reader has gone.

    ``auditor ... | head -1`` closes the pipe after one line; a Unix tool
    then stops printing without a word. The command goes on (its files
    are still written and its exit status is still the verdict); what it
    prints after that is dropped.
    """

    def __init__(self, stream):
        self._stream = stream
        self.gone = False

    def write(self, text: str) -> int:
        if not self.gone:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self.gone = True
                silence_stdout()
        return len(text)

    def flush(self) -> None:
        if not self.gone:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self.gone = True
                silence_stdout()

    def __getattr__(self, name):
        return getattr(self._stream, name)


def silence_stdout() -> None:
    """Point the process's standard output at the null device: the reader has gone, and the
    interpreter's last flush at exit must not fail on the closed pipe."""
    real = sys.__stdout__
    if real is None:  # no standard output at all (an embedded interpreter)
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, real.fileno())
        os.close(devnull)
    except (OSError, AttributeError, ValueError):  # no descriptor to point elsewhere
        pass


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.abspath(a) == os.path.abspath(b) or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False
