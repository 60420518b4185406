"""Perfect planar lattices as grids (no growth code), shared by the tests.

A triangle lattice of side R in axial coordinates and a square lattice of side R, covering a square
``[-half, half]^2`` of the plane z = 0, rotated and shifted, with rods and counter-clockwise faces.
"""

import math

import numpy as np

from warpgrid.grid import Grid


def place(xy, degrees, offset):
    """Points (n, 2) rotated by ``degrees`` about the origin, then shifted by ``offset``."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return xy @ np.array([[c, s], [-s, c]]) + np.asarray(offset, dtype=float)


def axial_topology(index):
    """Rods and counter-clockwise triangles of a triangle lattice given as {(q, r): node}."""
    rods, tris = [], []
    for (a, b), i in index.items():
        for dq, dr in ((1, 0), (0, 1), (-1, 1)):
            if (a + dq, b + dr) in index:
                rods.append((i, index[a + dq, b + dr]))
        for (q1, r1), (q2, r2) in (((1, 0), (0, 1)), ((0, 1), (-1, 1))):  # up and down triangles
            if (a + q1, b + r1) in index and (a + q2, b + r2) in index:
                tris.append((i, index[a + q1, b + r1], index[a + q2, b + r2]))
    return rods, tris


def tri_lattice(half, degrees=0.0, offset=(0.0, 0.0), R=1.0):
    """Triangle lattice of side R covering [-half, half]^2 (nodes inside it), z = 0."""
    n = int(math.ceil(2 * half / R)) + 2
    coords = [(q, r) for q in range(-2 * n, 2 * n + 1) for r in range(-n, n + 1)]
    q, r = np.array(coords, dtype=float).T
    xy = place(np.stack([R * (q + 0.5 * r), R * math.sqrt(3.0) / 2.0 * r], axis=1), degrees, offset)
    keep = np.all(np.abs(xy) <= half, axis=1)
    coords = [c for c, k in zip(coords, keep, strict=True) if k]
    rods, tris = axial_topology({c: i for i, c in enumerate(coords)})
    nodes = np.concatenate([xy[keep], np.zeros((len(coords), 1))], axis=1)
    return Grid(nodes=nodes, rods=rods, faces=tris, R=R, lattice=np.array(coords), method="pbpm",
                rounds=np.ones(len(coords)))


def quad_lattice(half, degrees=0.0, offset=(0.0, 0.0), R=1.0):
    """Square lattice of side R covering [-half, half]^2, z = 0."""
    n = int(math.ceil(1.5 * half / R)) + 2
    coords = [(i, j) for i in range(-n, n + 1) for j in range(-n, n + 1)]
    xy = place(R * np.array(coords, dtype=float), degrees, offset)
    keep = np.all(np.abs(xy) <= half, axis=1)
    coords = [c for c, k in zip(coords, keep, strict=True) if k]
    index = {c: i for i, c in enumerate(coords)}
    rods, quads = [], []
    for (a, b), i in index.items():
        for da, db in ((1, 0), (0, 1)):
            if (a + da, b + db) in index:
                rods.append((i, index[a + da, b + db]))
        corners = [(a, b), (a + 1, b), (a + 1, b + 1), (a, b + 1)]
        if all(c in index for c in corners):
            quads.append([index[c] for c in corners])
    nodes = np.concatenate([xy[keep], np.zeros((len(coords), 1))], axis=1)
    return Grid(nodes=nodes, rods=rods, faces=quads, R=R, lattice=np.array(coords), method="cbpm",
                rounds=np.ones(len(coords)))


LATTICES = {"tri": tri_lattice, "quad": quad_lattice}
