"""inside(), the boundary loops and their corners, the "on the boundary" tolerances."""

import math

import numpy as np
import pytest
import trimesh
from boundary_cases import SURFACES, R, surface_named
from warpgrid.kernels.closest import OFF_SURFACE_COS

from warpgrid.boundary import INSIDE_ANGLE, inside
from warpgrid.boundary.classify import (
    CORNER_ANGLE,
    BoundaryLoops,
    Tolerances,
    boundary_loops,
    classify_nodes,
    classify_points,
    corner_vertices,
)
from warpgrid.errors import GridError
from warpgrid.surface import Surface


def test_inside_points():
    surface = surface_named("square")
    points = np.array([
        [0.0, 0.0, 0.0],       # on the surface
        [4.9, 1.0, 0.0],       # near the edge
        [0.0, 0.0, 0.003],     # 3 mm above: off the mesh along the normal
        [5.0, 2.0, 0.0],       # on the boundary
        [5.0, 2.0, 0.004],     # above the boundary edge
        [5.0005, 2.0, 0.004],  # a hair beyond the edge, mostly along the normal: inside
        [5.3, 1.0, 0.0],       # on the extension band, 0.3 R beyond the edge
        [5.3, 1.0, 0.01],      # beyond, a little off the plane: the offset leans away from the normal
        [6.5, 6.5, 0.0],       # beyond the corner
        [500.0, 0.0, 0.0],     # far away: no surface within the search radius
    ])
    expect = [True, True, True, True, True, True, False, False, False, False]
    np.testing.assert_array_equal(inside(points, surface, R), expect)
    # the hole of the holed square is outside, its rim inside
    holed = surface_named("holed")
    np.testing.assert_array_equal(inside([[0.0, 0.0, 0.0], [2.0, 0.5, 0.0], [3.0, 0.5, 0.0]], holed, R),
                                  [False, True, True])
    sphere = Surface.from_trimesh(trimesh.creation.icosphere(subdivisions=1))
    assert inside(np.zeros((4, 3)), sphere, R).all()
    with pytest.raises(GridError, match="R must be"):
        inside(points, surface, 0.0)


def test_inside_angle_is_the_growths_off_surface_rule():
    # one rule: the trimming's angle is the one whose cosine the growth kernels test against
    assert math.cos(math.radians(INSIDE_ANGLE)) == OFF_SURFACE_COS
    surface = surface_named("square")
    # a point beyond the edge x = 5 whose offset leans just inside / just outside the angle
    for lean, expect in ((0.99, True), (1.01, False)):
        a = math.radians(INSIDE_ANGLE) * lean
        p = np.array([[5.0 + 0.01 * math.sin(a), 2.0, 0.01 * math.cos(a)]])
        assert inside(p, surface, R)[0] == expect


def test_tolerances_scale_with_R_and_the_surface():
    surface = surface_named("square")  # diagonal 10 sqrt(2) m
    tol = Tolerances.of(surface, 1.0)
    assert tol.eps == pytest.approx(1e-6 * surface.diagonal)
    assert tol.on == 4.0 * tol.eps and tol.area == 1e-10
    assert tol.coincident == 10.0 * tol.on  # above 1e-4 R here
    assert Tolerances.of(surface, 100.0).eps == pytest.approx(1e-4)


def test_boundary_loops_keep_the_surface_on_their_left():
    for name, loops in (("square", 1), ("holed", 2), ("disc", 1)):
        surface = surface_named(name)
        b = BoundaryLoops(surface, CORNER_ANGLE, 0.25 * R)
        assert len(b.loops) == loops
        # the outward direction points away from the surface: a step along it leaves the surface
        mid = 0.5 * (b.P + b.Q)
        assert not inside(mid + 0.1 * b.out, surface, R).any()
        assert inside(mid - 0.1 * b.out, surface, R).all()


def test_boundary_loops_are_built_once_per_surface_and_settings():
    surface = surface_named("square")
    b = boundary_loops(surface, CORNER_ANGLE, 0.25 * R)
    assert boundary_loops(surface, CORNER_ANGLE, 0.25 * R) is b
    assert boundary_loops(surface, 2.0 * CORNER_ANGLE, 0.25 * R) is not b
    assert boundary_loops(SURFACES["square"][0](), CORNER_ANGLE, 0.25 * R) is not b
    fresh = BoundaryLoops(surface, CORNER_ANGLE, 0.25 * R)
    np.testing.assert_array_equal(b.P, fresh.P)
    np.testing.assert_array_equal(b.corner, fresh.corner)


def test_side_and_nearest():
    b = BoundaryLoops(surface_named("square"), CORNER_ANGLE, 0.25 * R)
    points = np.array([[4.0, 1.0, 0.0], [5.5, 1.0, 0.0], [6.0, 6.0, 0.0]])
    side, seg, u, c = b.side(points)
    np.testing.assert_allclose(side, [-1.0, 0.5, math.sqrt(2.0)], atol=1e-12)
    np.testing.assert_allclose(c, [[5.0, 1.0, 0.0], [5.0, 1.0, 0.0], [5.0, 5.0, 0.0]], atol=1e-12)
    # the corner (5, 5) is a vertex of two segments: its outward direction is their mean
    np.testing.assert_allclose(b.outward(seg[2:], u[2:])[0], [math.sqrt(0.5), math.sqrt(0.5), 0.0], atol=1e-12)


def test_corners_of_a_square_with_a_jagged_and_a_rounded_side():
    # a 10 m square, its bottom side a zigzag of 1 mm (no corners) and its top-right corner rounded
    # over 0.1 m (one corner, at its sharpest vertex)
    x = np.linspace(0.0, 10.0, 101)
    bottom = np.stack([x, 0.001 * (np.arange(101) % 2), 0 * x], axis=1)[:-1]
    arc = np.radians(np.linspace(0.0, 90.0, 7))
    round_corner = np.stack([9.9 + 0.1 * np.sin(arc), 9.9 + 0.1 * np.cos(arc), 0 * arc], axis=1)[::-1]
    loop = np.concatenate([bottom, [[10.0, 0.0, 0.0]], round_corner, [[0.0, 10.0, 0.0]]])
    corner = corner_vertices(loop, CORNER_ANGLE, 0.25)
    assert corner.sum() == 4
    assert corner[0] and corner[100] and corner[-1]  # the three sharp corners
    assert not corner[1:100].any()  # the zigzag
    assert corner[101:108].sum() == 1  # the rounded corner once


def test_classification_near_the_boundary_agrees_with_the_side_test():
    surface = surface_named("square")
    b = BoundaryLoops(surface, CORNER_ANGLE, 0.25 * R)
    tol = Tolerances.of(surface, R)
    X = np.array([[4.5, 0.0, 0.0], [5.0, 0.0, 0.0], [5.0 + 1e-9, 0.0, 0.0], [5.2, 0.0, 0.0], [0.0, 0.0, 0.0]])
    sides = classify_nodes(X, surface, b, R, tol)
    np.testing.assert_array_equal(sides.inside, [True, True, True, False, True])
    np.testing.assert_array_equal(sides.on, [False, True, True, False, False])
    # nodes on the boundary are nudged inward for the topology, by twice the tolerance
    np.testing.assert_allclose(sides.topo[1], [5.0 - 2.0 * tol.on, 0.0, 0.0], atol=1e-15)
    np.testing.assert_array_equal(classify_points(X, surface, b, R, tol), sides.inside)


def test_distance_bound_is_a_lower_bound_and_overlapping_is_the_box_table():
    rng = np.random.default_rng(3)
    for name in ("holed", "disc"):
        b = BoundaryLoops(surface_named(name), CORNER_ANGLE, 0.25 * R)
        x = rng.uniform(-10.0, 10.0, (500, 3)) * [1.0, 1.0, 0.1]
        dist = b.nearest(x)[0]
        bound = b.distance_bound(x)
        assert np.all(bound <= dist) and np.all(bound >= 0.0)
        assert np.mean(bound > 0.5 * dist) > 0.5  # and not a useless one
        # the distance to the nearest box of segments, to rounding, less the margin (1e-12 of the size)
        gap = np.maximum(np.maximum(b._box_lo[None] - x[:, None], x[:, None] - b._box_hi[None]), 0.0)
        boxes = np.sqrt((gap * gap).sum(axis=2).min(axis=1))
        np.testing.assert_allclose(bound, boxes, rtol=1e-14, atol=1e-10)
        lo = rng.uniform(-9.0, 9.0, (200, 3)) * [1.0, 1.0, 0.0]
        hi = lo + rng.uniform(0.0, 2.0, (200, 3))
        table = np.all(b.lo[None] <= hi[:, None], axis=2) & np.all(b.hi[None] >= lo[:, None], axis=2)
        i, j = b.overlapping(lo, hi)
        want_i, want_j = np.nonzero(table)
        np.testing.assert_array_equal(i, want_i)
        np.testing.assert_array_equal(j, want_j)


def test_inside_asks_for_the_boundary_distance_only_near_the_boundary(monkeypatch):
    surface = surface_named("holed")
    rng = np.random.default_rng(5)
    points = np.concatenate([rng.uniform(-9.0, 9.0, (2000, 2)), rng.uniform(-0.05, 0.05, (2000, 1))], axis=1)
    # the rule written out on every point
    closest, d, face = surface.closest_point(points)
    eps = Tolerances.of(surface, R).eps
    offset = points - closest
    along = np.abs(np.einsum("ij,ij->i", offset, surface.mesh.face_normals[face])) >= OFF_SURFACE_COS * d
    want = (d <= eps) | (surface.distance_to_boundary(closest) > eps) | along
    deep = (surface.distance_to_boundary(points) > 1.0) & want
    asked = []
    real = type(surface).distance_to_boundary

    def counting(self, p):
        asked.append(len(p))
        return real(self, p)

    monkeypatch.setattr(type(surface), "distance_to_boundary", counting)
    np.testing.assert_array_equal(inside(points, surface, R), want)
    assert 0 < sum(asked) < len(points)
    # points off the surface plane but deep inside it: decided without asking
    asked.clear()
    tilted = points[deep] + [0.0, 0.0, 0.3]
    assert inside(tilted, surface, R).all() and sum(asked) == 0


def test_classify_nodes_measures_only_within_reach():
    surface = surface_named("holed")
    b = BoundaryLoops(surface, CORNER_ANGLE, 0.25 * R)
    tol = Tolerances.of(surface, R)
    rng = np.random.default_rng(11)
    X = np.concatenate([rng.uniform(-9.0, 9.0, (3000, 2)), np.zeros((3000, 1))], axis=1)
    X[:20, 0] = 6.0  # some on the boundary x = 6
    every = classify_nodes(X, surface, b, R, tol)
    some = classify_nodes(X, surface, b, R, tol, reach=2.0 * R)
    for field in ("inside", "on", "topo"):
        np.testing.assert_array_equal(getattr(some, field), getattr(every, field))
    assert some.reclassified == every.reclassified
    measured = np.isfinite(some.distance)
    np.testing.assert_array_equal(some.distance[measured], every.distance[measured])
    assert np.all(every.distance[~measured] > 2.0 * R) and (~measured).sum() > 500
