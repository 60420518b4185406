"""The assembly's array helpers against their plain numpy forms."""

import numpy as np
import pytest

from warpgrid.boundary.assembly import _merge_order, _rows


@pytest.mark.parametrize("sizes", [(0, 0), (0, 5), (7, 0), (1, 1), (40, 3), (3, 40), (200, 200)])
def test_merge_order_is_the_sort_of_both(sizes):
    # two ascending key arrays without a shared key: the merged order is that of a stable sort of
    # their concatenation
    rng = np.random.default_rng(sum(sizes))
    keys = rng.choice(10 * sum(sizes) + 1, sum(sizes), replace=False)
    pick = rng.permutation(len(keys))
    a, b = np.sort(keys[pick[: sizes[0]]]), np.sort(keys[pick[sizes[0]:]])
    order = _merge_order(a, b)
    np.testing.assert_array_equal(order, np.argsort(np.concatenate([a, b]), kind="stable"))
    # runs of either side, ends included
    a, b = np.array([0, 1, 2, 10, 11, 20]), np.array([3, 4, 12, 30, 31])
    np.testing.assert_array_equal(np.concatenate([a, b])[_merge_order(a, b)], np.sort(np.concatenate([a, b])))


def test_rows_is_fancy_indexing():
    rng = np.random.default_rng(3)
    for width in (2, 3, 4):
        a = rng.integers(0, 100, (50, width))
        index = rng.integers(0, 50, 80)
        np.testing.assert_array_equal(_rows(a, index), a[index])
        np.testing.assert_array_equal(_rows(a, np.zeros(0, np.int64)), a[:0])
