"""Compiled kernels of the tlog reader (numba), beside their numpy references.

Importing this module imports numba (about 0.6 s of CPU, and the first
call of a kernel, even a cached one, about as much again), so only the tlog
reader imports it, and only for a file large enough that the compiled
walk repays that (:data:`auditor.logs.tlog.COMPILED_FROM_BYTES`).

The kernels compute exactly what the vectorised code of
:mod:`auditor.logs.tlog` and :mod:`auditor.logs.crc` computes, one byte
at a time instead of one numpy step over all candidates:

- :func:`block_candidates` - every ``0xFE`` / ``0xFD`` byte of a block
  whose frame has an id the dialect defines, fits in the file, has valid
  incompat flags and passes its CRC-16/MCRF4XX (with the id's
  CRC_EXTRA); the reference is :func:`auditor.logs.tlog._scan_block`
  for a block within its checking budget;
- :func:`headers` - the header fields of frames at given offsets; the
  reference is :func:`auditor.logs.tlog._headers`;
- :func:`frame_crcs` - the same CRC for given frames; the reference is
  :func:`auditor.logs.crc.frame_crcs`;
- :func:`gather_payloads` - payload bytes of given frames into the
  zero-padded rows of a matrix; the reference is the gather in
  :func:`auditor.logs.tlog.decode`.

Tests compare each with its reference (tests/test_logs_fast.py).
"""

import numba
import numpy as np
from numpy.typing import NDArray

V1, V2 = 0xFE, 0xFD
SIGNATURE_LEN = 13


@numba.njit(cache=True, nogil=True)
def _crc(pad, first, span, extra, tables):  # pragma: no cover - compiled
    # Slicing by 8: the CRC is linear, so 8 bytes advance the state by one
    # look-up per byte in tables[k] (a byte followed by k zero bytes), all
    # independent, instead of 8 look-ups each waiting for the previous one.
    crc = np.int64(0xFFFF)
    i, end = first, first + span
    while i + 8 <= end:
        crc = (
            tables[7, (crc ^ pad[i]) & 0xFF]
            ^ tables[6, ((crc >> 8) ^ pad[i + 1]) & 0xFF]
            ^ tables[5, pad[i + 2]]
            ^ tables[4, pad[i + 3]]
            ^ tables[3, pad[i + 4]]
            ^ tables[2, pad[i + 5]]
            ^ tables[1, pad[i + 6]]
            ^ tables[0, pad[i + 7]]
        )
        i += 8
    while i < end:
        crc = (crc >> 8) ^ tables[0, (crc ^ pad[i]) & 0xFF]
        i += 1
    return (crc >> 8) ^ tables[0, (crc ^ extra) & 0xFF]


@numba.njit(cache=True, nogil=True)
def _marks(pad, lo, hi, out):  # pragma: no cover - compiled
    # Offsets (from lo) of the 0xFE / 0xFD bytes of [lo, hi), eight bytes per
    # step: a word holds a byte equal to c when (x - 0x01..) & ~x & 0x80.. is
    # not zero for x = word ^ c..; only such words are looked at byte by byte.
    words = pad[: pad.shape[0] // 8 * 8].view(np.uint64)
    ones, highs = np.uint64(0x0101010101010101), np.uint64(0x8080808080808080)
    fe, fd = np.uint64(0xFEFEFEFEFEFEFEFE), np.uint64(0xFDFDFDFDFDFDFDFD)
    n = 0
    at = lo
    while at < hi:
        if at % 8 == 0 and at + 8 <= hi:
            x = words[at >> 3]
            a, b = x ^ fe, x ^ fd
            if (((a - ones) & ~a) | ((b - ones) & ~b)) & highs == 0:
                at += 8
                continue
        m = pad[at]
        if (m == V1) | (m == V2):
            out[n] = at - lo
            n += 1
        at += 1
    return n


@numba.njit(cache=True, nogil=True)
def _block_candidates(pad, size, lo, hi, budget, pos_of_id, extras, tables, out):  # pragma: no cover - compiled
    n_marks = _marks(pad, lo, hi, out)
    if n_marks * 8 > budget:
        return -1
    n = 0
    for j in range(n_marks):  # the valid ones overwrite the list in place (n <= j)
        at = lo + out[j]
        plen = np.int64(pad[at + 1])
        if pad[at] == V2:
            flags = np.int64(pad[at + 2])
            if flags & 0xFE:
                continue
            msgid = np.int64(pad[at + 7]) | (np.int64(pad[at + 8]) << 8) | (np.int64(pad[at + 9]) << 16)
            hdr = 10
            total = 12 + plen + SIGNATURE_LEN * (flags & 1)
        else:
            msgid = np.int64(pad[at + 5])
            hdr = 6
            total = 8 + plen
        if at + total > size or msgid >= pos_of_id.shape[0]:
            continue
        k = pos_of_id[msgid]
        if k < 0:
            continue
        c = at + hdr + plen
        sent = np.int64(pad[c]) | (np.int64(pad[c + 1]) << 8)
        if _crc(pad, at + 1, hdr - 1 + plen, extras[k], tables) == sent:
            out[n] = out[j]
            n += 1
    return n


def block_candidates(
    pad: NDArray[np.uint8],
    size: int,
    lo: int,
    hi: int,
    budget: int,
    pos_of_id: NDArray[np.int32],
    extras: NDArray[np.uint8],
    tables: NDArray[np.int64],
) -> NDArray[np.int64] | None:
    """Offsets in ``[lo, hi)`` of the magic bytes of CRC-valid frames, ascending.

    Parameters
    ----------
    pad : ndarray of uint8, shape (>= size + 16,)
        The file's bytes, zero-padded (header reads may run past the end).
    size : int
        The file's size, bytes.
    lo, hi : int
        The block; every marker byte in it is checked, unless the block is
        too dense with markers for the budget.
    budget : int
        Checked bytes allowed for the block: when its markers times the
        shortest frame (8 bytes) exceed it, nothing is checked and None is
        returned (the numpy path orders and limits such a block's candidates).
    pos_of_id : ndarray of int32, shape (max_id + 1,)
        Message id -> index into ``extras``, -1 where the dialect lacks it.
    extras : ndarray of uint8
        CRC_EXTRA by index.
    tables : ndarray of int64, shape (8, 256)
        :func:`slice_tables` of CRC-16/MCRF4XX's byte table.

    Returns
    -------
    ndarray of int64, or None
        None when the block is too dense for the budget.
    """
    out = np.empty(max(hi - lo, 0), dtype=np.int32)  # offsets from lo: 4 bytes per byte of the block at most
    n = _block_candidates(pad, size, lo, hi, budget, pos_of_id, extras, tables, out)
    return None if n < 0 else out[:n] + np.int64(lo)


@numba.njit(cache=True, nogil=True)
def _frame_crcs(data, first, span, extra, tables, out):  # pragma: no cover - compiled
    for j in range(first.shape[0]):
        out[j] = _crc(data, first[j], span[j], extra[j], tables)


def frame_crcs(
    data: NDArray[np.uint8],
    first: NDArray[np.int64],
    span: NDArray[np.int64],
    extra: NDArray[np.uint8],
    tables: NDArray[np.int64],
) -> NDArray[np.uint16]:
    """CRC-16/MCRF4XX of ``data[first:first+span]`` then ``extra``, per frame (as :func:`auditor.logs.crc.frame_crcs`).

    ``tables`` is :func:`slice_tables` of the byte table.
    """
    out = np.empty(first.shape[0], dtype=np.uint16)
    _frame_crcs(data, np.asarray(first, np.int64), np.asarray(span, np.int64), extra, tables, out)
    return out


def slice_tables(byte_table: NDArray[np.uint16]) -> NDArray[np.int64]:
    """Tables for slicing by 8: row k maps a byte to the state after it and k zero bytes (from state 0).

    Row 0 is the byte table itself, as int64 (the kernels compute in int64).
    """
    t8 = byte_table.astype(np.int64)
    out = np.empty((8, 256), dtype=np.int64)
    out[0] = t8
    for k in range(1, 8):
        out[k] = (out[k - 1] >> 8) ^ t8[out[k - 1] & 0xFF]
    return out


@numba.njit(cache=True, nogil=True)
def _gather(data, pstart, plen, buf):  # pragma: no cover - compiled
    width = buf.shape[1]
    for j in range(pstart.shape[0]):
        s = pstart[j]
        n = min(plen[j], width)
        for i in range(n):
            buf[j, i] = data[s + i]


def gather_payloads(
    data: NDArray[np.uint8], pstart: NDArray[np.int64], plen: NDArray[np.int64], width: int
) -> NDArray[np.uint8]:
    """Payloads into rows of a zero-padded ``(n, width)`` matrix (MAVLink 2 truncation undone)."""
    buf = np.zeros((pstart.shape[0], width), dtype=np.uint8)
    _gather(data, pstart, plen, buf)
    return buf


@numba.njit(cache=True, nogil=True)
def _headers(pad, at, size, ids, is2, plen, hdr, msgid, signed, total, pos, known, fits):  # pragma: no cover
    top = ids.shape[0] - 1
    for j in range(at.shape[0]):
        a = at[j]
        v2 = pad[a] == V2
        n = np.int64(pad[a + 1])
        flags = np.int64(pad[a + 2]) if v2 else 0
        if v2:
            mid = np.int64(pad[a + 7]) | (np.int64(pad[a + 8]) << 8) | (np.int64(pad[a + 9]) << 16)
        else:
            mid = np.int64(pad[a + 5])
        h = 10 if v2 else 6
        sig = (flags & 1) == 1
        tot = h + n + 2 + SIGNATURE_LEN * sig
        p = min(np.searchsorted(ids, mid), top)
        is2[j], plen[j], hdr[j], msgid[j], signed[j], total[j] = v2, n, h, mid, sig, tot
        pos[j], known[j], fits[j] = p, ids[p] == mid, (a + tot <= size) and (flags & 0xFE) == 0


def headers(pad: NDArray[np.uint8], at: NDArray[np.int64], size: int, ids: NDArray[np.int64]) -> tuple:
    """The fields of ``auditor.logs.tlog._Headers`` for frames at ``at``, in one pass (reference: ``_headers``).

    Returns
    -------
    tuple
        ``is2, plen, hdr, msgid, signed, total, pos, known, fits`` (see ``_Headers``).
    """
    n = at.shape[0]
    i64 = [np.empty(n, np.int64) for _ in range(5)]
    is2, signed, known, fits = (np.empty(n, np.bool_) for _ in range(4))
    plen, hdr, msgid, total, pos = i64
    _headers(pad, at, size, ids, is2, plen, hdr, msgid, signed, total, pos, known, fits)
    return is2, plen, hdr, msgid, signed, total, pos, known, fits
