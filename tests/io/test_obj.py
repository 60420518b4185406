"""OBJ: trimesh reads the nodes and faces back; the rods are the `l` lines."""

import numpy as np
import trimesh

import warpgrid


def trimesh_split(face):
    """The triangles trimesh makes of an OBJ polygon: ABCD -> ABC, CDA; larger ones a fan from A."""
    face = list(face)
    if len(face) == 4:
        return [face[:3], [face[2], face[3], face[0]]]
    return [[face[0], face[k], face[k + 1]] for k in range(1, len(face) - 1)]


def test_trimesh_reads_nodes_and_faces(tmp_path, grid):
    path = warpgrid.export(grid, tmp_path / "grid.obj")
    mesh = trimesh.load(path, process=False, maintain_order=True)
    np.testing.assert_allclose(mesh.vertices, grid.nodes, rtol=1e-8, atol=1e-8)  # 9 significant digits
    # the quads, then the boundary panels (polygons of 3 to 5 nodes here), each as one OBJ face
    assert {len(face) for face in grid.boundary_faces} == {3, 4, 5}
    want = np.array([t for face in [*grid.faces, *grid.boundary_faces] for t in trimesh_split(face)])
    got = np.asarray(mesh.faces)
    assert len(got) == len(want)
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, want.tolist()))


def test_rods_are_lines(tmp_path, tri_grid):
    text = warpgrid.export(tri_grid, tmp_path / "grid.obj").read_text().splitlines()
    lines = np.array([[int(i) - 1 for i in line.split()[1:]] for line in text if line.startswith("l ")])
    np.testing.assert_array_equal(lines, tri_grid.rods)
    mesh = trimesh.load(tmp_path / "grid.obj", process=False, maintain_order=True)
    want = [t for face in [*tri_grid.faces, *tri_grid.boundary_faces] for t in trimesh_split(face)]
    assert sorted(map(tuple, mesh.faces.tolist())) == sorted(map(tuple, want))
