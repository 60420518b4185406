"""What makes a grid valid, measured: faces turned against the surface, face sides that are not
rods, rods that cross each other. Used by the seam and patch tests (a seam must not break any)."""

import numpy as np

from warpgrid.growth.fronts import surface_normals
from warpgrid.quality.coverage import grid_triangles


def turned_faces(grid, surface) -> int:
    """How many faces (lattice, boundary, seam) turn against the surface normal."""
    tris = grid_triangles(grid)
    p = grid.nodes[tris]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return int(np.sum(np.einsum("ij,ij->i", normal, surface_normals(surface, p.mean(axis=1))) <= 0.0))


def sides_not_rods(grid, faces) -> int:
    """How many sides of ``faces`` (F, k) are no rod of the grid."""
    faces = np.asarray(faces, dtype=np.int64)
    if not faces.size:
        return 0
    sides = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    rods = {tuple(r) for r in np.sort(grid.rods, axis=1).tolist()}
    return sum(tuple(s) not in rods for s in np.unique(sides, axis=0).tolist())


def crossing_rods(grid, surface) -> int:
    """How many pairs of rods without a common node cross, seen along the surface normal at the
    first one's middle (rods of a valid grid meet only at nodes)."""
    a, b = grid.nodes[grid.rods[:, 0]], grid.nodes[grid.rods[:, 1]]
    middle = 0.5 * (a + b)
    normal = surface_normals(surface, middle)
    reach = 2.0 * float(np.linalg.norm(b - a, axis=1).max())
    count = 0
    for i in range(len(grid.rods)):
        near = np.flatnonzero(np.linalg.norm(middle - middle[i], axis=1) < 0.5 * reach)
        near = near[(near > i) & ~np.isin(grid.rods[near], grid.rods[i]).any(axis=1)]
        if not len(near):
            continue
        n = normal[i]
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)

        frame = np.stack([e1, e2], axis=1)
        p1, p2, q1, q2 = ((x - middle[i]) @ frame for x in (a[i], b[i], a[near], b[near]))
        d1, d2 = _side(q1, q2, p1), _side(q1, q2, p2)
        d3, d4 = _side(p1, p2, q1), _side(p1, p2, q2)
        count += int(np.count_nonzero((d1 * d2 < 0) & (d3 * d4 < 0)))
    return count


def _side(o, a, b):
    o, a, b = np.broadcast_arrays(o, a, b)
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])
