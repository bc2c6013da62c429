"""A job of the service, as typed data: its configuration, its status, and one phase of it for a worker.

- :class:`JobStatus`: where a job is (``queued``, ``running``, ``done``,
  ``error``); a job's drawings (HTML report and recording) take the same
  four, or None before anyone asks for them;
- :class:`ConfigFile`: the platform, cueing or perception of a job: a stored
  TOML (by its SHA-256), a built-in one by name (a cueing preset, a shipped
  perception set), or the default;
- :class:`JobConfig`: what a job audits with, checked when it is made. Its
  :meth:`~JobConfig.to_dict` is the form the store keeps and the API shows
  (the ``config`` of ``GET /api/audits``), and :meth:`~JobConfig.from_dict`
  reads it back;
- :class:`Task`: one phase of a job (``verdict`` or ``artifacts``) as the pool
  sends it to :func:`auditor.serve.worker.run_audit`.
"""

import dataclasses
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from auditor.core.errors import ConfigError
from auditor.core.models import MODELS
from auditor.core.validate import check_number


class JobStatus(StrEnum):
    """Where a job is: waiting for a worker, in one, finished with a verdict, or finished without one."""

    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    ERROR = "error"


class Phase(StrEnum):
    """What a worker does for a job: the verdict and its text reports, or the drawings (see
    :mod:`auditor.serve.worker`)."""

    VERDICT = "verdict"
    ARTIFACTS = "artifacts"


#: The configuration files of a job, in the order the store keeps them.
KINDS = ("platform", "cueing", "perception")

_SHA256 = re.compile(r"[0-9a-f]{64}")


@dataclass(frozen=True)
class ConfigFile:
    """A job's platform, cueing or perception.

    Attributes
    ----------
    load : str or None
        A built-in's name (a cueing preset, a shipped perception set) the
        worker loads; None for a stored TOML or the default.
    sha256 : str or None
        The SHA-256 of the stored TOML (lowercase hex); None for a built-in or the default.
    label : str
        What the job list and the reports call it: ``default``, a registered
        or built-in name, or ``upload:<hash prefix>``.
    path : str or None
        Where the worker reads the stored TOML (set by the runner with
        :meth:`JobConfig.located`; never stored, never compared).
    """

    load: str | None = None
    sha256: str | None = None
    label: str = "default"
    path: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for name in ("load", "sha256", "path"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, str) or not value):
                raise ConfigError(f"`{name}` of a job's file must be a non-empty string or None, got {value!r}")
        if not isinstance(self.label, str) or not self.label:
            raise ConfigError(f"`label` of a job's file must be a non-empty string, got {self.label!r}")
        if self.sha256 is not None and not _SHA256.fullmatch(self.sha256):
            raise ConfigError(f"`sha256` of a job's file must be a SHA-256 in lowercase hex, got {self.sha256!r}")
        if self.sha256 is not None and self.load is not None:
            raise ConfigError(f"a job's file is a stored TOML or a built-in, not both ({self.load!r}, {self.sha256})")
        if self.path is not None and self.sha256 is None:
            raise ConfigError(f"only a stored TOML has a path, got {self.path!r} for {self.label}")

    @property
    def source(self) -> str | None:
        """What the worker's loader takes: the stored TOML's path, the built-in's name, or None (the default).

        A stored TOML the runner did not locate is a bug (RuntimeError), never the default in its place.
        """
        if self.sha256 is not None and self.path is None:
            raise RuntimeError(f"the stored TOML {self.sha256} of {self.label} was not located (JobConfig.located)")
        return self.path if self.sha256 is not None else self.load


@dataclass(frozen=True)
class JobConfig:
    """What a job audits with (the upload's form, resolved), checked when made.

    Attributes
    ----------
    platform, cueing, perception : ConfigFile
    scale : float
        The cue scale, > 0.
    model : str
        One of :data:`auditor.core.models.MODELS`.
    suggest : bool
        Search the largest safe scale.
    with_optimal : bool
        Also solve the optimal cueing's reference (``check --with-optimal``).

    Raises
    ------
    ConfigError
        A field of the wrong type or out of range, named.
    """

    platform: ConfigFile = ConfigFile()
    cueing: ConfigFile = ConfigFile()
    perception: ConfigFile = ConfigFile()
    scale: float = 1.0
    model: str = "paper"
    suggest: bool = True
    with_optimal: bool = False

    def __post_init__(self) -> None:
        for kind in KINDS:
            if not isinstance(getattr(self, kind), ConfigFile):
                raise ConfigError(f"`{kind}` must be a ConfigFile, got {getattr(self, kind)!r}")
        object.__setattr__(self, "scale", check_number(self.scale, "scale", minimum=0.0, strict=True))
        if self.model not in MODELS:
            raise ConfigError(f"`model` must be one of {', '.join(MODELS)}, got {self.model!r}")
        for flag in ("suggest", "with_optimal"):
            if not isinstance(getattr(self, flag), bool):
                raise ConfigError(f"`{flag}` must be true or false, got {getattr(self, flag)!r}")

    def to_dict(self) -> dict:
        """The stored form, flat: ``platform``, ``platform_sha256``, ``platform_label``, the same for
        ``cueing`` and ``perception``, then ``scale``, ``model``, ``suggest`` and, when set,
        ``with_optimal`` (JSON-ready)."""
        out: dict = {}
        for kind in KINDS:
            f = getattr(self, kind)
            out.update({kind: f.load, f"{kind}_sha256": f.sha256, f"{kind}_label": f.label})
        out.update(scale=self.scale, model=self.model, suggest=self.suggest)
        return {**out, "with_optimal": True} if self.with_optimal else out

    @classmethod
    def from_dict(cls, data: dict) -> "JobConfig":
        """The configuration of :meth:`to_dict`'s form; ConfigError for a key it does not have or a
        bad value. Missing keys take their defaults (a data folder from before perception was a
        field has no ``perception*`` keys)."""
        known = {
            *KINDS,
            *(f"{k}_{s}" for k in KINDS for s in ("sha256", "label")),
            "scale",
            "model",
            "suggest",
            "with_optimal",
        }
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"a job's configuration has no key {unknown[0]!r} (keys: {', '.join(sorted(known))})")
        platform, cueing, perception = (
            ConfigFile(data.get(kind), data.get(f"{kind}_sha256"), data.get(f"{kind}_label") or "default")
            for kind in KINDS
        )
        rest = {k: data[k] for k in ("scale", "model", "suggest", "with_optimal") if k in data}
        return cls(platform, cueing, perception, **rest)

    def located(self, path_of: Callable[[str], Path]) -> "JobConfig":
        """This configuration with each stored TOML's ``path``: ``path_of(sha256)`` (the store's
        :meth:`~auditor.serve.store.JobStore.config_path`)."""

        def located(f: ConfigFile) -> ConfigFile:
            return f if f.sha256 is None else dataclasses.replace(f, path=str(path_of(f.sha256)))

        return dataclasses.replace(self, platform=located(self.platform), cueing=located(self.cueing),
                                   perception=located(self.perception))  # fmt: skip


@dataclass(frozen=True)
class Task:
    """One phase of one job, as a worker runs it (:func:`auditor.serve.worker.run_audit`).

    Attributes
    ----------
    config : JobConfig
        With the stored TOMLs located (:meth:`JobConfig.located`).
    log_name : str
        What the reports and errors call the log: the client's file name (a label, never a path).
    log_sha256 : str or None
        The stored log's SHA-256 (None: hashed by the audit).
    phase : Phase
    """

    config: JobConfig = JobConfig()
    log_name: str = ""
    log_sha256: str | None = None
    phase: Phase = Phase.VERDICT

    def __post_init__(self) -> None:
        if not isinstance(self.config, JobConfig):
            raise ConfigError(f"`config` must be a JobConfig, got {self.config!r}")
        if not isinstance(self.log_name, str):
            raise ConfigError(f"`log_name` must be a string, got {self.log_name!r}")
        sha = self.log_sha256
        if sha is not None and not (isinstance(sha, str) and _SHA256.fullmatch(sha)):
            raise ConfigError(f"`log_sha256` must be a SHA-256 in lowercase hex, got {self.log_sha256!r}")
        try:
            object.__setattr__(self, "phase", Phase(self.phase))
        except ValueError:
            raise ConfigError(f"`phase` must be one of {', '.join(Phase)}, got {self.phase!r}") from None
