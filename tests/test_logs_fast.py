"""The tlog reader's compiled kernels give exactly what its numpy reference gives.

``scan_tlog(..., compiled=True)`` (numba, auditor/logs/_fast.py) against
``compiled=False`` (the vectorised reference): every field of the frames
(offsets, ids, lengths, stamps, skipped bytes and regions, bad CRCs,
unknown ids, chaining, unchecked candidates) and the warnings, on valid,
cut, byte-flipped and random logs, dense runs of markers, tiny inputs and
blocks so small that frames straddle their boundaries; the CRC and the
payload gather kernels against theirs.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from auditor.logs import _fast, crc, tlog
from auditor.logs.mavlink_dialect import id_tables
from auditor.logs.tlog import decode, scan_tlog
from auditor.logs.tlog_reader import damage_warnings
from tests._hostile import ff_run, flipped, random_bytes

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
SHARED = ROOT.parent / "shared" / "logs"
SHARED_TLOGS = ["copter_real_ubc_m2_ac357.tlog", "copter_sitl_mp_ac455.tlog"]


def both(data: bytes):
    """The frames found by the kernels and by the reference, asserted identical; the kernels' ones."""
    a = np.frombuffer(data, dtype=np.uint8)
    fast, ref = scan_tlog(a, "x.tlog", compiled=True), scan_tlog(a, "x.tlog", compiled=False)
    for name in ref.__dataclass_fields__:
        x, y = getattr(fast, name), getattr(ref, name)
        if isinstance(y, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), name
        else:
            assert x == y, name
    assert damage_warnings(fast) == damage_warnings(ref)
    return fast


@pytest.fixture(scope="module")
def sample() -> bytes:
    return SAMPLE.read_bytes()


def test_sample_is_read_whole_and_identically(sample):
    f = both(sample)
    assert len(f) > 10000 and f.skipped_bytes == 0 and f.chained == len(f)


@pytest.mark.parametrize("name", SHARED_TLOGS)
def test_real_logs_of_other_projects(name):
    path = SHARED / name
    if not path.is_file():
        pytest.skip(f"{path} absent")
    data = path.read_bytes()
    f = both(data)
    assert len(f) > 1000
    both(data[: len(data) // 2 + 7])  # cut inside a record
    both(flipped(data, 0.002, seed=5))


@pytest.mark.parametrize("cut", [1, 7, 8, 9, 15, 16, 17, 40, 100, 1001, 65537])
def test_cut_logs(sample, cut):
    both(sample[:cut])
    both(sample[: len(sample) - cut])


@pytest.mark.parametrize("fraction, seed", [(1e-4, 1), (1e-3, 2), (1e-2, 3), (0.1, 4)])
def test_flipped_logs(sample, fraction, seed):
    f = both(flipped(sample, fraction, seed))
    if fraction <= 1e-3:
        assert f.skipped_bytes > 0 and f.bad_crc > 0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_bytes(seed):
    both(random_bytes(3 << 20, seed))  # chance CRC matches: about one per 65536 candidates


def test_dense_blocks_take_the_budgeted_path(monkeypatch, sample):
    """A block of 0xFE / 0xFD runs is too dense to check whole: both paths order and limit it alike."""
    monkeypatch.setattr(tlog, "BLOCK_BYTES", 1 << 16)
    rng = np.random.default_rng(7)
    mixed = bytes(rng.choice(np.array([0xFD, 0xFE, 0x00, 0x01], np.uint8), 1 << 17, p=[0.45, 0.45, 0.05, 0.05]))
    f = both(sample[:200_000] + ff_run(100_000) + mixed + sample[200_000:400_000])
    assert f.unchecked_candidates > 0
    both(ff_run(1 << 17))


def test_tiny_inputs():
    for data in (b"\xfe", b"\xfd" * 9, bytes(8) + b"\xfe", bytes(20)):
        both(data)
    rec = SAMPLE.read_bytes()
    first = scan_tlog(np.frombuffer(rec, np.uint8), compiled=False)
    one = rec[: int(first.start[1]) - tlog.STAMP_LEN]  # one record exactly
    assert len(both(one)) == 1


@pytest.mark.parametrize("block", [1 << 12, 4099])
def test_frames_straddling_block_boundaries(monkeypatch, sample, block):
    monkeypatch.setattr(tlog, "BLOCK_BYTES", block)
    both(sample[:300_000])
    both(flipped(sample[:300_000], 1e-3, seed=9))


def test_crc_kernel_matches_reference():
    rng = np.random.default_rng(3)
    data = np.zeros(5000 + 16, np.uint8)
    data[:5000] = rng.integers(0, 256, 5000, dtype=np.uint8)
    span = np.concatenate((np.arange(0, 40), rng.integers(0, 300, 2000)))
    first = rng.integers(0, 5000 - 300, span.shape[0])
    extra = rng.integers(0, 256, span.shape[0], dtype=np.uint8)
    tables = _fast.slice_tables(crc.crc_table())
    assert np.array_equal(tables[0], crc.crc_table())
    got = _fast.frame_crcs(data, first, span, extra, tables)
    assert np.array_equal(got, crc.frame_crcs(data, first, span, extra))
    for j in range(0, 60, 7):
        b = data[first[j] : first[j] + span[j]].tobytes() + bytes([extra[j]])
        assert got[j] == crc.crc_bytes(b)


def test_kernel_tables_map_every_known_id():
    pos, extras, _ = tlog._kernel_tables()
    ids, ex, _ = id_tables()
    assert np.array_equal(extras[pos[ids]], ex)
    assert np.count_nonzero(pos >= 0) == ids.shape[0]


def test_decode_through_the_gather_kernel_matches_the_reference(sample, monkeypatch):
    """decode gathers payloads with the kernel once _fast is loaded, with numpy otherwise: same columns."""
    frames = scan_tlog(np.frombuffer(flipped(sample, 1e-4, seed=3), np.uint8), compiled=False)
    names = ("ATTITUDE", "HEARTBEAT", "RAW_IMU", "SYS_STATUS", "PARAM_VALUE", "STATUSTEXT")
    fast = {n: decode(frames, n) for n in names}
    monkeypatch.delitem(sys.modules, "auditor.logs._fast")
    for n in names:
        ref = decode(frames, n)
        assert fast[n].keys() == ref.keys()
        for f in ref:
            assert fast[n][f].dtype == ref[f].dtype and np.array_equal(fast[n][f], ref[f]), (n, f)
    assert _fast.gather_payloads(frames.data, np.zeros(0, np.int64), np.zeros(0, np.int64), 28).shape == (0, 28)


def test_block_kernel_checks_every_candidate_of_a_log(sample):
    """The compiled path really runs (not the fallback): its offsets are the log's records."""
    a = np.frombuffer(sample, np.uint8)
    pad = np.zeros(a.shape[0] + 16, np.uint8)
    pad[: a.shape[0]] = a
    size = a.shape[0]
    got = _fast.block_candidates(pad, size, tlog.STAMP_LEN, size, tlog.CRC_BUDGET * size, *tlog._kernel_tables())
    assert got is not None and got.dtype == np.int64
    assert np.array_equal(got, scan_tlog(a, compiled=False).start)  # a clean log: no chance match here
    assert _fast.block_candidates(pad, size, 8, 4096, 8, *tlog._kernel_tables()) is None  # over budget


def test_header_kernel_matches_reference(sample):
    """Header fields at any offset (real frames, garbage, the file's end) equal the vectorised ones."""
    rng = np.random.default_rng(11)
    junk = rng.integers(0, 256, 4000, dtype=np.uint8)
    junk[rng.integers(0, 4000, 800)] = rng.choice(np.array([0xFD, 0xFE], np.uint8), 800)
    for data in (np.frombuffer(sample[:100_000], np.uint8), junk):
        size = data.shape[0]
        pad = np.zeros(size + 16, np.uint8)
        pad[:size] = data
        at = np.concatenate((np.flatnonzero((data == 0xFD) | (data == 0xFE)), rng.integers(0, size, 500), [size - 1]))
        for offsets in (at, at[:1], at[:0]):
            ref, got = tlog._headers(pad, offsets, size), tlog._headers(pad, offsets, size, _fast)
            for f in ref.__dataclass_fields__:
                x, y = getattr(got, f), getattr(ref, f)
                assert x.dtype == y.dtype and np.array_equal(x, y), f
