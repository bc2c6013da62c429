"""The tlog reader's fast paths give exactly what their numpy references give.

Issue 28's reader kernels (auditor/logs/_fast.py) and the walk's reuse of a
window's margin blocks (auditor/logs/tlog.py, ``_carried``), each against
an independent computation of the same thing:

- ``id_lookup`` and the headers kernel against ``np.searchsorted`` and the
  vectorised ``_headers``, on ids inside, between and beyond the dialect's;
- ``unchained`` against the vectorised chain check of ``_scan``
  (``overlaps_earlier``, then the offsets ``at + total + 8`` that hold a
  marker and no accepted frame), and None whenever records overlap;
- ``frame_fields`` against the gathers of ``_owned`` (big-endian stamps,
  seq / sysid / compid at offsets 2-4, or 4-6 for MAVLink 2);
- ``records_in`` against ``records.coverage`` of the clipped records and
  the chaining masks, on random records (overlapping, unsorted ends) and
  windows (empty, at the ends, inside);
- ``frames_by_id`` against ``np.flatnonzero(msgid == m)`` and the
  zero-padded gather, with truncated and over-long payloads and ids beyond
  the wanted ones;
- the windowed walk with the kernels (blocks carried from a window to the
  next) against the whole-file walk of the numpy reference, on damage laid
  across window and buffer borders, with each block scanned once.
"""

from pathlib import Path

import numpy as np
import pytest

from auditor.logs import _fast, records, tlog
from auditor.logs.mavlink_dialect import id_tables, ids_by_name, layouts
from auditor.logs.tlog_series import FIELDS
from tests._hostile import ff_run, flipped, random_bytes

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
BLOCK = 4096
WINDOW = 2 * BLOCK


def test_id_lookup_is_searchsorted_clipped():
    ids = id_tables()[0]
    lut = _fast.id_lookup(ids)
    m = np.arange(int(ids[-1]) + 2)
    assert np.array_equal(lut, np.minimum(np.searchsorted(ids, m), ids.shape[0] - 1))
    assert lut.shape[0] == ids[-1] + 2


def test_headers_kernel_matches_the_vectorised_headers():
    """Random bytes with markers planted, so that ids fall inside, between and beyond the dialect's."""
    rng = np.random.default_rng(11)
    n = 200_000
    pad = np.zeros(n + 16, np.uint8)
    pad[:n] = rng.integers(0, 256, n, dtype=np.uint8)
    at = np.sort(rng.choice(np.arange(8, n), 20_000, replace=False))
    pad[at] = np.where(rng.random(at.shape[0]) < 0.5, tlog.V1, tlog.V2)
    pad[at[::7] + 2] = 0  # valid incompat flags for some MAVLink 2 headers
    ref = tlog._headers(pad, at, n)
    got = tlog._headers(pad, at, n, _fast)
    for name in ref.__dataclass_fields__:
        x, y = getattr(got, name), getattr(ref, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert ref.known.any() and (~ref.known).any() and (ref.msgid > id_tables()[0][-1]).any()


def _unchained_reference(pad, size, at, total):
    vs, ve = at, at + total
    if np.any(records.overlaps_earlier(vs - 8, ve)):
        return None
    nxt = ve + 8
    nxt = nxt[(nxt < size) & ((pad[np.minimum(nxt, size)] == tlog.V1) | (pad[np.minimum(nxt, size)] == tlog.V2))]
    if vs.shape[0]:
        nxt = nxt[vs[np.minimum(np.searchsorted(vs, nxt), vs.shape[0] - 1)] != nxt]
    return nxt


@pytest.mark.parametrize("seed", range(6))
def test_unchained_matches_the_vectorised_chain_check(seed):
    rng = np.random.default_rng(seed)
    n = 40_000
    pad = np.zeros(n + 16, np.uint8)
    pad[:n] = rng.choice([0, 1, tlog.V1, tlog.V2], n, p=[0.4, 0.3, 0.15, 0.15])
    gaps = rng.choice([0, 0, 0, 1, 5], 2000)  # mostly chained records, some gaps
    total = rng.integers(8, 60, 2000)
    at = 8 + np.cumsum(np.concatenate(([0], total[:-1] + 8 + gaps[:-1])))
    keep = at + total < n
    at, total = at[keep], total[keep]
    if seed % 3 == 2:  # an overlap somewhere: the kernel declines
        total[len(total) // 2] += 20
    got, ref = _fast.unchained(pad, n, at, total), _unchained_reference(pad, n, at, total)
    if ref is None:
        assert got is None
    else:
        assert got is not None and np.array_equal(got, ref) and ref.shape[0] > 0
    empty = np.zeros(0, np.int64)
    assert np.array_equal(_fast.unchained(pad, n, empty, empty), _unchained_reference(pad, n, empty, empty))


def test_frame_fields_match_the_gathers():
    rng = np.random.default_rng(5)
    n = 10_000
    pad = rng.integers(0, 256, n + 16, dtype=np.uint8)
    at = np.sort(rng.choice(np.arange(8, n), 3000, replace=False))
    is2 = rng.random(at.shape[0]) < 0.5
    stamp, version, seq, sysid, compid = _fast.frame_fields(pad, at, is2)
    for j in range(0, at.shape[0], 97):  # the stamp, read byte by byte
        assert int(stamp[j]) == int.from_bytes(pad[at[j] - 8 : at[j]].tobytes(), "big")
    ref_stamp = np.lib.stride_tricks.sliding_window_view(pad, 8)[at - 8].copy().view(">u8")[:, 0].astype(np.uint64)
    assert stamp.dtype == np.uint64 and np.array_equal(stamp, ref_stamp)
    assert np.array_equal(version, np.where(is2, 2, 1).astype(np.uint8))
    for got, k in ((seq, 2), (sysid, 3), (compid, 4)):
        assert got.dtype == np.uint8 and np.array_equal(got, pad[np.where(is2, at + k + 2, at + k)])


def _records_reference(rec_s, rec_e, size, lo, hi):
    touch = (rec_e > lo) & (rec_s < hi)
    cs, ce = np.clip(rec_s[touch], lo, hi) - lo, np.clip(rec_e[touch], lo, hi) - lo
    covered, regions = records.coverage(cs, ce, hi - lo)
    chained = np.zeros(rec_s.shape, dtype=bool)
    if rec_s.shape[0]:
        after = np.concatenate(([rec_s[0] == 0], rec_s[1:] == rec_e[:-1]))
        before = np.concatenate((rec_e[:-1] == rec_s[1:], [rec_e[-1] == size]))
        chained = after | before
    owned = (rec_s >= lo) & (rec_s < hi)
    gap_lo = hi > lo and (cs.shape[0] == 0 or cs[0] > 0)
    gap_hi = hi > lo and (ce.shape[0] == 0 or ce[-1] < hi - lo)
    return covered, regions, int(np.count_nonzero(chained[owned])), bool(gap_lo), bool(gap_hi)


@pytest.mark.parametrize("seed", range(8))
def test_records_in_matches_coverage_and_chaining(seed):
    rng = np.random.default_rng(seed)
    size = 5000
    length = rng.integers(1, 90, 120)
    gap = rng.choice([0, 0, 0, 3, 40], 120)
    rec_s = np.cumsum(np.concatenate(([rng.choice([0, 7])], (length + gap)[:-1])))
    rec_e = rec_s + length
    if seed % 2:  # hostile: a record reaching over its successors (unsorted ends)
        rec_e[30] += 200
    keep = rec_e <= size
    rec_s, rec_e = rec_s[keep], rec_e[keep]
    if seed == 4:
        size = int(rec_e[-1])  # the last record ends the buffer: chained
    for lo, hi in ((0, size), (0, 0), (size, size), (1000, 2000), (int(rec_s[5]), int(rec_e[40])), (17, 4096)):
        got = _fast.records_in(rec_s, rec_e, size, lo, hi)
        assert got == _records_reference(rec_s, rec_e, size, lo, hi), (lo, hi)
    none = np.zeros(0, np.int64)
    assert _fast.records_in(none, none, size, 10, 20) == _records_reference(none, none, size, 10, 20)


def test_frames_by_id_matches_flatnonzero_and_the_gather():
    rng = np.random.default_rng(2)
    n = 5000
    data = rng.integers(0, 256, 400_000, dtype=np.uint8)
    start = np.sort(rng.choice(np.arange(0, 399_000, 50), n, replace=False)).astype(np.int64)
    hdr = rng.choice([6, 10], n).astype(np.int64)
    wanted = [ids_by_name()[m] for m in ("ATTITUDE", "RAW_IMU", "HEARTBEAT", "SCALED_IMU3")]
    msgid = rng.choice(np.array([*wanted[:3], 0, 24, 300, 70000]), n).astype(np.int64)  # SCALED_IMU3: absent
    width = [layouts()[m].dtype.itemsize for m in wanted]
    plen = rng.integers(0, 40, n).astype(np.int64)  # truncated (MAVLink 2) and over-long payloads
    got = _fast.frames_by_id(data, start, hdr, plen, msgid, wanted, width)
    for (idx, buf), m, w in zip(got, wanted, width):
        ref_idx = np.flatnonzero(msgid == m)
        assert np.array_equal(idx, ref_idx)
        ref = np.zeros((ref_idx.shape[0], w), np.uint8)
        for r, j in enumerate(ref_idx):
            k = min(int(plen[j]), w)
            ref[r, :k] = data[start[j] + hdr[j] : start[j] + hdr[j] + k]
        assert buf.shape == (ref_idx.shape[0], w) and np.array_equal(buf, ref), m
    assert got[3][0].shape[0] == 0


def test_decode_many_matches_decode_on_the_reference_path():
    """The one-pass decode (kernels loaded) and each message's own decode (numpy gather) agree on every field."""
    frames = tlog.scan_tlog(np.frombuffer(flipped(SAMPLE.read_bytes(), 1e-4, seed=4), np.uint8), compiled=True)
    got = tlog.decode_many(frames, FIELDS)
    fast = tlog.sys.modules.pop("auditor.logs._fast")
    try:
        for msg, fields in FIELDS.items():
            ref = tlog.decode(frames, msg)
            for f in (*fields, "_stamp_us", "_sysid", "_compid"):
                assert got[msg][f].dtype == ref[f].dtype and np.array_equal(got[msg][f], ref[f]), (msg, f)
    finally:
        tlog.sys.modules["auditor.logs._fast"] = fast
    assert got["ATTITUDE"]["roll"].shape[0] > 1000


@pytest.fixture
def small_windows(monkeypatch):
    """4 KiB scan blocks and margins; windows of 8 KiB: frames straddle every buffer's end."""
    monkeypatch.setattr(tlog, "BLOCK_BYTES", BLOCK)
    monkeypatch.setattr(tlog, "MARGIN_BYTES", BLOCK)


def _assert_windows_equal_whole(path, monkeypatch):
    """Windows with the kernels (margin blocks carried) equal the whole walk of the reference; each block once."""
    calls = []
    scan_block = tlog._scan_block
    monkeypatch.setattr(
        tlog, "_scan_block", lambda pad, size, lo, hi, fast=None: calls.append(1) or scan_block(pad, size, lo, hi, fast)
    )
    stats, cols = tlog.read_tlog_columns(path, FIELDS, compiled=True, window=WINDOW)
    monkeypatch.setattr(tlog, "_scan_block", scan_block)
    frames = tlog.read_tlog_frames(path, compiled=False)
    assert stats == frames.stats()
    for msg, f in FIELDS.items():
        ref = tlog.decode_fields(frames, msg, f)
        for k, v in ref.items():
            assert cols[msg][k].dtype == v.dtype and np.array_equal(cols[msg][k], v), (msg, k)
    blocks = -(-path.stat().st_size // BLOCK)
    return stats, len(calls), blocks


def test_windows_carry_their_margin_blocks(small_windows, monkeypatch, tmp_path):
    path = tmp_path / "x.tlog"
    path.write_bytes(SAMPLE.read_bytes()[:300_000])
    stats, calls, blocks = _assert_windows_equal_whole(path, monkeypatch)
    windows = -(-blocks // 2)
    # without the carry each window scans its 2 blocks and 2 margins (4 per window, 3 for the ends)
    assert calls < 4 * windows - 2 and calls <= blocks + windows
    assert stats.chained == stats.frames


def test_damage_across_borders_with_the_carry(small_windows, monkeypatch, tmp_path):
    data = bytearray(SAMPLE.read_bytes()[:250_000])
    for k, at in enumerate(range(BLOCK - 41, len(data) - 4 * WINDOW, 3 * BLOCK + 57)):
        if k % 4 == 0:
            data[at : at + 60] = random_bytes(60, seed=k)  # garbage over a buffer's end
        elif k % 4 == 1:
            del data[at : at + 23]  # a record cut where a window's buffer ends
        elif k % 4 == 2:
            data[at : at + 2500] = ff_run(2500)  # a block too dense to check in full: not carried
        else:
            data[at : at + 8] = bytes(8)  # a broken stamp: the next frame is not chained
    path = tmp_path / "d.tlog"
    path.write_bytes(flipped(bytes(data), 2e-4, seed=7))
    stats, _, _ = _assert_windows_equal_whole(path, monkeypatch)
    assert stats.skipped_bytes > 0 and stats.unchecked_candidates > 0 and stats.bad_crc > 0


def _outliers_reference(t, reset_s):
    """The clock's outlier runs as first written: window reductions over ``sliding_window_view``."""
    from auditor.logs import timebase

    n, look = t.shape[0], timebase._OUTLIER_LOOK
    mark = np.zeros(n + 1, dtype=np.int64)
    later = np.lib.stride_tricks.sliding_window_view(np.concatenate((t, np.full(look, -np.inf))), look)[: n + 1]
    later = later.max(axis=1)
    for w in range(1, timebase.OUTLIER_MAX_RUN + 1):
        if n < w + 2:
            break
        low = np.lib.stride_tricks.sliding_window_view(t, w).min(axis=1)
        prev, run, nxt = t[: n - w - 1], low[1 : n - w], t[w + 1 :]
        i = np.flatnonzero((nxt > prev) & (run > nxt + reset_s) & (later[w + 2 : n + 1] < run - reset_s)) + 1
        np.add.at(mark, i, 1)
        np.add.at(mark, i + w, -1)
    out = np.cumsum(mark[:n]) > 0
    if n >= 3 and t[0] > t[1] + reset_s and t[2] > t[1] and later[2] < t[0] - reset_s:
        out[0] = True
    return out


def test_clock_outliers_match_the_window_reductions():
    """Shifted running minima and maxima give the runs that window reductions give (steps ahead, back, NaN)."""
    from auditor.logs import timebase

    rng = np.random.default_rng(8)
    found = 0
    for trial in range(3000):
        n = int(rng.integers(0, 40))
        steps = rng.choice([0.02, 0.02, 0.02, -5.0, 5.0, 0.0, np.nan if trial % 50 == 0 else 0.02], n)
        t = np.cumsum(steps)
        ref = _outliers_reference(t, 1.0)
        assert np.array_equal(timebase._outliers(t, 1.0), ref), t
        found += int(ref.any())
    assert found > 100


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_unwrapped_is_np_unwrap_bit_for_bit(dtype):
    """Columns without a half-turn step skip np.unwrap's zero correction: same bits (-0.0 included), else unwrap."""
    from auditor.logs.streams import _unwrapped

    rng = np.random.default_rng(1)
    n = 5000
    v = np.column_stack(
        (
            0.3 * np.sin(np.linspace(0, 20, n)),  # no wrap
            np.angle(np.exp(1j * np.linspace(0, 60, n))),  # wraps every turn
            np.where(rng.random(n) < 0.5, -0.0, 0.0),  # signed zeros
            np.concatenate((rng.normal(0, 0.1, n - 1), [np.nan])),  # a NaN step
            np.linspace(-np.pi, np.pi, n) * (1 - 1e-9),  # steps just under the test's threshold
        )
    ).astype(dtype)
    v[100, 4], v[101, 4] = -np.pi + 1e-3, np.pi - 1e-3  # one step just under a turn
    got = _unwrapped(v)
    ref = np.unwrap(v, axis=0).astype(np.float64)  # as the reader kept it: float64 columns
    assert got.dtype == np.float64
    assert np.array_equal(got.view(np.int64), ref.view(np.int64))  # bit for bit, signs of zeros and NaNs
