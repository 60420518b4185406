"""Mesh cleaning, winding and boundary loops of a Surface (warpgrid.surface.mesh)."""


import numpy as np
import pytest
import trimesh
from meshes import euler, grid_patch, perimeter

from warpgrid.surface import Surface


def test_cleaning_merges_and_drops():
    # unit square as two triangles; vertex 4 duplicates 2, vertex 5 duplicates 0 to 1e-13,
    # 6 lies on edge 0-1 (zero-area face), 7 is unused; plus a repeated and a duplicate face
    v = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1, 0], [1e-13, 0, 0], [0.5, 0, 0], [5, 5, 5]], float
    )
    f = np.array([[0, 1, 4], [5, 2, 3], [0, 6, 1], [0, 0, 3], [1, 2, 0]])
    s = Surface(v, f)
    assert len(s.vertices) == 4 and len(s.faces) == 2
    assert s.area == pytest.approx(1.0)
    assert len(s.boundary_loops) == 1 and perimeter(s.boundary_loops[0]) == pytest.approx(4.0)
    assert np.allclose(s.vertex_normals, [0, 0, 1])
    assert s.faces.dtype == np.int32 and s.vertices_local.dtype == np.float32
    assert "vertices=4" in repr(s) and "boundary_loops=1" in repr(s)


def test_empty_mesh_raises():
    with pytest.raises(ValueError, match="no vertices"):
        Surface(np.zeros((0, 3)), np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="no faces"):
        Surface.from_trimesh(trimesh.Trimesh(np.eye(3), np.zeros((0, 3), int), process=False))
    with pytest.raises(ValueError, match="no faces left"):
        Surface(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), [[0, 1, 2]])
    with pytest.raises(ValueError, match="face indices"):
        Surface(np.eye(3), [[0, 1, 3]])


def test_winding_made_consistent():
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    faces = sphere.faces.copy()
    faces[::3] = faces[::3, ::-1]  # scramble a third of the windings
    s = Surface(sphere.vertices, faces)
    assert np.all(np.sum(s.vertex_normals * s.vertices, axis=1) > 0)  # outwards
    assert s.mesh.is_winding_consistent and s.mesh.volume > 0
    v, f = grid_patch(4, 1.0)
    f[1::2] = f[1::2, ::-1]
    f = f[:, ::-1]  # mostly -z
    assert np.allclose(Surface(v, f).vertex_normals, [0, 0, 1])


def test_boundary_loops_square_and_hole():
    v, f = grid_patch(6, 3.0)
    s = Surface(v, f)
    assert len(s.boundary_loops) == 1 and perimeter(s.boundary_loops[0]) == pytest.approx(12.0)
    v, f = grid_patch(6, 3.0, hole=(2, 4))
    s = Surface(v, f)
    assert sorted(perimeter(lp) for lp in s.boundary_loops) == pytest.approx([4.0, 12.0])
    assert euler(s) == 0


def test_boundary_sides_mark_the_face_sides_of_one_face():
    from warpgrid.surface.mesh import boundary_sides

    # two triangles sharing the diagonal 0-2 of a square: every other side is on the boundary,
    # and every vertex
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(boundary_sides(faces), [0b111011, 0b111110])
    # a fan round an inner vertex 0: its sides to 0 are inner, 0 itself is not on the boundary
    fan = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1]])
    np.testing.assert_array_equal(boundary_sides(fan), [0b110010] * 3)
    assert boundary_sides(np.zeros((0, 3), int)).shape == (0,)
