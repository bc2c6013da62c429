"""MAVLink telemetry logs (.tlog): find, check and decode every frame in bulk.

A tlog is a sequence of records, each an 8-byte big-endian receive time
(microseconds since the Unix epoch, the ground station's clock) followed by
one MAVLink 1 (``0xFE``) or MAVLink 2 (``0xFD``) frame. Real files mix both
versions, carry signed frames (13 extra bytes after the CRC), message ids
above 255, several systems and components, and, when damaged, garbage or
cut records.

The walk is vectorised rather than byte-by-byte:

1. every ``0xFE`` / ``0xFD`` byte is a candidate frame start; its length,
   id and version follow from the header bytes, read for all candidates
   of a 1 MiB block at once (two blocks at a time, one per core);
2. candidates whose id pymavlink knows and whose frame fits in the file are
   CRC-checked with the id's CRC_EXTRA, all at once (:func:`auditor.logs.crc.frame_crcs`).
   A block is checked in full unless its candidates would cost more than
   :data:`CRC_BUDGET` checked bytes per byte of the block (a real log costs
   1.1 to 1.5; a run of ``0xFE`` bytes 262): then the candidates whose magic
   byte stands alone are checked first, the others in file order while the
   budget lasts, and the rest are counted as unchecked. Time and memory so
   follow the file's size, whatever its bytes;
3. frames that pass and do not overlap an earlier accepted record (its
   8-byte stamp included) are the records. Only when two passing
   candidates overlap (a chance CRC match inside another frame or inside
   damage, about one in 65536 candidates) does a walk in file order
   decide (:func:`auditor.logs.records.greedy_records`, shared with DataFlash);
4. each message type's payloads are gathered into one ``(n, size)`` byte
   matrix (MAVLink 2 zero-truncated payloads padded back to full size, as
   pymavlink does) and viewed through a structured dtype built from
   pymavlink's definitions (:mod:`auditor.logs.mavlink_dialect`).

Steps 1 to 4 run compiled (numba, :mod:`auditor.logs._fast`) for files of
:data:`COMPILED_FROM_BYTES` or more, with the same result: the candidates
of a block are found and checked byte by byte, the chain check and the
fields of the accepted frames take one pass each, and the payloads of all
the messages decoded are gathered in one pass in file order. The
vectorised code stays the reference the tests compare them with.

Bytes outside accepted records are counted as skipped, never hidden.
Records chained to their neighbours are counted too: a file whose valid
frames are all isolated holds chance CRC matches, not a log.
"""

import io
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, fields
from functools import cache
from pathlib import Path
from types import ModuleType

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from auditor.core.errors import LogFormatError
from auditor.logs.crc import crc_table, frame_crcs
from auditor.logs.mavlink_dialect import id_tables, ids_by_name, layouts
from auditor.logs.records import coverage, greedy_records, overlaps_earlier
from auditor.logs.sniff import require_regular

STAMP_LEN = 8
V1, V2 = 0xFE, 0xFD
SIGNATURE_LEN = 13


@dataclass(frozen=True, kw_only=True)
class WalkCounts:
    """What a walk over a tlog counted besides its frames (the fields are described in :class:`TlogFrames`)."""

    skipped_bytes: int = 0
    skipped_regions: int = 0
    bad_crc: int = 0
    unknown_frames: int = 0
    unknown_ids: dict = field(default_factory=dict)
    chained: int = 0
    unchecked_candidates: int = 0


@dataclass(frozen=True)
class TlogFrames(WalkCounts):
    """The accepted frames of a tlog, one entry per record, in file order.

    Attributes
    ----------
    name : str
        File name, for messages.
    data : ndarray of uint8, shape (N,)
        The file's bytes (payloads are decoded from it on demand).
    start : ndarray of int64, shape (n,)
        Offset of each frame's magic byte.
    msgid, plen, hdr : ndarray of int64, shape (n,)
        Message id, payload length as sent, header length (6 or 10).
    version : ndarray of uint8, shape (n,)
        1 or 2.
    signed : ndarray of bool, shape (n,)
    seq, sysid, compid : ndarray of uint8, shape (n,)
    stamp_us : ndarray of uint64, shape (n,)
        Receive time from the tlog record, us since the Unix epoch.
    skipped_bytes : int
        Bytes not inside any accepted record (damage, garbage, unknown ids).
    skipped_regions : int
        Number of separate runs of skipped bytes.
    bad_crc : int
        Frames at a record position whose CRC failed.
    unknown_frames : int
        Well-placed frames whose id pymavlink's dialect does not define
        (they cannot be CRC-checked or decoded; their bytes are not counted as
        skipped).
    unknown_ids : dict
        Id -> count of those frames.
    chained : int
        Records (accepted or unknown) that begin where the previous one ends
        or end where the next one begins (the file's start and end count): a
        telemetry log has nearly all its records chained, chance CRC matches
        in garbage almost none.
    unchecked_candidates : int
        Chance frame starts not CRC-checked because their region is too dense
        with 0xFD / 0xFE bytes to be a log (their bytes are counted as skipped).
    """

    name: str
    data: NDArray[np.uint8]
    start: NDArray[np.int64]
    msgid: NDArray[np.int64]
    plen: NDArray[np.int64]
    hdr: NDArray[np.int64]
    version: NDArray[np.uint8]
    signed: NDArray[np.bool_]
    seq: NDArray[np.uint8]
    sysid: NDArray[np.uint8]
    compid: NDArray[np.uint8]
    stamp_us: NDArray[np.uint64]

    def __len__(self) -> int:
        return self.start.shape[0]

    @property
    def size(self) -> int:
        """The file's size, bytes."""
        return self.data.shape[0]

    def stats(self) -> "ScanStats":
        """What the walk counted, without the frames."""
        keys, counts = np.unique(self.sysid.astype(np.int64) * 256 + self.compid, return_counts=True)
        return ScanStats(
            name=self.name,
            size=self.size,
            frames=len(self),
            sources=dict(zip(keys.tolist(), counts.tolist())),
            **{f: getattr(self, f) for f in _COUNTS},
        )


#: The counts a walk keeps beside its frames (:class:`TlogFrames`, :class:`ScanStats`).
_COUNTS = tuple(f.name for f in fields(WalkCounts))


@dataclass(frozen=True)
class ScanStats(WalkCounts):
    """What a walk over a tlog counted (the counts of :class:`TlogFrames`), with no frame kept.

    Attributes
    ----------
    name : str
    size : int
        The file's size, bytes.
    frames : int
        Accepted frames (``len()``).
    sources : dict
        ``256 * system + component`` -> accepted frames it sent.
    skipped_bytes, skipped_regions, bad_crc, unknown_frames, unknown_ids, chained, unchecked_candidates
        As in :class:`TlogFrames`.
    """

    name: str
    size: int
    frames: int
    sources: dict

    def __len__(self) -> int:
        return self.frames


def _u8(a: NDArray) -> NDArray[np.int64]:
    return a.astype(np.int64)


#: Bytes of the file whose candidate frame starts are found and checked together
#: (memory per block is a few tens of bytes per candidate, whatever the file holds).
BLOCK_BYTES = 1 << 20

#: At most this many frame bytes are CRC-checked per byte of a block. A real log
#: checks 1.1 to 1.5 (its records plus chance 0xFE / 0xFD bytes inside payloads);
#: a block of 0xFE bytes would check 262 for each.
CRC_BUDGET = 3

#: The shortest frame (a MAVLink 1 header, no payload, CRC), bytes.
MIN_FRAME = 8

#: From this file size on, frames are found, checked and decoded by the compiled
#: kernels (:mod:`auditor.logs._fast`). They read 44 MB in about 0.24 s of CPU
#: where the vectorised path takes 0.95 s, but numba's start-up in a fresh process
#: (its import and its first calls, even of cached kernels) costs 0.7-1.2 s of
#: CPU on the 2-core VM of the benchmarks: a fresh ``read_flight`` of the one-hour
#: tilt flight (44.7 MB) took 1.4-1.7 s compiled and 1.5-2.0 s in numpy, so the
#: kernels pay from about 40 MiB (an hour of telemetry) on; ``check`` loads numba
#: for the model from 150,000 samples anyway (benchmarks/bench_logs.py measures both).
COMPILED_FROM_BYTES = 40 << 20

#: Once numba is loaded in the process (a batch worker, another stage's
#: kernels), its start-up is paid: the compiled walk pays from this size on.
COMPILED_WARM_FROM_BYTES = 2 << 20


@dataclass(frozen=True)
class _Headers:
    """Header fields of frames assumed to start at ``at`` (offsets of the magic byte)."""

    at: NDArray[np.int64]
    is2: NDArray[np.bool_]
    plen: NDArray[np.int64]
    hdr: NDArray[np.int64]
    msgid: NDArray[np.int64]
    signed: NDArray[np.bool_]
    total: NDArray[np.int64]
    pos: NDArray[np.int64]  # index of msgid in the dialect's id table
    known: NDArray[np.bool_]  # the dialect defines the id
    fits: NDArray[np.bool_]  # the frame ends inside the file, its incompat flags are valid


def _headers(pad: NDArray[np.uint8], at: NDArray[np.int64], size: int, fast: ModuleType | None = None) -> _Headers:
    ids = id_tables()[0]
    if fast is not None:  # the same fields in one compiled pass
        return _Headers(at, *fast.headers(pad, at, size, ids, _header_lookup()))
    w = sliding_window_view(pad, 10)[at]  # the longest header, one gather (pad covers the end)
    is2 = w[:, 0] == V2
    plen = w[:, 1].astype(np.int64)
    hdr = np.where(is2, 10, 6)
    incompat = np.where(is2, w[:, 2], 0)
    msgid = np.where(is2, w[:, 7] | (w[:, 8].astype(np.int64) << 8) | (w[:, 9].astype(np.int64) << 16), w[:, 5])
    signed = (incompat & 1).astype(bool)
    total = hdr + plen + 2 + SIGNATURE_LEN * signed
    pos = np.minimum(np.searchsorted(ids, msgid), ids.shape[0] - 1)
    known = ids[pos] == msgid
    fits = (at + total <= size) & ((incompat & 0xFE) == 0)
    return _Headers(at, is2, plen, hdr, msgid, signed, total, pos, known, fits)


def _crc_ok(pad: NDArray[np.uint8], h: _Headers, k: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Whether the frames ``h.at[k]`` (known ids, fitting) pass their CRC."""
    extras = id_tables()[1]
    at, hdr, plen = h.at[k], h.hdr[k], h.plen[k]
    crc_at = at + hdr + plen
    sent = pad[crc_at].astype(np.uint16) | (pad[crc_at + 1].astype(np.uint16) << 8)
    return frame_crcs(pad, at + 1, hdr - 1 + plen, extras[h.pos[k]]) == sent


def _scan_block(
    pad: NDArray[np.uint8], size: int, lo: int, hi: int, fast: ModuleType | None = None
) -> tuple[NDArray[np.int64], int]:
    """CRC-valid frames whose magic byte lies in ``[lo, hi)``.

    ``fast``, the compiled kernels' module (:mod:`auditor.logs._fast`),
    checks a block within its budget byte by byte; a denser block, and
    every block without it, takes the vectorised path below (the reference).

    Returns
    -------
    at : ndarray of int64
        Offsets of the magic bytes of the valid frames, ascending.
    unchecked : int
        Candidates left unchecked because the block is too dense with
        0xFD / 0xFE bytes to be a log (beyond :data:`CRC_BUDGET`).
    """
    lo = max(lo, STAMP_LEN)
    if hi <= lo:
        return np.zeros(0, np.int64), 0
    budget = CRC_BUDGET * (hi - lo)
    if fast is not None:
        found = fast.block_candidates(pad, size, lo, hi, budget, *_kernel_tables())
        if found is not None:  # every candidate checked: the valid ones are known and fit
            return found, 0
    at = np.flatnonzero((pad[lo:hi] == V1) | (pad[lo:hi] == V2)) + lo
    n_marks = at.shape[0]
    if n_marks * MIN_FRAME > budget:
        # Too many candidates to check them all. First those whose magic byte has
        # no marker byte beside it (as nearly every real record's has), then those
        # with one, then the ones inside a run of markers that covers their stamp
        # and header (no real record's: a MAVLink 2 header cannot be all 0xFD /
        # 0xFE), each in file order, while the budget of checked bytes lasts.
        seg = pad[lo - STAMP_LEN : hi + 6]
        mark = (seg == V1) | (seg == V2)  # mark[j] is byte lo - 8 + j
        n = hi - lo
        beside = mark[STAMP_LEN - 1 : STAMP_LEN - 1 + n].astype(np.int8) + mark[STAMP_LEN + 1 : STAMP_LEN + 1 + n]
        run = np.concatenate(([0], np.cumsum(mark, dtype=np.int32)))
        in_run = run[STAMP_LEN + 6 : STAMP_LEN + 6 + n] - run[:n] == STAMP_LEN + 6  # bytes lo-8+j .. lo+j+5
        tier = np.where(in_run, 3, beside)
        is_mark, room = mark[STAMP_LEN : STAMP_LEN + n], budget // MIN_FRAME
        tiers: list[NDArray[np.int64]] = []
        for t in range(4):
            if room > 0:
                tiers.append((np.flatnonzero(is_mark & (tier == t)) + lo)[:room])
                room -= tiers[-1].shape[0]
        order = np.concatenate(tiers) if tiers else at[:0]
        plen, flags = pad[order + 1].astype(np.int64), pad[order + 2]
        span = np.where(pad[order] == V2, 12 + plen + SIGNATURE_LEN * (flags & 1), 8 + plen)
        at = np.sort(order[np.cumsum(span) <= budget])
    h = _headers(pad, at, size)
    k = np.flatnonzero(h.known & h.fits)
    unchecked = n_marks - at.shape[0]
    k = k[_crc_ok(pad, h, k)]
    return at[k], unchecked


@cache
def _kernel_tables() -> tuple[NDArray[np.int32], NDArray[np.uint8], NDArray[np.int32]]:
    """For the compiled walk: id -> index of its CRC_EXTRA (-1: unknown), the extras, the CRC tables."""
    from auditor.logs._fast import slice_tables  # numba: see _fast_module

    ids, extras, _ = id_tables()
    pos = np.full(int(ids[-1]) + 1, -1, dtype=np.int32)
    pos[ids] = np.arange(ids.shape[0], dtype=np.int32)
    return pos, extras, slice_tables(crc_table())


@cache
def _header_lookup() -> NDArray[np.int64]:
    """For the compiled headers: each id's index in the dialect's sorted ids (:func:`auditor.logs._fast.id_lookup`)."""
    from auditor.logs._fast import id_lookup  # numba: see _fast_module

    return id_lookup(id_tables()[0])


def _fast_module(size: int, compiled: bool | None, path: str | os.PathLike[str] | None = None) -> ModuleType | None:
    """The compiled kernels when asked for, or by default where they pay (:data:`COMPILED_FROM_BYTES`).

    By default, a file at ``path`` whose kernels are not compiled yet is read with the numpy path
    (the same frames) while a child process compiles them (:mod:`auditor.core.precompile`; the command
    line's :mod:`auditor.ahead`)."""
    if compiled is None:
        compiled = size >= (COMPILED_WARM_FROM_BYTES if "numba" in sys.modules else COMPILED_FROM_BYTES)
        if compiled and path is not None:
            from auditor.core import precompile

            if precompile.deferred(path):
                return None
    if not compiled:
        return None
    from auditor.logs import _fast  # here: numba's import (0.7 s) and the cached kernels, only for a large log

    return _fast


def scan_tlog(
    data: NDArray[np.uint8],
    name: str = "",
    *,
    padded: NDArray[np.uint8] | None = None,
    compiled: bool | None = None,
) -> TlogFrames:
    """Find and CRC-check every MAVLink frame of a tlog's bytes.

    Parameters
    ----------
    data : ndarray of uint8, shape (N,)
        The file's bytes.
    name : str
        File name, for messages.
    padded : ndarray of uint8, optional
        An array that starts with ``data`` and has at least 16 zero bytes
        after it (saves a copy of the file; see :func:`read_tlog_frames`).
    compiled : bool, optional
        Check candidates with the compiled kernels (True) or the vectorised
        numpy reference (False); by default compiled from
        :data:`COMPILED_FROM_BYTES` on (:data:`COMPILED_WARM_FROM_BYTES`
        once numba is loaded). Both give the same frames.

    Returns
    -------
    TlogFrames
        Accepted records (possibly none; the caller decides whether that is
        an error).

    Notes
    -----
    Candidates are found and checked :data:`BLOCK_BYTES` at a time (two
    blocks at once on two cores), so memory follows the accepted frames, not
    the candidates; a block whose candidates would need more than
    :data:`CRC_BUDGET` checked bytes per byte (runs of 0xFE, say) has the
    excess left unchecked and counted in ``unchecked_candidates``.
    """
    data = np.ascontiguousarray(data, dtype=np.uint8)
    size = data.shape[0]
    if padded is not None and padded.shape[0] >= size + 16:
        pad = padded
    else:
        pad = np.zeros(size + 16, dtype=np.uint8)  # header reads may run past the end
        pad[:size] = data
    sc = _scan(pad, size, _fast_module(size, compiled))
    return _owned(sc, pad, data, name, 0, size)[0]


@dataclass(frozen=True)
class _Scan:
    """What the walk found in a buffer, with positions (window offsets), so that
    the part of it a window owns can be taken (:func:`_owned`)."""

    v: _Headers  # the accepted frames
    unk_at: NDArray[np.int64]  # frames of unknown ids placed as records
    unk_id: NDArray[np.int64]
    bad_at: NDArray[np.int64]  # frames of known ids at a record's place whose CRC failed
    unchecked_lo: NDArray[np.int64]  # each scan block's first byte and its unchecked candidates
    unchecked_n: NDArray[np.int64]
    rec_s: NDArray[np.int64]  # every record (accepted or unknown): stamp start, frame end, sorted
    rec_e: NDArray[np.int64]
    rec_chained: NDArray[np.bool_] | None  # None when the kernels walked (they count it per window)
    size: int  # the walked bytes
    fast: ModuleType | None  # the kernels that walked, if any
    blocks: list  # ((lo, hi), (at, unchecked)) of each scan block (_scan_block's result)


def _scan(pad: NDArray[np.uint8], size: int, fast: ModuleType | None, known: dict | None = None) -> _Scan:
    """The walk over ``pad[:size]`` (steps 1 to 3 of the module doc).

    ``known`` maps the first byte of some scan blocks to what
    :func:`_scan_block` gives for them (a previous window's walk of the same
    bytes, :func:`_carried`): those blocks are not scanned again.
    """
    blocks = [(lo, min(lo + BLOCK_BYTES, size)) for lo in range(0, size, BLOCK_BYTES)]
    known = known or {}
    todo = [b for b in blocks if b[0] not in known]
    if len(todo) > 1 and (os.cpu_count() or 1) > 1:
        with ThreadPoolExecutor(2) as pool:  # numpy and the kernels (nogil) release the GIL
            done = list(pool.map(lambda b: _scan_block(pad, size, b[0], b[1], fast), todo))
    else:
        done = [_scan_block(pad, size, b[0], b[1], fast) for b in todo]
    found = [known[b[0]] if b[0] in known else done.pop(0) for b in blocks] if known else done
    scanned = list(zip(blocks, found))
    v = _headers(pad, np.concatenate([f[0] for f in found]) if found else np.zeros(0, np.int64), size, fast)
    unchecked_lo = np.array([b[0] for b in blocks], dtype=np.int64)
    unchecked_n = np.array([f[1] for f in found], dtype=np.int64)
    del found, done
    # Where each accepted record ends, the next record's stamp should begin: a
    # frame there whose id the dialect lacks, and that ends where the next
    # accepted record's stamp begins (or at the end of the file), is a record we
    # cannot decode; a frame there of a known id whose CRC fails is damage.
    nxt = fast.unchained(pad, size, v.at, v.total) if fast is not None else None  # None: records overlap
    vs, ve = v.at, v.at + v.total
    # the kernel's None means an overlap; without the kernel, look (a record is its stamp and its frame)
    if nxt is None and (fast is not None or np.any(overlaps_earlier(vs - STAMP_LEN, ve))):
        keep = _resolve_overlaps(vs, ve)
        v = _Headers(*(getattr(v, n)[keep] for n in _Headers.__dataclass_fields__))
        vs, ve = v.at, v.at + v.total
        if fast is not None:  # the records no longer overlap: the kernel finds where chains break
            nxt = fast.unchained(pad, size, v.at, v.total)
    if nxt is None:
        nxt = ve + STAMP_LEN
        nxt = nxt[(nxt < size) & ((pad[np.minimum(nxt, size)] == V1) | (pad[np.minimum(nxt, size)] == V2))]
        if vs.shape[0]:
            nxt = nxt[vs[np.minimum(np.searchsorted(vs, nxt), vs.shape[0] - 1)] != nxt]
    h = _headers(pad, nxt, size, fast)
    ue = nxt + h.total
    j = np.minimum(np.searchsorted(vs, ue + STAMP_LEN), max(vs.shape[0] - 1, 0))
    placed = ~h.known & h.fits & (((vs.shape[0] > 0) & (vs[j] == ue + STAMP_LEN)) | (ue == size))
    unk = np.flatnonzero(placed)
    k = np.flatnonzero(h.known & h.fits)
    bad_at = nxt[k[~_crc_ok(pad, h, k)]] if k.shape[0] else np.zeros(0, np.int64)

    # records (stamp + frame), and whether each is chained to a neighbour (or
    # to the file's start or end): chance CRC matches in garbage almost never are
    rec_s, rec_e = vs - STAMP_LEN, ve
    if unk.shape[0]:
        rec_s = np.concatenate((rec_s, nxt[unk] - STAMP_LEN))
        rec_e = np.concatenate((rec_e, ue[unk]))
        o = np.argsort(rec_s, kind="stable")
        rec_s, rec_e = rec_s[o], rec_e[o]
    chained = None  # the kernels count the chained records of a window themselves (_owned)
    if fast is None:
        chained = np.zeros(rec_s.shape, dtype=bool)
        if rec_s.shape[0]:
            after_prev = np.concatenate(([rec_s[0] == 0], rec_s[1:] == rec_e[:-1]))
            before_next = np.concatenate((rec_e[:-1] == rec_s[1:], [rec_e[-1] == size]))
            chained = after_prev | before_next
    return _Scan(
        v, nxt[unk], h.msgid[unk], bad_at, unchecked_lo, unchecked_n, rec_s, rec_e, chained, size, fast, scanned
    )


#: The longest frame: a MAVLink 2 header, 255 payload bytes, the CRC and a signature.
MAX_FRAME = 10 + 255 + 2 + SIGNATURE_LEN


def _carried(
    blocks: list, old_size: int, fast: ModuleType | None, pad: NDArray[np.uint8], size: int, shift: int
) -> dict:
    """The blocks of a window's walk that the next window's walk would scan alike, for its ``known``.

    ``blocks`` are ``_Scan.blocks`` of the window's walk over ``old_size``
    bytes. The next window's buffer starts ``shift`` bytes further into the
    file and runs further (``pad[:size]``, already read). Only blocks the
    kernels checked in full are carried: a dense block's choice of
    candidates is left to a new scan. A block's result depends on its own
    bytes, and on the buffer's ends only through two things, both redone:
    no frame starts in a buffer's first 8 bytes (they cannot hold its stamp),
    and a frame must end inside the buffer (the frames starting in the
    last :data:`MAX_FRAME` bytes of the old buffer are checked again).
    """
    if fast is None:
        return {}
    out = {}
    for (lo, hi), (at, unchecked) in blocks:
        nlo = lo - shift
        if nlo < 0 or unchecked or hi - lo != BLOCK_BYTES:
            continue
        at = at - shift
        at = at[at >= max(nlo, STAMP_LEN)]
        if hi == old_size:  # the old buffer's end: the frames that did not fit there may fit now
            tail = max(hi - MAX_FRAME, lo) - shift
            again = fast.block_candidates(
                pad, size, max(tail, STAMP_LEN), hi - shift, CRC_BUDGET * BLOCK_BYTES, *_kernel_tables()
            )
            if again is None:
                continue
            at = np.concatenate((at[at < tail], again))
        out[nlo] = (at, 0)
    return out


def _owned(
    sc: _Scan, pad: NDArray[np.uint8], data: NDArray[np.uint8], name: str, lo: int, hi: int
) -> tuple[TlogFrames, bool, bool]:
    """The part of a scan of ``data`` that a window owns: the records whose
    stamp begins in ``[lo, hi)``, with bytes and regions counted within
    ``[lo, hi)`` (offsets are ``data``'s).

    Returns
    -------
    frames : TlogFrames
    gap_at_lo, gap_at_hi : bool
        Whether a run of skipped bytes begins at ``lo`` / ends at ``hi``
        (so that one run across two windows' border counts once).
    """
    v = sc.v
    # the frames are sorted by offset: those the window owns are a slice
    i0, i1 = np.searchsorted(v.at, (lo + STAMP_LEN, hi + STAMP_LEN)).tolist()
    v = _Headers(*(getattr(v, n)[i0:i1] for n in _Headers.__dataclass_fields__))
    s = v.at
    if sc.fast is not None:
        stamp, version, seq, sysid, compid = sc.fast.frame_fields(pad, s, v.is2)
        covered, regions, chained, gap_at_lo, gap_at_hi = sc.fast.records_in(sc.rec_s, sc.rec_e, sc.size, lo, hi)
    else:
        stamp = (
            sliding_window_view(pad, STAMP_LEN)[s - STAMP_LEN].copy().view(">u8")[:, 0].astype(np.uint64)
            if s.shape[0]
            else np.zeros(0, np.uint64)
        )
        version = np.where(v.is2, 2, 1).astype(np.uint8)
        seq, sysid, compid = (pad[np.where(v.is2, s + k + 2, s + k)] for k in (2, 3, 4))
        recs = (sc.rec_s >= lo) & (sc.rec_s < hi)
        # the records' bytes inside [lo, hi): clip those that reach across either end
        touch = (sc.rec_e > lo) & (sc.rec_s < hi)
        cs, ce = np.clip(sc.rec_s[touch], lo, hi) - lo, np.clip(sc.rec_e[touch], lo, hi) - lo
        covered, regions = coverage(cs, ce, hi - lo)
        assert sc.rec_chained is not None  # the reference walk keeps it
        chained = int(np.count_nonzero(sc.rec_chained[recs]))
        gap_at_lo = hi > lo and (cs.shape[0] == 0 or cs[0] > 0)
        gap_at_hi = hi > lo and (ce.shape[0] == 0 or ce[-1] < hi - lo)
    unk = (sc.unk_at - STAMP_LEN >= lo) & (sc.unk_at - STAMP_LEN < hi)
    ids_u, counts = np.unique(sc.unk_id[unk], return_counts=True)
    bad = np.count_nonzero((sc.bad_at - STAMP_LEN >= lo) & (sc.bad_at - STAMP_LEN < hi))
    blocks = (sc.unchecked_lo >= lo) & (sc.unchecked_lo < hi)
    frames = TlogFrames(
        name=name,
        data=data,
        start=s,
        msgid=v.msgid,
        plen=v.plen,
        hdr=v.hdr,
        version=version,
        signed=v.signed,
        seq=seq,
        sysid=sysid,
        compid=compid,
        stamp_us=stamp,
        skipped_bytes=(hi - lo) - covered,
        skipped_regions=regions,
        bad_crc=int(bad),
        unknown_frames=int(np.count_nonzero(unk)),
        unknown_ids={int(i): int(c) for i, c in zip(ids_u, counts)},
        chained=chained,
        unchecked_candidates=int(sc.unchecked_n[blocks].sum()),
    )
    return frames, bool(gap_at_lo), bool(gap_at_hi)


def _resolve_overlaps(starts: NDArray[np.int64], ends: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which of the CRC-valid frames (``starts`` sorted) are the records.

    A frame that overlaps no other is one. The others come in clusters of
    mutually overlapping frames, a few in a million; each cluster is
    decided by :func:`_resolve_cluster` on it and its two neighbours either
    side (its chained records), not on the whole file.
    """
    clash = overlaps_earlier(starts - STAMP_LEN, ends)  # overlaps an earlier frame
    member = clash | np.concatenate((clash[1:], [False]))  # ... or a later one
    keep = np.ones(starts.shape, dtype=bool)
    idx = np.flatnonzero(member)
    if idx.shape[0]:
        win = np.unique(np.clip(idx[:, None] + np.arange(-2, 3), 0, starts.shape[0] - 1))
        decided = _resolve_cluster(starts[win], ends[win])
        keep[win] = decided | ~member[win]  # the neighbours overlap nothing: records
    return keep


def _resolve_cluster(starts: NDArray[np.int64], ends: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which of overlapping CRC-valid frames are the records.

    A real record is chained to its neighbours (the previous record ends
    where its stamp begins, or the next one's stamp begins where it ends); a
    chance CRC match almost never is. Unchained frames that overlap a
    chained one are dropped; whatever still overlaps (damage) goes to the
    walk in file order.
    """
    se = np.sort(ends)
    j = np.minimum(np.searchsorted(se, starts - STAMP_LEN), se.shape[0] - 1)
    after_prev = se[j] == starts - STAMP_LEN
    j = np.minimum(np.searchsorted(starts, ends + STAMP_LEN), starts.shape[0] - 1)
    before_next = starts[j] == ends + STAMP_LEN
    strong = after_prev | before_next
    strong[0] |= starts[0] == STAMP_LEN
    keep = strong.copy()
    ws = np.flatnonzero(~strong)
    if ws.shape[0]:
        ss, sen = starts[strong], ends[strong]
        # a weak frame survives when it lies wholly between two strong records
        k = np.searchsorted(ss, starts[ws])
        prev_ok = (k == 0) | (sen[np.maximum(k - 1, 0)] <= starts[ws] - STAMP_LEN)
        next_ok = (k == ss.shape[0]) | (ends[ws] + STAMP_LEN <= ss[np.minimum(k, ss.shape[0] - 1)])
        keep[ws] = prev_ok & next_ok
    idx = np.flatnonzero(keep)
    s, e = starts[idx], ends[idx]
    if np.any(overlaps_earlier(s - STAMP_LEN, e)):  # damage: the walk in file order decides
        keep[:] = False
        keep[idx[greedy_records(s - STAMP_LEN, e)]] = True
    return keep


def decode(frames: TlogFrames, name: str, select: NDArray[np.bool_] | None = None) -> dict[str, NDArray]:
    """Decode every frame of one message type into columns.

    Parameters
    ----------
    frames : TlogFrames
    name : str
        MAVLink message name, e.g. ``"ATTITUDE"``.
    select : ndarray of bool, shape (len(frames),), optional
        Frames to consider (e.g. one system and component).

    Returns
    -------
    columns : dict
        Field name (declaration order, pymavlink's ``fieldnames``) -> array of
        the field's wire type (sub-arrays have shape ``(n, k)``; char arrays are
        bytes, NUL-padded). Also ``_index`` (position in ``frames``),
        ``_stamp_us``, ``_sysid``, ``_compid``.
    """
    msgid = _message_id(frames, name)
    m = frames.msgid == msgid
    if select is not None:
        m &= select
    return _decode_at(frames, msgid, np.flatnonzero(m))


def _message_id(frames: TlogFrames, name: str) -> int:
    try:
        return ids_by_name()[name]
    except KeyError:
        raise LogFormatError(f"{frames.name}: pymavlink's dialect has no message {name!r}") from None


def _decode_at(
    frames: TlogFrames,
    msgid: int,
    idx: NDArray[np.int64],
    fields: tuple[str, ...] | None = None,
    buf: NDArray[np.uint8] | None = None,
    copy: bool = True,
    compiled: bool | None = None,
) -> dict[str, NDArray]:
    """:func:`decode` of the frames ``idx`` (all of id ``msgid``): every field, or only ``fields``.

    ``buf``, when given, holds their payloads already (zero-padded rows).
    ``copy=False`` leaves the fields strided views of the payloads, for a
    caller that copies them anyway. ``compiled=False``: numpy only (the
    same fields); by default the kernels when they are loaded.
    """
    lay = layouts()[msgid]
    size = lay.dtype.itemsize
    # loaded by the scan when the file is large enough
    fast = sys.modules.get("auditor.logs._fast") if compiled is not False else None
    if buf is None:
        pstart = frames.start[idx] + frames.hdr[idx]
        if fast is not None:
            buf = fast.gather_payloads(frames.data, pstart, frames.plen[idx], size)
        else:
            buf = np.zeros((idx.shape[0], size), dtype=np.uint8)
            plen = np.minimum(frames.plen[idx], size)
            for L in np.unique(plen).tolist():
                sel = plen == L
                if L > 0:
                    buf[sel, :L] = sliding_window_view(frames.data, L)[pstart[sel]]
    rec = buf.view(lay.dtype)[:, 0] if idx.shape[0] else np.zeros(0, lay.dtype)
    out = {f: np.ascontiguousarray(rec[f]) if copy else rec[f] for f in (lay.fieldnames if fields is None else fields)}
    out["_index"] = idx
    out["_stamp_us"] = frames.stamp_us[idx]
    out["_sysid"] = frames.sysid[idx]
    out["_compid"] = frames.compid[idx]
    return out


def message_names(frames: TlogFrames) -> NDArray:
    """Message name of each frame (object array, for counting)."""
    lay = layouts()
    u, inv = np.unique(frames.msgid, return_inverse=True)
    names = np.array([lay[int(i)].name for i in u], dtype=object)
    return names[inv]


def read_tlog_frames(path: str | os.PathLike[str], *, compiled: bool | None = None) -> TlogFrames:
    """Read a .tlog file and return its accepted frames.

    ``compiled`` is passed to :func:`scan_tlog`.

    Raises
    ------
    LogFormatError
        If the file is empty or not a regular file (a device or a pipe).
    """
    p = Path(path)
    with open(p, "rb") as fh:
        st = os.fstat(fh.fileno())
        require_regular(p, st)
        size = st.st_size
        buf = np.empty(size + 16, dtype=np.uint8)
        size = fh.readinto(buf[:size].data)
    if size == 0:
        raise LogFormatError(f"{p.name}: empty file")
    buf[size:] = 0
    return scan_tlog(buf[:size], p.name, padded=buf, compiled=compiled)


#: The columns of some message types: name -> field -> values (plus ``_stamp_us``, ``_sysid``, ``_compid``).
Columns = dict[str, dict[str, NDArray]]

#: A file larger than twice this is read in windows of this many bytes by
#: :func:`read_tlog_columns`: its bytes and frames are never in memory all at
#: once. A window's walk holds about five times its bytes at its peak (40 MB
#: for 8 MB), so 8 MB keeps what every long file pays once small; it reads a
#: one-hour 44 MB log 10 % slower than one whole walk, in a third of the memory.
WINDOW_BYTES = 8 << 20

#: Bytes read either side of a window, so that every record the window owns
#: is walked with its neighbours (one scan block: the blocks' CRC budgets then
#: fall where they fall on the whole file).
MARGIN_BYTES = BLOCK_BYTES


def decode_fields(frames: TlogFrames, name: str, fields: tuple[str, ...]) -> dict[str, NDArray]:
    """:func:`decode` of every frame of ``name``, only ``fields`` and the stamp and source columns kept."""
    return decode_many(frames, {name: fields})[name]


def decode_many(
    frames: TlogFrames, fields: dict[str, tuple[str, ...]], *, copy: bool = True, compiled: bool | None = None
) -> Columns:
    """:func:`decode_fields` of each message of ``fields`` (name -> its fields to keep).

    ``copy=False``: the payload fields may be strided views (see :func:`_decode_at`). ``compiled``:
    with the compiled kernels (True), or numpy (False; the same columns); by default the kernels
    when they are loaded.

    Only the fields asked for are copied out of the payloads, and the
    compiled kernels, when loaded, find every message's frames and gather
    their payloads in one pass over the frames in file order
    (:func:`auditor.logs._fast.frames_by_id`).
    """
    ids = [_message_id(frames, n) for n in fields]
    fast = sys.modules.get("auditor.logs._fast") if compiled is not False else None
    if compiled and fast is None:
        from auditor.logs import _fast as fast
    if fast is not None and ids:
        sizes = [layouts()[i].dtype.itemsize for i in ids]
        where = fast.frames_by_id(frames.data, frames.start, frames.hdr, frames.plen, frames.msgid, ids, sizes)
    else:
        where = [(np.flatnonzero(frames.msgid == i), None) for i in ids]
    out = {}
    for (name, keep), msgid, (idx, buf) in zip(fields.items(), ids, where):
        cols = _decode_at(frames, msgid, idx, tuple(keep), buf, copy, compiled=fast is not None)
        out[name] = {f: cols[f] for f in (*keep, "_stamp_us", "_sysid", "_compid")}
    return out


def read_tlog_columns(
    path: str | os.PathLike[str],
    fields: dict[str, tuple[str, ...]],
    *,
    compiled: bool | None = None,
    window: int | None = None,
) -> tuple[ScanStats, Columns]:
    """The walk's counts and the columns ``fields`` asks for, of every source.

    The same as :func:`read_tlog_frames` then :func:`decode_fields` of each
    message, with memory that follows the columns asked for rather than the
    file: a file over twice ``window`` bytes is read ``window`` bytes at a
    time, each window walked with :data:`MARGIN_BYTES` of its neighbours on
    either side and owning the records whose stamp begins in it. A record's
    acceptance depends on its neighbours only (the frames it overlaps, the
    records it chains to), so the result is the whole-file walk's unless a
    run of mutually overlapping CRC-valid frames spans more than the margin,
    a MiB (tests compare the two on damaged files with small windows).

    Parameters
    ----------
    path : str or Path
    fields : dict
        Message name -> the fields to keep.
    compiled : bool, optional
        As in :func:`scan_tlog` (by default decided by the file's size).
    window : int, optional
        Bytes per window, a multiple of :data:`BLOCK_BYTES`; default :data:`WINDOW_BYTES`.

    Raises
    ------
    LogFormatError
        If the file is empty or not a regular file.
    """
    window = WINDOW_BYTES if window is None else window
    if window % BLOCK_BYTES:
        raise ValueError(f"window must be a multiple of {BLOCK_BYTES} bytes, got {window}")
    p = Path(path)
    with open(p, "rb") as fh:
        st = os.fstat(fh.fileno())
        require_regular(p, st)
        if st.st_size <= 2 * window:
            frames = read_tlog_frames(p, compiled=compiled)
            return frames.stats(), decode_many(frames, fields)
        return _read_windows(fh, p, st.st_size, fields, compiled, window)


def _read_windows(
    fh: io.BufferedReader, path: Path, size: int, fields: dict, compiled: bool | None, window: int
) -> tuple[ScanStats, Columns]:
    """:func:`read_tlog_columns` of a large file, window by window."""
    fast = _fast_module(size, compiled, path)
    name = path.name
    buf = np.empty(window + 2 * MARGIN_BYTES + 16, dtype=np.uint8)
    # each window's columns are copied into one array per field, sized from the first window:
    # thousands of window-sized pieces would be left as holes in the heap once joined
    joined = {n: _Columns() for n in fields}
    windows = -(-size // window)
    sources = np.zeros(1 << 16, dtype=np.int64)
    counts: dict[str, int] = dict.fromkeys([c for c in _COUNTS if c != "unknown_ids"], 0)
    unknown_ids: dict[int, int] = {}
    frames = 0
    gap_before = False
    prev: tuple | None = None  # the previous window's walk and buffer start
    for lo in range(0, size, window):
        hi = min(lo + window, size)
        base, end = max(lo - MARGIN_BYTES, 0), min(hi + MARGIN_BYTES, size)
        fh.seek(base)
        n = fh.readinto(buf[: end - base].data)
        if n < hi - base:  # the file shrank while read: walk what is there
            hi = end = base + n
        buf[n : n + 16] = 0
        pad = buf[: n + 16]
        known = _carried(prev[0], prev[1], fast, pad, n, base - prev[2]) if prev is not None else None
        sc = _scan(pad, n, fast, known)
        wf, gap_at_lo, gap_at_hi = _owned(sc, pad, pad[:n], name, lo - base, hi - base)
        # the next window's margin is this one's last two blocks: keep their result, not the walk
        prev = (sc.blocks[-2:], sc.size, base)
        del sc
        for msg, cols in decode_many(wf, fields, copy=False, compiled=fast is not None).items():  # copied into `joined`
            joined[msg].append(cols, windows - lo // window)
        sources += np.bincount(wf.sysid.astype(np.int64) * 256 + wf.compid, minlength=1 << 16)
        frames += len(wf)
        for k in counts:
            counts[k] += getattr(wf, k)
        # a run of skipped bytes across the windows' border is one region
        counts["skipped_regions"] -= int(gap_before and gap_at_lo)
        gap_before = gap_at_hi
        for i, c in wf.unknown_ids.items():
            unknown_ids[i] = unknown_ids.get(i, 0) + c
        del wf
        if hi >= size or n < end - base:  # the end of the file (or of what is left of it)
            size = hi
            break
    keys = np.flatnonzero(sources)
    stats = ScanStats(
        name=name,
        size=size,
        frames=frames,
        sources=dict(zip(keys.tolist(), sources[keys].tolist())),
        unknown_ids=unknown_ids,
        **counts,
    )
    return stats, {m: c.columns() for m, c in joined.items()}


class _Columns:
    """One message's columns, window after window, each field in one growing array."""

    def __init__(self) -> None:
        self.arrays: dict[str, NDArray] = {}
        self.n = 0

    def append(self, cols: dict[str, NDArray], windows_left: int) -> None:
        """Add a window's columns; ``windows_left`` (this one included) sizes the arrays ahead."""
        m = next(iter(cols.values())).shape[0]
        if self.n == 0 and (m or not self.arrays):  # sized by the first window that holds the message
            cap = m * windows_left + m // 8 + 64  # the rate so far, an eighth more
            self.arrays = {f: np.empty((cap, *a.shape[1:]), a.dtype) for f, a in cols.items()}
        cap = next(iter(self.arrays.values())).shape[0]
        if self.n + m > cap:
            cap = max(self.n + m, cap + cap // 2)
            for f, a in self.arrays.items():
                grown = np.empty((cap, *a.shape[1:]), a.dtype)
                grown[: self.n] = a[: self.n]
                self.arrays[f] = grown
        for f, a in cols.items():
            self.arrays[f][self.n : self.n + m] = a
        self.n += m

    def columns(self) -> dict[str, NDArray]:
        """The columns, copied to their length when the arrays are more than a sixteenth too long."""
        cap = next(iter(self.arrays.values())).shape[0] if self.arrays else 0
        if cap - self.n > cap // 16:
            return {f: a[: self.n].copy() for f, a in self.arrays.items()}
        return {f: a[: self.n] for f, a in self.arrays.items()}
