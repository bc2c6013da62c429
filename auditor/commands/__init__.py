"""One module per ``auditor`` sub-command: ``add_parser`` and ``run``.

Also the stage a command is at (:func:`set_stage`), so that an
out-of-memory line can say what was being done.

Every command module is imported to build the parser, so whatever one
imports at its top every command pays, ``auditor --help`` included (about
0.8 s; numpy and the platform model, which ``sine --dof`` lists, are part
of it). Imports stay inside ``run`` only for what adds measurably to that,
each marked "lazy" (``python -X importtime``, on top of the model, on a
shared 2-core VM): the log readers (``auditor.logs``, +0.2 s), pandas
(``auditor.platform.trajio``, +1.1 s), the cueing (``cueing``: numba for its kernels, +0.5 s;
it no longer imports scipy.signal, which cost +4 s) and
rerun (``reports.recording``, +2.8 s).
"""

_stage: list = [None]


def set_stage(stage: str | None) -> None:
    """Record what the running command is doing (``"reading the log"``)."""
    _stage[0] = stage


def current_stage() -> str | None:
    """What :func:`set_stage` last recorded, or None."""
    return _stage[0]
