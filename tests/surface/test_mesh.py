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


def _mixed_mesh():
    """A closed sphere and an open wavy sheet, about a third of the windings scrambled, one mesh."""
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    v, f = grid_patch(7, 3.0, z=lambda x, y: 0.3 * np.sin(x) * y)
    rng = np.random.default_rng(6)
    v = np.concatenate([sphere.vertices, v + [5.0, 0.0, 0.0] + rng.normal(size=v.shape) * 1e-3])
    f = np.concatenate([sphere.faces, f + len(sphere.vertices)])
    flip = rng.random(len(f)) < 0.3
    f[flip] = f[flip][:, ::-1]
    return v, f.astype(np.int64)


def test_normals_and_areas_equal_their_formulas_corner_by_corner():
    """Bit for bit what the corner-by-corner formulas give (each corner's edges formed afresh)."""
    from warpgrid.surface.mesh import face_areas, face_normals, vertex_normals

    v, f = _mixed_mesh()
    tri = v[f]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    np.testing.assert_array_equal(face_areas(v, f), 0.5 * np.linalg.norm(cross, axis=1))
    np.testing.assert_array_equal(face_normals(v, f), cross / np.linalg.norm(cross, axis=1, keepdims=True))
    fn = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    acc = np.zeros((len(v) + 1, 3))  # one vertex no face uses
    for k in range(3):
        e1, e2 = tri[:, (k + 1) % 3] - tri[:, k], tri[:, (k + 2) % 3] - tri[:, k]
        angle = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), np.einsum("ij,ij->i", e1, e2))
        for c in range(3):
            acc[:, c] += np.bincount(f[:, k], angle * fn[:, c], len(v) + 1)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    want = np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 0)
    np.testing.assert_array_equal(vertex_normals(np.concatenate([v, [[9.0, 9.0, 9.0]]]), f), want)


def test_orient_winds_the_closed_part_outwards_and_the_open_part_up():
    from warpgrid.surface.mesh import boundary_loops, orient

    v, f = _mixed_mesh()
    oriented, comp = orient(v, f, components=True)
    assert comp.max() == 1 and np.all(comp[:320] == 0) and np.all(comp[320:] == 1)
    np.testing.assert_array_equal(np.sort(oriented, axis=1), np.sort(f, axis=1))  # the same faces
    sphere = trimesh.Trimesh(v, oriented[:320], process=False)
    assert sphere.is_winding_consistent and sphere.volume > 0
    tri = v[oriented[320:]]
    assert np.all(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2] > 0)  # the sheet faces +z
    # the sheet's boundary: the face sides no other face shares, chained
    loops = boundary_loops(oriented, len(v))
    sides = np.sort(np.stack([oriented.ravel(), np.roll(oriented, -1, axis=1).ravel()], axis=1), axis=1)
    _, inverse, count = np.unique(sides, axis=0, return_inverse=True, return_counts=True)
    once = {tuple(e) for e in sides[count[inverse.ravel()] == 1].tolist()}
    assert len(loops) == 1 and len(loops[0]) == len(once) == 28
    assert {tuple(sorted(e)) for e in zip(loops[0], np.roll(loops[0], -1), strict=True)} == once
