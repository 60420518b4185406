"""The written-out best triangulation of a quadrilateral against the dynamic programme."""

import numpy as np

import warpgrid.geometry.polygons as polygons


def _quads(rng, count):
    """Random quadrilaterals: convex, concave, folded, with corners on a line or repeated, and
    points on a coarse lattice so that ties and zero cross products come up."""
    for n in range(count):
        xy = rng.uniform(-1.0, 1.0, (4, 2))
        if n % 3 == 1:
            xy = np.round(xy * 2.0) / 2.0  # lattice points: collinear corners, equal qualities
        if n % 7 == 0:
            xy[2] = xy[0] + rng.uniform(0.0, 1.0) * (xy[3] - xy[0])  # on a line
        if n % 11 == 0:
            xy[3] = xy[1]
        if n % 5 and polygons.signed_area(xy.tolist()) < 0:
            xy = xy[::-1].copy()  # mostly counter-clockwise
        z = rng.uniform(-0.3, 0.3, 4) if n % 2 else np.zeros(4)
        yield xy.tolist(), np.column_stack([xy, z]).tolist()


def test_best_quad_is_the_dynamic_programme():
    rng = np.random.default_rng(3)
    found = []
    for xy, points in _quads(rng, 4000):
        for tol in (0.0, 0.05):
            want = polygons._klincsek(xy, tol, points)
            assert polygons.best_triangulation(xy, tol, points) == want
            found.append(None if want is None else want[0])
    # both diagonals and none come up
    assert min(found.count(None), found.count((0, 1, 3)), found.count((0, 2, 3))) > 500
