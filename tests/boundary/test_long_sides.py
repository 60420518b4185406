"""band._long_elements (the long-sides kernel) against the sides measured plainly in numpy."""

import numpy as np
import pytest
import warp as wp

from warpgrid.boundary.band import _long_elements


def plain_long(X, rods, faces, limit: float):
    """The nodes of rods and faces with a side whose float64 length is above the limit less the
    margin of ``_long_elements``, one side at a time."""
    bound = max(0.0, limit - 1e-5 * float(X.max() - X.min())) ** 2
    out = np.zeros(len(X), dtype=bool)
    for rows, closed in ((rods, False), (faces, True)):
        for row in rows:
            pairs = zip(row, np.roll(row, -1)) if closed else [tuple(row)]
            if any(float(np.dot(X[b] - X[a], X[b] - X[a])) > bound for a, b in pairs):
                out[row] = True
    return out


@pytest.mark.parametrize("width", [3, 4])
def test_long_elements_marks_the_nodes_of_long_sides(device, width):
    rng = np.random.default_rng(width)
    X = rng.uniform(-5.0, 5.0, (300, 3))
    rods = rng.integers(0, 300, (400, 2))
    faces = rng.integers(0, 300, (250, width))
    for limit in (0.0, 2.0, 6.0, 9.0, 20.0):  # every side long, some, few, none
        got = _long_elements(X, rods, faces, limit, wp.get_device(device))
        want = plain_long(X, rods, faces, limit)
        assert got.dtype == bool and np.array_equal(got, want), limit
    assert 0 < plain_long(X, rods, faces, 6.0).sum() < len(X)
    # a long side only a face has (between its last and first node), and rods or faces alone
    X = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [9, 9, 9]])
    face = np.array([[0, 1, 2]])
    for rods, faces, want in ((np.zeros((0, 2), np.int64), face, [1, 1, 1, 0]), (face[:, :2], face[:0], [0, 0, 0, 0]),
                              (np.array([[2, 3]]), face[:0], [0, 0, 1, 1])):
        np.testing.assert_array_equal(_long_elements(X, rods, faces, 1.5, wp.get_device(device)), want)
