"""The winding vote of the edge table reads only the faces near the boundary: the same vote as
all faces' Newell vectors and centroids, masked afterwards (the way it was first written)."""

import numpy as np
import pytest
from boundary_cases import R, surface_named
from lattices import tri_lattice

from warpgrid.boundary.classify import CORNER_ANGLE, CORNER_WINDOW, Tolerances, boundary_loops, classify_nodes
from warpgrid.boundary.cut import WINDING_BAND, _wound_clockwise
from warpgrid.geometry.polygons import newell_vectors


def _vote_of_all_faces(X, faces, distance, loops, R):
    pf = X[faces]
    fn, centroid = newell_vectors(pf), pf.mean(axis=1)
    close = distance[faces].min(axis=1) < WINDING_BAND * R
    if not close.any():
        return False
    _, sg, _, _ = loops.nearest(centroid[close])
    return float(np.einsum("ij,ij->", fn[close], loops.n[sg])) < 0.0


@pytest.mark.parametrize("name", ["square", "holed"])
def test_the_vote_of_the_faces_near_the_boundary_is_all_faces_vote(name):
    surface = surface_named(name)
    grid = tri_lattice(9.0, 17.0, (0.13, 0.29))
    loops = boundary_loops(surface, CORNER_ANGLE, CORNER_WINDOW * R)
    sides = classify_nodes(grid.nodes, surface, loops, R, Tolerances.of(surface, R))
    for faces in (grid.faces, grid.faces[:, ::-1]):
        got = _wound_clockwise(grid.nodes, faces, sides.distance, loops, R)
        assert got == _vote_of_all_faces(grid.nodes, faces, sides.distance, loops, R)
    far = np.full(len(grid.nodes), np.inf)  # no face near the boundary: no vote
    assert _wound_clockwise(grid.nodes, grid.faces, far, loops, R) is False
