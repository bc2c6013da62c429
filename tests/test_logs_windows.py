"""A tlog read in windows gives what the whole-file walk gives.

:func:`auditor.logs.tlog.read_tlog_columns` reads a large file a window at a
time, each window walked with a margin of its neighbours and owning the
records whose stamp begins in it. Here the scan blocks, the margin and the
windows are shrunk (4 KiB blocks, 8 KiB windows) so that a small log spans
dozens of windows, and the counts (skipped bytes and regions, bad CRCs,
unknown ids, chained records, unchecked candidates, frames per source) and
every decoded column are compared with the whole-file walk's, on the sample,
on damage placed across window borders (garbage, cut records, flipped
bytes, a dense run of markers, unknown ids), and on the real logs of other
projects where present. The flight read from the sample is the same series too.
"""

from pathlib import Path

import numpy as np
import pytest

from auditor.logs import tlog
from auditor.logs.flight import read_flight
from auditor.logs.tlog_series import FIELDS
from tests._hostile import ff_run, flipped, random_bytes

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "flight.tlog"
SHARED = ROOT.parent / "shared" / "logs"

BLOCK = 4096
WINDOW = 2 * BLOCK


@pytest.fixture
def small_windows(monkeypatch):
    """4 KiB scan blocks and margins; windows of 8 KiB."""
    monkeypatch.setattr(tlog, "BLOCK_BYTES", BLOCK)
    monkeypatch.setattr(tlog, "MARGIN_BYTES", BLOCK)


def _whole(path):
    frames = tlog.read_tlog_frames(path, compiled=False)
    return frames.stats(), {n: tlog.decode_fields(frames, n, f) for n, f in FIELDS.items()}


def assert_same_as_whole(path, compiled=False):
    """The windowed read equals the whole-file walk, field by field."""
    size = Path(path).stat().st_size
    assert size > 2 * WINDOW, "the file must be read in windows"
    stats, cols = tlog.read_tlog_columns(path, FIELDS, compiled=compiled, window=WINDOW)
    ref_stats, ref_cols = _whole(path)
    assert stats == ref_stats
    for msg, ref in ref_cols.items():
        for f, v in ref.items():
            assert cols[msg][f].dtype == v.dtype and np.array_equal(cols[msg][f], v), (msg, f)
    return stats


def _write(tmp_path, data: bytes, name="x.tlog") -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


def test_sample_in_windows(small_windows):
    stats = assert_same_as_whole(SAMPLE)
    assert stats.frames > 10000 and stats.skipped_bytes == 0 and stats.chained == stats.frames


def test_sample_in_windows_compiled(small_windows):
    assert_same_as_whole(SAMPLE, compiled=True)


def test_damage_across_window_borders(small_windows, tmp_path):
    data = bytearray(SAMPLE.read_bytes()[:200_000])
    # garbage straddling borders, a record cut at a border, and a run of
    # markers dense enough to exhaust a block's CRC budget
    for k, at in enumerate(range(WINDOW - 37, len(data) - 4 * WINDOW, 5 * WINDOW + 113)):
        if k % 3 == 0:
            data[at : at + 50] = random_bytes(50, seed=k)
        elif k % 3 == 1:
            del data[at : at + 21]
        else:
            data[at : at + 2500] = ff_run(2500)
    stats = assert_same_as_whole(_write(tmp_path, bytes(data)))
    assert stats.skipped_bytes > 0 and stats.skipped_regions > 1 and stats.unchecked_candidates > 0


def test_flipped_bytes_and_a_skipped_run_over_a_border(small_windows, tmp_path):
    data = bytearray(flipped(SAMPLE.read_bytes()[:150_000], 0.001, seed=5))
    # one long run of garbage covering a whole window: one region, not three
    data[3 * WINDOW - 100 : 4 * WINDOW + 100] = random_bytes(WINDOW + 200, seed=9)
    stats = assert_same_as_whole(_write(tmp_path, bytes(data)))
    assert stats.bad_crc > 0


def test_unknown_ids_at_borders(small_windows, tmp_path):
    data = bytearray(SAMPLE.read_bytes()[:120_000])
    frames = tlog.read_tlog_frames(_write(tmp_path, bytes(data), "clean.tlog"), compiled=False)
    # make records near each border unknown to the dialect (id 0xFFFFF0, MAVLink 2 only)
    near = frames.start[np.searchsorted(frames.start, np.arange(WINDOW, len(data), WINDOW)) - 1]
    v2 = near[frames.version[np.searchsorted(frames.start, near)] == 2]
    for s in v2.tolist():
        data[s + 7 : s + 10] = bytes([0xF0, 0xFF, 0xFF])
    stats = assert_same_as_whole(_write(tmp_path, bytes(data)))
    assert stats.unknown_frames > 0


def test_the_flight_read_in_windows_is_the_same_series(small_windows, monkeypatch):
    # read_flight takes the windowed path for files over two windows
    monkeypatch.setattr(tlog, "WINDOW_BYTES", WINDOW)
    windowed = read_flight(SAMPLE)
    monkeypatch.setattr(tlog, "WINDOW_BYTES", 1 << 30)
    whole = read_flight(SAMPLE)
    for name in ("t_s", "rpy", "omega_body", "f_body"):
        assert np.array_equal(getattr(windowed, name), getattr(whole, name)), name
    assert windowed.warnings == whole.warnings and windowed.sources == whole.sources


def test_window_must_be_whole_blocks(tmp_path):
    with pytest.raises(ValueError, match="multiple"):
        tlog.read_tlog_columns(SAMPLE, FIELDS, window=tlog.BLOCK_BYTES + 1)


@pytest.mark.parametrize("name", ["copter_real_ubc_m2_ac357.tlog", "copter_sitl_mp_ac455.tlog"])
def test_real_logs_in_windows(small_windows, name):
    path = SHARED / name
    if not path.is_file():
        pytest.skip(f"{path} absent")
    assert_same_as_whole(path)


@pytest.mark.parametrize("seed", range(4))
def test_random_splices(small_windows, tmp_path, seed):
    """Random garbage, marker runs and cuts at random places (borders included by chance)."""
    rng = np.random.default_rng(seed)
    data = bytearray(SAMPLE.read_bytes()[: 60_000 + 20_000 * seed])
    for _ in range(12):
        at = int(rng.integers(0, len(data) - 3000))
        kind = int(rng.integers(3))
        m = int(rng.integers(1, 2500))
        if kind == 0:
            data[at:at] = random_bytes(m, seed=int(rng.integers(1 << 30)))
        elif kind == 1:
            data[at:at] = ff_run(m)
        else:
            del data[at : at + m]
    assert_same_as_whole(_write(tmp_path, bytes(data)))


def test_window_columns_grow_past_the_first_windows_estimate():
    """The columns of a message that is rare in the first window and dense later (or absent at
    first) grow past the estimate; what comes out is the concatenation of the windows."""
    rng = np.random.default_rng(3)
    sizes = [0, 2, 0, 0, 150, 7, 0, 400, 1]
    parts = [{"a": rng.integers(0, 99, m).astype("<u4"), "b": rng.normal(size=(m, 3)).astype("<f4")} for m in sizes]
    cols = tlog._Columns()
    for i, p in enumerate(parts):
        cols.append(p, len(sizes) - i)
    out = cols.columns()
    for f in ("a", "b"):
        want = np.concatenate([p[f] for p in parts])
        assert out[f].dtype == want.dtype and np.array_equal(out[f], want), f


def test_reading_a_long_tlog_costs_what_its_samples_need(tmp_path, monkeypatch):
    """Issue 13, the reader's share of 300 B a sample: the tlog's columns are decoded window by
    window into one array per field (about 120 B a 50 Hz sample for the sample's attitude and
    three IMUs), the streams share their message's clocks, and the series (80 B) is resampled
    a column at a time. The peak of reading 16 copies of the sample on one clock, less that of
    8 copies, per added sample, stays under 250 B (it was about 400 B, with the windows' parts
    joined at the end and every stream's clock its own). Fixed costs (a window's walk) cancel."""
    import tracemalloc

    from samples.long_log import shifted_copies

    monkeypatch.setattr(tlog, "WINDOW_BYTES", tlog.BLOCK_BYTES)
    monkeypatch.setattr(tlog, "COMPILED_FROM_BYTES", 1 << 62)  # numpy's walk: what tracemalloc sees
    monkeypatch.setattr(tlog, "COMPILED_WARM_FROM_BYTES", 1 << 62)
    peaks, samples = [], []
    for copies in (8, 16):
        path = shifted_copies(SAMPLE, tmp_path / f"x{copies}.tlog", copies)
        read_flight(path)  # first: whatever is cached on the first read
        tracemalloc.start()
        try:
            flight = read_flight(path)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
        samples.append(len(flight.t_s))
    per_sample = (peaks[1] - peaks[0]) / (samples[1] - samples[0])
    assert samples[1] > 1.9 * samples[0]
    assert per_sample <= 250, f"{per_sample:.0f} B a sample"
