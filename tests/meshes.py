"""Small test meshes and mesh measures shared by the surface tests."""

import numpy as np
from lattices import axial_topology


def grid_patch(n, size, hole=None, z=None):
    """n x n cells on [0, size]^2 (optionally without the cells in index range `hole`), height z(x, y)."""
    x = np.linspace(0, size, n + 1)
    xy = np.stack(np.meshgrid(x, x, indexing="ij"), -1).reshape(-1, 2)
    v = np.c_[xy, np.zeros(len(xy)) if z is None else z(xy[:, 0], xy[:, 1])]
    faces = []
    for i in range(n):
        for j in range(n):
            if hole and hole[0] <= i < hole[1] and hole[0] <= j < hole[1]:
                continue
            a, b, c, d = (
                i * (n + 1) + j,
                (i + 1) * (n + 1) + j,
                (i + 1) * (n + 1) + j + 1,
                i * (n + 1) + j + 1,
            )
            faces += [(a, b, c), (a, c, d)]
    return v, np.array(faces)


def hex_patch(radius, side=1.0):
    """Triangulated hexagon of `radius` rings, side `side` [m], in the plane z = 0: (nodes (N, 3), rods (E, 2),
    triangles (F, 3)), counter-clockwise. 1, 7, 19, ... nodes for radius 0, 1, 2; the centre first and then ring
    by ring, so a smaller patch's nodes keep their indices in a larger one."""
    coords = [(q, r) for q in range(-radius, radius + 1) for r in range(-radius, radius + 1) if abs(q + r) <= radius]
    coords.sort(key=lambda c: (max(abs(c[0]), abs(c[1]), abs(c[0] + c[1])), c))
    index = {c: i for i, c in enumerate(coords)}
    q, r = np.array(coords, dtype=float).reshape(-1, 2).T
    nodes = np.stack([side * (q + 0.5 * r), side * np.sqrt(3.0) / 2.0 * r, np.zeros_like(q)], axis=1)
    rods, tris = axial_topology(index)
    return nodes, np.array(rods, dtype=np.int64).reshape(-1, 2), np.array(tris, dtype=np.int64).reshape(-1, 3)


def euler(surface):
    """Euler characteristic V - E + F of a surface's mesh."""
    f = surface.faces.astype(np.int64)
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    return len(surface.vertices) - len(edges) + len(f)


def perimeter(loop):
    """Length of the closed polyline `loop` (K, 3)."""
    return float(np.linalg.norm(np.roll(loop, -1, axis=0) - loop, axis=1).sum())


def plane_mesh(device, size=20.0):
    """The square z = 0 of side 2 size as a wp.Mesh (two triangles)."""
    import warp as wp

    v = np.array([[-size, -size, 0], [size, -size, 0], [size, size, 0], [-size, size, 0]], dtype=np.float32)
    f = np.array([0, 1, 2, 0, 2, 3], dtype=np.int32)
    return wp.Mesh(points=wp.array(v, dtype=wp.vec3, device=device), indices=wp.array(f, dtype=wp.int32, device=device))
