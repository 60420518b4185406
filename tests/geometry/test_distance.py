"""Point-segment and segment-segment distances (warpgrid.geometry.distance)."""

import numpy as np
import pytest

from warpgrid.geometry.distance import (
    loop_segments,
    near_segment_distance,
    nearest_on_segments,
    point_segment_distance,
    segment_distance,
    segment_pair_closest,
)


def brute(points, segments):
    """Distance, index and parameter of the nearest segment, one pair at a time."""
    out = []
    for p in points:
        best = (np.inf, -1, np.nan)
        for k, (a, b) in enumerate(segments):
            ab = b - a
            t = min(1.0, max(0.0, float((p - a) @ ab / max(ab @ ab, 1e-300))))
            d = float(np.linalg.norm(p - a - t * ab))
            if d < best[0]:
                best = (d, k, t)
        out.append(best)
    return [np.array(x) for x in zip(*out)]


def test_point_segment_distance_by_hand():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    p = np.array([[1.0, 1.0, 0.0], [-3.0, 4.0, 0.0], [5.0, 0.0, 4.0], [1.5, 0.0, 0.0]])
    np.testing.assert_allclose(point_segment_distance(p, a, b), [1.0, 5.0, 5.0, 0.0])
    assert point_segment_distance([1.0, 2.0, 2.0], a, a) == pytest.approx(3.0)  # degenerate: its point


def test_nearest_on_segments_matches_brute_force():
    rng = np.random.default_rng(1)
    segments = rng.normal(size=(40, 2, 3))
    points = rng.normal(size=(60, 3)) * 2
    d, k, t = nearest_on_segments(points, segments)
    ref_d, ref_k, ref_t = brute(points, segments)
    np.testing.assert_allclose(d, ref_d, atol=1e-12)
    np.testing.assert_array_equal(k, ref_k)
    np.testing.assert_allclose(t, ref_t, atol=1e-9)
    np.testing.assert_array_equal(segment_distance(points, segments), d)
    empty = nearest_on_segments(points, np.zeros((0, 2, 3)))
    assert np.all(np.isinf(empty[0])) and np.all(empty[1] == -1) and np.all(np.isnan(empty[2]))


def test_skip_leaves_segments_out():
    square = loop_segments(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float))
    p = np.array([[0.5, 0.1, 0.0], [0.5, 0.1, 0.0]])
    skip = np.array([[0, 0], [0, 3]])  # the second point also ignores the left side
    np.testing.assert_allclose(segment_distance(p, square, skip=skip), [0.5, 0.5])
    skip = np.array([[0, 1], [0, 3]])
    np.testing.assert_allclose(segment_distance(p, square, skip=skip), [0.5, 0.5])
    d, k, _ = nearest_on_segments(p, square, skip=np.array([[0, 3], [0, 1]]))
    np.testing.assert_allclose(d, [0.5, 0.5])
    np.testing.assert_array_equal(k, [1, 3])


def test_near_segment_distance_is_exact_below_the_radius():
    rng = np.random.default_rng(2)
    x = np.cumsum(rng.normal(size=(3000, 3)) * 0.05, axis=0)
    segments = loop_segments(x)
    points = x[::7] + rng.normal(size=(len(x[::7]), 3)) * 0.2
    skip = np.stack([np.arange(0, len(x), 7)] * 2, axis=1)
    near = near_segment_distance(points, segments, skip, 0.3)
    full = segment_distance(points, segments, skip=skip)
    under = full < 0.3
    np.testing.assert_array_equal(near[under], full[under])
    assert np.all(near[~under] >= 0.3)


def test_segment_pair_closest_crossing_parallel_and_apart():
    a0, a1 = np.array([[-1.0, 0, 0], [0, 0, 0], [0, 0, 0]]), np.array([[1.0, 0, 0], [2, 0, 0], [1, 0, 0]])
    b0, b1 = np.array([[0.0, -1, 1], [1, 1, 0], [3, 0, 0]]), np.array([[0.0, 1, 1], [3, 1, 0], [4, 0, 0]])
    u, v, d = segment_pair_closest(a0, a1, b0, b1)
    np.testing.assert_allclose(d, [1.0, 1.0, 2.0])
    np.testing.assert_allclose([u[0], v[0]], [0.5, 0.5])
    np.testing.assert_allclose([u[2], v[2]], [1.0, 0.0])
