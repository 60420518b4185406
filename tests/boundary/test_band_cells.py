"""The band's cells and bounds, column by column, are numpy's plain row-wise arithmetic bit for bit."""

import numpy as np
import pytest

from warpgrid.arrays import any_of
from warpgrid.boundary.band import _all_in, _Cells, _norms_to
from warpgrid.geometry.vectors import norms


@pytest.mark.parametrize("seed", range(4))
def test_cells_are_the_plain_floor_of_the_offset(seed):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(500, 3)) * 10.0 ** rng.uniform(-2, 3)
    size = float(rng.uniform(0.1, 3.0))
    cells = _Cells(X, size)
    origin = X.min(axis=0)
    q = np.floor((X - origin) / size).astype(np.int64)
    dims = q.max(axis=0) + 1
    assert np.array_equal(cells.origin, origin) and np.array_equal(cells.dims, dims)
    assert np.array_equal(cells.index(X), q)
    key = (q[:, 0] * dims[1] + q[:, 1]) * dims[2] + q[:, 2]
    assert np.array_equal(cells.key(q), key)
    keys, first, of = np.unique(key, return_index=True, return_inverse=True)
    assert np.array_equal(cells.keys, keys) and np.array_equal(cells.first, first)
    assert np.array_equal(cells.of, of.ravel())


def test_norms_to_is_norms_of_the_differences():
    rng = np.random.default_rng(7)
    X, Y = rng.normal(size=(300, 3)), rng.normal(size=(40, 3))
    of = rng.integers(0, 40, 300)
    assert np.array_equal(_norms_to(X, Y, of), norms(X - np.take(Y, of, axis=0)))


@pytest.mark.parametrize("width", [2, 3, 4])
def test_rows_any_and_all_in_a_mask_are_the_plain_ones(width):
    rng = np.random.default_rng(width)
    index = rng.integers(0, 50, (400, width))
    for share in (0.0, 0.1, 0.7, 1.0):
        mask = rng.random(50) < share
        assert np.array_equal(any_of(mask, index), mask[index].any(axis=1))
        assert np.array_equal(_all_in(mask, index), np.flatnonzero(mask[index].all(axis=1)))
    assert _all_in(mask, index[:0]).shape == (0,) and any_of(mask, index[:0]).shape == (0,)
