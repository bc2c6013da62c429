"""Where the model and the reader let a kernel's compilation happen ahead, elsewhere.

Two hooks, unset by default (each process compiles the kernels it calls, as numba does). The command
line sets them (:func:`auditor.ahead.enable`): a child process then compiles the kernels of a first
long read on an empty cache while the check goes on. Nothing here changes a result: the reader's
deferred path gives the same frames, and a wait only delays a kernel's first call.
"""

import os
from collections.abc import Callable

__all__ = ["deferred", "install", "wait"]

_wait: Callable[[str], None] | None = None
_deferred: Callable[[str | os.PathLike[str]], bool] | None = None


def install(wait_for: Callable[[str], None] | None, defer: Callable[[str | os.PathLike[str]], bool] | None) -> None:
    """Set the hooks (None: unset): ``wait_for(name)`` before a kernel set's first call, ``defer(path)``
    whether the reader should take its numpy path for the log at ``path``."""
    global _wait, _deferred
    _wait, _deferred = wait_for, defer


def wait(name: str) -> None:
    """Before the first call of kernel set ``name``: wait for whoever compiles it ahead, if anyone."""
    if _wait is not None:
        _wait(name)


def deferred(path: str | os.PathLike[str]) -> bool:
    """Whether the reader should read ``path`` with its numpy path while its kernels compile elsewhere."""
    return _deferred is not None and _deferred(path)
