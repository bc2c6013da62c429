"""One module per ``auditor`` sub-command: ``add_parser`` and ``run``.

Also the stage a command is at (:func:`set_stage`), so that an
out-of-memory line can say what was being done.
"""

_stage: list = [None]


def set_stage(stage: str | None) -> None:
    """Record what the running command is doing (``"reading the log"``)."""
    _stage[0] = stage


def current_stage() -> str | None:
    """What :func:`set_stage` last recorded, or None."""
    return _stage[0]
