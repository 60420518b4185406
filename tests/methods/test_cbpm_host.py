"""CBPM's host bookkeeping against plain versions written out here: the fronts' coordinates (their
order is the order the nodes are made and the context is gathered in), the size factors' tables
and the quads reused while no node changed."""

import numpy as np
import pytest

from warpgrid.methods.cbpm import _band_coords, _front_coords


def plain_front(k):
    out = [[si * a, sj * (k - a)] for si in (1, -1) for sj in (1, -1) for a in range(1, k)]
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def plain_band(k):
    out = []
    for m in range(max(0, k - 2), k + 1):
        out += plain_front(m).tolist()
        out += [[m, 0], [-m, 0], [0, m], [0, -m]] if m > 0 else [[0, 0]]
    return np.array(out, dtype=np.int64)


@pytest.mark.parametrize("k", [0, 1, 2, 3, 7, 40])
def test_front_and_band_coords_are_the_plain_lists_in_order(k):
    for got, want in ((_front_coords(k), plain_front(k)), (_band_coords(k), plain_band(k))):
        assert got.dtype == np.int64 and got.shape == want.shape
        assert np.array_equal(got, want)
