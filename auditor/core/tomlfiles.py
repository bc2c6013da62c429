"""TOML files that are either shipped in a package by name or given as a path.

The cueing presets (``cueing/presets``) and the perception sets
(``perception/sets``) are read the same way: a bare name with no suffix that
is not a file names a shipped file; anything else is a path. Errors that
make the file unusable are :class:`~auditor.core.errors.ConfigError` in one
line; an ``OSError`` of reading a path (a missing file, a folder) is left to
the caller, which names it in its own words.
"""

import os
import tomllib
from importlib import resources
from pathlib import Path

from auditor.core.errors import ConfigError


def shipped(package: str, folder: str) -> list[str]:
    """Names (file stems) of the ``.toml`` files shipped in ``package/folder``, sorted."""
    here = resources.files(package).joinpath(folder)
    return sorted(p.name[:-5] for p in here.iterdir() if p.name.endswith(".toml"))


def read_named_toml(
    name_or_path: str | os.PathLike[str],
    package: str,
    folder: str,
    kind: str,
    item: str,
    items: str,
    label: str | None = None,
) -> tuple[dict, str]:
    """The data of a shipped TOML file by name, or of a TOML file by path, and where it came from.

    Parameters
    ----------
    name_or_path : str or Path
    package, folder : str
        Where the shipped files are (``"cueing"``, ``"presets"``).
    kind, item, items : str
        Words for messages: ``"cueing"``, ``"preset"``, ``"presets"``.
    label : str, optional
        A shipped file's ``where`` is ``f"{label} {name}"`` (default ``item``).

    Returns
    -------
    (data, where) : (dict, str)

    Raises
    ------
    ConfigError
        An unknown name, a file that is not UTF-8 text, or not valid TOML.
    OSError
        Reading the path failed (FileNotFoundError, IsADirectoryError, ...).
    """
    p = Path(name_or_path)
    if not p.exists() and p.suffix == "" and p.parent == Path("."):
        names = shipped(package, folder)
        if str(name_or_path) not in names:
            raise ConfigError(f"no {kind} file or {item} named {str(name_or_path)!r} ({items}: {', '.join(names)})")
        text = resources.files(package).joinpath(folder, f"{name_or_path}.toml").read_text("utf-8")
        where = f"{label or item} {name_or_path}"
    else:
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ConfigError(f"{p}: not a TOML {kind} file (not UTF-8 text)") from None
        where = str(p)
    try:
        return tomllib.loads(text), where
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{where}: not valid TOML: {e}") from None
