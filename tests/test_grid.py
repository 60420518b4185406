"""Grid: the model every run returns; polygonal boundary faces, stable node ids, face sides."""

import numpy as np
import pytest

from warpgrid.errors import GridError
from warpgrid.grid import Grid

# two unit squares side by side (0-1-2-3, 1-8-4-2) and above them a hexagonal boundary panel
# 3-2-4-7-6-5 (a cell clipped by a boundary through 4, 7, 6, 5), every side a rod
NODES = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 1, 0], [0, 2, 0], [1, 2, 0], [1.8, 1.6, 0], [2, 0, 0]]
SQUARES = [[0, 1, 2, 3], [1, 8, 4, 2]]
PANEL = [3, 2, 4, 7, 6, 5]
RODS = [[0, 1], [1, 2], [2, 3], [3, 0], [1, 8], [8, 4], [4, 2], [4, 7], [7, 6], [6, 5], [5, 3]]


def test_face_edges_are_the_sides_of_faces_and_panels():
    grid = Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, boundary_faces=[PANEL])
    assert grid.boundary_faces[0].dtype == np.int64 and grid.boundary_faces[0].tolist() == PANEL
    # every side once, (low, high), sorted; the shared side 2-3 and 2-4 counted once
    assert grid.face_edges().tolist() == sorted(sorted(r) for r in RODS)
    # a panel whose side 2-6 is no rod shows it
    cut = Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, boundary_faces=[[2, 4, 7, 6], [2, 6, 5, 3]])
    assert [2, 6] in cut.face_edges().tolist()
    assert {tuple(e) for e in cut.face_edges().tolist()} - {tuple(sorted(r)) for r in RODS} == {(2, 6)}


def test_node_ids_default_and_must_be_unique():
    grid = Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0)
    np.testing.assert_array_equal(grid.node_ids, np.arange(len(NODES)))
    ids = np.arange(len(NODES)) * 7 + 100
    np.testing.assert_array_equal(Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, node_ids=ids).node_ids, ids)
    with pytest.raises(GridError, match="node_ids must be unique"):
        Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, node_ids=np.zeros(len(NODES), int))
    with pytest.raises(GridError, match=r"node_ids must have shape \(9,\)"):
        Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, node_ids=[1, 2])


@pytest.mark.parametrize("faces, match", [
    ([[0, 1]], r"boundary_faces\[0\] must be 3 or more integer node indices"),
    ([[0, 1, 2], [0.0, 1.0, 2.0]], r"boundary_faces\[1\] must be 3 or more integer"),
    ([[0, 1, 99]], "boundary_faces index nodes outside 0..8"),
    ([[0, 1, 2], [3, 4, 99], [7, 8, 120]], r"outside 0\.\.8 \(found 3\.\.99\)"),  # the first polygon out of range
    ([[0, 1, 99], [0, 1]], "boundary_faces index nodes outside 0..8"),  # in order, whatever the kind of error
])
def test_bad_boundary_faces_are_refused(faces, match):
    with pytest.raises(GridError, match=match):
        Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, boundary_faces=faces)


def test_repr_counts_boundary_faces():
    grid = Grid(nodes=NODES, rods=RODS, faces=SQUARES, R=1.0, boundary_faces=[PANEL], method="cbpm")
    assert repr(grid) == "Grid(cbpm: 9 nodes, 11 rods, 2 quads + 1 boundary faces, R=1 m)"
