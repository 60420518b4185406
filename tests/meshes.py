"""Small test meshes and mesh measures shared by the surface tests."""

import numpy as np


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


def euler(surface):
    """Euler characteristic V - E + F of a surface's mesh."""
    f = surface.faces.astype(np.int64)
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    return len(surface.vertices) - len(edges) + len(f)


def perimeter(loop):
    """Length of the closed polyline `loop` (K, 3)."""
    return float(np.linalg.norm(np.roll(loop, -1, axis=0) - loop, axis=1).sum())
