"""Grids that end exactly on the surface's edge: PBPM and CBPM grown on the extended surface and
trimmed, on a disc, a square and a square with a hole, and on the paper's roof."""

import math

import numpy as np
import pytest
import trimesh
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.boundary import inside
from warpgrid.quality.coverage import grid_triangles

R = 1.5


def disc():
    angles = np.linspace(0.0, 2 * math.pi, 181)[:-1]
    footprint = np.stack([7.0 * np.cos(angles), 7.0 * np.sin(angles)], axis=1)
    return wg.Surface.height_field(lambda x, y: 0.0 * x, (-7.0, 7.0), (-7.0, 7.0), footprint=footprint)


def square_with_hole():
    """A 14 m square with a 4 m square hole off its centre, as a plain mesh (no generator)."""
    xs = np.linspace(-7.0, 7.0, 29)
    vertices, faces, index = [], [], {}
    for i, x in enumerate(xs):
        for j, y in enumerate(xs):
            index[i, j] = len(vertices)
            vertices.append((x, y, 0.0))
    for i in range(28):
        for j in range(28):
            cx, cy = (xs[i] + xs[i + 1]) / 2, (xs[j] + xs[j + 1]) / 2
            if 1.0 < cx < 5.0 and 1.0 < cy < 5.0:
                continue  # the hole
            a, b, c, d = index[i, j], index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]
            faces += [(a, b, c), (a, c, d)]
    return wg.Surface.from_trimesh(trimesh.Trimesh(np.array(vertices), np.array(faces), process=False))


SURFACES = {
    "disc": disc,
    "square": lambda: builders.plane(size=(14.0, 14.0)),
    "square_with_hole": square_with_hole,
}


def grow(method, surface):
    start = np.array([-2.0, -2.5, 0.0])
    if method == "pbpm":
        return wg.pbpm(surface, R, center=start)
    d1, d2 = np.array([1.0, 0.3, 0.0]), np.array([-0.3, 1.0, 0.0])
    curves = (wg.Curve(np.stack([start - 20 * d1, start + 20 * d1])),
              wg.Curve(np.stack([start - 20 * d2, start + 20 * d2])))
    return wg.cbpm(surface, R, curves=curves)


def face_areas(grid):
    p = grid.nodes[grid_triangles(grid)]
    return 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])  # (F, 3), along the face normal


@pytest.mark.parametrize("method", ["pbpm", "cbpm"])
@pytest.mark.parametrize("name", sorted(SURFACES))
def test_trimmed_grid_ends_on_the_boundary(method, name):
    surface = SURFACES[name]()
    grid = grow(method, surface)
    report = wg.evaluate(grid, surface)
    assert report.coverage >= 0.99
    assert report.max_surface_distance <= 0.005
    assert inside(grid.nodes, surface, R).all()
    assert grid.rod_lengths.min() >= 0.3 * R - 1e-9
    assert len(np.unique(np.sort(grid.rods, axis=1), axis=0)) == len(grid.rods)
    # every side of every face, boundary panels included, is a rod
    rods = {tuple(r) for r in np.sort(grid.rods, axis=1).tolist()}
    assert {tuple(e) for e in grid.face_edges().tolist()} <= rods
    areas = face_areas(grid)
    # positive area, oriented with the surface normal (+z), no overlaps: the faces' area adds up
    # to the surface's (the trimmed edge follows the boundary polygon)
    assert areas[:, 2].min() > 0.0
    assert abs(np.linalg.norm(areas, axis=1).sum() - surface.area) <= 0.01 * surface.area
    # every boundary node sits on the boundary and has two boundary rods
    on = np.unique(grid.rods[grid.boundary_rods])
    assert np.all(surface.distance_to_boundary(grid.nodes[on]) < 1e-4)
    assert np.all(np.bincount(grid.rods[grid.boundary_rods].ravel(), minlength=len(grid.nodes))[on] == 2)
    assert len(surface.boundary_loops) == (2 if name == "square_with_hole" else 1)


def test_trim_off_keeps_the_untrimmed_grid():
    surface = builders.plane(size=(14.0, 14.0))
    grid = wg.pbpm(surface, R, trim=False)
    assert not grid.boundary_rods.any() and len(grid.boundary_faces) == 0
    assert wg.evaluate(grid, surface).coverage < 0.99  # it stops short of the edge


def test_roof_keeps_its_quality_when_trimmed():
    """Issue bar: interior alpha' <= 0.012 and at least 80% of all rods within 5 cm of R."""
    roof = builders.roof()
    grid = wg.pbpm(roof, 2.0)
    report = wg.evaluate(grid, roof)
    assert report.interior.alpha_prime <= 0.012
    assert report.full.tolerance_shares[0.05] >= 0.80
    assert report.coverage >= 0.99
    assert report.boundary_rods > 0
