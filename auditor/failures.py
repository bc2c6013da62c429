"""What a failure means: one exception -> one exit status and one line, for every front end.

:func:`classify` is the one mapping: the command line prints its line on
stderr (``auditor: error: LINE`` for 2, ``auditor: LINE`` for 3), a batch
row keeps it in ``error``, a service job in ``error``, each with the same
status. It imports only :mod:`auditor.core` and :mod:`auditor.status`, so
the command line loads it at start-up without numpy.

- An :class:`~auditor.core.errors.AuditorError` (a log, a configuration, an
  option, an output): exit 2, its message's first line.
- A :class:`UnicodeDecodeError` (a binary file where text was expected):
  exit 2.
- An :class:`OSError` (no such file, a folder, permission denied, ...):
  exit 2, naming the file when the error does.
- A :class:`MemoryError` (the input asks for more memory than there is):
  exit 2, ``NAME: out of memory while STAGE (numpy's message)``.
- Anything else is a bug in auditor: exit 3, ``internal error: TYPE: message``.

:class:`KeyboardInterrupt` and other :class:`BaseException` that are not
:class:`Exception` are not failures of the input: they are not classified
(the command line exits 130 on Ctrl-C; a batch or a service job stops).
"""

from auditor.core.errors import AuditorError
from auditor.status import ExitStatus

__all__ = ["classify", "first_line"]


def classify(exc: Exception, *, name: str | None = None, stage: str | None = None) -> tuple[ExitStatus, str]:
    """The exit status and the one line that report ``exc``.

    Parameters
    ----------
    exc : Exception
        What a command, a batch job or a service job raised.
    name : str, optional
        The input being worked on (a log's path): an out-of-memory line
        starts with it.
    stage : str, optional
        What was being done ("reading the log"): an out-of-memory line
        names it.

    Returns
    -------
    status : ExitStatus
        :attr:`~ExitStatus.ERROR` (2) for an input, option or resource the
        run cannot use; :attr:`~ExitStatus.INTERNAL` (3) for a bug.
    line : str
        One line, without the command line's ``auditor: error: `` prefix;
        for a bug it starts ``internal error: ``.
    """
    if not isinstance(exc, Exception):
        raise TypeError(f"classify takes an Exception, not {type(exc).__name__}")
    if isinstance(exc, AuditorError):
        return ExitStatus.ERROR, first_line(exc) or type(exc).__name__
    if isinstance(exc, UnicodeDecodeError):
        return ExitStatus.ERROR, f"an input is not UTF-8 text ({exc.reason} at byte {exc.start})"
    if isinstance(exc, OSError):
        return ExitStatus.ERROR, _os_line(exc)
    if isinstance(exc, MemoryError):
        msg = first_line(exc)
        where = f"{name}: " if name else ""
        during = f" while {stage}" if stage else ""
        return ExitStatus.ERROR, f"{where}out of memory{during}" + (f" ({msg})" if msg else "")
    msg = first_line(exc)
    return ExitStatus.INTERNAL, f"internal error: {type(exc).__name__}" + (f": {msg}" if msg else "")


def _os_line(e: OSError) -> str:
    """``FILE: problem``, the problem in a few words for the common kinds."""
    where = f"{e.filename}: " if e.filename not in (None, "") else ""
    if isinstance(e, FileNotFoundError):
        return f"{where}no such file"
    if isinstance(e, IsADirectoryError):
        return f"{where}is a directory, not a file"
    if isinstance(e, PermissionError):
        return f"{where}permission denied"
    return f"{where}{e.strerror or first_line(e) or type(e).__name__}"


def first_line(e: BaseException) -> str:
    """The first non-blank line of ``str(e)``, stripped ("" when there is none)."""
    lines = str(e).strip().splitlines()
    return lines[0].strip() if lines else ""
