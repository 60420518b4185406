"""Lattice bookkeeping (warpgrid.growth.lattice): the coordinate index and 1-D coordinate keys,
against plain numpy on small random inputs."""

import numpy as np

from warpgrid.growth.lattice import LatticeIndex, coord_keys, unique_coords


def test_unique_coords_is_numpys_row_unique_and_keys_sort_as_rows():
    rng = np.random.default_rng(3)
    for span in (3, 40, 1 << 20):
        coords = rng.integers(-span, span, size=(500, 2))
        np.testing.assert_array_equal(unique_coords(coords), np.unique(coords, axis=0))
        order = np.argsort(coord_keys(coords), kind="stable")
        np.testing.assert_array_equal(order, np.lexsort((coords[:, 1], coords[:, 0])))
    assert unique_coords(np.zeros((0, 2), np.int64)).shape == (0, 2)


def test_lattice_index_grows_to_hold_any_coordinate_and_answers_minus_one_elsewhere():
    rng = np.random.default_rng(4)
    index, truth = LatticeIndex(), {}
    for batch in range(6):
        coords = unique_coords(rng.integers(-30 * (batch + 1), 30 * (batch + 1), size=(50, 2)))
        coords = coords[[tuple(c) not in truth for c in coords.tolist()]]
        ids = np.arange(len(truth), len(truth) + len(coords))
        index.set(coords, ids)
        truth.update({tuple(c): i for c, i in zip(coords.tolist(), ids.tolist())})
    queries = rng.integers(-250, 250, size=(2000, 2))
    want = np.array([truth.get(tuple(q), -1) for q in queries.tolist()])
    np.testing.assert_array_equal(index.get(queries), want)
    np.testing.assert_array_equal(index.get(queries.reshape(40, 50, 2)), want.reshape(40, 50))
