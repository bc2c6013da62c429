"""Damaged logs: every undamaged record is still read, only LogFormatError is raised."""

from pathlib import Path

import numpy as np
import pytest

from auditor.core.errors import LogFormatError
from auditor.logs import inspect_log, read_flight
from auditor.logs.tlog import STAMP_LEN, _resolve_cluster, _resolve_overlaps, read_tlog_frames, scan_tlog

SAMPLE = Path(__file__).parents[1] / "samples" / "flight.tlog"


@pytest.fixture(scope="module")
def clean():
    data = np.fromfile(SAMPLE, dtype=np.uint8)
    fr = scan_tlog(data, "flight.tlog")
    assert fr.skipped_bytes == 0
    ends = fr.start + fr.hdr + fr.plen + 2 + np.where(fr.signed, 13, 0)
    return data, fr, ends


def _assert_kept(fr, starts):
    missing = np.setdiff1d(starts, fr.start)
    assert missing.size == 0, f"{missing.size} undamaged records lost"


def test_truncated_at_many_offsets(clean):
    data, fr, ends = clean
    rng = np.random.default_rng(11)
    for cut in np.concatenate(([1, 7, 8, 9, 20], rng.integers(30, data.size, 25))):
        got = scan_tlog(data[:cut], "cut")
        _assert_kept(got, fr.start[ends <= cut])
        assert got.skipped_bytes == cut - int(np.sum(ends[ends <= cut] - fr.start[ends <= cut] + STAMP_LEN))


def test_random_byte_flips(clean):
    data, fr, ends = clean
    rng = np.random.default_rng(12)
    for _ in range(15):
        bad = data.copy()
        pos = rng.choice(data.size, 40, replace=False)
        bad[pos] ^= rng.integers(1, 256, 40).astype(np.uint8)
        got = scan_tlog(bad, "flipped")
        hit = np.zeros(fr.start.shape, bool)
        for p in pos:  # a flip inside a frame (not its stamp) may lose that frame only
            hit |= (fr.start <= p) & (p < ends)
        _assert_kept(got, fr.start[~hit])
        assert len(got) <= len(fr) + 2


def test_garbage_inserted(clean):
    data, fr, ends = clean
    rng = np.random.default_rng(13)
    for _ in range(10):
        k = int(rng.integers(0, data.size))
        junk = rng.integers(0, 256, int(rng.integers(1, 600))).astype(np.uint8)
        junk[::7] = 0xFD  # plenty of false frame starts
        bad = np.concatenate((data[:k], junk, data[k:]))
        got = scan_tlog(bad, "garbage")
        before = ends <= k
        after = fr.start - STAMP_LEN >= k
        _assert_kept(got, np.concatenate((fr.start[before], fr.start[after] + junk.size)))
        assert got.skipped_bytes >= 1


def test_damaged_file_reads_with_a_warning(tmp_path, clean):
    data, fr, ends = clean
    bad = data.copy()
    bad[data.size // 2 : data.size // 2 + 5000] = 0x55
    p = tmp_path / "damaged.tlog"
    bad[: data.size - 33].tofile(p)
    s = read_flight(p)
    assert any("skipped" in w and "bytes" in w for w in s.warnings)
    assert s.t_s[-1] > 100


def test_fuzzed_reads_raise_only_our_error(tmp_path, clean):
    data = clean[0]
    rng = np.random.default_rng(14)
    for i in range(12):
        bad = data[: int(rng.integers(0, 4000))].copy()
        bad[rng.integers(0, max(bad.size, 1), 30) % max(bad.size, 1)] = rng.integers(0, 256, 30).astype(np.uint8)
        p = tmp_path / f"f{i}.tlog"
        bad.tofile(p)
        try:
            read_flight(p)
        except LogFormatError as e:
            assert p.name in str(e)


def test_empty_file(tmp_path):
    p = tmp_path / "empty.tlog"
    p.write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty.tlog: empty file"):
        read_flight(p)


@pytest.mark.parametrize("suffix", [".tlog", ".bin", ".ulg", ".dat"])
def test_not_a_log(tmp_path, suffix):
    p = tmp_path / f"notes{suffix}"
    p.write_bytes(b"these are notes, not a flight log\n" * 50)
    with pytest.raises(LogFormatError, match=f"notes{suffix}"):
        read_flight(p)
    with pytest.raises(LogFormatError):
        inspect_log(p)


def test_log_without_attitude(tmp_path, clean):
    data, fr, ends = clean
    keep = fr.msgid != 30  # drop every ATTITUDE record
    parts = [data[s - STAMP_LEN : e] for s, e in zip(fr.start[keep], ends[keep])]
    p = tmp_path / "noatt.tlog"
    np.concatenate(parts).tofile(p)
    with pytest.raises(LogFormatError, match="noatt.tlog: system 1 component 1 sent no attitude"):
        read_flight(p)
    assert "no attitude" in inspect_log(p).error


def test_truncated_dataflash_and_ulog_fail_cleanly(tmp_path):
    shared = Path(__file__).parents[1] / ".." / "shared" / "logs"
    if not shared.is_dir():
        pytest.skip("../shared/logs is absent")
    for name, cuts in (
        ("copter_real_motorfail_ac321.BIN", (50, 3000, 400_000)),
        ("quad_sitl_px4_events.ulg", (10, 3000, 700_000)),
    ):
        raw = (shared / name).read_bytes()
        for cut in cuts:
            p = tmp_path / f"cut{cut}{Path(name).suffix}"
            p.write_bytes(raw[:cut])
            try:
                s = read_flight(p)
                assert len(s) > 2
            except LogFormatError as e:
                assert p.name in str(e)


def test_frames_reader_empty(tmp_path):
    p = tmp_path / "e.tlog"
    p.write_bytes(b"")
    with pytest.raises(LogFormatError):
        read_tlog_frames(p)


def test_overlaps_resolved_per_cluster_equal_the_whole_file_resolution():
    """The scan settles overlapping CRC-valid frames cluster by cluster (each
    with two neighbours either side); on random chains of records with chance
    frames inside them and dropped records, that equals running the
    resolution over every frame at once."""

    rng = np.random.default_rng(1)
    clustered = 0
    for _ in range(2000):
        n = rng.integers(3, 60)
        lens = rng.integers(12, 60, n)
        s = np.cumsum(np.r_[STAMP_LEN, lens[:-1] + STAMP_LEN])
        e = s + lens
        if rng.random() < 0.3:  # a lost record
            j = rng.integers(0, n)
            s, e = np.delete(s, j), np.delete(e, j)
        m = rng.integers(0, 6)  # chance CRC matches inside records
        cs = rng.integers(STAMP_LEN, e[-1], m)
        starts, first = np.unique(np.r_[s, cs], return_index=True)
        ends = np.r_[e, cs + rng.integers(12, 80, m)][first]
        clustered += int(np.any(starts[1:] - STAMP_LEN < np.maximum.accumulate(ends)[:-1]))
        np.testing.assert_array_equal(_resolve_overlaps(starts, ends), _resolve_cluster(starts, ends))
    assert clustered > 1000  # most cases had overlaps to settle
