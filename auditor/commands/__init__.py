"""One module per ``auditor`` sub-command: ``add_parser`` and ``run``.

Also the stage a command is at (:func:`set_stage`), so that an
out-of-memory line can say what was being done.

The command line imports a command's module only when that command runs
or its own ``--help`` is asked for (:data:`auditor.cli.COMMANDS` holds every
command's one-line help), so ``auditor --version`` and ``auditor --help``
import none of them and no numpy. Within a module, imports stay inside
``run`` for what adds measurably to that command's ``--help`` and usage
errors, each marked "lazy" (``python -X importtime``, on a shared 2-core
VM): the log readers (``auditor.logs``, +0.2 s), pandas
(``auditor.trajio``, +1.1 s), the cueing (``cueing``: numba for its
kernels, +0.5 s; it no longer imports scipy.signal, which cost +4 s),
rerun (``reports.recording``, +2.8 s), and for ``check`` the model and the
envelope (numpy, +0.2 s).
"""

_stage: list = [None]


def set_stage(stage: str | None) -> None:
    """Record what the running command is doing (``"reading the log"``)."""
    _stage[0] = stage


def current_stage() -> str | None:
    """What :func:`set_stage` last recorded, or None."""
    return _stage[0]
