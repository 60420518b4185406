"""What spacing finds once for a whole grid, so that placing its boundary costs what the boundary
holds: the rods and faces at boundary nodes, and undoing folds among those faces only."""

import numpy as np
from boundary_cases import surface_named

import warpgrid as wg
from warpgrid.boundary.spacing import BoundarySpacing, face_groups, undo_folds


def test_folds_of_moved_boundary_nodes_are_undone_as_over_every_face():
    """Boundary nodes shaken by half a rod (faces fold): undoing among the faces of boundary
    nodes gives the positions and count that undoing among every face of the grid does."""
    surface = surface_named("square")
    grid = wg.pbpm(surface, 1.0, center=[-3.3, 0.2, 0.0], rod_tolerance=None, objective="squared")
    spacing = BoundarySpacing(grid, surface)
    assert spacing.touching.tolist() == np.isin(grid.rods, spacing.ids).any(axis=1).tolist()
    assert sum(map(len, spacing.moving_faces)) < sum(map(len, face_groups(grid)))
    rng = np.random.default_rng(1)
    moved = grid.nodes.copy()
    moved[spacing.ids, :2] += rng.uniform(-0.5, 0.5, (len(spacing.ids), 2))
    near, near_undone = undo_folds(moved, grid.nodes, spacing.moving_faces, spacing.surface)
    every, every_undone = undo_folds(moved, grid.nodes, face_groups(grid), spacing.surface)
    np.testing.assert_array_equal(near, every)
    assert near_undone == every_undone > 0
