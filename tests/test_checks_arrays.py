"""warpgrid.checks for grid arrays: nodes, node indices, per-rod values and tolerances."""

import numpy as np
import pytest

from warpgrid import checks
from warpgrid.errors import GridError


def test_point_array_takes_lists_empties_and_casts():
    nodes = checks.point_array([[0, 1, 2]], "f")
    assert nodes.dtype == np.float64 and nodes.flags.c_contiguous
    assert checks.point_array([], "f").shape == (0, 3)
    assert checks.point_array(np.ones((2, 3)), "f", dtype=np.float32).dtype == np.float32


@pytest.mark.parametrize(
    "value, message",
    [
        (None, r"f: nodes must have shape \(N, 3\), got None"),
        (np.zeros((4, 2)), r"f: nodes must have shape \(N, 3\), got \(4, 2\)"),
        (np.array([["a", "b", "c"]]), "nodes must be numeric"),
        (np.full((1, 3), np.inf), "nodes contain non-finite values"),
        (np.full((1, 3), 1e39), "non-finite"),  # beyond float32: fails the float32 check below
    ],
)
def test_point_array_refuses(value, message):
    with pytest.raises(GridError, match=message):
        checks.point_array(value, "f", dtype=np.float32)


def test_index_array_shapes_and_empties():
    assert checks.index_array(None, "rods", "f", count=3, widths=(2,)).shape == (0, 2)
    assert checks.index_array([], "faces", "f", count=3, min_width=3).shape == (0, 3)
    assert checks.index_array(np.zeros((0, 4)), "faces", "f", count=3, widths=(3, 4)).shape == (0, 4)
    got = checks.index_array(np.array([[0, 2]], dtype=np.uint64), "rods", "f", count=3, widths=(2,))
    assert got.dtype == np.int32 and got.tolist() == [[0, 2]]
    assert checks.index_array([[0, 1, 2, 0, 1]], "faces", "f", count=3, min_width=3).shape == (1, 5)


@pytest.mark.parametrize(
    "value, kwargs, message",
    [
        ([[0, 1, 2]], dict(widths=(2,)), r"rods must have shape \(M, 2\), got \(1, 3\)"),
        ([[0, 1]], dict(min_width=3), r"rods must have shape \(M, k\) with k >= 3, got \(1, 2\)"),
        (np.zeros((0, 5)), dict(widths=(3, 4)), r"rods must have shape \(M, 3\) or \(M, 4\), got \(0, 5\)"),
        ([[0.0, 1.0]], dict(widths=(2,)), "rods must be an integer array"),
        ([[0, 3]], dict(widths=(2,)), r"rods index nodes outside 0..2 \(found 0..3\)"),
        ([[-1, 0]], dict(widths=(2,)), "rods index nodes outside"),
    ],
)
def test_index_array_refuses(value, kwargs, message):
    with pytest.raises(GridError, match=message):
        checks.index_array(value, "rods", "f", count=3, **kwargs)


def test_shaped_fills_and_checks():
    np.testing.assert_array_equal(checks.shaped(None, "rod_rest", "f", shape=(3,), dtype=float, fill=2.0), [2.0] * 3)
    assert checks.shaped([1, 0], "flags", "f", shape=(2,), dtype=bool, fill=False).dtype == bool
    with pytest.raises(GridError, match=r"f: rod_rest must have shape \(3,\), got \(2,\)"):
        checks.shaped([1.0, 2.0], "rod_rest", "f", shape=(3,), dtype=float, fill=0.0)


def test_lengths():
    assert checks.lengths([0.01, 0], "tolerances", "f") == (0.01, 0.0)
    assert checks.lengths((), "tolerances", "f") == ()
    with pytest.raises(GridError, match="one or more finite lengths"):
        checks.lengths((), "tolerances", "f", at_least_one=True)
    for bad in ([-0.01], [float("nan")], ["x"], 3.0):
        with pytest.raises(GridError, match="tolerances"):
            checks.lengths(bad, "tolerances", "f")
