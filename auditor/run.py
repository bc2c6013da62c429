"""The one audit entry: read a log (or take a flight already read) and audit it.

:func:`run_check` is what ``auditor check`` (through :func:`auditor.check`),
``auditor batch`` (each job), ``auditor serve`` (each job's worker) and
``auditor replay`` run: :class:`RunConfig` is the configuration, resolved
and checked once when it is made; :class:`Outcome` is the
:class:`~auditor.audit.AuditResult` with the log's name and SHA-256 and the
Python warnings raised while it ran. What a failure means (exit status and
line) is :func:`auditor.failures.classify`'s, for every caller.

It sits above :mod:`auditor.audit` (which reads no logs) and
:mod:`auditor.logs`, below the commands, batch, serve and replay
(docs/design.md, "Layers").
"""

import dataclasses
import hashlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

from auditor.audit import audit
from auditor.audit.result import AuditResult
from auditor.core.errors import AuditorError, ConfigError, FilterDesignError
from auditor.core.recorder import Recorder, Update
from auditor.core.series import FlightSeries
from auditor.logs import read_flight
from auditor.platform import Platform, load_platform
from auditor.platform.dynamics import check_model
from cueing import CueingParams, load_cueing
from perception import PerceptionParams, load_perception

__all__ = ["LastStage", "LogChanged", "Outcome", "RunConfig", "run_check"]


class LogChanged(AuditorError):
    """A log's bytes are not the ones its caller hashed earlier (a batch's plan): its row's key
    would not describe what was audited."""


@dataclass(frozen=True, init=False)
class RunConfig:
    """How to audit: what :func:`run_check` needs besides the log, resolved and checked once.

    Parameters
    ----------
    platform : Platform, str, Path or None
        A platform, or its file; None: the embedded Table 1 platform.
    cueing : CueingParams, str, Path or None
        Cueing parameters, a cueing file or a preset's name; None: the
        built-in tuning.
    perception : PerceptionParams, str, Path or None
        Perception parameters, a shipped set's name or a TOML file; None:
        the default set.
    scale : float
        Multiplies every cue gain, > 0 (``--scale``).
    model : {"paper", "exact"}
        The dynamics model.
    suggest : bool
        Search the largest passing cue scale.
    series : bool
        Keep the per-sample series (HTML plots, the recording, the envelope,
        replay's frames); False keeps none, the verdict is the same.
    with_optimal : bool
        Also score the optimal cueing, the reference (``fidelity.optimal``;
        ``--with-optimal``, docs/optimal.md).
    system, component : int or None
        The MAVLink source (0 to 255) to read from a tlog with several.

    Raises
    ------
    ConfigError
        A file the platform, cueing or perception cannot be read from, a
        scale that is not a finite number > 0, an unknown model, a source id
        that is no MAVLink id: the same one-line errors ``auditor check``
        gives, before any log is read.

    Notes
    -----
    The attributes hold the resolved objects (``config.platform`` is a
    :class:`~auditor.platform.Platform`), so one configuration audits many
    logs with no file read again; :func:`dataclasses.replace` resolves and
    checks again.
    """

    platform: Platform
    cueing: CueingParams
    perception: PerceptionParams
    scale: float
    model: str
    suggest: bool
    series: bool
    system: int | None
    component: int | None
    with_optimal: bool

    def __init__(
        self,
        platform: Platform | str | os.PathLike | None = None,
        cueing: CueingParams | str | os.PathLike | None = None,
        perception: PerceptionParams | str | os.PathLike | None = None,
        *,
        scale: float = 1.0,
        model: str = "paper",
        suggest: bool = True,
        series: bool = True,
        system: int | None = None,
        component: int | None = None,
        with_optimal: bool = False,
    ):
        # the options first, then the files: a typo costs no file read
        if isinstance(scale, bool) or not isinstance(scale, int | float) or not 0 < scale < float("inf"):
            raise ConfigError(f"--scale must be a number > 0, got {scale!r}")  # audit()'s own message
        check_model(model)
        for flag, switch in (("suggest", suggest), ("series", series), ("with_optimal", with_optimal)):
            if not isinstance(switch, bool):
                raise ConfigError(f"`{flag}` must be True or False, got {switch!r}")
        for flag, ident in (("system", system), ("component", component)):
            if ident is not None and (isinstance(ident, bool) or not isinstance(ident, int) or not 0 <= ident <= 255):
                raise ConfigError(f"--{flag} must be a MAVLink id from 0 to 255, got {ident!r}")
        resolved = {
            "platform": platform if isinstance(platform, Platform) else load_platform(platform),
            "cueing": cueing if isinstance(cueing, CueingParams) else load_cueing(cueing),
            "perception": perception if isinstance(perception, PerceptionParams) else load_perception(perception),
            "scale": float(scale),
            "model": model,
            "suggest": suggest,
            "series": series,
            "system": system,
            "component": component,
            "with_optimal": with_optimal,
        }
        for key, value in resolved.items():
            object.__setattr__(self, key, value)


@dataclass(frozen=True)
class Outcome:
    """What :func:`run_check` returns.

    Attributes
    ----------
    result : AuditResult
        The audit; ``result.to_dict()`` is the JSON report.
    flight : FlightSeries
        The flight audited, as read: audit it again (another scale) with
        ``run_check(outcome.flight, ..., name=outcome.log_name,
        sha256=outcome.sha256)``, without reading the log again.
    log_name : str or None
        The log as the reports name it: ``name=``, else the flight's own
        name (a reader gives the file's name), else the path given; None
        for an unnamed flight series.
    sha256 : str or None
        The log file's SHA-256, hex; None for a flight series given without
        one, or a path that is not a regular file.
    warnings : tuple of warnings.WarningMessage
        The Python warnings raised while it ran (numpy's RuntimeWarning),
        in order; they were recorded, not shown (:meth:`rewarn`).
    """

    result: AuditResult
    flight: FlightSeries
    log_name: str | None
    sha256: str | None
    warnings: tuple[warnings.WarningMessage, ...]

    def warning_lines(self) -> list[str]:
        """``Category: message`` of each Python warning, once each, in order (a batch row's)."""
        lines = (f"{w.category.__name__}: {str(w.message).strip()}" for w in self.warnings)
        return [line for line in dict.fromkeys(lines) if line]

    def rewarn(self) -> None:
        """Issue the recorded warnings again, where they were raised, to the filters in force
        (what :func:`auditor.check` does, so that a caller sees them as before)."""
        for w in self.warnings:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)


class LastStage:
    """A :class:`~auditor.core.recorder.Recorder` listener that keeps the last stage announced:
    what an out-of-memory line names (:func:`auditor.failures.classify`'s ``stage``)."""

    def __init__(self) -> None:
        self.stage: str | None = None

    def __call__(self, update: Update) -> None:
        self.stage = update.stage


def run_check(
    flight_or_path: FlightSeries | str | os.PathLike,
    config: RunConfig,
    *,
    recorder: Recorder | None = None,
    name: str | None = None,
    sha256: str | None = None,
) -> Outcome:
    """Read a log, if given a path, and audit it: what ``auditor check`` does.

    Parameters
    ----------
    flight_or_path : FlightSeries, str or Path
        A .tlog, .bin, .ulg or export-format .csv file, or a flight already
        read (:func:`auditor.logs.read_flight`).
    config : RunConfig
    recorder : Recorder, optional
        Told each stage ("reading the log" first, for a path) and keeps
        their times.
    name : str, optional
        What the reports call the log (a service names it as its client
        did); default the file's own name, as the reader gives it.
    sha256 : str, optional
        The SHA-256 (hex) of the log's file, if the caller knows it. A path
        whose bytes hash otherwise is refused before it is read
        (:class:`LogChanged`); a flight series is reported as read from that
        file.

    Returns
    -------
    Outcome

    Raises
    ------
    AuditorError, OSError, MemoryError
        What :func:`auditor.failures.classify` turns into one line and
        exit 2 (a :class:`~auditor.core.errors.FilterDesignError` names the
        log); anything else is a bug (exit 3). Warnings raised before the
        exception are dropped with it.
    """
    rec = recorder if recorder is not None else Recorder()
    try:
        return _run_check(flight_or_path, config, rec, name, sha256)
    except FilterDesignError as e:  # the flight's sample rate is what a filter cannot take: say whose
        label = name if name is not None or isinstance(flight_or_path, FlightSeries) else str(flight_or_path)
        if label is None:
            raise
        raise FilterDesignError(f"{label}: {e}") from None


def _run_check(flight_or_path, config: RunConfig, rec: Recorder, name: str | None, sha256: str | None) -> Outcome:
    # recorded, not shown: a worker process has no terminal, and the command line prints them
    # once each after a run that finishes (auditor.cli.main)
    with warnings.catch_warnings(record=True) as caught:
        if isinstance(flight_or_path, FlightSeries):
            flight, fallback, digest = flight_or_path, None, sha256
        else:
            path = Path(flight_or_path)
            digest = _sha256(path)
            if sha256 is not None and digest is not None and digest != sha256:  # (None: the reader refuses it)
                raise LogChanged(f"{flight_or_path}: the file changed since it was hashed (its SHA-256 differs)")
            with rec.stage("reading the log", announce="reading the log"):
                flight = read_flight(path, system=config.system, component=config.component)
            fallback = str(flight_or_path)  # the report's name for a flight the reader left unnamed
        if name is not None and flight.name != name:
            flight = dataclasses.replace(flight, name=name)
        log_name = name if name is not None else fallback
        result = audit(
            flight,
            config.platform,
            config.cueing,
            perception=config.perception,
            scale=config.scale,
            model=config.model,
            suggest=config.suggest,
            series=config.series,
            recorder=rec,
            log_name=log_name,
            log_sha256=digest,
            with_optimal=config.with_optimal,
        )
    return Outcome(result, flight, flight.name or log_name, digest, tuple(caught))


def _sha256(path: Path) -> str | None:
    """The file's SHA-256, hex, read in blocks; None for what is not a regular file (a pipe,
    ``/dev/zero``: the reader refuses it, and hashing it would never end)."""
    if not path.is_file():
        return None
    with open(path, "rb") as fh:  # in blocks: a long log is not held in memory a second time
        return hashlib.file_digest(fh, "sha256").hexdigest()
