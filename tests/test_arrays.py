"""Array helpers (warpgrid.arrays)."""

import numpy as np
import pytest

from warpgrid.arrays import ascending, difference, distinct


@pytest.mark.parametrize("make", [
    lambda rng: rng.integers(0, 50, size=1000),
    lambda rng: rng.integers(0, 1 << 40, size=(300, 2)),
    lambda rng: np.where(rng.random(200) < 0.2, np.nan, rng.integers(0, 9, size=200).astype(float)),
    lambda rng: np.zeros(0, dtype=np.int64),
])
def test_distinct_is_numpys_unique(make):
    values = make(np.random.default_rng(0))
    got, want = distinct(values), np.unique(values)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("make", [
    lambda rng: (np.arange(100, 160), rng.integers(90, 170, size=12)),  # a front's ids: sorted, distinct
    lambda rng: (rng.integers(0, 40, size=80), rng.integers(0, 40, size=30)),  # unsorted, repeated
    lambda rng: (np.arange(5), np.zeros(0, dtype=np.int64)),
    lambda rng: (np.zeros(0, dtype=np.int64), np.arange(3)),
    lambda rng: (np.array([7]), np.array([7])),
])
def test_difference_and_ascending_are_numpys_setdiff1d_and_unique(make):
    a, b = make(np.random.default_rng(1))
    got, want = difference(a, b), np.setdiff1d(a, b)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(ascending(a), np.unique(a))
