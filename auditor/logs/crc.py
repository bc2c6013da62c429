"""The MAVLink checksum (CRC-16/MCRF4XX, "X.25"), over many frames at once.

pymavlink's ``x25crc`` checks one frame per call; a one-hour telemetry log
holds about a million frames, so a Python call per frame would dominate
the read. Here the CRC state of every frame is advanced together, two bytes
per numpy step, with a 65536-entry table (the 16-bit state is fully
shifted out by two input bytes, so one table look-up replaces two byte
steps). Frames are sorted by length, longest first, so at each step the
frames still running are a prefix of the arrays: about 140 numpy steps for
a whole log, whatever its mix of message lengths.
"""

import numpy as np
from numpy.typing import NDArray

_POLY = 0x8408  # reflected 0x1021


def _byte_table() -> NDArray[np.uint16]:
    crc = np.arange(256, dtype=np.uint32)
    for _ in range(8):
        crc = np.where(crc & 1, (crc >> 1) ^ _POLY, crc >> 1)
    return crc.astype(np.uint16)


_T8 = _byte_table()


def crc_table() -> NDArray[np.uint16]:
    """The byte table: state s, byte b -> ``(s >> 8) ^ table[(s ^ b) & 0xff]``."""
    return _T8


def _word_table() -> NDArray[np.uint16]:
    # state s, input word w: after bytes (w & 0xff), (w >> 8) from state s the new
    # state depends only on x = s ^ w; start from state x with input bytes 0, 0.
    x = np.arange(65536, dtype=np.uint32)
    s = (x >> 8) ^ _T8[x & 0xFF]
    s = (s >> 8) ^ _T8[s & 0xFF]
    return s.astype(np.uint16)


_T16 = _word_table()


def crc_bytes(buf: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of one byte string (reference, for tests).

    Parameters
    ----------
    buf : bytes
        The bytes to check.
    crc : int
        Initial state (0xFFFF for MAVLink).
    """
    for b in buf:
        crc = int((crc >> 8) ^ _T8[(crc ^ b) & 0xFF])
    return crc


def frame_crcs(
    data: NDArray[np.uint8],
    first: NDArray[np.int64],
    span: NDArray[np.int64],
    extra: NDArray[np.uint8],
) -> NDArray[np.uint16]:
    """CRCs of many frames at once.

    Parameters
    ----------
    data : ndarray of uint8, shape (N,)
        The whole file, with at least 2 bytes of padding after the last
        frame checked.
    first : ndarray of int64, shape (n,)
        Offset of the first checked byte of each frame (the byte after the
        magic marker).
    span : int or ndarray of int, shape (n,)
        Number of checked bytes of each frame (header after the marker and
        payload).
    extra : ndarray of uint8, shape (n,)
        The message type's CRC_EXTRA byte, appended after the checked bytes.

    Returns
    -------
    crc : ndarray of uint16, shape (n,)

    Notes
    -----
    Byte pairs are read as little-endian uint16 words through two views of
    ``data`` (even and odd offsets), so no word array is built: a frame's
    parity never changes as it advances two bytes at a time.
    """
    first = np.asarray(first, dtype=np.int64)
    span = np.broadcast_to(np.asarray(span, dtype=np.int64), first.shape)
    crc = np.full(first.shape, 0xFFFF, dtype=np.uint16)
    m = (data.shape[0] - 1) // 2 * 2
    even = data[:m].view("<u2")
    odd = data[1 : m + 1].view("<u2") if data.shape[0] > m else data[1 : m - 1].view("<u2")
    for parity, words in ((0, even), (1, odd)):
        sel = np.flatnonzero((first & 1) == parity)
        if sel.shape[0] == 0:
            continue
        sel = sel[np.argsort(-(span[sel] // 2), kind="stable")]  # longest first
        steps = span[sel] // 2
        # frames still running at word step j: those with more than j steps, a prefix
        running = sel.shape[0] - np.searchsorted(steps[::-1], np.arange(steps[0]), side="right")
        c = crc[sel]
        idx = first[sel] >> 1
        for j, a in enumerate(running.tolist()):
            c[:a] = _T16[c[:a] ^ words[idx[:a] + j]]
        crc[sel] = c
    tail = np.flatnonzero(span % 2)  # the odd last byte
    if tail.shape[0]:
        c = crc[tail]
        crc[tail] = (c >> 8) ^ _T8[(c ^ data[first[tail] + span[tail] - 1]) & 0xFF]
    crc = (crc >> 8) ^ _T8[(crc ^ extra) & 0xFF]
    return crc.astype(np.uint16)
