"""The record walk both binary readers share (auditor.logs.records), against plain sequential references."""

import numpy as np

from auditor.logs.records import coverage, greedy_records, overlaps_earlier


def _walk(s, e):
    """The walk as it reads: keep each record that starts at or after the last kept one's end."""
    keep, last = np.zeros(s.shape, bool), 0
    for i, (a, b) in enumerate(zip(s.tolist(), e.tolist())):
        if a >= last:
            keep[i], last = True, b
    return keep


def _random_records(rng):
    s = np.unique(rng.integers(0, 3000, rng.integers(1, 300)))
    return s, s + rng.integers(1, 90, s.shape[0])


def test_greedy_records_equals_the_sequential_walk():
    rng = np.random.default_rng(4)
    for _ in range(500):
        s, e = _random_records(rng)
        np.testing.assert_array_equal(greedy_records(s, e), _walk(s, e))


def test_overlaps_earlier_against_pairwise_overlap():
    rng = np.random.default_rng(5)
    for _ in range(200):
        s, e = _random_records(rng)
        want = np.array([bool(np.any(e[:i] > s[i])) for i in range(s.shape[0])])
        np.testing.assert_array_equal(overlaps_earlier(s, e), want)
        kept = greedy_records(s, e)
        assert not overlaps_earlier(s[kept], e[kept]).any()  # what the walk keeps never overlaps


def test_coverage_counts_bytes_and_regions_like_a_byte_mask():
    rng = np.random.default_rng(6)
    for _ in range(200):
        s, e = _random_records(rng)
        kept = greedy_records(s, e)
        s, e = s[kept], e[kept]
        size = int(e[-1]) + int(rng.integers(0, 3))
        mask = np.zeros(size, bool)
        for a, b in zip(s.tolist(), e.tolist()):
            mask[a:b] = True
        gaps = np.count_nonzero(np.diff(np.concatenate(([1], mask.astype(np.int8)))) == -1)
        assert coverage(s, e, size) == (int(mask.sum()), int(gaps))


def test_empty_inputs():
    z = np.zeros(0, np.int64)
    assert greedy_records(z, z).shape == (0,)
    assert overlaps_earlier(z, z).shape == (0,)
    assert coverage(z, z, 0) == (0, 0)
    assert coverage(z, z, 10) == (0, 1)
