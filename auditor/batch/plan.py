"""Planning a batch: which logs, which configurations, which audits.

A *scenario* is one row of the results table: one log file (by path), one
platform and one cueing configuration. An *audit* is the work behind it,
keyed by what decides its outcome: the sha256 of the log's bytes and the
hash of the resolved configuration (:func:`config_hash`). Two scenarios with
the same key (the same log content at two paths, or two platform files
that resolve to the same platform) share one audit; each keeps its own row.
"""

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from auditor.core.errors import ConfigError
from auditor.platform import Platform, load_platform
from auditor.platform.dynamics import check_model
from auditor.version import __version__
from cueing import CueingParams, load_cueing
from perception import PerceptionParams, load_perception

#: Extensions of the logs a directory is searched for (case-insensitive).
LOG_EXTENSIONS = (".tlog", ".bin", ".ulg", ".csv")

#: Label of the embedded platform and of the built-in cueing in the table.
DEFAULT_LABEL = "default"


@dataclass(frozen=True)
class Config:
    """One resolved platform x cueing configuration, and how it is run.

    Attributes
    ----------
    platform_label, cueing_label : str
        What the user named (a path, a preset, or ``"default"``).
    platform : Platform
        The platform the label names, read.
    cueing : CueingParams
        The cueing the label names, read.
    model : str
        The dynamic model, "paper" or "exact".
    scale : float
        The scale factor applied to the cue (1: full scale).
    suggest : bool
        Whether the audit searches for the largest scale that passes.
    hash : str
        :func:`config_hash` of all the above but the labels.
    perception_label : str
        What the user named with ``--perception`` (a set's name, a path, or
        ``"default"``).
    perception : PerceptionParams or None
        The perception set the fidelity is scored with (None: the default
        set, :data:`perception.DEFAULT_SET`).
    with_optimal : bool
        Whether each audit also solves the optimal cueing on the same flight,
        as the fidelity's reference (``check --with-optimal``).
    """

    platform_label: str
    cueing_label: str
    platform: object = field(repr=False)
    cueing: object = field(repr=False)
    model: str = "paper"
    scale: float = 1.0
    suggest: bool = True
    hash: str = ""
    perception_label: str = DEFAULT_LABEL
    perception: object = field(default=None, repr=False)
    with_optimal: bool = False


@dataclass(frozen=True)
class Job:
    """One audit: a log's content against one configuration.

    Attributes
    ----------
    log : str
        The path the log is read from (the first scenario's).
    log_sha256 : str
        sha256 of the log's bytes when the batch was planned.
    config : Config
        The platform x cueing configuration it is audited with.
    """

    log: str
    log_sha256: str
    config: Config

    @property
    def key(self) -> tuple[str, str]:
        """(log_sha256, config hash): what the results table is keyed by."""
        return (self.log_sha256, self.config.hash)


@dataclass(frozen=True)
class LogFile:
    """A log found for the batch, with its hash (or why it has none).

    ``sha256`` is "" and ``error`` says why when the file could not be read.
    """

    path: str
    size: int = 0
    mtime_ns: int = 0
    sha256: str = ""
    error: str = ""
    error_type: str = ""


def find_logs(paths, exclude=()) -> list[str]:
    """Expand files and directories into the list of logs to audit.

    Parameters
    ----------
    paths : iterable of str or Path
        Files are taken as they are, whatever their extension; directories
        are searched recursively for :data:`LOG_EXTENSIONS` (any case),
        hidden files and folders skipped.
    exclude : iterable of str or Path
        Files never taken (the results table and the summaries, which may
        sit among the logs).

    Returns
    -------
    logs : list of str
        In the order given, each directory's files sorted; a file named
        twice is listed once.

    Raises
    ------
    ConfigError
        A path that does not exist, or no log at all.
    """
    skip = {os.path.realpath(p) for p in exclude}
    seen, logs = set(), []

    def take(p: Path):
        real = os.path.realpath(p)
        if real not in seen and real not in skip:
            seen.add(real)
            logs.append(str(p))

    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            found = []
            for root, dirs, files in os.walk(p):
                dirs[:] = sorted(d for d in dirs if not d.startswith("."))
                found += [Path(root, f) for f in files if not f.startswith(".") and f.lower().endswith(LOG_EXTENSIONS)]
            for f in sorted(found):
                take(f)
        elif p.exists():
            take(p)
        else:
            raise ConfigError(f"{raw}: no such file or directory")
    if not logs:
        where = ", ".join(map(str, paths)) or "(no paths given)"
        raise ConfigError(f"no logs found in {where} (looked for {', '.join(LOG_EXTENSIONS)})")
    return logs


def hash_log(path, known=None) -> LogFile:
    """sha256 of a log's bytes, reusing a known hash when size and mtime match.

    Parameters
    ----------
    path : str
    known : dict, optional
        ``(path, size, mtime_ns) -> sha256`` from an earlier results table;
        a file whose path, size and modification time all match is not read
        again (make's rule; ``--force`` re-reads every file).

    Returns
    -------
    LogFile
        With ``error`` set instead of raising when the file cannot be read.
    """
    try:
        st = os.stat(path)
        key = (str(path), st.st_size, st.st_mtime_ns)
        if known and key in known:
            return LogFile(str(path), st.st_size, st.st_mtime_ns, known[key])
        with open(path, "rb") as fh:
            digest = hashlib.file_digest(fh, "sha256").hexdigest()
        return LogFile(str(path), st.st_size, st.st_mtime_ns, digest)
    except OSError as e:
        return LogFile(str(path), error=f"{path}: {e.strerror or e}", error_type=type(e).__name__)


def config_hash(
    platform: Platform,
    cueing: CueingParams,
    model: str,
    scale: float,
    suggest: bool,
    perception: PerceptionParams | None = None,
    with_optimal: bool = False,
) -> str:
    """sha256 of everything besides the log that decides an audit's row.

    Parameters
    ----------
    platform : Platform
        Hashed as :meth:`Platform.to_dict` without ``source`` (where the
        file was read from does not change the audit; its content does).
    cueing : CueingParams
        Hashed as :meth:`CueingParams.to_dict`.
    model : str
        The dynamic model, "paper" or "exact".
    scale : float
        The scale factor applied to the cue.
    suggest : bool
        A row audited without the scale search lacks the suggested scale.
    perception : PerceptionParams, optional
        Hashed as :meth:`PerceptionParams.to_dict` (None: the default set),
        as it decides the row's fidelity.
    with_optimal : bool
        A row audited with the optimal cueing's reference has its
        ``optimal_total_thr``.

    Returns
    -------
    str
        64 hex digits. The auditor version is hashed too, so rows from
        another version are audited again.
    """
    pf = platform.to_dict()
    pf.pop("source", None)
    payload = {
        "platform": pf,
        "cueing": cueing.to_dict(),
        "model": model,
        "scale": float(scale),
        "suggest": bool(suggest),
        # only when set, so every hash of before the option still names its rows
        **({"with_optimal": True} if with_optimal else {}),
        "perception": (perception if perception is not None else load_perception()).to_dict(),
        "auditor_version": __version__,
    }
    text = json.dumps(payload, sort_keys=True, default=_jsonable, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot hash {type(x).__name__}")


def load_configs(
    platforms, cueings, *, model="paper", scale=1.0, suggest=True, perception=None, with_optimal=False
) -> list[Config]:
    """Resolve every platform x cueing combination, failing on the first bad file.

    Parameters
    ----------
    platforms : sequence of str, Path or None
        Platform files; None is the embedded Table 1 platform.
    cueings : sequence of str, Path or None
        Cueing files or preset names; None is the built-in tuning.
    model : {"paper", "exact"}
        The dynamic model (:func:`auditor.audit.audit`).
    scale : float
        The scale factor applied to the cue, > 0.
    suggest : bool
        Whether each audit searches for the largest scale that passes.
    perception : str, Path or None
        A perception set's name or TOML file (``--perception``), the same
        for every configuration; None is the default set.
    with_optimal : bool
        Whether each audit also solves the optimal cueing's reference
        (``--with-optimal``).

    Returns
    -------
    list of Config
        Platforms outer, cueings inner, in the order given; duplicates
        (by label) dropped.

    Raises
    ------
    ConfigError
        A file that cannot be read or holds an impossible value, a bad
        model or scale: it would spoil every row, so nothing is audited.
    """
    check_model(model)
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0):
        raise ConfigError(f"--scale must be a number > 0, got {scale!r}")

    def resolved(loader, path, what):
        try:
            return loader(path)
        except OSError as e:
            raise ConfigError(f"{what} {path}: {e.strerror or e}") from None
        except UnicodeDecodeError:
            raise ConfigError(f"{what} {path}: not a text (TOML) file") from None

    pfs = {_label(p): resolved(load_platform, p, "--platform") for p in platforms or [None]}
    cus = {_label(c): resolved(load_cueing, c, "--cueing") for c in cueings or [None]}
    pe = resolved(load_perception, perception, "--perception")
    return [
        Config(
            pl,
            cl,
            pf,
            cu,
            model,
            float(scale),
            bool(suggest),
            config_hash(pf, cu, model, scale, suggest, pe, with_optimal=bool(with_optimal)),
            perception_label=_label(perception),
            perception=pe,
            with_optimal=bool(with_optimal),
        )
        for pl, pf in pfs.items()
        for cl, cu in cus.items()
    ]


def _label(p) -> str:
    return DEFAULT_LABEL if p is None else str(p)
