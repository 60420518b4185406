"""Planar polygons (warpgrid.geometry.polygons), on small polygons whose answers are known by hand."""

import math

import numpy as np
import pytest

from warpgrid.geometry.polygons import (
    best_triangulation,
    cross2,
    crossings,
    ear_clip,
    is_simple,
    newell_normal,
    newell_vectors,
    self_intersection,
    signed_area,
    to_plane,
    triangle_quality,
    triangulate,
    triangulate_polygons,
)

SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
BOWTIE = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]


def tri_area(xy, tris):
    return sum(0.5 * cross2(xy[a], xy[b], xy[c]) for a, b, c in tris)


def test_orientation_and_area():
    assert cross2((0, 0), (1, 0), (0, 1)) == 1.0 and cross2((0, 0), (0, 1), (1, 0)) == -1.0
    assert signed_area(SQUARE) == 1.0 and signed_area(SQUARE[::-1]) == -1.0


def test_newell_normal_and_projection():
    # a unit square tilted about the x axis by 30 degrees: its normal, and its shape in its plane
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, c, s], [0.0, c, s]])
    n = newell_normal(pts)
    np.testing.assert_allclose(n, [0.0, -s, c], atol=1e-15)
    xy = to_plane(pts, n)
    assert xy.shape == (4, 2) and np.all(xy[0] == 0.0)
    assert signed_area(xy.tolist()) == pytest.approx(1.0, rel=1e-14)  # counter-clockwise about n
    assert signed_area(to_plane(pts, -n).tolist()) == pytest.approx(-1.0, rel=1e-14)
    np.testing.assert_array_equal(newell_normal(np.zeros((3, 3))), [0.0, 0.0, 1.0])  # degenerate


def test_crossings_of_a_bowtie_and_a_touching_polygon():
    assert crossings(SQUARE) == [] and is_simple(SQUARE)
    assert crossings(BOWTIE) == [(0, 2)] and not is_simple(BOWTIE)
    # vertex 4 touches side 0 -> 1 (at (1, 0)): touching counts
    touching = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 1.0], [1.0, 0.0], [0.0, 2.0]]
    assert (0, 3) in crossings(touching) and (0, 4) in crossings(touching)
    assert len(crossings(touching, first_only=True)) == 1
    assert crossings([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) == []  # a triangle has none


def crossings_reference(xy):
    """All crossing or touching pairs of non-adjacent edges, by the textbook segment test."""
    def orient(p, q, r):
        return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    def on(p, q, r):
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])

    k, out = len(xy), []
    for i in range(k):
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue
            a, b, c, d = xy[i], xy[(i + 1) % k], xy[j], xy[(j + 1) % k]
            o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
            if (o1 * o2 < 0 and o3 * o4 < 0) or (o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d)) \
                    or (o3 == 0 and on(c, d, a)) or (o4 == 0 and on(c, d, b)):
                out.append((i, j))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_crossings_of_large_polygons_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(33, 90))  # above the scalar limit: the blocked path
    angle = np.sort(rng.uniform(0, 2 * np.pi, k))
    radius = rng.uniform(0.5, 1.0, k) if seed % 2 else np.ones(k)
    xy = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    if seed >= 2:  # scramble a few vertices: real crossings
        swap = rng.choice(k, 6, replace=False)
        xy[swap] = xy[swap[::-1]]
    xy = np.round(xy, 3)  # snapped: collinear and touching cases happen
    expected = crossings_reference(xy)
    assert crossings(xy.tolist()) == expected
    assert crossings(xy.tolist(), first_only=True) == expected[:1]
    assert (seed < 2) == (expected == [])


def test_self_intersection_finds_a_fold_first():
    # side 1 -> 2 runs straight back along side 0 -> 1: a fold, not visible to crossings
    folded = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    assert self_intersection(folded) == (0, 1)
    assert self_intersection(BOWTIE) == (0, 2)
    assert self_intersection(SQUARE) is None


def test_triangle_quality():
    h = math.sqrt(3.0) / 2.0
    assert triangle_quality((0, 0, 0), (1, 0, 0), (0.5, h, 0)) == pytest.approx(1.0, rel=1e-15)
    assert triangle_quality((0, 0, 0), (1, 0, 0), (2, 0, 0)) == 0.0  # flat
    assert triangle_quality((0, 0, 0), (0, 0, 0), (0, 0, 0)) == 0.0  # no size
    # a right isosceles triangle: 4 sqrt(3) (1/2) / (1 + 1 + 2)
    assert triangle_quality((0, 0, 0), (1, 0, 0), (0, 1, 0)) == pytest.approx(math.sqrt(3.0) / 2.0)


# half an ellipse (3 x 1 m) on its long axis: the ear at the first vertex is a sliver
ARC = [[3.0, 0.0], [2.427, 0.588], [0.927, 0.951], [-0.927, 0.951], [-2.427, 0.588], [-3.0, 0.0]]


def worst_quality(xy, tris):
    pts = [(x, y, 0.0) for x, y in xy]
    return min(triangle_quality(pts[a], pts[b], pts[c]) for a, b, c in tris)


def test_ear_clip_best_and_first():
    for pick in ("best", "first"):
        tris = ear_clip(ARC, pick=pick)
        assert len(tris) == len(ARC) - 2
        assert tri_area(ARC, tris) == pytest.approx(signed_area(ARC), rel=1e-12)
    assert ear_clip(ARC, pick="first")[0] == (5, 0, 1)  # in vertex order, the first ear
    assert worst_quality(ARC, ear_clip(ARC, pick="best")) > worst_quality(ARC, ear_clip(ARC, pick="first")) + 0.05
    # the dynamic programme does at least as well as the greedy best ear
    best = best_triangulation(ARC, 0.0, [(x, y, 0.0) for x, y in ARC])
    assert worst_quality(ARC, best) >= worst_quality(ARC, ear_clip(ARC, pick="best"))


def test_ear_clip_when_rounding_hides_every_ear():
    # a clockwise square has no ear: "fail" gives None, "largest" clips anyway (degenerate)
    cw = SQUARE[::-1]
    assert ear_clip(cw) is None
    tris = ear_clip(cw, stuck="largest")
    assert len(tris) == 2
    # a tolerance larger than the polygon's triangles hides them too
    assert ear_clip(SQUARE, tol=5.0) is None


def test_ear_clip_coincident_points():
    # a pinched polygon visiting (1, 1) twice: the repeated point blocks the ears at it unless
    # coincident points are allowed through
    pinched = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [2.0, 2.0], [1.0, 1.0], [0.0, 2.0]]
    loose = ear_clip(pinched, coincident_blocks=False, pick="first", stuck="largest")
    assert len(loose) == 4 and tri_area(pinched, loose) == pytest.approx(signed_area(pinched))
    assert ear_clip(pinched) is None


def test_best_triangulation_maximises_the_worst_triangle():
    # a convex hexagon, squashed: no fan (6 of its 14 triangulations) has a better worst triangle
    xy = [[0.0, 0.0], [2.0, -0.3], [4.0, 0.0], [4.0, 1.0], [2.0, 1.3], [0.0, 1.0]]
    tris = best_triangulation(xy, 0.0, [(x, y, 0.0) for x, y in xy])
    assert len(tris) == 4 and tri_area(xy, tris) == pytest.approx(signed_area(xy))
    fans = [[(r, (r + i) % 6, (r + i + 1) % 6) for i in range(1, 5)] for r in range(6)]
    assert worst_quality(xy, tris) >= max(worst_quality(xy, f) for f in fans)
    # an L (concave): diagonals through the outside are not used
    L = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]]
    tris = best_triangulation(L, 0.0, [(x, y, 0.0) for x, y in L])
    assert tri_area(L, tris) == pytest.approx(3.0)
    assert all(cross2(L[a], L[b], L[c]) > 0 for a, b, c in tris)


def test_triangulate_refuses_what_it_cannot_do():
    assert triangulate(SQUARE, min_area=0.0) == [(0, 1, 3), (1, 2, 3)]
    assert triangulate(SQUARE[::-1], min_area=0.0) is None  # clockwise
    assert triangulate(BOWTIE, min_area=0.0) is None  # not simple
    assert triangulate(SQUARE, min_area=1.0) is None  # no area above the limit
    assert triangulate([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], min_area=0.0) == [(0, 1, 2)]


def test_triangulate_polygons_covers_each_polygon_in_its_own_plane():
    # an L-shaped hexagon (concave, area 3) tilted out of the xy plane, a triangle and a square
    L = [[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]
    c, s = math.cos(0.4), math.sin(0.4)
    points = np.array([[x, y * c, y * s] for x, y in L] + [[5, 0, 0], [6, 0, 0], [5, 1, 0]]
                      + [[8, 0, 0], [9, 0, 0], [9, 1, 0], [8, 1, 0]], dtype=float)
    polygons = [list(range(6)), [6, 7, 8], np.array([9, 10, 11, 12])]
    tris = triangulate_polygons(points, polygons)
    assert tris.dtype == np.int64 and tris.shape == (4 + 1 + 2, 3)
    p = points[tris]
    normals = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    # every triangle turns like its polygon, and each polygon's triangles add up to its area
    np.testing.assert_allclose(np.linalg.norm(normals[:4], axis=1).sum(), 3.0, rtol=1e-12)
    np.testing.assert_allclose(normals[:4] / np.linalg.norm(normals[:4], axis=1, keepdims=True),
                               np.tile([0.0, -s, c], (4, 1)), atol=1e-12)
    assert normals[4:, 2].min() > 0 and normals[4:, 2].sum() == pytest.approx(0.5 + 1.0)
    # the concave corner (1, 1) is a vertex of triangles, never cut across: each triangle's
    # vertices are the polygon's own
    assert set(tris[:4].ravel().tolist()) <= set(range(6))
    assert triangulate_polygons(points, []).shape == (0, 3)


def test_triangulate_polygons_falls_back_to_a_fan_for_a_folded_polygon():
    bowtie = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(triangulate_polygons(bowtie, [[0, 1, 2, 3]]), [[0, 1, 2], [0, 2, 3]])


def test_newell_vectors_are_the_summed_cross_products_bit_for_bit():
    rng = np.random.default_rng(12)
    for shape in ((40, 3, 3), (40, 4, 3), (9, 11, 3), (6, 3), (13, 3)):  # 8 corners and more sum pairwise
        p = rng.normal(size=shape) * 50.0
        assert np.array_equal(newell_vectors(p), np.cross(p, np.roll(p, -1, axis=-2)).sum(axis=-2))


def _quads(seed: int, n: int):
    """n quadrilaterals (xy lists, 3D point lists) meant to hit ties and edge cases: random ones
    (convex, concave, crossed), on a small integer lattice (collinear and repeated corners, equal
    qualities), with a corner on a neighbour's line or on another corner, and with NaN."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = i % 5
        if kind == 0:
            xy = rng.normal(size=(4, 2))
        elif kind == 1:
            xy = rng.integers(-2, 3, size=(4, 2)).astype(float)
        elif kind == 2:  # corner 1 on the line of corners 0 and 2 (a flat corner), maybe beyond
            xy = rng.normal(size=(4, 2))
            xy[1] = xy[0] + rng.choice([0.0, 0.5, 1.0, 1.5, -0.5]) * (xy[2] - xy[0])
            xy = np.roll(xy, int(rng.integers(4)), axis=0)
        elif kind == 3:  # two corners the same
            xy = rng.normal(size=(4, 2))
            a, b = rng.choice(4, size=2, replace=False)
            xy[a] = xy[b]
        else:
            xy = rng.normal(size=(4, 2)) * 10.0 ** rng.integers(-6, 4)
            if rng.random() < 0.1:
                xy[rng.integers(4), rng.integers(2)] = np.nan
        if i % 2 and signed_area(xy.tolist()) < 0:  # half of them counter-clockwise where they can be
            xy = xy[::-1].copy()
        z = rng.normal(size=(4, 1)) * rng.choice([0.0, 0.1, 1.0])
        out.append((xy.tolist(), np.hstack([xy, z]).tolist()))
    return out


@pytest.mark.parametrize("seed", range(4))
def test_best_triangulation_of_a_quad_is_the_dynamic_programming_s(seed):
    # the written-out quad against the general O(K^3) dynamic programming, on quads of ties,
    # collinear and repeated corners, both orientations, with tolerances that refuse triangles
    from warpgrid.geometry.polygons import _best_quad, _minimax

    for xy, pts in _quads(seed, 4000):
        for tol in (0.0, 1e-12, 0.05, 0.5):
            for points in (pts, [(x, y, 0.0) for x, y in xy]):
                assert _best_quad(xy, tol, points) == _minimax(xy, tol, points), (xy, tol, points)
    assert best_triangulation(SQUARE, 0.0, [(x, y, 0.0) for x, y in SQUARE]) == [(0, 1, 3), (1, 2, 3)]
