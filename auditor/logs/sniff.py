"""Which reader a file needs: by content first, by extension second."""

import os
import stat
from pathlib import Path

from auditor.core.errors import LogFormatError

ULOG_MAGIC = b"ULog\x01\x12\x35"
DATAFLASH_FMT = b"\xa3\x95\x80"
EXTENSIONS = {".tlog": "tlog", ".bin": "dataflash", ".ulg": "ulog", ".csv": "csv"}


def detect_format(path: str | os.PathLike[str]) -> str:
    """Format of a log file: ``"tlog"``, ``"dataflash"``, ``"ulog"`` or ``"csv"``.

    ULog and DataFlash files are recognised by their magic bytes (a
    DataFlash log starts with a FMT record), CSV by its ``t,`` header,
    anything else by its extension, and a file with none of these is tried
    as a tlog (whose reader fails clearly when it holds no frames).

    Parameters
    ----------
    path : str or Path
        The log file (its first bytes are read).

    Returns
    -------
    str
        ``"tlog"``, ``"dataflash"``, ``"ulog"`` or ``"csv"``.

    Raises
    ------
    LogFormatError
        If the file is empty, or not a regular file (a device such as
        /dev/zero, a pipe or a socket: an endless or one-pass stream).
    FileNotFoundError, IsADirectoryError
        From opening the file (the command line turns them into one line).
    """
    p = Path(path)
    with open(p, "rb") as fh:
        require_regular(p, os.fstat(fh.fileno()))
        head = fh.read(65536)
    if not head:
        raise LogFormatError(f"{p.name}: empty file")
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(DATAFLASH_FMT):
        return "dataflash"
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text.startswith(b"t,"):
        return "csv"
    ext = EXTENSIONS.get(p.suffix.lower())
    if ext:
        return ext
    if DATAFLASH_FMT in head:
        return "dataflash"
    return "tlog"


def require_regular(path: str | os.PathLike[str], st: os.stat_result) -> None:
    """Refuse anything but a regular file.

    A log is read whole and more than once (its format is sniffed first), so
    a character device (``/dev/zero``: endless), a pipe or a socket (one
    pass) cannot be one; copy it to a file first.

    Raises
    ------
    LogFormatError
        Naming the path as given and what it is.
    """
    if stat.S_ISREG(st.st_mode):
        return
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(21, "Is a directory", str(path))
    kind = (
        "a character device" if stat.S_ISCHR(st.st_mode)
        else "a block device" if stat.S_ISBLK(st.st_mode)
        else "a pipe" if stat.S_ISFIFO(st.st_mode)
        else "a socket" if stat.S_ISSOCK(st.st_mode)
        else "not a file"
    )  # fmt: skip
    raise LogFormatError(f"{path}: not a regular file ({kind}); a log must be a file (copy the stream to one first)")
