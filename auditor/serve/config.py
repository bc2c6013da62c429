"""The service's configuration file (``auditor serve --config lab.toml``) and its API keys.

A lab's file names its platforms and cueing tunings, its API keys and its
limits; every table is optional::

    [service]
    max_upload_mb = 512     # uploads over this are answered 413
    workers = 2             # audit worker processes (ignored with --scheduler)
    wait_s = 60             # the longest POST /api/audits?wait=true waits, s

    [limits]
    job_memory_mb = 4096    # address space an audit may add to its worker's; 0: none, else 256 at least
    job_time_s = 600        # wall time of one audit; 0: none

    [platforms]             # name = platform file, relative to this file
    rig-a = "platforms/rig_a.toml"

    [cueings]               # name = cueing file, relative to this file
    gentle = "cueing/gentle.toml"

    [keys.ci]               # a key's name is what the job list shows, never the key
    sha256 = "9f86d0..."    # SHA-256 of the key, in hex (auditor serve --new-key)
    scopes = ["write"]      # "read", "write" (includes read), "admin" (includes both)

Keys are given as the hash of their secret, so the file itself grants
nothing to whoever reads it. Options on the command line override the file.
"""

import hashlib
import re
import secrets
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from auditor.core.errors import ConfigError
from auditor.core.validate import check_number
from auditor.serve.pool import Limits

#: What each scope grants: write includes read, admin includes both.
SCOPES = {"read": {"read"}, "write": {"read", "write"}, "admin": {"read", "write", "admin"}}

#: Names of registered platforms, cueings and keys: what the API and the page show.
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")

#: The tables of the file and the keys each may hold (None: any name, checked by the table's reader).
_TABLES: dict[str, set[str] | None] = {"service": {"max_upload_mb", "workers", "wait_s"},
                                       "limits": {"job_memory_mb", "job_time_s"},
                                       "platforms": None, "cueings": None, "keys": None}  # fmt: skip


@dataclass(frozen=True)
class Key:
    """An API key: its ``name``, the SHA-256 of its secret, and the scopes it grants (expanded)."""

    name: str
    sha256: str
    scopes: frozenset


@dataclass(frozen=True)
class ServeConfig:
    """Everything ``--config`` can set, with the embedded defaults."""

    max_upload_mb: float = 512.0
    workers: int = 2
    wait_s: float = 60.0
    limits: Limits = field(default_factory=Limits)
    platforms: dict = field(default_factory=dict)  # name -> Path
    cueings: dict = field(default_factory=dict)  # name -> Path
    keys: tuple = ()  # of Key

    def key_for(self, secret: str | None) -> Key | None:
        """The key whose secret this is, or None (compared in constant time against every key)."""
        if not secret:
            return None
        digest = hashlib.sha256(secret.encode()).hexdigest()
        found = None
        for key in self.keys:
            if secrets.compare_digest(key.sha256, digest):
                found = key
        return found


def new_key() -> tuple[str, str]:
    """A fresh API key: (secret, its SHA-256 for the config file)."""
    secret = secrets.token_urlsafe(32)
    return secret, hashlib.sha256(secret.encode()).hexdigest()


def load_serve_config(path=None) -> ServeConfig:
    """Read ``--config`` (None: the defaults), checking every key; a bad file raises ConfigError naming it."""
    if path is None:
        return ServeConfig()
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"--config {path}: {e.strerror or e}") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"--config {path}: not a valid TOML file ({e})") from None
    try:
        return _config(data, path.parent)
    except ConfigError as e:
        raise ConfigError(f"--config {path}: {e}") from None


def _config(data: dict, here: Path) -> ServeConfig:
    for name, value in data.items():
        if name not in _TABLES:
            raise ConfigError(f"unknown table [{name}] (known: {', '.join(_TABLES)})")
        if not isinstance(value, dict):
            raise ConfigError(f"[{name}] must be a table")
        allowed = _TABLES[name]
        if allowed is None:
            continue
        for key in value:
            if key not in allowed:
                raise ConfigError(f"unknown key {key!r} in [{name}] (known: {', '.join(sorted(allowed))})")
    service, limits = data.get("service", {}), data.get("limits", {})
    return ServeConfig(
        max_upload_mb=_number(service, "max_upload_mb", 512.0, "service", lo=0.0, hi=1 << 20, strict=True),
        workers=int(_number(service, "workers", 2, "service", lo=1, hi=256, integer=True)),
        wait_s=_number(service, "wait_s", 60.0, "service", lo=0.0, hi=3600.0),
        limits=Limits(
            memory_mb=_memory(limits),
            time_s=_number(limits, "job_time_s", Limits.time_s, "limits", lo=0.0, hi=7 * 86400.0),
        ),
        platforms=_files(data.get("platforms", {}), "platforms", here),
        cueings=_files(data.get("cueings", {}), "cueings", here),
        keys=tuple(_key(name, value) for name, value in data.get("keys", {}).items()),
    )


def _memory(limits: dict) -> float:
    """``job_memory_mb``: 0 (none) or 256 at least. It is what an audit may add to the address space
    of its worker at rest (about 490 MB: the pipeline, numba's compiler); the 2-minute sample adds
    about 70 MB, an hour of tlog 140, three hours 220: under 256 a lab would refuse ordinary flights."""
    value = _number(limits, "job_memory_mb", Limits.memory_mb, "limits", lo=0.0, hi=1 << 24)
    if 0 < value < 256:
        raise ConfigError(f"[limits] job_memory_mb must be 0 (no limit) or at least 256, got {value!r}")
    return value


def _number(table: dict, key: str, default: float, where: str, *, lo: float, hi: float, strict: bool = False,
            integer: bool = False) -> float:  # fmt: skip
    """``[where] key`` of the file (``default`` when absent), by :func:`~auditor.core.validate.check_number`
    (named ``where.key``), in [lo, hi] ((lo, hi] when ``strict``); ``integer``: a TOML integer too."""
    value = table.get(key, default)
    if integer and (isinstance(value, bool) or not isinstance(value, int)):
        raise ConfigError(f"`{where}.{key}` must be an integer, got {value!r}")
    return check_number(value, f"{where}.{key}", minimum=lo, strict=strict, maximum=hi)


def _files(table: dict, where: str, here: Path) -> dict:
    out = {}
    for name, value in table.items():
        if not NAME.match(name):
            raise ConfigError(f"[{where}] {name!r}: a name is letters, digits, '.', '_' or '-' (64 at most)")
        if not isinstance(value, str):
            raise ConfigError(f"[{where}] {name} must be a file path (a string)")
        out[name] = (here / value).resolve()
    return out


def _key(name: str, value) -> Key:
    if not NAME.match(name):
        raise ConfigError(f"[keys] {name!r}: a name is letters, digits, '.', '_' or '-' (64 at most)")
    if not isinstance(value, dict) or set(value) - {"sha256", "scopes"}:
        raise ConfigError(f"[keys.{name}] holds sha256 and scopes only")
    digest, scopes = value.get("sha256"), value.get("scopes")
    if not isinstance(digest, str) or not re.fullmatch(r"[0-9a-f]{64}", digest):
        raise ConfigError(f"[keys.{name}] sha256 must be the key's SHA-256 in lowercase hex (auditor serve --new-key)")
    if not isinstance(scopes, list) or not scopes or any(s not in SCOPES for s in scopes):
        raise ConfigError(f"[keys.{name}] scopes must be a list of {', '.join(SCOPES)}")
    return Key(name, digest, frozenset().union(*(SCOPES[s] for s in scopes)))
