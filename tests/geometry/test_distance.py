"""Point-segment and segment-segment distances (warpgrid.geometry.distance)."""

import numpy as np
import pytest
import warp as wp
from warpgrid.kernels.segments import segment_candidates_kernel

from warpgrid.geometry.distance import (
    SegmentIndex,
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


def _kernel_candidates(points, segments, group_size, margin, device, room=8):
    """Run the candidate kernel directly: (count (N,), candidates (N, room))."""
    a, ab = segments[:, 0], segments[:, 1] - segments[:, 0]
    starts = np.arange(0, len(segments), group_size)
    group = np.arange(len(segments)) // group_size
    centre = np.stack([segments[group == g].reshape(-1, 3).mean(axis=0) for g in range(len(starts))])
    radius = np.array([np.linalg.norm(segments[group == g] - centre[g], axis=2).max() for g in range(len(starts))])
    count = wp.zeros(len(points), dtype=wp.int32, device=device)
    found = wp.zeros((len(points), room), dtype=wp.int32, device=device)
    arrays = [wp.array(x, dtype=t, device=device) for x, t in (
        (points, wp.vec3d), (a, wp.vec3d), (ab, wp.vec3d), (1.0 / np.einsum("ij,ij->i", ab, ab), wp.float64),
        (centre, wp.vec3d), (radius * (1 + 1e-12), wp.float64))]
    wp.launch(segment_candidates_kernel, dim=len(points), device=device,
              inputs=[*arrays, group_size, wp.float64(margin)], outputs=[count, found])
    return count.numpy(), found.numpy()


def test_candidate_kernel_keeps_the_segments_within_the_margin_of_the_least(device):
    rng = np.random.default_rng(3)
    segments = np.cumsum(rng.normal(size=(90, 2, 3)), axis=0)  # runs of nearby segments, as loops are
    segments[40] = segments[12]  # an exact tie: both are candidates
    points = np.concatenate([rng.normal(size=(50, 3)) * 5 + segments[:, 0].mean(axis=0), segments[12, :1]])
    margin = 0.05
    count, found = _kernel_candidates(points, segments, 7, margin, device)
    d = point_segment_distance(points[:, None], segments[None, :, 0], segments[None, :, 1])  # numpy reference
    low = d.min(axis=1, keepdims=True)
    for p in range(len(points)):
        kept = set(found[p, : min(count[p], 8)].tolist())
        must, may = np.flatnonzero(d[p] <= low[p] + 0.5 * margin), np.flatnonzero(d[p] <= low[p] + 2.0 * margin)
        assert len(must) <= count[p] <= len(may)
        if count[p] <= 8:
            assert set(must.tolist()) <= kept <= set(may.tolist())
            assert list(found[p, : count[p]]) == sorted(kept)  # in index order
    assert {12, 40} <= set(found[-1, : count[-1]].tolist())


def test_segment_index_equals_brute_force_bit_for_bit(device):
    rng = np.random.default_rng(4)
    theta = np.linspace(0.0, 2.0 * np.pi, 401)[:-1]
    circle = loop_segments(np.stack([3.0 * np.cos(theta), 3.0 * np.sin(theta), 0.1 * np.sin(5 * theta)], axis=1))
    walk = np.cumsum(rng.normal(size=(300, 2, 3)) * 0.3, axis=0)
    walk[200:210] = walk[100:110]  # exact ties go to the lowest index
    square = loop_segments(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float).repeat(50, axis=0))
    for segments in (circle, walk, square):
        lo, hi = segments.reshape(-1, 3).min(axis=0), segments.reshape(-1, 3).max(axis=0)
        points = np.concatenate([rng.uniform(lo - 1, hi + 1, (400, 3)), segments[::7, 0], [[0.0, 0.0, 0.0]],
                                 [[0.5, 0.5, 0.0]]])  # the circle's centre ties with every segment
        index = SegmentIndex(segments, device=device)
        ref = nearest_on_segments(points, segments)
        assert len(points) * len(segments) > 1 << 15  # through the kernel, not the small-query path
        np.testing.assert_array_equal(index.distance(points), ref[0])
        for got, want in zip(index.nearest(points), ref, strict=True):
            np.testing.assert_array_equal(got, want)
    flat = loop_segments(np.stack([3.0 * np.cos(theta), 3.0 * np.sin(theta), np.zeros_like(theta)], axis=1))
    centre = np.zeros((100, 3))  # every point ties with every segment: all left to the host
    index = SegmentIndex(flat, device=device)
    np.testing.assert_array_equal(index.distance(centre), segment_distance(centre, flat))
    for got, want in zip(index.nearest(centre), nearest_on_segments(centre, flat), strict=True):
        np.testing.assert_array_equal(got, want)
