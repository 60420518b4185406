"""Triangle-mesh routines of a surface: cleaning, winding, normals, edges, boundary loops.

Arrays in, arrays out: vertices (V, 3) float64 [m], faces (F, 3) int. These are the mesh facts
:class:`~warpgrid.surface.Surface` is built from and the extension checks itself with.

trimesh has routines of the same names (``weighted_vertex_normals``, ``points_to_barycentric``,
``area_faces``, ``edges_unique``) but they round differently in the last bits or order their
output differently, which would move the grids; these keep the arithmetic the grids were
grown with.
"""

from __future__ import annotations

import numpy as np

from ..arrays import distinct
from ..errors import GridError
from ..geometry.merging import merge_close
from ..geometry.vectors import tangent_frame, unit

__all__ = [
    "AREA_REL",
    "MERGE_REL",
    "barycentric",
    "boundary_loops",
    "clean",
    "clean_oriented",
    "dihedrals",
    "edge_table",
    "face_areas",
    "face_normals",
    "frozen",
    "orient",
    "row_keys",
    "runs",
    "unique_edges",
    "vertex_curvature",
    "vertex_normals",
]

MERGE_REL = 1e-9
"""Vertices closer than this fraction of the bounding-box diagonal are merged."""
AREA_REL = 1e-12
"""Faces with an area below this fraction of the squared diagonal are degenerate."""


def frozen(a: np.ndarray) -> np.ndarray:
    """``a`` as a contiguous read-only array (a copy only where it was not contiguous)."""
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def clean(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Merge close vertices, drop degenerate/duplicate faces and unused vertices."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.size == 0:
        raise GridError("Surface: mesh has no vertices")
    if f.size == 0:
        raise GridError("Surface: mesh has no faces")
    if v.ndim != 2 or v.shape[1] != 3:
        raise GridError(f"Surface: vertices must have shape (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise GridError(f"Surface: faces must be integer with shape (F, 3), got {f.dtype} {f.shape}")
    f = f.astype(np.int64)
    if f.min() < 0 or f.max() >= len(v):
        raise GridError(f"Surface: face indices must lie in [0, {len(v)})")
    used = distinct(f)
    if not np.all(np.isfinite(v[used])):
        raise GridError("Surface: vertices must be finite")
    v, f = v[used], np.searchsorted(used, f)
    lo, hi = v.min(axis=0), v.max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    if diagonal > 0:
        rep = merge_close(v - 0.5 * (lo + hi), MERGE_REL * diagonal)
        f = rep[f]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    f = f[face_areas(v, f) > AREA_REL * diagonal**2]
    _, first = np.unique(row_keys(f, len(v)), return_index=True)
    f = f[np.sort(first)]
    if len(f) == 0:
        raise GridError("Surface: mesh has no faces left after cleaning (all degenerate)")
    used = distinct(f)
    return v[used], np.searchsorted(used, f)


def clean_oriented(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """:func:`clean`, then :func:`orient`: what :class:`~warpgrid.surface.Surface` does to its arrays."""
    vertices, faces = clean(vertices, faces)
    return vertices, orient(vertices, faces)


def face_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(F,) triangle areas [m^2]."""
    return 0.5 * np.linalg.norm(_face_cross(v, f), axis=1)


def _face_cross(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(F, 3) ``(x1 - x0) x (x2 - x0)`` of each face (twice its vector area), from one gather per
    corner (contiguous rows, cheaper than slicing ``v[f]``)."""
    x0 = v[f[:, 0]]
    return np.cross(v[f[:, 1]] - x0, v[f[:, 2]] - x0)


def row_keys(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """One integer per face (F,) naming its vertex set: equal exactly for faces with the same three
    vertices in any order, ordered like the sorted rows (what ``np.unique(np.sort(faces, axis=1),
    axis=0)`` compares, at a fraction of the cost)."""
    rows = np.sort(np.asarray(faces, dtype=np.int64), axis=1)
    if n_vertices**3 < 2**62:
        return (rows[:, 0] * n_vertices + rows[:, 1]) * n_vertices + rows[:, 2]
    return np.unique(rows, axis=0, return_inverse=True)[1].ravel()  # too many vertices for one int64


def unique_edges(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges (E, 2) and the edge index of each face side (F, 3)."""
    a, b = f, np.roll(f, -1, axis=1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * (int(f.max()) + 1) + hi
    _, first, inv = np.unique(key.ravel(), return_index=True, return_inverse=True)
    return np.stack([lo.ravel()[first], hi.ravel()[first]], axis=1), inv.reshape(f.shape)


def boundary_sides(f: np.ndarray) -> np.ndarray:
    """(F,) int32 bit mask of what of each face lies on the boundary: bit k (k = 0, 1, 2) for side
    k, from vertex k to vertex k + 1 (an edge of one face only), bit 3 + k for vertex k (an end of
    such an edge)."""
    f = np.asarray(f, dtype=np.int64)
    if not len(f):
        return np.zeros(0, dtype=np.int32)
    _, side = unique_edges(f)
    once = np.bincount(side.ravel())[side] == 1
    rim = np.zeros(int(f.max()) + 1, dtype=bool)
    rim[f[once]] = True
    rim[np.roll(f, -1, axis=1)[once]] = True
    return ((once * np.array([1, 2, 4])).sum(axis=1) + (rim[f] * np.array([8, 16, 32])).sum(axis=1)).astype(np.int32)


def orient(v: np.ndarray, f: np.ndarray, *, components: bool = False):
    """Consistent winding per connected component; closed outwards, open towards +z.

    With ``components``, also returns the component label of each face.
    """
    nf = len(f)
    a, b = f.ravel(), np.roll(f, -1, axis=1).ravel()
    key = np.minimum(a, b) * len(v) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    start, length = runs(key[order])
    s1, s2 = order[start[length == 2]], order[start[length == 2] + 1]
    nbr = np.full(3 * nf, -1)
    nbr[s1], nbr[s2] = s2 // 3, s1 // 3
    same = np.zeros(3 * nf, dtype=bool)  # neighbour traverses the shared edge the same way: flip it
    same[s1] = same[s2] = a[s1] == a[s2]
    nbr, same = nbr.reshape(nf, 3), same.reshape(nf, 3)

    comp = np.full(nf, -1)
    flip = np.zeros(nf, dtype=bool)
    n_comp, seed = 0, 0
    while seed < nf:
        if comp[seed] >= 0:  # skip to the next unvisited face, a window at a time
            window = np.flatnonzero(comp[seed : seed + 4096] < 0)
            seed += int(window[0]) if window.size else 4096
            continue
        comp[seed], frontier = n_comp, np.array([seed])
        while frontier.size:
            nb = nbr[frontier]
            fl = flip[frontier, None] ^ same[frontier]
            keep = nb >= 0
            nb, fl = nb[keep], fl[keep]
            keep = comp[nb] < 0
            nb, idx = np.unique(nb[keep], return_index=True)
            comp[nb], flip[nb] = n_comp, fl[keep][idx]
            frontier = nb
        n_comp += 1

    f = np.where(flip[:, None], f[:, ::-1], f)
    closed = np.bincount(comp, (nbr < 0).any(axis=1), n_comp) == 0
    centre, shut = v.mean(axis=0), closed[comp]  # a closed component's volume, an open one's lean decides
    x = [v[f[shut, k]] - centre for k in range(3)]
    volume = np.bincount(comp[shut], np.einsum("ij,ij->i", x[0], np.cross(x[1], x[2])), n_comp)
    x = [v[f[~shut, k]] - centre for k in range(3)]
    cross = np.cross(x[1] - x[0], x[2] - x[0])
    up = np.bincount(comp[~shut], cross[:, 2], n_comp)
    area2 = np.bincount(comp[~shut], np.linalg.norm(cross, axis=1), n_comp)
    reverse = np.where(closed, volume < 0, up < -1e-6 * area2)
    f = np.where(reverse[comp][:, None], f[:, ::-1], f)
    return (f, comp) if components else f


def vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(V, 3) unit angle-weighted vertex normals; zero for a vertex no face uses.

    Each face's sides ``d[k] = x[k + 1] - x[k]`` are formed once: corner k's edges are ``d[k]``
    and ``-d[k - 1]``, and negating is exact, so the angles and normals are those of the corner
    edges formed one by one."""
    x = [v[f[:, k]] for k in range(3)]
    d = [x[1] - x[0], x[2] - x[1], x[0] - x[2]]
    acc = np.zeros((len(v), 3))
    fn = None
    for k in range(3):
        cross = np.cross(d[k], d[k - 1])  # minus the cross product of corner k's edges
        if fn is None:  # corner 0's: (x1 - x0) x (x2 - x0)
            fn = -cross
            fn /= np.linalg.norm(fn, axis=1, keepdims=True)
        angle = np.arctan2(np.linalg.norm(cross, axis=1), -np.einsum("ij,ij->i", d[k], d[k - 1]))
        for c in range(3):
            acc[:, c] += np.bincount(f[:, k], angle * fn[:, c], len(v))
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    # a vertex no face uses keeps a zero normal rather than NaN
    return np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 0)


def boundary_loops(f: np.ndarray, n_vertices: int) -> list[np.ndarray]:
    """Vertex indices of each boundary loop, chained along the face winding."""
    a, b = f.ravel().astype(np.int64), np.roll(f, -1, axis=1).ravel().astype(np.int64)
    key = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    start, length = runs(key[order])
    edge = np.zeros(len(key), dtype=bool)  # sides of one face only
    edge[order[start[length == 1]]] = True
    start, end = a[edge].tolist(), b[edge].tolist()
    outgoing: dict[int, list[int]] = {}
    for i, s in enumerate(start):
        outgoing.setdefault(s, []).append(i)
    used = [False] * len(start)
    loops = []
    for i0 in range(len(start)):
        if used[i0]:
            continue
        loop, i = [], i0
        while True:
            used[i] = True
            loop.append(start[i])
            nxt = [j for j in outgoing.get(end[i], ()) if not used[j]]
            if end[i] == start[i0] or not nxt:
                break
            i = nxt[0]
        loops.append(np.array(loop))
    return loops


def barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (N, 3) of points p (N, 3) projected on triangles (N, 3, 3)."""
    e1, e2, d = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], p - tri[:, 0]
    d11, d12, d22 = (np.einsum("ij,ij->i", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    d1, d2 = np.einsum("ij,ij->i", d, e1), np.einsum("ij,ij->i", d, e2)
    det = d11 * d22 - d12 * d12
    u, w = (d22 * d1 - d12 * d2) / det, (d11 * d2 - d12 * d1) / det
    bary = np.clip(np.stack([1.0 - u - w, u, w], axis=1), 0.0, None)
    return bary / bary.sum(axis=1, keepdims=True)


def runs(sorted_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(start (R,), length (R,)) of each run of equal values in the sorted array ``sorted_keys``: what
    ``np.unique(sorted_keys, return_index=True, return_counts=True)`` gives, without its sort."""
    start = np.flatnonzero(np.concatenate([[True], sorted_keys[1:] != sorted_keys[:-1]]))
    return start, np.diff(np.append(start, len(sorted_keys)))


def edge_table(faces: np.ndarray, n_vertices: int):
    """Undirected edge key, directed key and face of every face side."""
    faces = np.asarray(faces, dtype=np.int64)
    a, b = faces.ravel(), np.roll(faces, -1, axis=1).ravel()
    return (
        np.minimum(a, b) * n_vertices + np.maximum(a, b),
        a * n_vertices + b,
        np.repeat(np.arange(len(faces)), 3),
    )


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) unit face normals (right-hand rule on the winding)."""
    return unit(_face_cross(vertices, faces))


def dihedrals(vertices: np.ndarray, faces: np.ndarray):
    """Interior edges: their undirected keys (sorted), the two face sides on each (side s is side
    s % 3 of face s // 3, as ``edge_table`` numbers them) and the angle between the face normals
    [rad]. An edge of three or more faces gives a pair per two of them in a row (repeating its key)."""
    key = edge_table(faces, len(vertices))[0]
    side = np.argsort(key, kind="stable")
    key = key[side]
    pair = np.flatnonzero(key[1:] == key[:-1])
    sa, sb = side[pair], side[pair + 1]
    normals = face_normals(vertices, faces)
    cos = np.clip(np.einsum("ij,ij->i", normals[sa // 3], normals[sb // 3]), -1.0, 1.0)
    return key[pair], sa, sb, np.arccos(cos)


def vertex_curvature(x: np.ndarray, n: np.ndarray, faces: np.ndarray, loops: list[np.ndarray]) -> np.ndarray:
    """Absolute mean curvature |H| (V,) [1/m] per vertex of vertices x and unit normals n (V, 3).

    See :meth:`Surface.mean_curvature <warpgrid.surface.Surface.mean_curvature>` for the
    estimate; ``loops`` are the boundary vertex loops (one-sided normals there).
    """
    edges, _ = unique_edges(faces.astype(np.int64))
    i = np.concatenate([edges[:, 0], edges[:, 1]])
    j = np.concatenate([edges[:, 1], edges[:, 0]])
    d = x[j] - x[i]
    kappa = np.einsum("ij,ij->i", n[j] - n[i], d) / np.einsum("ij,ij->i", d, d)
    # tangent frame per vertex, and each edge's direction in it
    e1, e2 = tangent_frame(n)
    c, s = np.einsum("ij,ij->i", d, e1[i]), np.einsum("ij,ij->i", d, e2[i])
    r = np.hypot(c, s)
    c, s = c / r, s / r
    rows = np.stack([c * c, 2.0 * c * s, s * s], axis=1)  # kappa = [a, b, c] . rows
    nv = len(x)
    # boundary normals are one-sided: interior vertices ignore edges to the boundary, and
    # boundary vertices take the mean of their interior neighbours
    boundary = np.zeros(nv, dtype=bool)
    boundary[np.concatenate(loops or [np.zeros(0, int)])] = True
    w = (~boundary[j] | boundary[i]).astype(np.float64)
    ata = np.stack(
        [np.bincount(i, w * rows[:, p] * rows[:, q], nv) for p in range(3) for q in range(3)], axis=1
    ).reshape(nv, 3, 3)
    atb = np.stack([np.bincount(i, w * rows[:, p] * kappa, nv) for p in range(3)], axis=1)
    mean = np.bincount(i, w * kappa, nv) / np.maximum(np.bincount(i, w, nv), 1.0)
    eig = np.linalg.eigvalsh(ata)
    ok = eig[:, 0] > 1e-6 * np.maximum(eig[:, 2], np.finfo(float).tiny)
    fit = np.linalg.solve(ata[ok], atb[ok][:, :, None])[:, :, 0]
    h = mean.copy()  # too few edge directions to fit: plain average of the edge curvatures
    h[ok] = 0.5 * (fit[:, 0] + fit[:, 2])
    h = np.abs(h)
    inner = ~boundary[j]
    total, count = np.bincount(i, np.where(inner, h[j], 0.0), nv), np.bincount(i, inner, nv)
    fix = boundary & (count > 0)
    h[fix] = total[fix] / count[fix]
    corner = boundary & (count == 0)  # e.g. a patch corner: mean of all its neighbours
    h[corner] = (np.bincount(i, h[j], nv) / np.maximum(np.bincount(i, minlength=nv), 1))[corner]
    return h
