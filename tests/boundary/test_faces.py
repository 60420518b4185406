"""Face polygons as cycles of node ids: triangulating them, joining two across a side, slivers."""

import numpy as np

import warpgrid.boundary.faces as faces
from warpgrid.boundary.faces import (
    Triangulations,
    _turned,
    area_below,
    dedupe,
    is_thin,
    project,
    sliver_chord,
    splice,
    split_pinched,
    triangulate_ids,
)

UP = np.array([0.0, 0.0, 1.0])
# a unit square (0-3) and the square right of it (1, 4, 5, 2), a sliver (6-9) along y = 0
POS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0],
                [0, -0.001, 0], [1, -0.002, 0], [2, -0.001, 0], [3, 0, 0]], dtype=float)


def test_triangulate_ids_gives_node_ids_or_none():
    assert triangulate_ids([0, 1, 2, 3], POS, UP, 1e-10) == [(0, 1, 3), (1, 2, 3)]
    assert triangulate_ids([3, 2, 1, 0], POS, UP, 1e-10) is None  # clockwise seen from +z
    assert triangulate_ids([0, 1, 2, 3], POS, -UP, 1e-10) is None  # ... seen from below
    assert triangulate_ids([0, 1, 1, 2], POS, UP, 1e-10) is None  # a node twice
    assert triangulate_ids([0, 1, 2], POS, UP, 1e-10) == [(0, 1, 2)]


def test_triangulations_remember_their_answers(monkeypatch):
    calls = []
    real = faces.triangulate
    monkeypatch.setattr(faces, "triangulate", lambda xy, **k: calls.append(len(xy)) or real(xy, **k))
    memo = Triangulations(1e-10)
    pos = POS.copy()
    square = [0, 1, 2, 3]
    assert memo.area(square, pos, UP) == project(square, pos, UP)[1] and not calls  # no triangles asked
    assert memo(square, pos, UP) == triangulate_ids(square, pos, UP, 1e-10) == [(0, 1, 3), (1, 2, 3)]
    assert memo(square, pos, UP) == [(0, 1, 3), (1, 2, 3)] and len(calls) == 2  # once by memo, once plainly
    seen = memo.polygon(square, pos, UP)
    assert seen.xy == project(square, pos, UP)[0] and seen.points.tobytes() == pos[square].tobytes()
    assert memo.triangles(seen, square) is memo(square, pos, UP) and len(calls) == 2
    pos[2] = [1.0, 2.0, 0.0]  # a node moved: asked again
    assert memo(square, pos, UP) == triangulate_ids(square, pos, UP, 1e-10)
    assert len(calls) == 4
    assert memo([3, 2, 1, 0], pos, UP) is None and memo([0, 1, 1, 2], pos, UP) is None  # as triangulate_ids


def test_splice_two_faces_across_their_common_side():
    # square 0-1-2-3 holds side 1 -> 2, the right square 1-4-5-2 holds it reversed (2 -> 1)
    assert splice([0, 1, 2, 3], 1, [1, 4, 5, 2]) == [0, 1, 4, 5, 2, 3]
    assert splice([0, 1, 2, 3], 0, [1, 4, 5, 2]) is None  # no side 1 -> 0 there


def test_slivers():
    # 6 -> 9 -> 8 -> 7: a thin polygon under the chord from (0, 0) to (3, 0), its two sharp ends
    # at 6 and 9, so it hangs from side 0 (6 -> 9)
    sliver = [6, 9, 8, 7]
    assert is_thin(sliver, POS, project(sliver, POS, UP)[1])
    assert sliver_chord(sliver, POS) == 0
    assert not is_thin([0, 1, 2, 3], POS, 1.0)
    assert sliver_chord([0, 1, 2, 3], POS) is None  # four right angles: not a sliver


def test_split_pinched_and_dedupe():
    assert dedupe([1, 1, 2, 3, 3, 1]) == [2, 3, 1]  # the cycle 1, 2, 3
    assert split_pinched([5, 1, 2, 5, 3, 4], 5) == [[5, 1, 2], [5, 3, 4]]
    assert split_pinched([5, 1, 5, 3, 4], 5) == [[5, 3, 4]]  # the two-node loop goes
    assert split_pinched([1, 2], 5) == []


def _random_frame(rng):
    """A random unit normal and two unit vectors completing a right-handed frame with it."""
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    e1 = np.cross(normal, rng.normal(size=3))
    e1 /= np.linalg.norm(e1)
    return normal, e1, np.cross(normal, e1)


def _triangles_near(rng, bound, count):
    """Random triangles 100 m from the origin, 1 mm to 10 m across, seen from random unit normals,
    their areas a hair from ``bound`` [m^2] (after rounding their corners): (points, normal)."""
    for _ in range(count):
        normal, e1, e2 = _random_frame(rng)
        size = 10.0 ** rng.uniform(-3, 1)
        x1, y1, x2 = size * rng.uniform(0.3, 1.0), size * rng.uniform(-1.0, 1.0), size * rng.uniform(-1.0, 1.0)
        y2 = (2.0 * bound + y1 * x2) / x1  # x1 y2 - y1 x2 = 2 bound
        a = rng.uniform(-100.0, 100.0, 3)
        d1 = x1 * e1 + y1 * e2 + size * rng.uniform(-0.1, 0.1) * normal
        d2 = x2 * e1 + y2 * e2 + size * rng.uniform(-0.1, 0.1) * normal
        yield np.array([a, a + d1, a + d2]), normal


def test_area_below_tells_what_the_projected_area_tells(monkeypatch):
    rng = np.random.default_rng(2)
    memo = Triangulations(1e-10)
    settled = 0
    for bound in (-1e-10, 0.0, -1e-4, 1e-10):
        for points, normal in _triangles_near(rng, bound, 1500):
            told = area_below(points.tolist(), normal.tolist(), bound)
            if told is not None:
                assert told == (memo.area([0, 1, 2], points, normal) < bound)
                settled += 1
            if bound == memo.tol_area:  # a triangle's triangulation, told so where it can be
                assert memo([0, 1, 2], points, normal) == triangulate_ids([0, 1, 2], points, normal, memo.tol_area)
        for points, normal in _triangles_near(rng, bound + 1e-3, 200):  # clear of the bound: always told
            assert area_below(points.tolist(), normal.tolist(), bound) == (bound + 1e-3 < bound)
    assert 400 < settled < 5000  # some near ones told, the nearest left to the projection
    assert area_below(POS[[0, 1, 2]].tolist(), [0.0, 0.0, 2.0], 0.0) is None  # no unit normal
    # without its rounding allowance the cross product would tell some of the near ones wrongly
    monkeypatch.setattr(faces, "AREA_ROUNDING", 0.0)
    wrong = sum(area_below(p.tolist(), n.tolist(), -1e-10) != (memo.area([0, 1, 2], p, n) < -1e-10)
                for p, n in _triangles_near(rng, -1e-10, 3000))
    assert wrong > 0


def _quads(rng, count):
    """Random quadrilaterals 100 m from the origin, 1 mm to 10 m across, seen from random unit
    normals: convex, any, and thin convex ones (heights 1e-13 to 1e-2 of their length)."""
    for n in range(count):
        normal, e1, e2 = _random_frame(rng)
        if n % 3 == 0:  # convex: corners on an ellipse in order
            t = np.sort(rng.uniform(0.0, 2.0 * np.pi, 4))
            xy = np.column_stack([np.cos(t), rng.uniform(0.2, 1.0) * np.sin(t)])
        elif n % 3 == 1:
            xy = rng.uniform(-1.0, 1.0, (4, 2))
        else:
            h = 10.0 ** rng.uniform(-13, -2)
            xy = np.array([[0.0, 0.0], [1.0, rng.uniform(-h, h)], [rng.uniform(0.5, 1.0), h],
                           [rng.uniform(0.0, 0.5), h]])
        xy *= 10.0 ** rng.uniform(-3, 1)
        lift = rng.uniform(-0.01, 0.01, 4) * np.abs(xy).max()
        yield rng.uniform(-100.0, 100.0, 3) + xy[:, :1] * e1 + xy[:, 1:] * e2 + lift[:, None] * normal, normal


def test_a_clearly_convex_quad_triangulates(monkeypatch):
    rng = np.random.default_rng(4)
    quads = list(_quads(rng, 6000))
    told = 0
    for tol in (1e-10, 0.0, 1e-4):
        for points, normal in quads:
            if faces.clearly_convex(points.tolist(), normal.tolist(), 2.0 * tol):
                assert triangulate_ids([0, 1, 2, 3], points, normal, tol) is not None
                told += 1
    assert 3000 < told < 12000  # the convex ones, less the thinnest
    # without its margin, some thin ones would be taken for convex that do not triangulate
    monkeypatch.setattr(faces, "CONVEX_MARGIN", 0.0)
    assert any(faces.clearly_convex(p.tolist(), n.tolist(), 0.0) and triangulate_ids([0, 1, 2, 3], p, n, 0.0) is None
               for p, n in quads)


def test_turned_rows_are_numpys_roll():
    a = np.random.default_rng(3).normal(size=(6, 3))
    assert np.array_equal(_turned(a, 1), np.roll(a, -1, axis=0))
    assert np.array_equal(_turned(a, -1), np.roll(a, 1, axis=0))
