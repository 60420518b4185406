"""The array helpers of the band and the assembly against their plain numpy forms (the splice
itself is held to the whole-grid trim in tests/boundary/test_trim_band.py)."""

import numpy as np

from warpgrid.boundary.assembly import _edge_keys, _rows
from warpgrid.boundary.band import _distinct


def test_rows_is_fancy_indexing():
    rng = np.random.default_rng(3)
    for width in (2, 3, 4):
        a = rng.integers(0, 100, (50, width))
        index = rng.integers(0, 50, 80)
        np.testing.assert_array_equal(_rows(a, index), a[index])
        np.testing.assert_array_equal(_rows(a, np.zeros(0, np.int64)), a[:0])


def test_edge_keys_are_min_times_count_plus_max():
    ends = np.random.default_rng(4).integers(0, 1000, (200, 2))
    np.testing.assert_array_equal(_edge_keys(ends, 1000), ends.min(axis=1) * 1000 + ends.max(axis=1))
    assert _edge_keys(ends[:0], 1000).shape == (0,)


def test_distinct_is_unique_with_first_and_inverse():
    # both ways, the table (keys dense in their range) and the sort (sparse), against np.unique
    rng = np.random.default_rng(6)
    for count, n in ((50, 400), (1000, 300), (10**9, 500), (7, 1)):
        key = rng.integers(0, count, n)
        keys, first, of = _distinct(key, count)
        want = np.unique(key, return_index=True, return_inverse=True)
        for got, ref in zip((keys, first, of), want, strict=True):
            assert got.dtype == np.int64 and np.array_equal(got, ref.ravel())
    keys, first, of = _distinct(np.zeros(0, np.int64), 10)
    assert len(keys) == len(first) == len(of) == 0
