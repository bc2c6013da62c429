"""Exit codes of the ``auditor`` command (a contract CI jobs rely on; README, "Exit codes")."""

from enum import IntEnum


class ExitStatus(IntEnum):
    """0: feasible (pass); 1: a limit is exceeded (fail); 2: could not audit; 3: internal error.

    3 is a bug in auditor (an unexpected exception), never a verdict: a CI
    gate must not read a crash as a failed flight (pytest's convention).
    """

    PASS = 0
    FAIL = 1
    ERROR = 2
    INTERNAL = 3
