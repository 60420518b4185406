"""OBJ: trimesh reads the nodes and faces back; the rods are the `l` lines."""

import numpy as np
import trimesh

import warpgrid


def test_trimesh_reads_nodes_and_faces(tmp_path, grid):
    path = warpgrid.export(grid, tmp_path / "grid.obj")
    mesh = trimesh.load(path, process=False, maintain_order=True)
    np.testing.assert_allclose(mesh.vertices, grid.nodes, rtol=1e-8, atol=1e-8)  # 9 significant digits
    a, b, c, d = grid.faces.T
    # trimesh splits each quad ABCD into ABC and CDA, after all quads come the boundary triangles
    want = np.concatenate([np.stack([a, b, c], 1), np.stack([c, d, a], 1), grid.boundary_faces])
    got = np.asarray(mesh.faces)
    assert len(got) == len(want)
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, want.tolist()))


def test_rods_are_lines(tmp_path, tri_grid):
    text = warpgrid.export(tri_grid, tmp_path / "grid.obj").read_text().splitlines()
    lines = np.array([[int(i) - 1 for i in line.split()[1:]] for line in text if line.startswith("l ")])
    np.testing.assert_array_equal(lines, tri_grid.rods)
    mesh = trimesh.load(tmp_path / "grid.obj", process=False, maintain_order=True)
    np.testing.assert_array_equal(mesh.faces, np.concatenate([tri_grid.faces, tri_grid.boundary_faces]))
