"""The exceptions auditor raises on bad input.

Every error the tool can diagnose is an :class:`AuditorError`; the ones
about a value also subclass :class:`ValueError` (python-control's pattern), so
callers can catch them by domain or by builtin. The command line turns any
of them into one line on stderr and exit code 2.
"""


class AuditorError(Exception):
    """Base class: the input could not be audited."""


class LogFormatError(AuditorError, ValueError):
    """A flight log, or a CSV series, could not be read."""


class ConfigError(AuditorError, ValueError):
    """A platform or cueing file, or an option, holds an impossible value."""


class ShapeError(AuditorError, ValueError):
    """An array has the wrong shape or holds non-finite values."""


class OutputError(AuditorError):
    """An output file cannot be written: no folder, a folder in its place, a full disk.

    The message names the option (``--json``) and the file the user asked for,
    never the temporary name the file is written under.
    """


class FilterDesignError(ConfigError):
    """A washout filter cannot be discretised at the series' sample rate."""
