"""Planar surfaces with boundaries, and what a trimmed grid must satisfy (shared by tests/boundary/).

The true surfaces are a disc (radius 6, a 256-gon), a 10 x 10 square and a 12 x 12 square with a
4 x 4 hole, at z = 0; each comes with the half-width of the lattice that covers it with 3 R to
spare and its corners (where trimming puts a node).
"""

import numpy as np
import pytest

from warpgrid.boundary import inside
from warpgrid.quality import coverage
from warpgrid.surface import Surface

R = 1.0


def disc(radius=6.0, n=256):
    a = 2.0 * np.pi * np.arange(n) / n
    v = np.concatenate([[[0.0, 0.0, 0.0]], np.stack([radius * np.cos(a), radius * np.sin(a), 0 * a], 1)])
    return Surface(v, [(0, 1 + i, 1 + (i + 1) % n) for i in range(n)], name="disc")


def squares(lo, hi, cells, hole=None):
    """[lo, hi]^2 in cells x cells squares (two triangles each), less the cells within |x|, |y| < hole."""
    xs = np.linspace(lo, hi, cells + 1)
    vid = np.arange((cells + 1) ** 2).reshape(cells + 1, cells + 1)
    v = np.stack([*np.meshgrid(xs, xs, indexing="ij"), np.zeros((cells + 1, cells + 1))], -1).reshape(-1, 3)
    f = []
    for i in range(cells):
        for j in range(cells):
            cx, cy = 0.5 * (xs[i] + xs[i + 1]), 0.5 * (xs[j] + xs[j + 1])
            if hole is not None and abs(cx) < hole and abs(cy) < hole:
                continue
            a, b, c, d = vid[i, j], vid[i + 1, j], vid[i + 1, j + 1], vid[i, j + 1]
            f += [(a, b, c), (a, c, d)]
    return Surface(v, f)


# name: (builder, half-width of the covering lattice, corners)
SURFACES = {
    "disc": (lambda: disc(), 9.0, []),
    "square": (lambda: squares(-5.0, 5.0, 4), 8.0, [(x, y) for x in (-5, 5) for y in (-5, 5)]),
    "holed": (lambda: squares(-6.0, 6.0, 12, hole=2.0), 9.0,
              [(x, y) for x in (-6, 6) for y in (-6, 6)] + [(x, y) for x in (-2, 2) for y in (-2, 2)]),
}

_cache = {}


def surface_named(name):
    if name not in _cache:
        _cache[name] = SURFACES[name][0]()
    return _cache[name]


def signed_areas(nodes, faces):
    """Signed area (seen from +z) of each face: an (F, k) array or a list of polygons."""
    areas = []
    for face in faces:
        x, y = nodes[face, 0], nodes[face, 1]
        areas.append(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return np.array(areas)


def edges_without_rods(grid):
    """The face sides (faces and boundary faces) that are no rod of ``grid``, as (low, high) pairs."""
    rods = {tuple(r) for r in np.sort(grid.rods, axis=1).tolist()}
    return {tuple(e) for e in grid.face_edges().tolist()} - rods


def ring_area(points):
    """Area of the polygon through points sorted by angle about the origin (a convex ring)."""
    p = points[np.argsort(np.arctan2(points[:, 1], points[:, 0]))]
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def boundary_components(grid):
    """Connected components of the boundary-rod graph, each as a list of rods."""
    rods = grid.rods[grid.boundary_rods]
    parent = {int(v): int(v) for v in rods.ravel()}

    def find(v):
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in rods.tolist():
        parent[find(a)] = find(b)
    groups = {}
    for a, b in rods.tolist():
        groups.setdefault(find(a), []).append((a, b))
    return list(groups.values())


def check_trimmed(out, grid, surface, *, merge=0.3, exact=True):
    """Everything a trimmed grid of a planar lattice must satisfy (``exact``: the boundary is a
    polygon whose corners the grid reaches, so the faces' area is the surface's)."""
    nodes = out.nodes
    assert np.all(np.isfinite(nodes))
    # every node inside or on the boundary; the new ones on it
    assert inside(nodes, surface, R).all()
    d = surface.distance_to_boundary(nodes)
    flagged = np.unique(out.rods[out.boundary_rods])
    assert d[flagged].max() < 1e-9
    assert np.all(d[out.rounds == -1] < 1e-9)
    # no rod shorter than merge R, no duplicate rods, no unused nodes
    lengths = out.rod_lengths
    assert lengths.min() >= max(merge * R, 1e-4 * R) - 1e-12
    key = np.sort(out.rods, axis=1)
    assert len(np.unique(key, axis=0)) == len(key)
    used = np.zeros(len(nodes), dtype=bool)
    used[out.rods.ravel()] = True
    assert used.all()
    # faces: positive area, +z; every side of every face, boundary faces included, a rod
    a_faces, a_bound = signed_areas(nodes, out.faces), signed_areas(nodes, out.boundary_faces)
    assert np.concatenate([a_faces, a_bound]).min() > 1e-9
    assert edges_without_rods(out) == set()
    # whole faces in faces, of the input's kind; clipped ones as polygons in boundary_faces, each a
    # simple polygon of 3 or more nodes, no node twice
    assert out.faces.shape[1] == grid.faces.shape[1]
    assert all(len(face) >= 3 and len(set(face.tolist())) == len(face) for face in out.boundary_faces)
    # no overlaps and no gaps: the face areas sum to the area of the trimmed region ...
    total = a_faces.sum() + a_bound.sum()
    if exact:
        assert total == pytest.approx(surface.area, rel=1e-9)
    else:  # the disc: the polygon of its boundary nodes (chords), inside the 256-gon
        assert total == pytest.approx(ring_area(nodes[flagged]), rel=1e-9)
        assert total < surface.area
    # ... and they cover it
    assert coverage(out, surface, samples=4000) >= 0.99
    # boundary rods: closed chains, one per loop, two at every boundary node, rest R
    count = np.bincount(out.rods[out.boundary_rods].ravel(), minlength=len(nodes))
    assert set(count[flagged].tolist()) == {2}
    assert len(boundary_components(out)) == len(surface.boundary_loops)
    np.testing.assert_array_equal(out.rod_rest[out.boundary_rods], R)
    # interior faces untouched: input faces at least R inside are output faces, node for node
    far = (surface.distance_to_boundary(grid.nodes) >= R) & inside(grid.nodes, surface, R)
    deep = far[grid.faces].all(axis=1)
    as_set = {tuple(np.round(nodes[f], 9).ravel().tolist()) for f in out.faces}
    for f in grid.faces[deep]:
        assert tuple(np.round(grid.nodes[f], 9).ravel().tolist()) in as_set
    # the inside nodes of the input keep position, lattice and round
    src = np.flatnonzero(far)
    match = {tuple(np.round(p, 9).tolist()): i for i, p in enumerate(nodes)}
    for i in src:
        j = match[tuple(np.round(grid.nodes[i], 9).tolist())]
        assert tuple(out.lattice[j]) == tuple(grid.lattice[i]) and out.rounds[j] == grid.rounds[i]
    meta = out.meta["trim"]
    assert meta["merge"] == merge and meta["boundary_nodes"] == len(flagged)
    assert meta["dropped_nodes"] > 0 and meta["repaired_faces"] == 0 and meta["short_rods"] == 0
    assert out.method == grid.method and out.R == grid.R
