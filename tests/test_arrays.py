"""Array helpers (warpgrid.arrays)."""

import numpy as np
import pytest

from warpgrid.arrays import distinct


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
