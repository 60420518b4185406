"""Merging close points and connected components (warpgrid.geometry.merging)."""

import numpy as np

from warpgrid.geometry.merging import connected_components, merge_close


def test_merge_close_labels_each_group_with_its_smallest_index():
    p = np.array([[0, 0, 0], [5, 0, 0], [1e-4, 0, 0], [5, 1e-4, 0], [2, 2, 2], [0.0049, 0, 0]], float)
    # the straddling pair 0.0049 / 0.0051 around a cell line of pitch 0.01 merges through the
    # offset grid; 0 and 2 share a cell
    p = np.vstack([p, [[0.0051, 0.0, 0.0]]])
    rep = merge_close(p, 0.01)
    np.testing.assert_array_equal(rep, [0, 1, 0, 1, 4, 0, 0])


def test_merge_close_keeps_far_points_apart():
    p = np.arange(10, dtype=float)[:, None] * [1.0, 0.0, 0.0]
    np.testing.assert_array_equal(merge_close(p, 0.1), np.arange(10))


def test_connected_components_smallest_index_per_component():
    edges = [(5, 3), (3, 0), (1, 2), (6, 6), (2, 1)]
    np.testing.assert_array_equal(connected_components(8, edges), [0, 1, 1, 0, 4, 0, 6, 7])
    np.testing.assert_array_equal(connected_components(3, np.zeros((0, 2), int)), [0, 1, 2])


def test_connected_components_of_a_long_path_reversed():
    n = 2000
    edges = np.stack([np.arange(n - 1)[::-1], np.arange(1, n)[::-1]], axis=1)
    assert np.all(connected_components(n, edges) == 0)


def test_merge_close_equals_merging_by_unique_rows():
    """merge_close groups the cells by a lexsort: the same labels as grouping them with
    np.unique(axis=0), written plainly here, on clustered random points."""
    rng = np.random.default_rng(5)
    p = rng.integers(0, 12, (3000, 3)) * 0.01 + rng.normal(0.0, 2e-3, (3000, 3))
    tol = 0.01
    groups = [np.unique(np.floor(p / tol + off).astype(np.int64), axis=0, return_inverse=True)[1].ravel()
              for off in (0.0, 0.5)]
    rep = np.arange(len(p))
    while True:
        prev = rep
        for g in groups:
            low = np.full(g.max() + 1, len(p))
            np.minimum.at(low, g, rep)
            rep = low[g]
        rep = rep[rep]
        if np.array_equal(rep, prev):
            break
    got = merge_close(p, tol)
    np.testing.assert_array_equal(got, rep)
    assert 1 < len(np.unique(got)) < len(p) // 2
    assert len(merge_close(np.zeros((0, 3)), tol)) == 0
