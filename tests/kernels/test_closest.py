"""Closest-point kernels against plain numpy: nodes held on the mesh's edge."""

import numpy as np
import warp as wp
from warpgrid.kernels.closest import on_edge_kernel

from warpgrid.surface.mesh import boundary_sides


def square(device, n=4, size=4.0):
    """An n x n grid of squares split into triangles on z = 0, counter-clockwise seen from +z."""
    g = np.linspace(0.0, size, n + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1).astype(np.float32)
    ids = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    mesh = wp.Mesh(points=wp.array(v, dtype=wp.vec3, device=device),
                   indices=wp.array(f.ravel().astype(np.int32), dtype=wp.int32, device=device))
    return mesh, f


def test_on_edge_flags_the_nodes_whose_closest_point_is_on_the_boundary(device):
    mesh, f = square(device)
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(0.2, 3.8, (20, 3)), [[0.0, 2.0, 0], [4.0, 1.3, 0], [2.0, 4.0, 0], [4.0, 4.0, 0],
                                                         [5.0, 2.0, 0.1], [1.0, -0.5, 0.0]]]).astype(np.float32)
    x[:20, 2] = 0.0
    sides = wp.array(boundary_sides(f), dtype=wp.int32, device=device)
    ids = np.arange(len(x), dtype=np.int32)[::-1].copy()
    out = wp.zeros(len(x), dtype=wp.int32, device=device)
    wp.launch(on_edge_kernel, dim=len(x), device=device,
              inputs=[mesh.id, sides, wp.array(x, dtype=wp.vec3, device=device),
                      wp.array(ids, dtype=wp.int32, device=device), 0.5, 10.0], outputs=[out])
    # the closest point of (p_x, p_y) on the square [0, 4]^2 is on its edge when p is on or outside it
    clamped = np.clip(x[ids, :2], 0.0, 4.0)
    expected = np.any((clamped == 0.0) | (clamped == 4.0), axis=1)
    np.testing.assert_array_equal(out.numpy() > 0, expected)
    assert expected.sum() == 6
