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
def _crc(
    pad: NDArray, first: int | np.integer, span: int | np.integer, extra: int | np.integer, tables: NDArray
) -> int:  # pragma: no cover - compiled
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
def _marks(pad: NDArray, lo: int, hi: int, out: NDArray) -> int:  # pragma: no cover - compiled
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
def _block_candidates(
    pad: NDArray,
    size: int,
    lo: int,
    hi: int,
    budget: int,
    pos_of_id: NDArray,
    extras: NDArray,
    tables: NDArray,
    out: NDArray,
) -> int:  # pragma: no cover - compiled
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
    tables: NDArray[np.int32],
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
    tables : ndarray of int32, shape (8, 256)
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
def _frame_crcs(
    data: NDArray, first: NDArray, span: NDArray, extra: NDArray, tables: NDArray, out: NDArray
) -> None:  # pragma: no cover - compiled
    for j in range(first.shape[0]):
        out[j] = _crc(data, first[j], span[j], extra[j], tables)


def frame_crcs(
    data: NDArray[np.uint8],
    first: NDArray[np.int64],
    span: NDArray[np.int64],
    extra: NDArray[np.uint8],
    tables: NDArray[np.int32],
) -> NDArray[np.uint16]:
    """CRC-16/MCRF4XX of ``data[first:first+span]`` then ``extra``, per frame (as :func:`auditor.logs.crc.frame_crcs`).

    ``tables`` is :func:`slice_tables` of the byte table.
    """
    out = np.empty(first.shape[0], dtype=np.uint16)
    _frame_crcs(data, np.asarray(first, np.int64), np.asarray(span, np.int64), extra, tables, out)
    return out


def slice_tables(byte_table: NDArray[np.uint16]) -> NDArray[np.int32]:
    """Tables for slicing by 8: row k maps a byte to the state after it and k zero bytes (from state 0).

    Row 0 is the byte table itself, as int32: the kernels compute in int64,
    but the 8 KiB of int32 tables stay in L1 beside the bytes where 16 KiB of
    int64 ones do not (a third less time for the walk's CRCs).
    """
    t8 = byte_table.astype(np.int32)
    out = np.empty((8, 256), dtype=np.int32)
    out[0] = t8
    for k in range(1, 8):
        out[k] = (out[k - 1] >> 8) ^ t8[out[k - 1] & 0xFF]
    return out


@numba.njit(cache=True, nogil=True)
def _gather(data: NDArray, pstart: NDArray, plen: NDArray, buf: NDArray) -> None:  # pragma: no cover - compiled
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
def _headers(
    pad: NDArray,
    at: NDArray,
    size: int,
    ids: NDArray,
    lookup: NDArray,
    is2: NDArray,
    plen: NDArray,
    hdr: NDArray,
    msgid: NDArray,
    signed: NDArray,
    total: NDArray,
    pos: NDArray,
    known: NDArray,
    fits: NDArray,
) -> None:  # pragma: no cover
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
        p = lookup[min(mid, lookup.shape[0] - 1)]  # min(searchsorted(ids, mid), top), from a table
        is2[j], plen[j], hdr[j], msgid[j], signed[j], total[j] = v2, n, h, mid, sig, tot
        pos[j], known[j], fits[j] = p, ids[p] == mid, (a + tot <= size) and (flags & 0xFE) == 0


def headers(
    pad: NDArray[np.uint8], at: NDArray[np.int64], size: int, ids: NDArray[np.int64], lookup: NDArray[np.int64]
) -> tuple:
    """The fields of ``auditor.logs.tlog._Headers`` for frames at ``at``, in one pass (reference: ``_headers``).

    ``lookup`` is :func:`id_lookup` of ``ids``: a table look-up instead of a
    binary search per frame (a third of the pass on a real log).

    Returns
    -------
    tuple
        ``is2, plen, hdr, msgid, signed, total, pos, known, fits`` (see ``_Headers``).
    """
    n = at.shape[0]
    i64 = [np.empty(n, np.int64) for _ in range(5)]
    is2, signed, known, fits = (np.empty(n, np.bool_) for _ in range(4))
    plen, hdr, msgid, total, pos = i64
    _headers(pad, at, size, ids, lookup, is2, plen, hdr, msgid, signed, total, pos, known, fits)
    return is2, plen, hdr, msgid, signed, total, pos, known, fits


def id_lookup(ids: NDArray[np.int64]) -> NDArray[np.int64]:
    """``min(searchsorted(ids, m), len(ids) - 1)`` for every id ``m`` up to ``ids[-1] + 1`` (larger ids: the last).

    ``ids`` is sorted ascending (the dialect's ids); the table has ``ids[-1] + 2`` entries.
    """
    return np.minimum(np.searchsorted(ids, np.arange(int(ids[-1]) + 2)), ids.shape[0] - 1).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _chain(pad: NDArray, size: int, at: NDArray, total: NDArray, out: NDArray) -> int:  # pragma: no cover - compiled
    prev_end = np.int64(0)
    n = at.shape[0]
    for i in range(n):  # records are their stamp and their frame
        if at[i] - 8 < prev_end:
            return -1
        prev_end = max(prev_end, at[i] + total[i])
    m = 0
    for i in range(n):
        q = at[i] + total[i] + 8
        if q >= size or (pad[q] != V1 and pad[q] != V2):
            continue
        if i + 1 < n and at[i + 1] == q:  # without overlaps, the first start at or after q is the next one's
            continue
        out[m] = q
        m += 1
    return m


def unchained(pad: NDArray[np.uint8], size: int, at: NDArray[np.int64], total: NDArray[np.int64]) -> NDArray | None:
    """Where a record's successor should begin but no accepted frame does, when no records overlap.

    The reference is the vectorised code of :func:`auditor.logs.tlog._scan`
    (``overlaps_earlier`` of the records, then the offsets ``at + total + 8``
    inside the file that hold a 0xFE / 0xFD byte and no accepted frame).

    Parameters
    ----------
    pad : ndarray of uint8
        The bytes, zero-padded.
    size : int
        Bytes of ``pad`` that are the file's (or the window's).
    at, total : ndarray of int64, shape (n,)
        The accepted frames' offsets (ascending) and lengths, bytes.

    Returns
    -------
    ndarray of int64, or None
        The offsets, ascending; None when a record (its 8-byte stamp
        included) overlaps an earlier one (the caller resolves overlaps first).
    """
    out = np.empty(at.shape[0], dtype=np.int64)
    m = _chain(pad, size, np.asarray(at, np.int64), np.asarray(total, np.int64), out)
    return None if m < 0 else out[:m]


@numba.njit(cache=True, nogil=True)
def _frame_fields(
    pad: NDArray,
    at: NDArray,
    is2: NDArray,
    stamp: NDArray,
    version: NDArray,
    seq: NDArray,
    sysid: NDArray,
    compid: NDArray,
) -> None:  # pragma: no cover - compiled
    eight = np.uint64(8)
    for j in range(at.shape[0]):
        a = at[j]
        s = np.uint64(0)
        for k in range(8):  # the record's stamp: big-endian, just before the frame
            s = (s << eight) | np.uint64(pad[a - 8 + k])
        stamp[j] = s
        o = 2 if is2[j] else 0  # MAVLink 2 has the incompat and compat flags before seq
        version[j] = 2 if is2[j] else 1
        seq[j] = pad[a + 2 + o]
        sysid[j] = pad[a + 3 + o]
        compid[j] = pad[a + 4 + o]


def frame_fields(pad: NDArray[np.uint8], at: NDArray[np.int64], is2: NDArray[np.bool_]) -> tuple:
    """Stamp (us, uint64), version (1 or 2), seq, sysid and compid (uint8) of the frames at ``at``.

    The reference is the gathers of :func:`auditor.logs.tlog._owned`.
    """
    n = at.shape[0]
    stamp = np.empty(n, np.uint64)
    version, seq, sysid, compid = (np.empty(n, np.uint8) for _ in range(4))
    _frame_fields(pad, np.asarray(at, np.int64), is2, stamp, version, seq, sysid, compid)
    return stamp, version, seq, sysid, compid


@numba.njit(cache=True, nogil=True)
def _records_in(
    rec_s: NDArray, rec_e: NDArray, size: int, lo: int, hi: int, res: NDArray
) -> None:  # pragma: no cover - compiled
    n = rec_s.shape[0]
    covered, between, count, chained = 0, 0, 0, 0
    first_cs, last_ce = np.int64(0), np.int64(0)
    for i in range(n):
        s, e = rec_s[i], rec_e[i]
        if s >= lo and s < hi:
            after_prev = s == 0 if i == 0 else s == rec_e[i - 1]
            before_next = e == size if i == n - 1 else e == rec_s[i + 1]
            chained += after_prev or before_next
        if e > lo and s < hi:  # the part of the record inside [lo, hi)
            cs, ce = min(max(s, lo), hi) - lo, min(max(e, lo), hi) - lo
            covered += ce - cs
            if count == 0:
                first_cs = cs
            elif cs > last_ce:
                between += 1
            last_ce = ce
            count += 1
    width = hi - lo
    res[0] = covered
    res[1] = (width > 0) if count == 0 else (first_cs > 0) + between + (last_ce < width)
    res[2] = chained
    res[3] = width > 0 and (count == 0 or first_cs > 0)
    res[4] = width > 0 and (count == 0 or last_ce < width)


def records_in(rec_s: NDArray[np.int64], rec_e: NDArray[np.int64], size: int, lo: int, hi: int) -> tuple:
    """What a window ``[lo, hi)`` owns of a walk's records, in one pass.

    The reference is the masks of :func:`auditor.logs.tlog._owned` with
    :func:`auditor.logs.records.coverage` and the chaining of
    :func:`auditor.logs.tlog._scan`.

    Parameters
    ----------
    rec_s, rec_e : ndarray of int64, shape (n,)
        Every record's stamp start and frame end, bytes, sorted by start.
    size : int
        The walked buffer's size (a record ending there is chained).
    lo, hi : int
        The window, offsets in the buffer.

    Returns
    -------
    covered, regions, chained : int
        Record bytes inside the window, runs of bytes in it outside every
        record, records starting in it that are chained to a neighbour.
    gap_at_lo, gap_at_hi : bool
        Whether a run of uncovered bytes begins at ``lo`` / ends at ``hi``.
    """
    res = np.zeros(5, dtype=np.int64)
    _records_in(np.asarray(rec_s, np.int64), np.asarray(rec_e, np.int64), size, lo, hi, res)
    return int(res[0]), int(res[1]), int(res[2]), bool(res[3]), bool(res[4])


@numba.njit(cache=True, nogil=True)
def _by_id(
    data: NDArray, start: NDArray, hdr: NDArray, plen: NDArray, msgid: NDArray, slot: NDArray, width: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:  # pragma: no cover - compiled
    top = slot.shape[0] - 1
    m = width.shape[0]
    starts = np.zeros(m + 1, np.int64)
    for j in range(msgid.shape[0]):
        k = slot[min(msgid[j], top)]
        if k >= 0:
            starts[k + 1] += 1
    base = np.zeros(m + 1, np.int64)  # each message's first byte in flat
    for k in range(m):
        base[k + 1] = base[k] + starts[k + 1] * width[k]
        starts[k + 1] += starts[k]
    out = np.empty(starts[m], np.int64)  # only the wanted frames' indices
    flat = np.empty(base[m], np.uint8)
    fill = starts[:-1].copy()
    for j in range(msgid.shape[0]):  # in file order: the bytes are read once, in the order they lie
        k = slot[min(msgid[j], top)]
        if k < 0:
            continue
        r = fill[k] - starts[k]
        out[fill[k]] = j
        fill[k] += 1
        w = width[k]
        o = base[k] + r * w
        s = start[j] + hdr[j]
        n = min(plen[j], w)
        for i in range(n):
            flat[o + i] = data[s + i]
        for i in range(n, w):  # MAVLink 2 truncates trailing zero bytes
            flat[o + i] = 0
    return out, starts, flat, base


def frames_by_id(
    data: NDArray[np.uint8],
    start: NDArray[np.int64],
    hdr: NDArray[np.int64],
    plen: NDArray[np.int64],
    msgid: NDArray[np.int64],
    wanted: list[int],
    width: list[int],
) -> list[tuple[NDArray[np.int64], NDArray[np.uint8]]]:
    """Each wanted message's frames and payloads, in one pass over the frames in file order.

    The reference is, for each id ``m`` of ``wanted`` (distinct,
    non-negative), ``idx = np.flatnonzero(msgid == m)`` and the gather of
    :func:`auditor.logs.tlog.decode` (:func:`gather_payloads`).

    Parameters
    ----------
    data : ndarray of uint8
        The bytes the frames are in.
    start, hdr, plen, msgid : ndarray of int64, shape (n,)
        The frames' offsets, header lengths, payload lengths and ids (:class:`~auditor.logs.tlog.TlogFrames`).
    wanted : list of int
        Message ids.
    width : list of int
        Each wanted message's full payload size, bytes.

    Returns
    -------
    list of (idx, payloads)
        Per wanted id: its frames' indices (ascending) and their payloads,
        zero-padded rows of an ``(len(idx), width)`` matrix.
    """
    slot = np.full(max(wanted, default=0) + 2, -1, dtype=np.int64)  # the last entry: every larger id
    slot[wanted] = np.arange(len(wanted))
    w = np.array(width, dtype=np.int64)
    out, starts, flat, base = _by_id(data, start, hdr, plen, np.asarray(msgid, np.int64), slot, w)
    return [
        (
            out[starts[k] : starts[k + 1]],
            flat[base[k] : base[k + 1]].reshape(-1, w[k]) if w[k] else flat[:0].reshape(-1, 0),
        )
        for k in range(len(wanted))
    ]
