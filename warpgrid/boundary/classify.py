"""Which side of the true boundary a point is on: the boundary loops, :func:`inside`, and the one
"on the boundary" rule of trimming, with its tolerances in units of R.

Two tests decide the side of a point:

- :func:`inside`, from the surface alone (its closest point and the surface normal there), for
  points farther than :data:`SIDE_BAND` R from the boundary;
- the side of the nearest boundary point (:meth:`BoundaryLoops.side`), for nearer points: the same
  test the rod crossings are computed with, so nodes and crossings agree.

Points within :attr:`Tolerances.on` of the boundary are on it (and count as inside).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import positive
from ..geometry.distance import SegmentIndex
from ..kernels.closest import OFF_SURFACE_COS

__all__ = [
    "CORNER_ANGLE",
    "CORNER_WINDOW",
    "INSIDE_ANGLE",
    "SIDE_BAND",
    "BoundaryLoops",
    "NodeSides",
    "Tolerances",
    "boundary_loops",
    "classify_nodes",
    "classify_points",
    "corner_vertices",
    "inside",
]

INSIDE_ANGLE = math.degrees(math.acos(OFF_SURFACE_COS))
"""Degrees (about 14.07): a point whose offset from its closest surface point (on the boundary) is
within this angle of the surface normal is inside (it is just off the mesh, not beyond its edge).
The growth's off-the-surface test (``kernels.closest.OFF_SURFACE_COS``, cos of this angle) is the
same rule on the device: one rule, one constant."""

CORNER_ANGLE = 30.0
"""Degrees: a boundary polyline vertex where the boundary turns by at least this much is a corner;
the trimmed grid gets a node there."""

CORNER_WINDOW = 0.25
"""The turning at a boundary vertex is measured between the points this far (times R) along the
loop before and after it: far enough that a finely tessellated curve has no corners, near enough
that two corners of one grid face (R apart) stay two."""

SIDE_BAND = 1.0
"""Times R: nodes nearer than this to the boundary polylines are classified by the side of their
nearest boundary point (the crossings' test), farther ones by :func:`inside`. One rod length: the
nodes whose rods can cross the boundary."""

_CHUNK = 1 << 20  # point-segment pairs per block in the vectorised distance computations
_BOXES = 64  # bounding boxes of runs of consecutive boundary segments in the distance bound


def _run_length(count: int) -> int:
    """Segments per run: as few as keep the boxes to ``_BOXES``, so that each box is small (one
    segment per box on a coarse polygon) and a point meets few of them."""
    return max(1, -(-count // _BOXES))


def _segment_boxes(P, Q):
    """Bounding boxes (B, 3), (B, 3) of runs of :func:`_run_length` consecutive segments
    ``P -> Q`` (S, 3)."""
    lo, hi = np.minimum(P, Q), np.maximum(P, Q)
    if not len(P):
        return lo, hi
    starts = np.arange(0, len(P), _run_length(len(P)))
    return np.minimum.reduceat(lo, starts, axis=0), np.maximum.reduceat(hi, starts, axis=0)


def _distance_bound(x, box_lo, box_hi) -> np.ndarray:
    """(M,) a lower bound of the distance [m] from each point (M, 3) to the segments inside the
    boxes: the distance to the nearest box (inf without boxes), less a rounding margin (the
    point-segment distances are computed another way and may round a few ulps lower)."""
    out = np.full(len(x), np.inf)
    if not len(box_lo):
        return out
    margin = 1e-12 * (1.0 + float(np.abs(box_lo).max()) + float(np.abs(box_hi).max()))
    step = max(1, _CHUNK // len(box_lo))
    lo, hi = np.ascontiguousarray(box_lo.T), np.ascontiguousarray(box_hi.T)
    for s in range(0, len(x), step):
        square = None  # the squared gaps added axis by axis, in order (a (m, B) table per axis)
        for c in range(3):
            p = x[s : s + step, c, None]
            gap = np.maximum(np.maximum(lo[c] - p, p - hi[c]), 0.0)
            gap *= gap
            square = gap if square is None else square + gap
        out[s : s + step] = np.sqrt(square.min(axis=1))
    return np.maximum(out - margin, 0.0)


# ---- tolerances ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tolerances:
    """The numerical tolerances of trimming [m, m^2], all from R and the surface's size.

    Attributes
    ----------
    eps : float
        'Numerically on the surface': closest points come from float32 Warp queries in the
        surface's recentred frame, about 1e-7 of its size, so ``max(1e-6 R, 1e-6 diagonal)``.
    on : float
        'On the boundary': ``4 eps``, a few float32 roundings of a closest point on a boundary edge.
        Nodes this near count as on it; for the topology they are nudged ``2 on`` inward.
    coincident : float
        Nodes nearer than this are one node even with ``merge = 0``: ``max(1e-4 R, 10 on)``, well
        above the rounding of a crossing and well below any rod the growth makes.
    area : float
        'Zero area' of a polygon [m^2]: ``1e-10 R^2``, a sliver 1e-10 R wide.
    """

    eps: float
    on: float
    coincident: float
    area: float

    @classmethod
    def of(cls, surface, R: float) -> Tolerances:
        eps = max(1e-6 * R, 1e-6 * float(getattr(surface, "diagonal", 0.0)))
        on = 4.0 * eps
        return cls(eps=eps, on=on, coincident=max(1e-4 * R, 10.0 * on), area=1e-10 * R * R)


# ---- the boundary polylines ---------------------------------------------------------------------


class BoundaryLoops:
    """The boundary loops of a surface as segments, oriented with the surface on their left (seen
    from the surface normal), with per-segment normals, outward directions and corner flags.

    Parameters
    ----------
    surface : Surface
        The true surface (``boundary_loops``, ``closest_point``, ``mesh``, ``vertices``, ``faces``).
    corner_angle : float
        Degrees of turning that make a vertex a corner (:func:`corner_vertices`).
    window : float
        [m]: the arc length over which the turning is measured.

    Attributes
    ----------
    loops : list of (K, 3) float64
        The loops [m], each oriented with the surface on its left.
    P, Q, D : (S, 3) float64
        Segment starts, ends and ``Q - P`` [m], all loops one after the other.
    loop, local : (S,) int64
        Loop of each segment and its position in the loop; ``next``, ``prev`` the neighbours.
    start, count : (L,) int64
        First segment and segment count of each loop.
    n, out : (S, 3) float64
        Surface normal at each segment's midpoint, unit outward direction (``D x n``).
    vout : (S, 3) float64
        Outward direction at vertex i (the start of segment i): the mean of its two segments'.
    corner : (S,) bool
        Vertex i is a corner; ``corners_of[l]`` the corner positions of loop l.
    lo, hi : (S, 3) float64
        Bounding box of each segment [m].
    """

    def __init__(self, surface, corner_angle: float, window: float):
        normals = surface.mesh.face_normals
        fixed = []
        for lp in (np.asarray(lp, dtype=np.float64) for lp in surface.boundary_loops if len(lp) >= 3):
            p, q = lp, np.roll(lp, -1, axis=0)
            mid = 0.5 * (p + q)
            _, _, face = surface.closest_point(mid)
            face = np.where(face < 0, 0, face)
            centroid = surface.vertices[surface.faces[face]].mean(axis=1)
            # the surface lies left of each segment: face centroids vote
            vote = np.einsum("ij,ij->", centroid - mid, np.cross(normals[face], q - p))
            fixed.append(lp[::-1].copy() if vote < 0 else lp)
        self.loops = fixed
        count = np.array([len(lp) for lp in fixed], dtype=np.int64)
        start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
        self.count, self.start = count, start
        P = np.concatenate(fixed) if fixed else np.zeros((0, 3))
        Q = np.concatenate([np.roll(lp, -1, axis=0) for lp in fixed]) if fixed else np.zeros((0, 3))
        self.P, self.Q, self.D = P, Q, Q - P
        self.loop = np.repeat(np.arange(len(fixed)), count)
        self.local = np.arange(len(P)) - start[self.loop]
        self.next = start[self.loop] + (self.local + 1) % count[self.loop]
        self.prev = start[self.loop] + (self.local - 1) % count[self.loop]
        self.len2 = np.einsum("ij,ij->i", self.D, self.D)
        self._index = None  # SegmentIndex of the segments, on the first nearest() query
        self._device = surface.device  # where its queries run
        _, _, face = surface.closest_point(0.5 * (P + Q)) if len(P) else (None, None, np.zeros(0, int))
        self.n = normals[np.where(face < 0, 0, face)] if len(P) else np.zeros((0, 3))
        out = np.cross(self.D, self.n)
        self.out = out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)
        vout = self.out[self.prev] + self.out
        self.vout = vout / np.maximum(np.linalg.norm(vout, axis=1, keepdims=True), 1e-300)
        self.corner = np.concatenate(
            [corner_vertices(lp, corner_angle, window) for lp in fixed]) if fixed else np.zeros(0, bool)
        self.corners_of = [np.flatnonzero(self.corner[s : s + c]) for s, c in zip(start, count, strict=True)]
        self.lo = np.minimum(P, Q)
        self.hi = np.maximum(P, Q)
        self._box_lo, self._box_hi = _segment_boxes(P, Q)

    def overlapping(self, lo, hi):
        """The segments whose bounding boxes overlap the boxes ``lo``, ``hi`` (K, 3) [m]: (box, segment)
        index arrays, ordered by box, then segment (as ``np.nonzero`` of the (K, S) overlap table).

        Runs of consecutive segments (64 runs at most) are tested first, so the cost is K times 64
        plus the pairs in overlapping runs."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        hit = np.ones((len(lo), len(self._box_lo)), dtype=bool)
        for c in range(3):  # axis by axis: reductions along a short last axis are slow
            hit &= (self._box_lo[None, :, c] <= hi[:, c, None]) & (self._box_hi[None, :, c] >= lo[:, c, None])
        box, run = np.nonzero(hit)
        size = _run_length(len(self.P))
        seg = run[:, None] * size + np.arange(size)[None]
        valid = seg < len(self.P)
        i, j = np.broadcast_to(box[:, None], seg.shape)[valid], seg[valid]
        keep = np.ones(len(i), dtype=bool)
        for c in range(3):
            keep &= (self.lo[j, c] <= hi[i, c]) & (self.hi[j, c] >= lo[i, c])
        return i[keep], j[keep]

    def distance_bound(self, x) -> np.ndarray:
        """(M,) a lower bound of the distance [m] from each point (M, 3) to the boundary: cheap
        (points times 64 box tests at most), to cull the points :meth:`nearest` need not see."""
        return _distance_bound(np.asarray(x, dtype=np.float64).reshape(-1, 3), self._box_lo, self._box_hi)

    def nearest(self, x):
        """Nearest boundary point of each point, through a spatial index of the loops' segments
        (:class:`~warpgrid.geometry.distance.SegmentIndex`, built once).

        Parameters
        ----------
        x : (M, 3) array_like
            Points [m].

        Returns
        -------
        distance : (M,) float64
            [m]; inf when the surface has no boundary.
        segment : (M,) int64
        u : (M,) float64
            Position along the segment, in [0, 1].
        point : (M, 3) float64
            The nearest boundary point [m].
        """
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        if not len(self.P) or not len(x):
            return np.full(len(x), np.inf), np.zeros(len(x), np.int64), np.zeros(len(x)), x.copy()
        if self._index is None:
            self._index = SegmentIndex(np.stack([self.P, self.Q], axis=1), device=self._device)
        dist, seg, u = self._index.nearest(x)
        return dist, seg, u, self.P[seg] + u[:, None] * self.D[seg]

    def outward(self, seg, u):
        """(M, 3) outward tangent directions at boundary points (segment, u): the segment's, or at
        a vertex the mean of its two segments' (the pseudo-normal that makes the side test exact
        in 2D)."""
        out = self.out[seg].copy()
        at_start, at_end = u <= 1e-12, u >= 1.0 - 1e-12
        out[at_start] = self.vout[seg[at_start]]
        out[at_end] = self.vout[self.next[seg[at_end]]]
        return out

    def side(self, x):
        """Signed distance to the boundary [m], (M,): < 0 on the surface side; and the nearest-point
        data of :meth:`nearest` (segment, u, point)."""
        dist, seg, u, c = self.nearest(x)
        s = np.einsum("ij,ij->i", np.asarray(x, dtype=np.float64).reshape(-1, 3) - c, self.outward(seg, u))
        return np.where(s > 0, dist, -dist), seg, u, c

    def corners_between(self, loop: int, p0: float, p1: float) -> list[int]:
        """Global vertex indices of the corners strictly between loop positions p0 and p1 (segment
        index plus u), going forward along the loop (wrapping around)."""
        k = int(self.count[loop])
        span = (p1 - p0) % k
        local = self.corners_of[loop]
        if not len(local):
            return []
        ahead = (local - p0) % k
        keep = (ahead > 1e-9) & (ahead < span - 1e-9)
        order = np.argsort(ahead[keep])
        return (self.start[loop] + local[keep][order]).tolist()


def corner_vertices(loop, corner_angle: float, window: float) -> np.ndarray:
    """The corners of a closed polyline.

    Parameters
    ----------
    loop : (K, 3) float64
        The polyline [m].
    corner_angle : float
        Degrees of turning that make a corner.
    window : float
        [m]: the turning at a vertex is measured between the points this far before and after it
        along the polyline (a loop shorter than 4 windows: a quarter of its shortest segment).

    Returns
    -------
    (K,) bool
        The vertices turning by at least ``corner_angle``, each the sharpest within ``window`` of
        it: a jagged tessellation has no corners, a chamfered or rounded corner one (at its
        sharpest vertex).
    """
    k = len(loop)
    seg = np.linalg.norm(np.roll(loop, -1, axis=0) - loop, axis=1)
    total = float(seg.sum())
    s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    if total < 4.0 * window:  # a loop this small: turning between its adjacent segments
        window = 0.25 * float(seg.min()) if k else window
    ext_s = np.concatenate([s - total, s, s + total, [2.0 * total]])
    ext_p = np.concatenate([loop, loop, loop, loop[:1]])

    def at(t):
        return np.stack([np.interp(t, ext_s, ext_p[:, c]) for c in range(3)], axis=1)

    before, after = loop - at(s - window), at(s + window) - loop
    cos = np.einsum("ij,ij->i", before, after) / np.maximum(
        np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1), 1e-300)
    turn = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    corner = turn >= corner_angle
    for i in np.flatnonzero(corner):  # keep the sharpest of close candidates
        gap = np.abs(s - s[i])
        close = corner & (np.minimum(gap, total - gap) < window)
        sharpest = turn[close].max()
        if turn[i] < sharpest or (turn[i] == sharpest and i != np.flatnonzero(close & (turn == turn[i]))[0]):
            corner[i] = False
    return corner


# ---- classification -----------------------------------------------------------------------------


def inside(points, surface, R: float, *, angle: float = INSIDE_ANGLE) -> np.ndarray:
    """Which points lie on the true surface (inside its boundary).

    Parameters
    ----------
    points : (N, 3) array_like
        Grid nodes [m], e.g. grown on an extended version of ``surface``.
    surface : Surface
        The true surface (``closest_point``, ``distance_to_boundary``, ``boundary_loops``, ``mesh``).
    R : float
        The rod length [m]; sets the numerical tolerance.
    angle : float, keyword-only
        Degrees; see below.

    Returns
    -------
    (N,) bool

    Raises
    ------
    GridError
        ``R`` not a finite number > 0 (a ValueError).

    Notes
    -----
    A point is inside when

    - its closest surface point is (numerically) the point itself: distance under
      :attr:`Tolerances.eps` (the float32 precision of the surface's Warp queries); or
    - its closest surface point is not on the boundary (``distance_to_boundary`` of the closest
      point above the same tolerance): it projects onto the surface along the normal, so it is
      merely off the mesh (a few mm, where the extension's tessellation differs); or
    - its closest point is on the boundary but the offset (point - closest) is within ``angle`` of
      the face normal there: it sits above or below the boundary edge, not beyond it.

    A point beyond the boundary (on the extension band) is off the surface *tangentially*: its
    closest point lies on a boundary edge and the offset leans away from the normal, so it is
    outside; so is a point with no surface within the bounding-box diagonal. A closed surface has
    nothing outside: all True.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    R = positive(R, "R", "inside")
    n = len(points)
    if not surface.boundary_loops or not n:
        return np.ones(n, dtype=bool)
    closest, dist, face = surface.closest_point(points)
    eps = Tolerances.of(surface, R).eps
    hit = face >= 0
    result = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(hit)
    if not len(idx):
        return result
    c, d = closest[idx], dist[idx]
    offset = points[idx] - c
    normal = surface.mesh.face_normals[face[idx]]
    along = np.abs(np.einsum("ij,ij->i", offset, normal)) >= math.cos(math.radians(angle)) * d
    result[idx] = (d <= eps) | along
    result[idx[~result[idx]]] = _foot_off_boundary(surface, points[idx], c, d, ~result[idx], eps)
    return result


def _foot_off_boundary(surface, points, closest, d, ask, eps: float) -> np.ndarray:
    """For the points ``ask`` (a mask), whether their closest surface point lies off the boundary
    (``distance_to_boundary`` above ``eps``).

    The closest point lies within ``d`` of its point, so its distance to the boundary polylines is
    at least the point's less ``d``: where a cheap lower bound of that already clears ``2 eps``
    (``eps`` of margin, far above float64 rounding), the answer is yes without the query."""
    loops = [np.asarray(lp, dtype=np.float64) for lp in surface.boundary_loops]
    box_lo, box_hi = _segment_boxes(np.concatenate(loops), np.concatenate([np.roll(lp, -1, axis=0) for lp in loops]))
    rows = np.flatnonzero(ask)
    clear = _distance_bound(points[rows], box_lo, box_hi) - d[rows] > 2.0 * eps
    off = np.ones(len(rows), dtype=bool)
    query = rows[~clear]
    off[~clear] = np.asarray(surface.distance_to_boundary(closest[query]), dtype=np.float64) > eps
    return off


@dataclass
class NodeSides:
    """The classification of the grid nodes against the boundary.

    Attributes
    ----------
    inside : (N,) bool
        Inside the true surface or on its boundary.
    on : (N,) bool
        On the boundary (within :attr:`Tolerances.on`).
    distance : (N,) float64
        Distance to the boundary polylines [m]; inf beyond the reach that was asked for.
    topo : (N, 3) float64
        The positions the topology is computed with [m]: the nodes on the boundary nudged
        ``2 on`` inward, so a boundary through a node or along a rod is not a special case.
    reclassified : int
        Nodes near the boundary where the side test overrode :func:`inside`.
    """

    inside: np.ndarray
    on: np.ndarray
    distance: np.ndarray
    topo: np.ndarray
    reclassified: int


def classify_nodes(X, surface, loops: BoundaryLoops, R: float, tol: Tolerances, *,
                   reach: float = math.inf, hints=None) -> NodeSides:
    """Classify the nodes ``X`` (N, 3) [m] (see :class:`NodeSides` and the module notes).

    Only nodes that may lie within ``reach`` [m] of the boundary (at least ``SIDE_BAND R``) are
    measured; the others get distance inf: what they are is :func:`inside`'s answer alone.
    ``hints`` (``band.NodeBounds``: per node a lower bound of the distance to the boundary and
    whether :func:`inside` is proven True) spare the measuring of nodes bound to lie beyond
    ``reach`` and the asking of :func:`inside` where its answer is known."""
    N = len(X)
    limit = max(reach, SIDE_BAND * R) + tol.eps
    if hints is None:
        band = np.flatnonzero(loops.distance_bound(X) <= limit)
    else:
        band = np.flatnonzero(hints.lower <= limit)
        band = band[loops.distance_bound(X[band]) <= limit]
    side, seg, u = np.full(N, np.inf), np.zeros(N, np.int64), np.zeros(N)
    side[band], seg[band], u[band], _ = loops.side(X[band])
    dist = np.abs(side)
    if hints is None:
        cls = inside(X, surface, R)
    else:
        cls = np.ones(N, dtype=bool)
        cls[~hints.proven] = inside(X[~hints.proven], surface, R)
    on = dist <= tol.on
    near = (dist < SIDE_BAND * R) & ~on
    reclassified = int(np.count_nonzero(cls[near] != (side[near] < 0)))
    cls[near] = side[near] < 0
    cls[on] = True
    topo = X.copy()
    topo[on] -= 2.0 * tol.on * loops.outward(seg[on], u[on])
    return NodeSides(inside=cls, on=on, distance=dist, topo=topo, reclassified=reclassified)


def classify_points(points, surface, loops: BoundaryLoops, R: float, tol: Tolerances) -> np.ndarray:
    """(M,) bool: the rule of :func:`classify_nodes` for other points (inside or on the boundary)."""
    s, _, _, _ = loops.side(points)
    c = inside(points, surface, R)
    d = np.abs(s)
    c[d < SIDE_BAND * R] = s[d < SIDE_BAND * R] < 0
    c[d <= tol.on] = True
    return c


def boundary_loops(surface, corner_angle: float, window: float) -> BoundaryLoops:
    """The :class:`BoundaryLoops` of `surface` at these corner settings, built once per surface
    (``Surface.derived``) and device (their segment index runs on it): trimming and each round of
    boundary spacing ask for the same loops."""
    return surface.derived(f"boundary loops {float(corner_angle)!r} {float(window)!r} {surface.device.alias}",
                           lambda: BoundaryLoops(surface, corner_angle, window))
