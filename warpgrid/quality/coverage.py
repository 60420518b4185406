"""How much of a surface a grid covers: :func:`coverage`, the share of the surface's area under the
grid's faces and boundary faces, from area-uniform samples and closest points on the grid in Warp
(``warpgrid.kernels.coverage``)."""

from __future__ import annotations

import numpy as np
import warp as wp

from .. import checks
from ..geometry.polygons import triangulate_polygons
from ..kernels import coverage as _coverage_kernels

__all__ = ["area_samples", "coverage", "grid_offsets", "grid_triangles", "near_nodes"]

# Multiples of R in the coverage test (see :func:`coverage`, Notes).
# Faces farther than this from the surface lie beyond its boundary (an untrimmed grid) and say
# nothing about how far the grid's faces sag below a curved surface.
NEAR_SURFACE = 0.5
# The floor of the normal tolerance: over a flat surface the sagitta is 0, yet the nodes' own small
# offsets from it (float32 pull-back, relaxation) must still let a sample under a face count.
MIN_NORMAL_TOLERANCE = 0.02
# The in-plane offset a covered sample may have: only a sample beyond the grid's edge has one, and
# the float32 closest-point query's rounding stays far below a thousandth of R.
PLANE_TOLERANCE = 1e-3


def grid_triangles(grid) -> np.ndarray:
    """(T, 3) int triangles of a grid: its faces (quads split along the 0-2 diagonal), its
    boundary faces (polygons, each split in its own plane: ``triangulate_polygons``) and its seam
    faces."""
    parts = []
    faces = getattr(grid, "faces", None)
    if faces is not None:
        faces = np.asarray(faces, dtype=np.int64)
        if faces.size:
            faces = faces.reshape(len(faces), -1)
            parts += [faces[:, [0, k, k + 1]] for k in range(1, faces.shape[1] - 1)]
    extra = getattr(grid, "boundary_faces", None)
    if extra is not None and len(extra):
        parts.append(triangulate_polygons(grid.nodes, extra))
    seams = getattr(grid, "seam_faces", None)
    if seams is not None and np.asarray(seams).size:
        parts.append(np.asarray(seams, dtype=np.int64).reshape(-1, 3))
    return np.concatenate(parts) if parts else np.zeros((0, 3), dtype=np.int64)


def grid_offsets(points, nodes, triangles, max_dist: float, device=None):
    """Closest-point offsets of points from a triangle mesh, in Warp.

    Parameters
    ----------
    points : (P, 3) float
        Query points [m].
    nodes : (N, 3) float
        Mesh vertices [m] (the grid's nodes).
    triangles : (T, 3) int
        Mesh triangles (:func:`grid_triangles`).
    max_dist : float
        Search radius [m].
    device : str or wp.Device, optional
        Warp device of the query.

    Returns
    -------
    normal, plane : (P,) float64
        |offset along the closest triangle's normal| and |offset in its plane| [m]; ``max_dist``
        for a miss (nothing within ``max_dist``).
    face : (P,) int64
        The closest triangle, or -1 for a miss.
    """
    device = wp.get_device(device)
    nodes = np.asarray(nodes, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    origin = 0.5 * (nodes.min(axis=0) + nodes.max(axis=0))  # float32 keeps precision near the grid
    mesh_points = wp.array((nodes - origin).astype(np.float32), dtype=wp.vec3, device=device)
    indices = wp.array(np.asarray(triangles, dtype=np.int32).ravel(), dtype=wp.int32, device=device)
    mesh = wp.Mesh(points=mesh_points, indices=indices)
    query = wp.array((points - origin).astype(np.float32), dtype=wp.vec3, device=device)
    normal = wp.empty(len(points), dtype=float, device=device)
    plane = wp.empty(len(points), dtype=float, device=device)
    face = wp.empty(len(points), dtype=wp.int32, device=device)
    wp.launch(_coverage_kernels.grid_offset_kernel, dim=len(points),
              inputs=[mesh.id, query, float(max_dist)], outputs=[normal, plane, face], device=device)
    return (normal.numpy().astype(np.float64), plane.numpy().astype(np.float64),
            face.numpy().astype(np.int64))


def near_nodes(points, nodes, radius: float, device=None) -> np.ndarray:
    """(P,) bool: whether some node lies within ``radius`` of each point (float32 in a frame
    centred on the nodes, a ``wp.HashGrid`` of cell ``radius``), in Warp. A point with a grid
    node that near is at most that far from the grid's faces, without building their mesh.

    Parameters
    ----------
    points : (P, 3) float
        Query points [m].
    nodes : (N, 3) float
        The nodes [m].
    radius : float
        Search radius [m], > 0.
    device : str or wp.Device, optional
        Warp device of the query.
    """
    device = wp.get_device(device)
    nodes = np.asarray(nodes, dtype=np.float64).reshape(-1, 3)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(nodes) or not len(points):
        return np.zeros(len(points), dtype=bool)
    origin = 0.5 * (nodes.min(axis=0) + nodes.max(axis=0))
    grid_nodes = wp.array((nodes - origin).astype(np.float32), dtype=wp.vec3, device=device)
    dims = np.clip(np.ceil((nodes.max(axis=0) - nodes.min(axis=0)) / radius).astype(int) + 1, 1, 128)
    grid = wp.HashGrid(int(dims[0]), int(dims[1]), int(dims[2]), device=device)
    grid.build(grid_nodes, float(radius))
    query = wp.array((points - origin).astype(np.float32), dtype=wp.vec3, device=device)
    near = wp.empty(len(points), dtype=wp.int32, device=device)
    wp.launch(_coverage_kernels.near_node_kernel, dim=len(points), inputs=[grid.id, grid_nodes, query, float(radius)],
              outputs=[near], device=device)
    return near.numpy().astype(bool)


def area_samples(surface, count: int, *, seed: int = 0) -> np.ndarray:
    """(count, 3) points [m] drawn uniformly by area on a surface mesh (``vertices`` (V, 3),
    ``faces`` (F, 3)), reproducibly (``numpy.random.default_rng(seed)``)."""
    v = np.asarray(surface.vertices, dtype=np.float64)
    f = np.asarray(surface.faces, dtype=np.int64)
    corners = v[f]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    rng = np.random.default_rng(seed)
    cdf = np.cumsum(area)
    draw = rng.random(count) * cdf[-1]
    order = np.argsort(draw)  # searched in order: the same faces in half the time
    pick = np.empty(count, dtype=np.int64)
    pick[order] = np.minimum(np.searchsorted(cdf, draw[order], side="right"), len(f) - 1)
    r1, r2 = np.sqrt(rng.random(count)), rng.random(count)
    c = corners[pick]
    return (1.0 - r1)[:, None] * c[:, 0] + (r1 * (1.0 - r2))[:, None] * c[:, 1] + (r1 * r2)[:, None] * c[:, 2]


def coverage(grid, surface, *, samples: int = 20000, seed: int = 0, device=None) -> float:
    """Share of a surface's area that a grid's faces cover.

    Parameters
    ----------
    grid : Grid-like
        ``nodes`` (N, 3), ``faces`` (F, 3) or (F, 4), ``R``; optionally ``boundary_faces`` (polygons
        of node indices: the panels :func:`warpgrid.boundary.trim` leaves along the boundary).
    surface : Surface-like
        ``vertices`` (V, 3), ``faces`` (F, 3) and ``closest_point``; e.g. a :class:`warpgrid.Surface`
        (of an extended surface, its ``core``: the true surface).
    samples : int, keyword-only
        Points sampled uniformly by area on the surface.
    seed : int, keyword-only
        Seed of the sampling (``numpy.random.default_rng``); the figure is reproducible.
    device : str or wp.Device, keyword-only, optional
        Warp device of the closest-point queries.

    Returns
    -------
    float
        Covered samples / samples, in [0, 1]. Standard error about sqrt(c (1 - c) / samples).

    Notes
    -----
    A sample is covered when its closest point on the grid's triangles (quads split in two) lies
    over a triangle: the offset along that triangle's normal is within the grid's own deviation
    from the surface, ``max(0.02 R, 2 * the largest distance of a face centroid from the
    surface)`` over the faces less than R / 2 off it (a flat face of side R over a surface of
    radius rho sits about R^2 / (8 rho) off it), and the offset in the triangle's plane, which
    only a sample beyond the grid's edge has, is under ``1e-3 R`` plus half the normal offset
    (the slack lets samples over a fold between two faces count). The closest points come from
    a Warp kernel (``wp.Mesh`` of the grid faces, ``mesh_query_point_no_sign``).
    """
    samples = checks.integer(samples, "samples", "coverage", minimum=1)
    nodes = checks.point_array(grid.nodes, "coverage")
    R = float(grid.R)
    tris = grid_triangles(grid)
    if len(tris) == 0 or len(nodes) == 0:
        return 0.0
    checks.index_range(tris, "faces", "coverage", count=len(nodes))
    surface = getattr(surface, "core", surface)  # an extended surface: the true one's area
    points = area_samples(surface, samples, seed=seed)

    # the grid's own deviation from the surface: its face centroids' distances, of the faces over
    # the surface (an untrimmed grid's faces beyond the boundary are far off it and say nothing)
    off_surface = np.asarray(surface.closest_point(nodes[tris].mean(axis=1))[1], dtype=np.float64)
    off_surface = off_surface[off_surface < NEAR_SURFACE * R]
    sagitta = float(off_surface.max()) if len(off_surface) else 0.0
    tol_normal = max(MIN_NORMAL_TOLERANCE * R, 2.0 * sagitta)
    tol_plane = PLANE_TOLERANCE * R
    normal, plane, face = grid_offsets(points, nodes, tris, 2.0 * tol_normal + tol_plane, device)
    covered = (face >= 0) & (normal <= tol_normal) & (plane <= tol_plane + 0.5 * normal)
    return float(np.count_nonzero(covered)) / samples
