"""Where CBPM's first crossing cannot reach: more patches, each from a crossing of its own.

A quad net from one crossing covers what its four quadrants' parallelograms reach: its lattice
lines run nearly straight (a Chebyshev net), so they cannot wrap round an oculus, and the part of
the roof behind it stays empty. After the first patch has grown, :func:`next_crossing` finds the
uncovered place of the true surface farthest from both the grid and the boundary; where it has
room for a patch of its own (``PATCH_CLEARANCE R``), a second patch grows from there, from the
default base curves through it, until its fronts meet the grid already grown (its nodes within
``PATCH_MEET R`` of it stop, as do its base curves); more follow while such a place is left, up to
``MAX_PATCHES``. The seams then close the narrow gaps between the patches (``growth.seams``), at
the places where fronts met and at the places between two patches that neither covers
(:func:`gap_sites`: nets whose lattice lines run out of base curve nodes end short of each other
without meeting).
"""

from __future__ import annotations

import numpy as np

from ..growth import NODE_UNBORN
from ..growth.seams import SEAM_WIDTH
from ..quality.coverage import area_samples, grid_offsets, near_nodes

__all__ = ["MAX_PATCHES", "PATCH_CLEARANCE", "PATCH_MEET", "gap_sites", "next_crossing", "patch_frontier"]

MAX_PATCHES = 4
"""The most patches a CBPM run grows by default."""

PATCH_CLEARANCE = 2.5
"""Times R: an uncovered place this far from the grid and from the boundary gets a patch of its
own; a narrower gap is left to the seams."""

PATCH_MEET = 0.8
"""Times R: a node of a new patch this close to a node of an earlier one has met it (a node inside
a quad of side R is at most R / sqrt(2) from its nearest corner)."""

COVERED = 0.5
"""Times R: a place of the surface this near a patch's quads is under them."""

SAMPLES_PER_R2 = 4.0
"""Places of the true surface looked at, per R^2 of its area (drawn uniformly by area)."""

MAX_SAMPLES = 200_000

CORNER_NEAR = 0.9
"""Share of a distance d: a place with a quad's corner within this share of d is nearer than d to
the quads (the 10% margin dwarfs the float32 rounding), so it cannot be the next crossing (d =
``PATCH_CLEARANCE R``) or a gap site (d = ``COVERED R``); the quads' mesh is queried only for the
other places (none on a covered surface)."""

SEARCH = 20.0
"""Times R: how far the distance to the grid is measured (farther counts as this far)."""


def next_crossing(truth, nodes: np.ndarray, faces: np.ndarray, R: float, tried: list) -> np.ndarray | None:
    """(3,) world [m]: the place of the true surface farthest from the grid and from the boundary,
    if it is at least ``PATCH_CLEARANCE R`` from both (and from every crossing in ``tried``), else
    None.

    Parameters
    ----------
    truth : Surface
        The true surface.
    nodes : (N, 3) float
        The grid's nodes, world [m].
    faces : (F, 4) int
        Its quads.
    R : float
        The rod length [m].
    tried : list of (3,) arrays
        Crossings already grown from.
    """
    x = _places(truth, R)
    if len(faces):
        x = x[~near_nodes(x, _quad_corners(nodes, faces), CORNER_NEAR * PATCH_CLEARANCE * R, truth.device)]
        if not len(x):
            return None
    room = np.full(len(x), np.inf)
    if len(faces):
        tris = np.concatenate([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])
        normal, plane, _ = grid_offsets(x, nodes, tris, SEARCH * R, truth.device)
        room = np.minimum(room, np.hypot(normal, plane))
    for point in tried:
        room = np.minimum(room, np.linalg.norm(x - point, axis=1))
    if truth.boundary_loops:
        room = _with_boundary_room(truth, x, room)
    best = int(np.argmax(room))
    return x[best].copy() if room[best] >= PATCH_CLEARANCE * R else None


def _with_boundary_room(truth, x: np.ndarray, room: np.ndarray) -> np.ndarray:
    """``min(room, distance to the boundary)`` wherever it can be the largest, `room` (an upper
    bound of it) elsewhere: the places are measured in order of `room`, largest first, in
    doubling chunks, until the next `room` is below the best measured. The argmax is the one of
    measuring every place (ties included), at a fraction of the boundary distances (on a 65k-vertex
    cap 2.5 s of a 1k-node CBPM run)."""
    out = room.copy()
    order = np.argsort(-room, kind="stable")
    best, start, chunk = -np.inf, 0, 256
    while start < len(order) and room[order[start]] >= best:
        ids = order[start:start + chunk]
        out[ids] = np.minimum(room[ids], truth.distance_to_boundary(x[ids]))
        best = max(best, float(out[ids].max()))
        start, chunk = start + chunk, 2 * chunk
    return out


def gap_sites(truth, patches: list, R: float) -> np.ndarray:
    """(S, 3) world [m]: the places of the true surface between patches that a seam should close:
    uncovered (farther than ``COVERED R`` from every patch's quads) and within ``SEAM_WIDTH R`` of
    two or more patches. Two patches whose quadrants end short of each other (a lattice line runs
    out of base curve nodes) leave such a gap without their fronts ever meeting. At most one site
    per cube of side R.

    Parameters
    ----------
    truth : Surface
    patches : list of ((N, 3) float, (F, 4) int)
        Each patch's nodes (world [m]) and quads.
    R : float
    """
    x = _places(truth, R)
    corners = np.concatenate([np.zeros((0, 3))] + [_quad_corners(nodes, faces) for nodes, faces in patches])
    x = x[~near_nodes(x, corners, CORNER_NEAR * COVERED * R, truth.device)]  # the rest is covered
    near = np.zeros(len(x), dtype=np.int64)
    uncovered = np.ones(len(x), dtype=bool)
    for nodes, faces in patches:
        if not len(faces):
            continue
        tris = np.concatenate([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])
        normal, plane, _ = grid_offsets(x, nodes, tris, 2.0 * SEAM_WIDTH * R, truth.device)
        gap = np.hypot(normal, plane)
        uncovered &= gap > COVERED * R
        near += gap < SEAM_WIDTH * R
    sites = x[uncovered & (near >= 2)]
    _, first = np.unique(np.floor(sites / R).astype(np.int64), axis=0, return_index=True)
    return sites[np.sort(first)]


def patch_frontier(growth, ids: np.ndarray) -> np.ndarray:
    """The nodes of ``ids`` (placed) on the edge of their patch, with their lattice neighbours: a
    node with fewer than four placed neighbours, and the nodes linked to one. A later patch's
    front can meet only these (a node deeper inside lies farther than ``PATCH_MEET R`` from any
    place outside)."""
    ids = np.asarray(ids, dtype=np.int64)
    link = growth.link[ids]
    placed = (link >= 0) & (growth.state[np.maximum(link, 0)] != NODE_UNBORN)
    edge = ids[placed.sum(axis=1) < link.shape[1]]
    neighbours = growth.link[edge].ravel()
    return np.union1d(edge, neighbours[neighbours >= 0])


def _quad_corners(nodes: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(K, 3) world [m]: the nodes at a corner of some quad (a node of none is no part of the
    quads' mesh)."""
    used = np.zeros(len(nodes), dtype=bool)
    used[np.asarray(faces, dtype=np.int64).ravel()] = True
    return np.asarray(nodes, dtype=np.float64)[used]


def _places(truth, R: float) -> np.ndarray:
    """(P, 3) world [m], read-only: the places of the true surface the patch search looks at, its
    vertices and ``SAMPLES_PER_R2`` per R^2 drawn uniformly by area (a coarse mesh of a flat part
    has few vertices). Drawn once per surface and count (``Surface.derived``): each patch and the
    gap sites look at the same places."""
    count = int(min(MAX_SAMPLES, max(1.0, SAMPLES_PER_R2 * truth.area / R ** 2)))

    def draw():
        x = np.concatenate([truth.vertices, area_samples(truth, count)])
        x.flags.writeable = False
        return x

    return truth.derived(f"patch places {count}", draw)
