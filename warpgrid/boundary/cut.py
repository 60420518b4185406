"""Cutting a grid at the boundary: the grid's edges, where they cross the boundary loops, the loop
pieces between crossings (boundary rods, corner nodes), the node table of the cut grid, the
clipped face polygons and the rods' inside pieces.

The steps run in that order (:func:`warpgrid.boundary.trim` calls them); each takes the
previous steps' results as explicit arguments and returns a small dataclass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.polygons import newell_vectors
from ..geometry.vectors import cross, norms
from .classify import BoundaryLoops, NodeSides, Tolerances, classify_points

__all__ = [
    "Crossings",
    "Edges",
    "FacePolygons",
    "LoopPieces",
    "Nodes",
    "clip_faces",
    "cut_rods",
    "distance_reach",
    "edge_table",
    "find_crossings",
    "loop_pieces",
    "node_table",
]

WINDING_BAND = 2.0
"""Times R: the faces with a node this near the boundary vote on the grid's winding (against the
boundary's surface normal there); far faces may lie on another part of a curved surface."""

SPAN_SLACK = 0.05
"""Fraction of a rod: plane crossings this far past a rod end are kept as candidates, to repair a
rod whose crossing count round-off put just outside its span."""

CANDIDATE_PAD = 4.0
"""Times ``Tolerances.on``: slack on the distance and bounding-box tests that pick the rods and
segments to intersect, so that round-off never hides a crossing from them."""

HIT_OFFSET = 0.5
"""Fraction of a rod: a plane crossing farther than this from the rod's line is another part of
the boundary (the plane of a rod cuts a curved boundary far away too)."""

BISECTION_STEPS = 48
"""Halvings of a rod when no plane crossing is at hand: to 2^-48 of its length, far below what the
float32 surface queries resolve."""

_CHUNK = 1 << 20  # rod-segment pairs per block (times 4) in the vectorised crossing search


# ---- edges ----------------------------------------------------------------------------------------


def distance_reach(grid, X, R: float, tol: Tolerances) -> float:
    """[m]: nodes farther than this from the boundary need no exact distance for cutting.

    The winding vote looks at nodes within ``WINDING_BAND R``, the crossing search at edges with
    an end within the edge's length (plus ``CANDIDATE_PAD on``; the topology nudges each end by
    up to ``2 on``) of the boundary: the longest rod or face side bounds that."""
    rods = np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
    faces = np.asarray(grid.faces, dtype=np.int64)
    faces = faces.reshape(-1, faces.shape[1] if faces.ndim == 2 and faces.size else 3)
    ends = np.concatenate([rods, np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)])
    longest = float(np.linalg.norm(X[ends[:, 1]] - X[ends[:, 0]], axis=1).max()) if len(ends) else 0.0
    return max(WINDING_BAND * R, longest + (CANDIDATE_PAD + 4.0) * tol.on)



@dataclass
class Edges:
    """The edges of a grid, each once: its rods and its faces' sides.

    Attributes
    ----------
    faces : (F, W) int64
        The grid's faces, counter-clockwise seen from the surface normal (``flip``: reversed).
    flip : bool
        The input faces were wound clockwise.
    ends : (E, 2) int64
        Node indices of each edge.
    face_edge : (F, W) int64
        The edge of each face side (side k from vertex k to k + 1).
    face_fwd : (F, W) bool
        Face side k runs along its edge (``ends[e, 0]`` to ``ends[e, 1]``).
    left_face, right_face : (E,) int64
        The face left / right of each edge (seen along it from the surface normal), -1 for none.
    is_rod : (E,) bool
        The edge is a rod of the grid.
    rest : (E,) float64
        Rest length [m]: the first rod's along an edge, R for face sides that are no rods.
    flag : (E,) bool
        A boundary rod of the input runs along the edge.
    """

    faces: np.ndarray
    flip: bool
    ends: np.ndarray
    face_edge: np.ndarray
    face_fwd: np.ndarray
    left_face: np.ndarray
    right_face: np.ndarray
    is_rod: np.ndarray
    rest: np.ndarray
    flag: np.ndarray

    @property
    def width(self) -> int:
        return self.faces.shape[1]


def _wound_clockwise(X, faces, distance, loops: BoundaryLoops, R: float) -> bool:
    """The faces near the boundary turn clockwise about the boundary's surface normal (they vote
    with their Newell vectors)."""
    if not len(faces):
        return False
    close = distance[faces].min(axis=1) < WINDING_BAND * R
    if not close.any():
        return False
    pf = X[faces[close]]  # row by row, the same Newell vectors and centroids as of all faces
    _, sg, _, _ = loops.nearest(pf.mean(axis=1))
    return float(np.einsum("ij,ij->", newell_vectors(pf), loops.n[sg])) < 0.0


def edge_table(grid, X, sides: NodeSides, loops: BoundaryLoops, R: float) -> Edges:
    """The :class:`Edges` of ``grid`` (nodes ``X`` (N, 3) [m]), faces turned counter-clockwise."""
    N = len(X)
    rods_in = np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
    faces_in = np.asarray(grid.faces, dtype=np.int64)
    width = faces_in.shape[1] if faces_in.ndim == 2 and faces_in.size else 3
    faces_in = faces_in.reshape(-1, width)
    flip = _wound_clockwise(X, faces_in, sides.distance, loops, R)
    faces = faces_in[:, ::-1] if flip else faces_in
    F, E = len(faces), len(rods_in)
    fe = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    every = np.concatenate([rods_in, fe])
    key = np.minimum(every[:, 0], every[:, 1]) * max(N, 1) + np.maximum(every[:, 0], every[:, 1])
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    ends = every[first]
    n_edges = len(ends)
    rod_edge = inverse[:E]
    face_edge = inverse[E:].reshape(F, width)
    face_fwd = ends[face_edge][..., 0] == faces
    left_face = np.full(n_edges, -1, dtype=np.int64)
    right_face = np.full(n_edges, -1, dtype=np.int64)
    face_ids = np.repeat(np.arange(F), width).reshape(F, width)
    left_face[face_edge[face_fwd]] = face_ids[face_fwd]
    right_face[face_edge[~face_fwd]] = face_ids[~face_fwd]
    is_rod = np.zeros(n_edges, dtype=bool)
    is_rod[rod_edge] = True
    rest = np.full(n_edges, R)
    rest[rod_edge[::-1]] = np.asarray(grid.rod_rest, dtype=np.float64)[::-1]  # the first rod of an edge wins
    flag = np.zeros(n_edges, dtype=bool)
    np.logical_or.at(flag, rod_edge, np.asarray(grid.boundary_rods, dtype=bool))
    return Edges(faces=faces, flip=flip, ends=ends, face_edge=face_edge, face_fwd=face_fwd,
                 left_face=left_face, right_face=right_face, is_rod=is_rod, rest=rest, flag=flag)


# ---- crossings ------------------------------------------------------------------------------------


@dataclass
class Crossings:
    """Where edges cross the boundary loops, sorted by edge and then along it; crossing h becomes
    node ``N + h`` of the cut grid.

    Attributes
    ----------
    edge : (H,) int64
    t : (H,) float64
        Position along the edge (0 at ``ends[e, 0]``), in [0, 1].
    seg : (H,) int64
        The boundary segment crossed.
    u : (H,) float64
        Position along the segment, in [0, 1].
    x : (H, 3) float64
        The crossing point, on the boundary polyline [m] (a corner's vertex at a corner).
    left : (H,) bool
        The boundary crosses the edge from its right to its left (so it enters the left face).
    at_corner : (H,) bool
        The crossing is at a corner vertex (a rod through the corner): it is that corner's node.
    entered, exited : (H,) int64
        The face the boundary runs into / out of at the crossing, -1 for none.
    """

    edge: np.ndarray
    t: np.ndarray
    seg: np.ndarray
    u: np.ndarray
    x: np.ndarray
    left: np.ndarray
    at_corner: np.ndarray | None = None
    entered: np.ndarray | None = None
    exited: np.ndarray | None = None

    _FIELDS = ("edge", "t", "seg", "u", "x", "left")

    def __len__(self) -> int:
        return len(self.edge)

    def select(self, index) -> Crossings:
        """The crossings ``index`` (a mask or an index array) of the six base fields."""
        return Crossings(*(getattr(self, f)[index] for f in self._FIELDS))

    def sorted(self) -> Crossings:
        """Sorted by edge, then along it."""
        return self.select(np.lexsort((self.t, self.edge)))

    def join(self, other: Crossings) -> Crossings:
        return Crossings(*(np.concatenate([getattr(self, f), getattr(other, f)]) for f in self._FIELDS))


def _plane_hits(a, b, normal, L, loops: BoundaryLoops, tol: Tolerances):
    """The boundary segments passing through the plane of each rod ``a -> b`` (K, 3) and the
    surface ``normal`` (K, 3) at it, within the rod's span (``SPAN_SLACK``): (rod row, t, segment,
    u, point, left) arrays, rows in order."""
    ab = b - a
    m = cross(ab, normal)
    m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-300)
    pad = (HIT_OFFSET * L + CANDIDATE_PAD * tol.on)[:, None]  # a kept hit lies within the padded box
    lo, hi = np.minimum(a, b) - pad, np.maximum(a, b) + pad
    i, j = loops.overlapping(lo, hi)
    sp = np.einsum("ij,ij->i", loops.P[j] - a[i], m[i])
    sq = np.einsum("ij,ij->i", loops.Q[j] - a[i], m[i])
    crossing = (sp > 0) != (sq > 0)  # half-open segment ends: a vertex on the plane counts once
    i, j, sp, sq = i[crossing], j[crossing], sp[crossing], sq[crossing]
    u = np.clip(sp / (sp - sq), 0.0, 1.0)
    xh = loops.P[j] + u[:, None] * loops.D[j]
    t = np.einsum("ij,ij->i", xh - a[i], ab[i]) / np.einsum("ij,ij->i", ab[i], ab[i])
    h = norms(xh - (a[i] + t[:, None] * ab[i]))
    keep = (t >= -SPAN_SLACK) & (t <= 1.0 + SPAN_SLACK) & (h <= HIT_OFFSET * L[i])
    return i[keep], t[keep], j[keep], u[keep], xh[keep], sq[keep] < sp[keep]


def _candidate_hits(edges: Edges, sides: NodeSides, need, loops: BoundaryLoops, tol: Tolerances) -> Crossings:
    """Plane crossings of the edges that may cross the boundary (an end within the edge's length
    of it, or ends of different classes), unsorted, with those just past an end."""
    ea, eb = edges.ends[:, 0], edges.ends[:, 1]
    A, Bq = sides.topo[ea], sides.topo[eb]
    L = norms(Bq - A)
    cand = np.flatnonzero((np.minimum(sides.distance[ea], sides.distance[eb]) <= L + CANDIDATE_PAD * tol.on) | need)
    cand = cand[L[cand] > 0]
    parts = []
    if len(cand) and len(loops.P):
        _, sg_mid, _, _ = loops.nearest(0.5 * (A[cand] + Bq[cand]))
        normal_e = loops.n[sg_mid]
        step = max(1, (4 * _CHUNK) // len(loops.P))
        for s in range(0, len(cand), step):
            ce = cand[s : s + step]
            i, t, j, u, xh, left = _plane_hits(A[ce], Bq[ce], normal_e[s : s + step], L[ce], loops, tol)
            parts.append(Crossings(ce[i], t, j, u, xh, left))
    if not parts:
        return Crossings(np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), np.zeros(0),
                         np.zeros((0, 3)), np.zeros(0, bool))
    return Crossings(*(np.concatenate([getattr(p, f) for p in parts]) for f in Crossings._FIELDS))


def _repair_parity(hits: Crossings, need, n_edges: int):
    """The crossings inside the span must flip the class an odd number of times exactly when the
    two ends differ: where not, the one nearest a rod end is dropped, or one just past an end
    added. Returns (the mask of crossings kept, the edges with none at hand that need one)."""
    in_span = (hits.t >= 0.0) & (hits.t <= 1.0)
    count_in = np.bincount(hits.edge[in_span], minlength=n_edges)
    bad = np.flatnonzero((count_in % 2 == 1) != need)
    starts = np.searchsorted(hits.edge, bad, side="left")
    stops = np.searchsorted(hits.edge, bad, side="right")
    fallback = []
    for e, s0, s1 in zip(bad.tolist(), starts.tolist(), stops.tolist(), strict=True):
        if s1 > s0:
            t = hits.t[s0:s1]
            to_end = np.where(t < 0.0, -t, np.where(t > 1.0, t - 1.0, np.minimum(t, 1.0 - t)))
            k = s0 + int(np.argmin(to_end))
            in_span[k] = not in_span[k]
        elif need[e]:
            fallback.append(e)
    return in_span, np.array(fallback, dtype=np.int64)


def _bisected(fb, edges: Edges, sides: NodeSides, surface, loops: BoundaryLoops, R: float,
              tol: Tolerances) -> Crossings:
    """Crossings of the edges ``fb`` found by bisection on the classification, snapped to the
    polyline."""
    A, Bq = sides.topo[edges.ends[fb, 0]], sides.topo[edges.ends[fb, 1]]
    lo_t, hi_t = np.zeros(len(fb)), np.ones(len(fb))
    a_in = sides.inside[edges.ends[fb, 0]]
    for _ in range(BISECTION_STEPS):
        mid_t = 0.5 * (lo_t + hi_t)
        same = classify_points(A + mid_t[:, None] * (Bq - A), surface, loops, R, tol) == a_in
        lo_t, hi_t = np.where(same, mid_t, lo_t), np.where(same, hi_t, mid_t)
    t_fb = 0.5 * (lo_t + hi_t)
    _, sg, u, xh = loops.nearest(A + t_fb[:, None] * (Bq - A))
    _, sg_mid, _, _ = loops.nearest(0.5 * (A + Bq))
    m = cross(Bq - A, loops.n[sg_mid])
    left = np.einsum("ij,ij->i", loops.D[sg], m) < 0
    return Crossings(fb, t_fb, sg, u, xh, left)


def find_crossings(edges: Edges, sides: NodeSides, surface, loops: BoundaryLoops, R: float,
                   tol: Tolerances) -> Crossings:
    """Where the edges cross the boundary loops (see the notes of :func:`~warpgrid.boundary.trim`).

    A rod crosses a boundary segment where the segment passes through the plane containing the
    rod and the surface normal, within the rod's span; the count is made to agree with the ends'
    classes (:func:`_repair_parity`), by bisection where no crossing is at hand."""
    ea, eb = edges.ends[:, 0], edges.ends[:, 1]
    need = sides.inside[ea] != sides.inside[eb]
    hits = _candidate_hits(edges, sides, need, loops, tol).sorted()
    keep, fallback = _repair_parity(hits, need, len(edges.ends))
    hits = hits.select(keep)
    hits.t = np.clip(hits.t, 0.0, 1.0)
    if len(fallback):
        hits = hits.join(_bisected(fallback, edges, sides, surface, loops, R, tol)).sorted()
    # a crossing at a corner vertex (a rod through the corner) is that corner's node
    at_start = (hits.u <= 1e-9) & loops.corner[hits.seg]
    at_end = (hits.u >= 1.0 - 1e-9) & loops.corner[loops.next[hits.seg]]
    hits.x[at_start] = loops.P[hits.seg[at_start]]
    hits.x[at_end] = loops.Q[hits.seg[at_end]]
    hits.at_corner = at_start | at_end
    hits.entered = np.where(hits.left, edges.left_face[hits.edge], edges.right_face[hits.edge])
    hits.exited = np.where(hits.left, edges.right_face[hits.edge], edges.left_face[hits.edge])
    return hits


# ---- loop pieces ----------------------------------------------------------------------------------


@dataclass
class LoopPieces:
    """The boundary between consecutive crossings of a loop, where it runs through one face.

    Attributes
    ----------
    next : dict
        Crossing h (where the loop enters a face) -> crossing g (where it leaves it).
    corners : dict
        Crossing h -> node ids of the corners on the piece from h to ``next[h]``, in loop order.
    corner_vertex : (C,) int64
        Boundary vertex of each corner node (node ``N + H + c``).
    corner_from : (C,) int64
        The crossing whose piece holds each corner node.
    unmatched : int
        Pieces whose ends lie in different faces (an inconsistency, not expected).
    """

    next: dict
    corners: dict
    corner_vertex: np.ndarray
    corner_from: np.ndarray
    unmatched: int


def loop_pieces(hits: Crossings, loops: BoundaryLoops, N: int) -> LoopPieces:
    """The :class:`LoopPieces` of the crossings of a grid of ``N`` nodes."""
    H = len(hits)
    h_loop = loops.loop[hits.seg] if H else np.zeros(0, np.int64)
    h_pos = loops.local[hits.seg] + hits.u if H else np.zeros(0)
    along = np.lexsort((h_pos, h_loop))
    chain_next, chain_corners, corner_vertex, corner_from = {}, {}, [], []
    unmatched = 0
    for loop in np.unique(h_loop).tolist():
        seq = along[h_loop[along] == loop].tolist()
        if len(seq) < 2:
            continue
        for i, h in enumerate(seq):
            g = seq[(i + 1) % len(seq)]
            f = hits.entered[h]
            if f < 0 or hits.exited[g] != f:
                unmatched += int(f >= 0 or hits.exited[g] >= 0)
                continue
            chain_next[h] = g
            ids = []
            for v in loops.corners_between(loop, h_pos[h], h_pos[g]):
                ids.append(N + H + len(corner_vertex))
                corner_vertex.append(v)
                corner_from.append(h)
            chain_corners[h] = ids
    return LoopPieces(next=chain_next, corners=chain_corners, corner_vertex=np.array(corner_vertex, dtype=np.int64),
                      corner_from=np.array(corner_from, dtype=np.int64), unmatched=unmatched)


# ---- the node table -------------------------------------------------------------------------------


@dataclass
class Nodes:
    """The nodes of the cut grid: the N input nodes, the H crossings, the C corner nodes.

    Attributes
    ----------
    pos : (M, 3) float64
        Positions [m].
    lattice : (M, 2) int64
        Lattice coordinates: a crossing's from the inside end of its rod, a corner's from the
        crossing its loop piece starts at.
    rounds : (M,) int64
        Round of birth, -1 for the nodes trimming adds.
    orig : (M,) bool
        An input node.
    bnd : (M,) bool
        On the boundary.
    is_corner : (M,) bool
        At a boundary corner (corner nodes never move).
    """

    pos: np.ndarray
    lattice: np.ndarray
    rounds: np.ndarray
    orig: np.ndarray
    bnd: np.ndarray
    is_corner: np.ndarray

    def __len__(self) -> int:
        return len(self.pos)


def node_table(grid, X, sides: NodeSides, edges: Edges, hits: Crossings, pieces: LoopPieces,
               loops: BoundaryLoops) -> Nodes:
    """The :class:`Nodes` of the cut grid."""
    N, H, C = len(X), len(hits), len(pieces.corner_vertex)
    cls = sides.inside
    pos = np.concatenate([X, hits.x, loops.P[pieces.corner_vertex] if C else np.zeros((0, 3))])
    lat_in = np.asarray(grid.lattice, dtype=np.int64).reshape(N, 2)
    ha, hb = edges.ends[hits.edge, 0], edges.ends[hits.edge, 1]
    src = np.where(cls[ha], ha, np.where(cls[hb], hb, np.where(hits.t < 0.5, ha, hb)))
    hit_lat = lat_in[src] if H else np.zeros((0, 2), np.int64)
    corner_lat = hit_lat[pieces.corner_from] if C else np.zeros((0, 2), np.int64)
    M = N + H + C
    orig = np.zeros(M, dtype=bool)
    orig[:N] = True
    bnd = np.ones(M, dtype=bool)
    bnd[:N] = sides.on
    is_corner = np.zeros(M, dtype=bool)
    is_corner[N : N + H] = hits.at_corner
    is_corner[N + H :] = True
    rounds = np.concatenate([np.asarray(grid.rounds, dtype=np.int64).reshape(N), np.full(H + C, -1)])
    return Nodes(pos=pos, lattice=np.concatenate([lat_in, hit_lat, corner_lat]), rounds=rounds, orig=orig,
                 bnd=bnd, is_corner=is_corner)


# ---- faces ----------------------------------------------------------------------------------------


@dataclass
class FacePolygons:
    """The faces of the cut grid as node-id polygons, counter-clockwise.

    Attributes
    ----------
    polys : list of list of int
        Whole faces first (in face order), then the clipped polygons.
    normals : list
        Reference normal of each polygon (its face's Newell normal), None for whole faces (their
        normal is computed when needed).
    regular : list of int
        The input face of a whole face, -1 for a clipped polygon.
    repaired : int
        Faces clipped by the fallback polygon.
    whole : (W, width) int64
        The whole faces (the first W polygons) as an array.
    """

    polys: list
    normals: list
    regular: list
    repaired: int
    whole: np.ndarray

    @property
    def n_whole(self) -> int:
        return len(self.whole)


def _face_events(edges: Edges, hits: Crossings) -> dict:
    """Face -> its crossings, faces in order of their first crossing."""
    events = {}
    left, right = edges.left_face[hits.edge].tolist(), edges.right_face[hits.edge].tolist()
    for h, (fl, fr) in enumerate(zip(left, right, strict=True)):
        for f in (fl, fr):
            if f >= 0:
                events.setdefault(f, []).append(h)
    return events


def _outline_events(f: int, hs, face_edge, face_fwd, hit_edge, hit_t, entered) -> list:
    """The crossings ``hs`` of face f as (outline position, crossing, role) sorted along its
    outline; the position is side k plus the fraction along it, role 1 where the boundary enters, 0
    where it exits (``face_edge``, ``face_fwd``: the face's row of the edge table, as lists; the
    crossings' edge, t and entered face, as lists)."""
    ev = []
    for h in hs:
        k = face_edge.index(hit_edge[h])
        t = hit_t[h] if face_fwd[k] else 1.0 - hit_t[h]
        role = 1 if entered[h] == f else 0
        ev.append((k + min(max(t, 1e-9), 1.0 - 1e-9), h, role))
    ev.sort()
    return ev


def _trace(i0: int, ev, where, used, verts, cls, N: int, pieces: LoopPieces):
    """One inside polygon of a cut face: from exit event ``i0`` along the outline to the next
    entry, then along the loop piece to its exit, and so on round; None where the events do not
    pair up or an outline vertex on the way is outside."""
    width = len(verts)
    poly, i, ok = [], i0, True
    for _ in range(len(ev) + 1):
        p, h, _ = ev[i]
        used.add(h)
        poly.append(N + h)
        j = (i + 1) % len(ev)
        span = (ev[j][0] - p) % width if j != i else width
        first_k = math.floor(p) + 1
        for step in range(width + 1):
            k = first_k + step
            if k - p >= span:
                break
            v = int(verts[k % width])
            ok = ok and bool(cls[v])
            poly.append(v)
        _, h2, r2 = ev[j]
        if r2 != 1 or h2 in used or h2 not in pieces.next:
            return None
        used.add(h2)
        poly.append(N + h2)
        poly += pieces.corners[h2]
        g = pieces.next[h2]
        if g not in where or ev[where[g]][2] != 0:
            return None
        i = where[g]
        if i == i0:
            return poly if ok else None
        if g in used:
            return None
    return None


def _clip_face(ev, verts, cls, N: int, pieces: LoopPieces):
    """The inside polygons of one cut face, or None when its events are inconsistent."""
    where = {h: i for i, (_, h, _) in enumerate(ev)}
    found, used = [], set()
    for i0, (_, h0, r0) in enumerate(ev):
        if r0 != 0 or h0 in used:
            continue
        poly = _trace(i0, ev, where, used, verts, cls, N, pieces)
        if poly is None:
            return None
        found.append(poly)
    return found if len(used) == len(ev) else None


def _newell_normals(pf) -> list:
    """The unit Newell normals of the polygons (F, W, 3), each as ``newell_normal`` gives it (the
    same sums and norm; the cross products at once)."""
    n = newell_vectors(pf)
    out = []
    for row in n:
        row = row.copy()  # a fresh (3,) vector, as newell_normal's, for its norm's dot product
        norm = np.linalg.norm(row)
        out.append(row / norm if norm > 0 else np.array([0.0, 0.0, 1.0]))
    return out


def clip_faces(edges: Edges, cls, hits: Crossings, pieces: LoopPieces, X) -> FacePolygons:
    """The :class:`FacePolygons`: whole faces (all nodes inside, no crossing) and the inside
    polygons of the cut ones. A cut face whose loop pieces do not pair up falls back to the
    polygon of its inside nodes and crossings in outline order (counted in ``repaired``)."""
    N, faces, width = len(X), edges.faces, edges.width
    events = _face_events(edges, hits)
    face_has_events = np.zeros(len(faces), dtype=bool)
    face_has_events[list(events)] = True
    whole = ~face_has_events & (cls[faces].all(axis=1) if len(faces) else np.zeros(0, dtype=bool))
    whole = np.flatnonzero(whole)
    out = FacePolygons(polys=faces[whole].tolist(), normals=[None] * len(whole), regular=whole.tolist(),
                       repaired=0, whole=faces[whole])
    cut = np.array(list(events), dtype=np.int64)
    normals = _newell_normals(X[faces[cut]])
    face_edge, face_fwd = edges.face_edge[cut].tolist(), edges.face_fwd[cut].tolist()
    crossing = hits.edge.tolist(), hits.t.tolist(), hits.entered.tolist()
    for i, (f, hs) in enumerate(events.items()):
        verts = faces[f]
        ev = _outline_events(f, hs, face_edge[i], face_fwd[i], *crossing)
        found = _clip_face(ev, verts, cls, N, pieces)
        if found is None:
            out.repaired += 1
            outline = [(float(k), int(verts[k])) for k in range(width) if cls[verts[k]]]
            outline += [(p, N + h) for p, h, _ in ev]
            found = [[v for _, v in sorted(outline)]]
        normal = normals[i]
        for poly in found:
            out.polys.append(poly)
            out.normals.append(normal)
            out.regular.append(-1)
    return out


# ---- rods -----------------------------------------------------------------------------------------


def cut_rods(edges: Edges, cls, hits: Crossings, pieces: LoopPieces, N: int, R: float):
    """The rods of the cut grid: the inside rods, the inside pieces of the cut ones (they keep
    their rest length) and the boundary rods along the loop pieces (rest R).

    Returns
    -------
    rods : (K, 2) int64
    rests : (K,) float64
        [m]
    flags : (K,) bool
        Boundary rods.
    plain : int
        The first ``plain`` rods are the uncut inside ones, in edge order.
    """
    ea, eb = edges.ends[:, 0], edges.ends[:, 1]
    no_hits = np.ones(len(edges.ends), dtype=bool)
    no_hits[hits.edge] = False
    plain = np.flatnonzero(edges.is_rod & no_hits & cls[ea] & cls[eb])
    rods, rests, flags = [edges.ends[plain]], [edges.rest[plain]], [edges.flag[plain]]
    cut = np.flatnonzero(edges.is_rod & ~no_hits)
    starts = np.searchsorted(hits.edge, cut, side="left")
    stops = np.searchsorted(hits.edge, cut, side="right")
    extra = []
    for e, s0, s1 in zip(cut.tolist(), starts.tolist(), stops.tolist(), strict=True):
        seq = [int(ea[e])] + list(range(N + s0, N + s1)) + [int(eb[e])]
        state = bool(cls[ea[e]])
        for k in range(len(seq) - 1):  # the pieces alternate inside / outside from the first end
            if state:
                extra.append((seq[k], seq[k + 1], edges.rest[e], edges.flag[e]))
            state = not state
    chain = []
    for h, g in pieces.next.items():
        seq = [N + h] + pieces.corners[h] + [N + g]
        chain += [(seq[k], seq[k + 1], R, True) for k in range(len(seq) - 1)]
    for more in (extra, chain):
        if more:
            rods.append(np.array([p[:2] for p in more], dtype=np.int64))
            rests.append(np.array([p[2] for p in more], dtype=np.float64))
            flags.append(np.array([p[3] for p in more], dtype=bool))
    return np.concatenate(rods).reshape(-1, 2), np.concatenate(rests), np.concatenate(flags), len(plain)
