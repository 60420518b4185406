"""Trimming a grown grid at the true surface boundary (DESIGN.md, "Boundaries").

The grid grows on the surface extended 2-3 R beyond its boundary, so it covers the true surface and
spills over it. :func:`trim` cuts it back at the true boundary, automatically, where the paper
works by hand:

1. every node is classified inside / outside the true surface (:func:`inside`, refined near the
   boundary, see the notes of :func:`trim`);
2. where a rod crosses a boundary loop a boundary node is placed, on the boundary polyline; the rod
   keeps its inside piece(s);
3. between consecutive boundary nodes of a loop a boundary rod follows the boundary as a straight
   chord, through a node at every sharp corner of the loop (a square's corner);
4. everything outside is dropped; a face cut by the boundary becomes the polygon of its inside
   part (inside nodes, boundary nodes, corner nodes), triangulated into ``Grid.boundary_faces``;
   whole faces stay in ``Grid.faces``;
5. boundary nodes closer than ``merge * R`` to a neighbour are merged with it (an inside node snaps
   onto the boundary node), faces that collapse are dropped, polygons re-triangulated.

The grid is returned as a new :class:`~warpgrid.grid.Grid` with ``boundary_faces`` and
``meta["trim"]``; :func:`inside` is the classification on its own.

Everything is numpy, vectorised where it matters (nearest boundary points, rod-boundary crossings);
the per-face polygon walk and the merge loop are Python over the boundary band only.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

__all__ = ["CORNER_ANGLE", "INSIDE_ANGLE", "inside", "trim"]

INSIDE_ANGLE = 14.0
"""Degrees: a node whose offset from its closest surface point (on the boundary) is within this
angle of the surface normal is inside (it is just off the mesh, not beyond its edge)."""

CORNER_ANGLE = 30.0
"""Degrees: a boundary polyline vertex where the boundary turns by at least this much is a corner;
the trimmed grid gets a node there."""

CORNER_WINDOW = 0.25
"""The turning at a boundary vertex is measured between the points this far (times R) along the
loop before and after it."""

_SPAN_SLACK = 0.05  # crossings this far (fraction of the rod) past a rod end may repair a parity
_CHUNK = 1 << 20  # point-segment pairs per block in the vectorised distance computations


# ---- tolerances ---------------------------------------------------------------------------------


def _tolerance(surface, R: float) -> float:
    """'Numerically on the surface' [m]: closest points come from float32 Warp queries in the
    surface's recentred frame, about 1e-7 of its size, so the floor is 1e-6 of R and of the
    bounding-box diagonal."""
    return max(1e-6 * R, 1e-6 * float(getattr(surface, "diagonal", 0.0)))


# ---- the boundary polylines ---------------------------------------------------------------------


class _Boundary:
    """The boundary loops of a surface as segments, oriented with the surface on their left (seen
    from the surface normal), with per-segment normals, outward directions and corner flags."""

    def __init__(self, surface, corner_angle: float, window: float):
        loops = [np.asarray(lp, dtype=np.float64) for lp in surface.boundary_loops if len(lp) >= 3]
        normals = surface.mesh.face_normals
        fixed = []
        for lp in loops:
            p, q = lp, np.roll(lp, -1, axis=0)
            mid = 0.5 * (p + q)
            _, _, face = surface.closest_point(mid)
            face = np.where(face < 0, 0, face)
            n = normals[face]
            centroid = surface.vertices[surface.faces[face]].mean(axis=1)
            vote = np.einsum("ij,ij->", centroid - mid, np.cross(n, q - p))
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
        _, _, face = surface.closest_point(0.5 * (P + Q)) if len(P) else (None, None, np.zeros(0, int))
        n = normals[np.where(face < 0, 0, face)] if len(P) else np.zeros((0, 3))
        self.n = n
        out = np.cross(self.D, n)
        self.out = out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)
        vout = self.out[self.prev] + self.out
        self.vout = vout / np.maximum(np.linalg.norm(vout, axis=1, keepdims=True), 1e-300)
        # vertex i (the start of segment i) is a corner where the boundary turns by corner_angle
        # over +-window of arc length: a jagged tessellation has no corners, a chamfered or
        # rounded corner one (at its sharpest vertex)
        self.corner = np.concatenate(
            [_corners(lp, corner_angle, window) for lp in fixed]) if fixed else np.zeros(0, bool)
        self.corners_of = [np.flatnonzero(self.corner[s : s + c]) for s, c in zip(start, count, strict=True)]
        self.lo = np.minimum(P, Q)
        self.hi = np.maximum(P, Q)

    def nearest(self, x):
        """Nearest boundary point of each point: (distance, segment, u in [0, 1], point)."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        m = len(x)
        dist, seg, u = np.full(m, np.inf), np.zeros(m, np.int64), np.zeros(m)
        if not len(self.P) or not m:
            return dist, seg, u, x.copy()
        inv = 1.0 / np.maximum(self.len2, 1e-300)
        step = max(1, _CHUNK // len(self.P))
        for s in range(0, m, step):
            ap = x[s : s + step, None, :] - self.P[None]
            t = np.clip(np.einsum("msk,sk->ms", ap, self.D) * inv, 0.0, 1.0)
            d2 = np.einsum("msk,msk->ms", ap - t[..., None] * self.D, ap - t[..., None] * self.D)
            j = np.argmin(d2, axis=1)
            rows = np.arange(len(j))
            dist[s : s + step] = np.sqrt(d2[rows, j])
            seg[s : s + step], u[s : s + step] = j, t[rows, j]
        return dist, seg, u, self.P[seg] + u[:, None] * self.D[seg]

    def outward(self, seg, u):
        """Outward tangent direction at boundary points (segment, u): the segment's, or at a vertex
        the mean of its two segments' (the pseudo-normal that makes the side test exact in 2D)."""
        out = self.out[seg].copy()
        at_start, at_end = u <= 1e-12, u >= 1.0 - 1e-12
        out[at_start] = self.vout[seg[at_start]]
        out[at_end] = self.vout[self.next[seg[at_end]]]
        return out

    def side(self, x):
        """Signed distance to the boundary [m]: < 0 on the surface side, and the nearest-point data."""
        dist, seg, u, c = self.nearest(x)
        s = np.einsum("ij,ij->i", np.asarray(x, dtype=np.float64).reshape(-1, 3) - c, self.outward(seg, u))
        return np.where(s > 0, dist, -dist), seg, u, c

    def corners_between(self, loop: int, p0: float, p1: float) -> list[int]:
        """Global vertex indices of the corners strictly between loop positions p0 and p1, going
        forward along the loop (wrapping around)."""
        k = int(self.count[loop])
        span = (p1 - p0) % k
        local = self.corners_of[loop]
        if not len(local):
            return []
        ahead = (local - p0) % k
        keep = (ahead > 1e-9) & (ahead < span - 1e-9)
        order = np.argsort(ahead[keep])
        return (self.start[loop] + local[keep][order]).tolist()


def _corners(loop, corner_angle: float, window: float) -> np.ndarray:
    """(K,) bool: the vertices of a closed polyline (K, 3) where it turns by at least
    ``corner_angle`` degrees between the points ``window`` before and after along it, each the
    sharpest within ``window`` of it."""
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

    Notes
    -----
    A point is inside when

    - its closest surface point is (numerically) the point itself: distance under
      ``max(1e-6 R, 1e-6 diagonal)`` (the float32 precision of the surface's Warp queries); or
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
    R = float(R)
    if not R > 0.0:
        raise ValueError(f"inside: R must be > 0, got {R}")
    n = len(points)
    if not surface.boundary_loops or not n:
        return np.ones(n, dtype=bool)
    closest, dist, face = surface.closest_point(points)
    eps = _tolerance(surface, R)
    hit = face >= 0
    result = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(hit)
    if not len(idx):
        return result
    c, d = closest[idx], dist[idx]
    foot = np.asarray(surface.distance_to_boundary(c), dtype=np.float64)
    offset = points[idx] - c
    normal = surface.mesh.face_normals[face[idx]]
    along = np.abs(np.einsum("ij,ij->i", offset, normal)) >= math.cos(math.radians(angle)) * d
    result[idx] = (d <= eps) | (foot > eps) | along
    return result


# ---- polygons -----------------------------------------------------------------------------------


def _frame(normal) -> np.ndarray:
    """(2, 3): unit vectors e1, e2 with (e1, e2, normal) right-handed."""
    nx, ny, nz = (float(c) for c in normal)
    hx, hy, hz = (1.0, 0.0, 0.0) if abs(nx) < 0.9 else (0.0, 1.0, 0.0)
    ax, ay, az = hy * nz - hz * ny, hz * nx - hx * nz, hx * ny - hy * nx
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / norm, ay / norm, az / norm
    return np.array([[ax, ay, az], [ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax]])


def _newell(pts):
    """Unit Newell normal of a polygon (K, 3)."""
    n = np.cross(pts, np.roll(pts, -1, axis=0)).sum(axis=0)
    norm = np.linalg.norm(n)
    return n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])


def _cross2(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _crossings(xy, first_only=False) -> list:
    """Pairs (i, j) of non-adjacent edges of the closed polygon xy (edge i from point i to i + 1)
    that cross or touch."""
    k = len(xy)
    found = []
    if k <= 3:
        return found
    for i in range(k):
        a, b = xy[i], xy[(i + 1) % k]
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue
            c, d = xy[j], xy[(j + 1) % k]
            o1, o2 = _cross2(a, b, c), _cross2(a, b, d)
            o3, o4 = _cross2(c, d, a), _cross2(c, d, b)
            if ((o1 > 0) != (o2 > 0) or o1 == 0 or o2 == 0) and ((o3 > 0) != (o4 > 0) or o3 == 0 or o4 == 0):
                # proper crossing, or touching: check the touching case by bounding boxes
                if (min(a[0], b[0]) <= max(c[0], d[0]) and min(c[0], d[0]) <= max(a[0], b[0])
                        and min(a[1], b[1]) <= max(c[1], d[1]) and min(c[1], d[1]) <= max(a[1], b[1])):
                    found.append((i, j))
                    if first_only:
                        return found
    return found


def _simple(xy) -> bool:
    """No two non-adjacent edges of the closed polygon meet."""
    return not _crossings(xy, first_only=True)


def _quality(p, q, r) -> float:
    """Qt = 4 sqrt(3) area / (sum of squared sides) of a 3D triangle: 1 equilateral, 0 flat."""
    u = [q[i] - p[i] for i in range(3)]
    v = [r[i] - p[i] for i in range(3)]
    w = [r[i] - q[i] for i in range(3)]
    cx, cy, cz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
    sq = sum(c * c for c in u) + sum(c * c for c in v) + sum(c * c for c in w)
    return 2.0 * math.sqrt(3.0) * math.sqrt(cx * cx + cy * cy + cz * cz) / sq if sq > 0 else 0.0


def _ear_clip(xy, tol, pts=None):
    """Triangulate a counter-clockwise simple polygon (K, 2): local index triples, or None. Of the
    ears at hand the best shaped (Qt of ``pts`` (K, 3), else of ``xy``) goes first, so points
    along a curved boundary do not end up in a sliver of their own."""
    pts = [(x, y, 0.0) for x, y in xy] if pts is None else pts
    idx = list(range(len(xy)))
    tris = []
    while len(idx) > 3:
        m = len(idx)
        best, best_q = None, -1.0
        for a in range(m):
            i0, i1, i2 = idx[a - 1], idx[a], idx[(a + 1) % m]
            if _cross2(xy[i0], xy[i1], xy[i2]) <= tol:
                continue
            blocked = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = xy[j]
                if (_cross2(xy[i0], xy[i1], p) >= -tol and _cross2(xy[i1], xy[i2], p) >= -tol
                        and _cross2(xy[i2], xy[i0], p) >= -tol):
                    blocked = True
                    break
            if not blocked:
                q = _quality(pts[i0], pts[i1], pts[i2])
                if q > best_q:
                    best, best_q = a, q
        if best is None:
            return None
        tris.append((idx[best - 1], idx[best], idx[(best + 1) % m]))
        idx.pop(best)
    if _cross2(xy[idx[0]], xy[idx[1]], xy[idx[2]]) > tol:
        tris.append(tuple(idx))
    return tris


def _best_triangulation(xy, tol, pts):
    """Triangulate a counter-clockwise simple polygon (K, 2) so that its worst triangle (Qt of
    ``pts`` (K, 3)) is as good as can be (dynamic programming over diagonals, O(K^3)): local
    index triples, or None."""
    k = len(xy)

    def left(a, b, c):
        return _cross2(xy[a], xy[b], xy[c]) > 0.0

    def left_on(a, b, c):
        return _cross2(xy[a], xy[b], xy[c]) >= 0.0

    def in_cone(a, b):
        a0, a1 = (a - 1) % k, (a + 1) % k
        if left_on(a, a1, a0):
            return left(a, b, a0) and left(b, a, a1)
        return not (left_on(a, b, a1) and left_on(b, a, a0))

    def diagonal(a, b):
        if (b - a) % k in (1, k - 1):
            return True
        if not (in_cone(a, b) and in_cone(b, a)):
            return False
        pa, pb = xy[a], xy[b]
        for i in range(k):
            j = (i + 1) % k
            if i in (a, b) or j in (a, b):
                continue
            pc, pd = xy[i], xy[j]
            o1, o2 = _cross2(pa, pb, pc), _cross2(pa, pb, pd)
            o3, o4 = _cross2(pc, pd, pa), _cross2(pc, pd, pb)
            if (o1 > 0) != (o2 > 0) and (o3 > 0) != (o4 > 0):
                return False
            if o1 == 0 or o2 == 0:  # a vertex on the diagonal's line: on the diagonal itself?
                for q, o in ((pc, o1), (pd, o2)):
                    if o == 0 and min(pa[0], pb[0]) <= q[0] <= max(pa[0], pb[0]) \
                            and min(pa[1], pb[1]) <= q[1] <= max(pa[1], pb[1]):
                        return False
        return True

    ok = [[diagonal(a, b) if a != b else False for b in range(k)] for a in range(k)]
    best = [[None] * k for _ in range(k)]  # (worst quality, split) of the chain a..b
    for span in range(2, k):
        for a in range(0, k - span):
            b = a + span
            if not ok[a][b]:
                continue
            top = None
            for m in range(a + 1, b):
                if not (ok[a][m] and ok[m][b]) or _cross2(xy[a], xy[m], xy[b]) <= tol:
                    continue
                worst = _quality(pts[a], pts[m], pts[b])
                for lo, hi in ((a, m), (m, b)):
                    if hi - lo >= 2:
                        if best[lo][hi] is None:
                            worst = None
                            break
                        worst = min(worst, best[lo][hi][0])
                if worst is not None and (top is None or worst > top[0]):
                    top = (worst, m)
            best[a][b] = top
    if best[0][k - 1] is None:
        return None
    tris, stack = [], [(0, k - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        m = best[a][b][1]
        tris.append((a, m, b))
        stack += [(a, m), (m, b)]
    return tris


def _project(ids, pos, normal):
    """The polygon ``ids`` in the plane normal to ``normal``: (K, 2) list of points and its signed
    area."""
    pts = pos[ids]
    xy = ((pts - pts[0]) @ _frame(normal).T).tolist()
    k = len(xy)
    area = 0.5 * sum(xy[i][0] * xy[(i + 1) % k][1] - xy[(i + 1) % k][0] * xy[i][1] for i in range(k))
    return xy, area


def _triangulate(ids, pos, normal, tol_area):
    """Triangles (node id triples) of the polygon ``ids`` seen from ``normal``, or None when it is
    not a simple counter-clockwise polygon of positive area."""
    if len(ids) < 3 or len(set(ids)) != len(ids):
        return None
    xy_list, area = _project(ids, pos, normal)
    if area <= tol_area:
        return None
    if len(ids) == 3:
        return [tuple(ids)]
    if not _simple(xy_list):
        return None
    pts = pos[ids].tolist()
    tris = _best_triangulation(xy_list, 2.0 * tol_area, pts) or _ear_clip(xy_list, 2.0 * tol_area, pts)
    if tris is None:
        return None
    total = sum(0.5 * _cross2(xy_list[a], xy_list[b], xy_list[c]) for a, b, c in tris)
    if abs(total - area) > 1e-6 * area:
        return None
    return [(ids[a], ids[b], ids[c]) for a, b, c in tris]


def _dissolve(p, polys, pos, normal, tol_area, is_boundary_rod):
    """Repair polygon ``p`` (one loop in ``polys[p]``) that a merge made cross itself: typically
    an inside node snapped onto the boundary beside a concave corner, whose rod to a neighbour
    now cuts across the corner. Find a crossing side that is not a boundary rod, shared (reversed)
    with another polygon of ``polys``; the union of the two, without that side, replaces them
    when it is a simple polygon of positive area. Returns (other polygon, union, (a, b)) or None."""
    ids = polys[p][0]
    xy, _ = _project(ids, pos, normal)
    k = len(ids)
    sides = sorted({i for pair in _crossings(xy) for i in pair})
    for i in sides:
        a, b = ids[i], ids[(i + 1) % k]
        if is_boundary_rod(a, b):
            continue
        for q, pieces in polys.items():
            if q == p or len(pieces) != 1:
                continue
            other = pieces[0]
            m = len(other)
            for j in range(m):
                if other[j] == b and other[(j + 1) % m] == a:
                    # p: ... a, b ...; q: ... b, a ...: walk p to a, q from a round to b, p on
                    path = [other[(j + 1 + t) % m] for t in range(1, m - 1)]
                    union = ids[: i + 1] + path + ids[i + 1 :]
                    if _triangulate(union, pos, normal, tol_area) is not None:
                        return q, union, (a, b)
    return None


def _splice(ids, i, other):
    """Union of polygon ``ids`` (side a -> b at i) and ``other`` (holding b -> a) across that side:
    ``ids`` up to a, ``other`` from a round to b, ``ids`` on from b; None without the side."""
    k, m = len(ids), len(other)
    a, b = ids[i], ids[(i + 1) % k]
    for j in range(m):
        if other[j] == b and other[(j + 1) % m] == a:
            path = [other[(j + 1 + t) % m] for t in range(1, m - 1)]
            return ids[: i + 1] + path + ids[i + 1 :]
    return None


def _sliver_chord(ids, pos, *, loose=False):
    """A sliver along the boundary has two sharp ends (interior angle under 90 degrees), the other
    corners nearly straight; when the ends are neighbours, the side between them is the chord the
    sliver hangs from: its index i (side ids[i] -> ids[i + 1]); else None (a folded sliver).
    Corners a hair apart (closer than 1e-3 of the perimeter, about to merge) count as one; with
    ``loose``, a sliver whose ends are neighbours only so returns -1."""
    pts = pos[ids]
    k = len(ids)
    perimeter = float(np.linalg.norm(pts - np.roll(pts, -1, axis=0), axis=1).sum())
    keep = [0]
    for i in range(1, k):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > 1e-3 * perimeter:
            keep.append(i)
    while len(keep) > 1 and np.linalg.norm(pts[keep[-1]] - pts[keep[0]]) <= 1e-3 * perimeter:
        keep.pop()
    if len(keep) < 3:
        return -1 if loose else None
    q = pts[keep]
    close = np.linalg.norm(q[:, None] - q[None], axis=2) <= 1e-3 * perimeter
    if close.sum() > len(keep):  # pinched: two corners about to merge split it
        return -1 if loose else None
    prev, nxt = np.roll(q, 1, axis=0) - q, np.roll(q, -1, axis=0) - q
    cos = np.einsum("ij,ij->i", prev, nxt) / np.maximum(
        np.linalg.norm(prev, axis=1) * np.linalg.norm(nxt, axis=1), 1e-300)
    sharp = np.flatnonzero(cos > 0.0)
    if len(sharp) != 2:
        return None
    n = len(keep)
    i, j = int(sharp[0]), int(sharp[1])
    if (i - j) % n == 1:
        i, j = j, i
    if (j - i) % n != 1:
        return None
    a, b = keep[i], keep[j]
    if (b - a) % k == 1:
        return a
    return -1 if loose else None


def _thin(ids, pos, area) -> bool:
    """A sliver: isoperimetric quotient 4 pi |area| / perimeter^2 under 1 %."""
    pts = pos[ids]
    perimeter = float(np.linalg.norm(pts - np.roll(pts, -1, axis=0), axis=1).sum())
    return 4.0 * math.pi * abs(area) < 0.01 * perimeter * perimeter


def _split(ids, s):
    """A cyclic vertex list in which ``s`` may now occur more than once (two of its corners were
    merged): the loops it pinches into, those of at least 3 vertices."""
    occ = [i for i, w in enumerate(ids) if w == s]
    if len(occ) <= 1:
        return [ids] if len(ids) >= 3 else []
    k = len(ids)
    loops = [_dedupe([ids[m % k] for m in range(a, b)]) for a, b in zip(occ, occ[1:] + [occ[0] + k], strict=True)]
    return [lp for lp in loops if len(lp) >= 3]


def _dedupe(ids):
    """Drop consecutive repeats of a cyclic vertex list."""
    out = [v for i, v in enumerate(ids) if v != ids[i - 1]] if len(ids) > 1 else list(ids)
    return out


# ---- trim ---------------------------------------------------------------------------------------


def trim(grid, surface, *, merge: float = 0.3, corner_angle: float = CORNER_ANGLE):
    """Trim a grid grown on an extended surface at the true surface's boundary.

    Parameters
    ----------
    grid : Grid
        Nodes on (an extension of) ``surface``; faces counter-clockwise seen from the surface normal
        (triangles or quads; a grid wound the other way is handled and keeps its winding). Trim an
        untrimmed grid: the ``boundary_faces`` of an input grid are not carried over.
    surface : Surface
        The true surface, world coordinates, with its ``boundary_loops``. Given an extended
        surface (``Surface.extended``), its ``core`` is the true one.
    merge : float, keyword-only
        In [0, 0.5): boundary nodes closer than ``merge * R`` to a neighbour are merged (see
        Notes). 0 merges only coincident nodes (closer than about 1e-4 R).
    corner_angle : float, keyword-only
        Degrees of turning that make a boundary polyline vertex a corner (default 30).

    Returns
    -------
    Grid
        A new grid (same method and R): the inside nodes (original order), then the boundary
        nodes (``rounds`` -1, lattice copied from the inside end of their rod); rods cut to their
        inside pieces (they keep their ``rod_rest``), boundary rods along every loop
        (``boundary_rods`` True, ``rod_rest`` R); whole faces in ``faces``, the clipped faces
        triangulated in ``boundary_faces``. ``meta["trim"]`` holds ``merge``, ``boundary_nodes``
        (nodes on the boundary), ``merged`` (merges done), ``dropped_nodes`` (input nodes removed),
        ``corner_nodes``, ``boundary_faces``, ``short_rods`` (rods at a boundary node still under
        ``merge R`` where a merge would have folded a face), ``removed_rods`` (see Notes),
        ``repaired_faces`` (faces clipped by the fallback polygon, see Notes) and
        ``reclassified`` (nodes near the boundary where the side test overrode :func:`inside`).
        A surface without boundary returns ``grid`` itself.

    Raises
    ------
    ValueError
        ``merge`` outside [0, 0.5).

    Notes
    -----
    Classification. Nodes farther than R from the boundary polylines are classified by
    :func:`inside`. Nearer ones use the side of the nearest boundary point: the sign of
    (node - nearest point) along the boundary's outward tangent there (at a polyline vertex the
    mean of its two segments' outward directions, which makes the test exact for plane polygons).
    This is the test the rod crossings are computed with, so nodes and crossings agree; where it
    differs from :func:`inside` (a node a hair beyond the edge but mostly off the mesh along the
    normal) it wins, and ``meta["trim"]["reclassified"]`` counts such nodes. Nodes within
    ``4 max(1e-6 R, 1e-6 diagonal)`` of the boundary count as on it (inside), and for the
    topology only are nudged inward by twice that, so a boundary through a node or along a rod is
    not a special case.

    Crossings. A rod crosses a boundary segment where the segment passes through the plane
    containing the rod and the surface normal, within the rod's span (half-open segment ends, so a
    polyline vertex on that plane counts once or not at all). The crossing point is on the
    boundary polyline. A rod may cross several times (a rod cutting off a square's corner with
    both ends outside keeps its middle piece; a rod with both ends inside that dips across a
    hole's corner loses its middle piece). Where the count disagrees with the end classes (round
    off), the crossing nearest a rod end is dropped or one just past the end added; with none at
    hand the crossing is found by bisection and snapped to the polyline.

    Faces. The boundary loops keep the surface on their left, so a loop piece inside a face runs
    from where it enters the face to where it leaves; walking the face outline counter-clockwise
    from each exit to the next entry, then along the loop piece (its corner nodes) to its exit,
    gives the inside polygon(s) of the face, counter-clockwise. A face whose loop pieces do not
    pair up (an inconsistency, not expected) falls back to the polygon of its inside nodes and
    crossings in outline order, counted in ``repaired_faces``. A hole smaller than a face, lying
    inside it without crossing its rods, is not cut out.

    Clipped polygons are triangulated for the best worst triangle (shape quality Qt in 3D, by
    dynamic programming over the diagonals; ear clipping as a fallback). The diagonals are no rods.

    Merging. Pairs closer than ``merge * R`` with a boundary node, along a rod or across a
    clipped polygon (a corner node beside an inside node), are contracted, shortest first: an
    inside node snaps onto the boundary node (it keeps its index, lattice and round and becomes
    a boundary node); two boundary nodes merge at their midpoint snapped onto the boundary, or at
    the corner when one is a corner node (corners never move). Faces that collapse are dropped.
    A contraction that would fold a face is skipped (counted in ``short_rods``; this happens
    beside concave corners, rarely), except where the fold is a rod now cutting across a concave
    corner: that rod goes (``removed_rods``) and its two faces become one polygon. A face that
    a merge flattens onto the boundary (a sliver between boundary nodes) goes, with the chord it
    hung from; the boundary then runs along its other sides. Duplicate rods are merged (a rod
    along the boundary is a boundary rod). Short rods between two inside nodes are the growth's
    and are left alone.
    """
    from .grid import Grid

    merge = float(merge)
    if not (0.0 <= merge < 0.5):
        raise ValueError(f"trim: merge must be in [0, 0.5), got {merge}")
    surface = getattr(surface, "core", surface)  # an extended surface is trimmed at its core
    if not surface.boundary_loops:
        return grid
    R = float(grid.R)
    X = np.asarray(grid.nodes, dtype=np.float64)
    N = len(X)
    rods_in = np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
    faces_in = np.asarray(grid.faces, dtype=np.int64)
    width = faces_in.shape[1] if faces_in.ndim == 2 and faces_in.size else 3
    faces_in = faces_in.reshape(-1, width)
    B = _Boundary(surface, corner_angle, CORNER_WINDOW * R)

    eps = _tolerance(surface, R)
    delta = 4.0 * eps
    coincident = max(1e-4 * R, 10.0 * delta)
    tol_area = 1e-10 * R * R

    # ---- 1. classification -------------------------------------------------------------------
    side, seg_b, u_b, _ = B.side(X)
    dist_b = np.abs(side)
    cls = inside(X, surface, R)
    on = dist_b <= delta
    near = (dist_b < R) & ~on
    reclassified = int(np.count_nonzero(cls[near] != (side[near] < 0)))
    cls[near] = side[near] < 0
    cls[on] = True
    topo = X.copy()
    topo[on] -= 2.0 * delta * B.outward(seg_b[on], u_b[on])

    def classify(points):
        s, _, _, _ = B.side(points)
        c = inside(points, surface, R)
        d = np.abs(s)
        c[d < R] = s[d < R] < 0
        c[d <= delta] = True
        return c

    # ---- faces: winding relative to the surface normal ------------------------------------
    F = len(faces_in)
    flip = False
    if F:
        pf = X[faces_in]
        fn = np.cross(pf, np.roll(pf, -1, axis=1)).sum(axis=1)
        centroid = pf.mean(axis=1)
        close = dist_b[faces_in].min(axis=1) < 2.0 * R
        if close.any():
            _, sg, _, _ = B.nearest(centroid[close])
            flip = float(np.einsum("ij,ij->", fn[close], B.n[sg])) < 0.0
    faces = faces_in[:, ::-1] if flip else faces_in

    # ---- edges: rods and face sides ----------------------------------------------------------
    E = len(rods_in)
    fe = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    every = np.concatenate([rods_in, fe])
    key = np.minimum(every[:, 0], every[:, 1]) * max(N, 1) + np.maximum(every[:, 0], every[:, 1])
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    edges = every[first]
    n_edges = len(edges)
    rod_edge = inverse[:E]
    face_edge = inverse[E:].reshape(F, width)
    face_fwd = edges[face_edge][..., 0] == faces
    left_face = np.full(n_edges, -1, dtype=np.int64)
    right_face = np.full(n_edges, -1, dtype=np.int64)
    face_ids = np.repeat(np.arange(F), width).reshape(F, width)
    left_face[face_edge[face_fwd]] = face_ids[face_fwd]
    right_face[face_edge[~face_fwd]] = face_ids[~face_fwd]
    is_rod = np.zeros(n_edges, dtype=bool)
    is_rod[rod_edge] = True
    rest_in = np.asarray(grid.rod_rest, dtype=np.float64)
    flag_in = np.asarray(grid.boundary_rods, dtype=bool)
    edge_rest = np.full(n_edges, R)
    edge_rest[rod_edge[::-1]] = rest_in[::-1]  # the first rod of an edge wins
    edge_flag = np.zeros(n_edges, dtype=bool)
    np.logical_or.at(edge_flag, rod_edge, flag_in)

    # ---- 2. crossings ------------------------------------------------------------------------
    ea, eb = edges[:, 0], edges[:, 1]
    A, Bq = topo[ea], topo[eb]
    L = np.linalg.norm(Bq - A, axis=1)
    need = cls[ea] != cls[eb]
    cand = np.flatnonzero((np.minimum(dist_b[ea], dist_b[eb]) <= L + 4.0 * delta) | need)
    cand = cand[L[cand] > 0]
    h_edge, h_t, h_seg, h_u, h_x, h_left = [], [], [], [], [], []
    if len(cand) and len(B.P):
        _, sg_mid, _, _ = B.nearest(0.5 * (A[cand] + Bq[cand]))
        normal_e = B.n[sg_mid]
        step = max(1, (4 * _CHUNK) // len(B.P))
        for s in range(0, len(cand), step):
            ce = cand[s : s + step]
            a, b, ne = A[ce], Bq[ce], normal_e[s : s + step]
            ab = b - a
            m = np.cross(ab, ne)
            m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-300)
            pad = (0.5 * L[ce] + 4.0 * delta)[:, None]
            lo, hi = np.minimum(a, b) - pad, np.maximum(a, b) + pad
            ok = np.all(B.lo[None] <= hi[:, None], axis=2) & np.all(B.hi[None] >= lo[:, None], axis=2)
            i, j = np.nonzero(ok)
            sp = np.einsum("ij,ij->i", B.P[j] - a[i], m[i])
            sq = np.einsum("ij,ij->i", B.Q[j] - a[i], m[i])
            crossing = (sp > 0) != (sq > 0)
            i, j, sp, sq = i[crossing], j[crossing], sp[crossing], sq[crossing]
            u = np.clip(sp / (sp - sq), 0.0, 1.0)
            xh = B.P[j] + u[:, None] * B.D[j]
            t = np.einsum("ij,ij->i", xh - a[i], ab[i]) / np.einsum("ij,ij->i", ab[i], ab[i])
            h = np.linalg.norm(xh - (a[i] + t[:, None] * ab[i]), axis=1)
            keep = (t >= -_SPAN_SLACK) & (t <= 1.0 + _SPAN_SLACK) & (h <= 0.5 * L[ce][i])
            h_edge.append(ce[i[keep]])
            h_t.append(t[keep])
            h_seg.append(j[keep])
            h_u.append(u[keep])
            h_x.append(xh[keep])
            h_left.append(sq[keep] < sp[keep])
    def cat(parts, shape):
        return np.concatenate(parts) if parts else np.zeros(shape)

    h_edge = cat(h_edge, (0,)).astype(np.int64)
    h_t, h_seg, h_u = cat(h_t, (0,)), cat(h_seg, (0,)).astype(np.int64), cat(h_u, (0,))
    h_x, h_left = cat(h_x, (0, 3)), cat(h_left, (0,)).astype(bool)

    # parity repair: the crossings inside the span must flip the class an odd number of times
    # exactly when the two ends differ
    order = np.lexsort((h_t, h_edge))
    h_edge, h_t, h_seg, h_u, h_x, h_left = (v[order] for v in (h_edge, h_t, h_seg, h_u, h_x, h_left))
    in_span = (h_t >= 0.0) & (h_t <= 1.0)
    count_in = np.bincount(h_edge[in_span], minlength=n_edges)
    bad = np.flatnonzero((count_in % 2 == 1) != need)
    starts = np.searchsorted(h_edge, bad, side="left")
    stops = np.searchsorted(h_edge, bad, side="right")
    fallback = []
    for e, s0, s1 in zip(bad.tolist(), starts.tolist(), stops.tolist(), strict=True):
        if s1 > s0:
            t = h_t[s0:s1]
            to_end = np.where(t < 0.0, -t, np.where(t > 1.0, t - 1.0, np.minimum(t, 1.0 - t)))
            k = s0 + int(np.argmin(to_end))
            in_span[k] = not in_span[k]
        elif need[e]:
            fallback.append(e)
    keep = in_span
    h_edge, h_t, h_seg, h_u, h_x, h_left = (v[keep] for v in (h_edge, h_t, h_seg, h_u, h_x, h_left))
    h_t = np.clip(h_t, 0.0, 1.0)
    if fallback:
        fb = np.array(fallback, dtype=np.int64)
        lo_t, hi_t = np.zeros(len(fb)), np.ones(len(fb))
        a_in = cls[ea[fb]]
        for _ in range(48):
            mid_t = 0.5 * (lo_t + hi_t)
            c = classify(A[fb] + mid_t[:, None] * (Bq[fb] - A[fb]))
            same = c == a_in
            lo_t, hi_t = np.where(same, mid_t, lo_t), np.where(same, hi_t, mid_t)
        t_fb = 0.5 * (lo_t + hi_t)
        _, sg, u, xh = B.nearest(A[fb] + t_fb[:, None] * (Bq[fb] - A[fb]))
        _, sg_mid, _, _ = B.nearest(0.5 * (A[fb] + Bq[fb]))
        m = np.cross(Bq[fb] - A[fb], B.n[sg_mid])
        left = np.einsum("ij,ij->i", B.D[sg], m) < 0
        h_edge = np.concatenate([h_edge, fb])
        h_t, h_seg, h_u = np.concatenate([h_t, t_fb]), np.concatenate([h_seg, sg]), np.concatenate([h_u, u])
        h_x, h_left = np.concatenate([h_x, xh]), np.concatenate([h_left, left])
        order = np.lexsort((h_t, h_edge))
        h_edge, h_t, h_seg, h_u, h_x, h_left = (v[order] for v in (h_edge, h_t, h_seg, h_u, h_x, h_left))
    H = len(h_edge)
    hit_node = N + np.arange(H)
    # a crossing at a corner vertex (a rod through the corner) is that corner's node
    at_start = (h_u <= 1e-9) & B.corner[h_seg]
    at_end = (h_u >= 1.0 - 1e-9) & B.corner[B.next[h_seg]]
    h_x[at_start] = B.P[h_seg[at_start]]
    h_x[at_end] = B.Q[h_seg[at_end]]
    h_at_corner = at_start | at_end
    entered = np.where(h_left, left_face[h_edge], right_face[h_edge])
    exited = np.where(h_left, right_face[h_edge], left_face[h_edge])

    # ---- 3. loop pieces between consecutive crossings: boundary rods and corners -------------
    h_loop = B.loop[h_seg] if H else np.zeros(0, np.int64)
    h_pos = B.local[h_seg] + h_u if H else np.zeros(0)
    along = np.lexsort((h_pos, h_loop))
    chain_next = {}
    chain_corners = {}
    corner_vertex = []
    corner_from = []
    unmatched = 0
    for loop in np.unique(h_loop).tolist():
        seq = along[h_loop[along] == loop].tolist()
        if len(seq) < 2:
            continue
        for i, h in enumerate(seq):
            g = seq[(i + 1) % len(seq)]
            f = entered[h]
            if f < 0 or exited[g] != f:
                unmatched += int(f >= 0 or exited[g] >= 0)
                continue
            chain_next[h] = g
            ids = []
            for v in B.corners_between(loop, h_pos[h], h_pos[g]):
                ids.append(N + H + len(corner_vertex))
                corner_vertex.append(v)
                corner_from.append(h)
            chain_corners[h] = ids
    C = len(corner_vertex)
    corner_vertex = np.array(corner_vertex, dtype=np.int64)

    # ---- node table ----------------------------------------------------------------------------
    M = N + H + C
    pos = np.concatenate([X, h_x, B.P[corner_vertex] if C else np.zeros((0, 3))])
    lat_in = np.asarray(grid.lattice, dtype=np.int64).reshape(N, 2)
    ha, hb = ea[h_edge], eb[h_edge]
    src = np.where(cls[ha], ha, np.where(cls[hb], hb, np.where(h_t < 0.5, ha, hb)))
    hit_lat = lat_in[src] if H else np.zeros((0, 2), np.int64)
    corner_lat = hit_lat[np.array(corner_from, dtype=np.int64)] if C else np.zeros((0, 2), np.int64)
    lattice = np.concatenate([lat_in, hit_lat, corner_lat])
    rounds = np.concatenate([np.asarray(grid.rounds, dtype=np.int64).reshape(N), np.full(H + C, -1)])
    orig = np.zeros(M, dtype=bool)
    orig[:N] = True
    bnd = np.ones(M, dtype=bool)
    bnd[:N] = on
    is_corner = np.zeros(M, dtype=bool)
    is_corner[N : N + H] = h_at_corner
    is_corner[N + H :] = True

    # ---- 4. faces: walk each cut face's outline ---------------------------------------------
    events = {}
    for h in range(H):
        e = h_edge[h]
        for f in (left_face[e], right_face[e]):
            if f >= 0:
                events.setdefault(int(f), []).append(h)
    polys, normals, regular = [], [], []  # regular: index into faces for whole faces, else -1
    repaired = 0
    face_has_events = np.zeros(F, dtype=bool)
    face_has_events[list(events)] = True
    whole = ~face_has_events & (cls[faces].all(axis=1) if F else np.zeros(0, dtype=bool))
    for f in np.flatnonzero(whole).tolist():
        polys.append(faces[f].tolist())
        normals.append(None)
        regular.append(f)
    for f, hs in events.items():
        verts = faces[f]
        ev = []
        for h in hs:
            k = int(np.flatnonzero(face_edge[f] == h_edge[h])[0])
            t = h_t[h] if face_fwd[f, k] else 1.0 - h_t[h]
            role = 1 if entered[h] == f else 0  # 1 entry, 0 exit
            ev.append((k + min(max(t, 1e-9), 1.0 - 1e-9), h, role))
        ev.sort()
        where = {h: i for i, (_, h, _) in enumerate(ev)}
        found, used, ok = [], set(), True
        for i0, (_, h0, r0) in enumerate(ev):
            if r0 != 0 or h0 in used:
                continue
            poly, i = [], i0
            for _ in range(len(ev) + 1):
                p, h, _ = ev[i]
                used.add(h)
                poly.append(int(hit_node[h]))
                j = (i + 1) % len(ev)
                pj = ev[j][0]
                span = (pj - p) % width if j != i else width
                first_k = math.floor(p) + 1
                for step in range(width + 1):
                    k = first_k + step
                    if k - p >= span:
                        break
                    v = int(verts[k % width])
                    if not cls[v]:
                        ok = False
                    poly.append(v)
                _, h2, r2 = ev[j]
                if r2 != 1 or h2 in used or h2 not in chain_next:
                    ok = False
                    break
                used.add(h2)
                poly.append(int(hit_node[h2]))
                poly += chain_corners[h2]
                g = chain_next[h2]
                if g not in where or ev[where[g]][2] != 0:
                    ok = False
                    break
                i = where[g]
                if i == i0:
                    break
                if g in used:
                    ok = False
                    break
            else:
                ok = False
            if not ok:
                break
            found.append(poly)
        if ok and len(used) != len(ev):
            ok = False
        if not ok:
            repaired += 1
            # fallback: inside nodes and crossings in outline order
            outline = [(float(k), int(verts[k])) for k in range(width) if cls[verts[k]]]
            outline += [(p, int(hit_node[h])) for p, h, _ in ev]
            found = [[v for _, v in sorted(outline)]]
        normal = _newell(X[verts])
        for poly in found:
            polys.append(poly)
            normals.append(normal)
            regular.append(-1)

    # ---- rods: inside pieces, and boundary rods along the loop pieces ------------------------
    rods, rests, flags = [], [], []
    no_hits = np.ones(n_edges, dtype=bool)
    no_hits[h_edge] = False
    plain = np.flatnonzero(is_rod & no_hits & cls[ea] & cls[eb])
    rods.append(edges[plain])
    rests.append(edge_rest[plain])
    flags.append(edge_flag[plain])
    cut = np.flatnonzero(is_rod & ~no_hits)
    starts = np.searchsorted(h_edge, cut, side="left")
    stops = np.searchsorted(h_edge, cut, side="right")
    pieces = []
    for e, s0, s1 in zip(cut.tolist(), starts.tolist(), stops.tolist(), strict=True):
        seq = [int(ea[e])] + hit_node[s0:s1].tolist() + [int(eb[e])]
        state = bool(cls[ea[e]])
        for k in range(len(seq) - 1):
            if state:
                pieces.append((seq[k], seq[k + 1], edge_rest[e], edge_flag[e]))
            state = not state
    chain_rods = []
    for h, g in chain_next.items():
        seq = [int(hit_node[h])] + chain_corners[h] + [int(hit_node[g])]
        chain_rods += [(seq[k], seq[k + 1], R, True) for k in range(len(seq) - 1)]
    for extra in (pieces, chain_rods):
        if extra:
            rods.append(np.array([p[:2] for p in extra], dtype=np.int64))
            rests.append(np.array([p[2] for p in extra], dtype=np.float64))
            flags.append(np.array([p[3] for p in extra], dtype=bool))
    rods = np.concatenate(rods).reshape(-1, 2)
    rests = np.concatenate(rests)
    flags = np.concatenate(flags)

    # ---- 5. merge ------------------------------------------------------------------------------
    rep = np.arange(M)
    incident = [set() for _ in range(M)]
    for p, poly in enumerate(polys):
        for v in poly:
            incident[v].add(p)
    alive = [True] * len(polys)
    threshold = max(merge * R, coincident)
    merged = 0
    refused = set()

    if F:  # Newell normals of the input faces, for the whole ones
        pf = X[faces]
        face_normal = np.cross(pf, np.roll(pf, -1, axis=1)).sum(axis=1)
        face_normal /= np.maximum(np.linalg.norm(face_normal, axis=1, keepdims=True), 1e-300)

    def ref_normal(p):
        if normals[p] is None:  # a whole face: its own normal
            normals[p] = face_normal[regular[p]]
        return normals[p]

    def flatten():
        while True:
            nxt = rep[rep]
            if np.array_equal(nxt, rep):
                return rep
            rep[:] = nxt

    node_rods = [[] for _ in range(M)]
    for k, (a, b) in enumerate(rods.tolist()):
        node_rods[a].append(k)
        node_rods[b].append(k)
    removed = np.zeros(len(rods), dtype=bool)

    def find(v):
        while rep[v] != v:
            v = rep[v]
        return v

    def rods_between(a, b):
        """Indices of the live rods joining a and b (their current representatives)."""
        return [k for k in node_rods[a] if not removed[k]
                and {find(int(rods[k, 0])), find(int(rods[k, 1]))} == {a, b}]

    def is_boundary_rod(a, b):
        return any(flags[k] for k in rods_between(a, b))

    def pairs():
        """Merge candidates: (length, u, v) for rods and for two corners of one polygon (a corner
        node beside an inside node has no rod to it), with a boundary node, under the threshold."""
        r = flatten()[rods[~removed]]
        r = r[r[:, 0] != r[:, 1]]
        length = np.linalg.norm(pos[r[:, 1]] - pos[r[:, 0]], axis=1)
        short = (length < threshold) & (bnd[r[:, 0]] | bnd[r[:, 1]])
        out = list(zip(length[short].tolist(), r[short, 0].tolist(), r[short, 1].tolist(), strict=True))
        for p, poly in enumerate(polys):
            if alive[p] and len(poly) > 3 and (regular[p] < 0 or bnd[poly].any()):
                pts = pos[poly]
                d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
                k = len(poly)
                for i, j in zip(*np.nonzero(d < threshold), strict=True):
                    if j > i + 1 and not (i == 0 and j == k - 1) and (bnd[poly[i]] or bnd[poly[j]]):
                        out.append((float(d[i, j]), poly[i], poly[j]))
        out.sort()
        return out

    for _ in range(64):
        touched, changed = set(), False
        refused.clear()  # what other merges changed may let a refused one through now
        for _, u, v in pairs():
            u, v = int(u), int(v)
            if u in touched or v in touched or (min(u, v), max(u, v)) in refused:
                continue
            # survivor: an input node before a corner before any other
            keep_u = (orig[u], is_corner[u], -u) >= (orig[v], is_corner[v], -v)
            s, o = (u, v) if keep_u else (v, u)
            if is_corner[s] or is_corner[o]:
                target = pos[s] if is_corner[s] else pos[o]
            elif bnd[s] and bnd[o]:
                target = B.nearest(0.5 * (pos[s] + pos[o]))[3][0]
            else:
                target = pos[s] if bnd[s] else pos[o]
            old = pos[s].copy()
            affected = sorted(p for p in incident[s] | incident[o] if alive[p])
            before = {p: _triangulate(polys[p], pos, ref_normal(p), tol_area) is not None for p in affected}
            pos[s] = target
            rep[o] = s  # tentatively, so rod look-ups see the merge; undone if refused
            node_rods[s] += node_rods[o]
            s_bnd = bnd[s] or bnd[o]
            new_polys = {p: _split(_dedupe([s if w == o else w for w in polys[p]]), s) for p in affected}

            def bad(p, ids, s=s, s_bnd=s_bnd, before=before):
                area = _project(ids, pos, ref_normal(p))[1]
                if all(s_bnd if w == s else bnd[w] for w in ids) and _thin(ids, pos, area):
                    # a sliver between boundary chords goes at the end, unless it folds back
                    return _sliver_chord(ids, pos, loose=True) is None
                # folding a face is refused; a sliver (already degenerate, e.g. between a node on
                # the boundary and its coincident crossing) may stay so until it collapses
                return area < -tol_area or (area > tol_area and before[p]
                                            and _triangulate(ids, pos, ref_normal(p), tol_area) is None)

            valid, dissolved = True, []
            for p in affected:
                if not any(bad(p, ids) for ids in new_polys[p]):
                    continue
                fix = _dissolve(p, new_polys, pos, ref_normal(p), tol_area, is_boundary_rod) \
                    if len(new_polys[p]) == 1 else None
                if fix is None:
                    valid = False
                    break
                q, union, edge = fix
                new_polys[p], new_polys[q] = [union], []
                dissolved.append(edge)
            if not valid:
                pos[s] = old
                rep[o] = o
                del node_rods[s][len(node_rods[s]) - len(node_rods[o]) :]
                refused.add((min(u, v), max(u, v)))
                continue
            for a, b in dissolved:  # the rod across a concave corner goes
                removed[rods_between(a, b)] = True
            bnd[s] = bnd[s] or bnd[o]
            is_corner[s] = is_corner[s] or is_corner[o]
            incident[s] |= incident[o]
            for p, pieces in new_polys.items():
                if not pieces:
                    alive[p] = False
                    continue
                if regular[p] >= 0 and (len(pieces) > 1 or len(pieces[0]) != width):
                    normals[p] = ref_normal(p)
                    regular[p] = -1
                polys[p] = pieces[0]
                for extra in pieces[1:]:
                    polys.append(extra)
                    normals.append(normals[p])
                    regular.append(-1)
                    alive.append(True)
                    for w in extra:
                        incident[w].add(len(polys) - 1)
            touched.update((u, v))
            merged += 1
            changed = True
        if not changed:
            break

    # ---- output ------------------------------------------------------------------------------
    final = flatten().copy()
    dropped_faces = 0

    def sides(ids):
        return [min(x, y) * M + max(x, y) for x, y in zip(ids, ids[1:] + ids[:1], strict=True)]

    kept, slivers = [], []  # kept: [ids, normal, whole]
    for p, poly in enumerate(polys):
        if not alive[p]:
            continue
        ids = _dedupe([int(final[w]) for w in poly])
        if regular[p] >= 0 and len(ids) == width:
            kept.append([ids, ref_normal(p), True])
            continue
        if len(ids) < 3:
            continue
        if bnd[ids].all() and _thin(ids, pos, _project(ids, pos, ref_normal(p))[1]):
            slivers.append(ids)
        else:
            kept.append([ids, ref_normal(p), False])
    # a sliver between boundary chords (an inside node snapped onto the boundary between two
    # boundary nodes, or moved along it): the boundary now runs along its path, not its chord.
    # Its chord goes; the face across the chord, if any, takes the path in.
    chords = set()
    side_of = {}
    for n_k, (ids, _, _) in enumerate(kept):
        for i in range(len(ids)):
            side_of[ids[i], ids[(i + 1) % len(ids)]] = n_k
    for ids in slivers:
        i = _sliver_chord(ids, pos)
        if i is None or i < 0:
            continue
        a, b = ids[i], ids[(i + 1) % len(ids)]
        chords.add(min(a, b) * M + max(a, b))
        n_k = side_of.get((b, a))
        if n_k is not None:
            union = _splice(kept[n_k][0], kept[n_k][0].index(b), ids[i + 1 :] + ids[: i + 1])
            if union is not None and len(set(union)) == len(union):
                kept[n_k] = [union, kept[n_k][1], False]
                for j in range(len(union)):
                    side_of[union[j], union[(j + 1) % len(union)]] = n_k
    whole_faces, tris, outlines = [], [], []
    for ids, normal, whole in kept:
        if whole:
            whole_faces.append(ids)
            outlines.append(ids)
            continue
        got = _triangulate(ids, pos, normal, tol_area)
        if got is None:
            dropped_faces += int(abs(_project(ids, pos, normal)[1]) > 1e-6 * R * R)  # zero-area ones quietly
            continue
        tris += got
        outlines.append(ids)
    rods = final[rods]
    live = (rods[:, 0] != rods[:, 1]) & ~removed
    rods, rests, flags = rods[live], rests[live], flags[live]
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    gone = np.isin(key, np.array(sorted(chords), dtype=np.int64))
    rods, rests, flags, key = rods[~gone], rests[~gone], flags[~gone], key[~gone]
    side_keys, side_uses = np.unique(np.array([k for ids in outlines for k in sides(ids)], dtype=np.int64),
                                     return_counts=True)
    slot = np.clip(np.searchsorted(side_keys, key), 0, max(len(side_keys) - 1, 0))
    uses = np.where(side_keys[slot] == key, side_uses[slot], 0) if len(side_keys) else np.zeros(len(key), np.int64)
    # a rod with one face and both ends on the boundary, running along it, is a boundary rod
    # (a lattice rod on the boundary line, the sides of a dropped sliver)
    along = np.flatnonzero((uses == 1) & bnd[rods[:, 0]] & bnd[rods[:, 1]] & ~flags)
    if len(along):
        ends = pos[rods[along]]
        gap = B.nearest(ends.mean(axis=1))[0]
        flags[along[gap <= 0.1 * np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1) + delta]] = True
    _, once = np.unique(key, return_index=True)
    length = np.linalg.norm(pos[rods[once, 1]] - pos[rods[once, 0]], axis=1)
    short_rods = int(np.count_nonzero((length < merge * R) & (bnd[rods[once, 0]] | bnd[rods[once, 1]])))
    used = np.zeros(M, dtype=bool)
    used[rods.ravel()] = True
    for poly in whole_faces:
        used[poly] = True
    for tri in tris:
        used[list(tri)] = True
    used[:N] |= cls & (final[:N] == np.arange(N))
    used &= final == np.arange(M)
    new_index = np.full(M, -1, dtype=np.int64)
    new_index[used] = np.arange(int(used.sum()))
    rods = new_index[rods]
    # duplicate rods: one each, a boundary rod if any copy is one (then its rest is R)
    key = np.minimum(rods[:, 0], rods[:, 1]) * M + np.maximum(rods[:, 0], rods[:, 1])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    inv = inv.ravel()
    dup_flag = np.zeros(len(first), dtype=bool)
    np.logical_or.at(dup_flag, inv, flags)
    out_rods = rods[first]
    out_rest = np.where(dup_flag, R, rests[first])
    order = np.argsort(first, kind="stable")
    out_rods, out_rest, dup_flag = out_rods[order], out_rest[order], dup_flag[order]
    out_faces = new_index[np.array(whole_faces, dtype=np.int64).reshape(-1, width)]
    out_tris = new_index[np.array(tris, dtype=np.int64).reshape(-1, 3)]
    if flip:
        out_faces, out_tris = out_faces[:, ::-1], out_tris[:, ::-1]
    if repaired or dropped_faces or unmatched:
        warnings.warn(
            f"trim: {repaired} faces clipped by the fallback polygon, {dropped_faces} dropped as "
            f"invalid, {unmatched} loop pieces without a matching face",
            stacklevel=2,
        )
    meta = dict(grid.meta)
    meta["trim"] = {
        "merge": merge,
        "boundary_nodes": int(np.count_nonzero(bnd[used])),
        "merged": int(merged),
        "dropped_nodes": int(N - np.count_nonzero(used[:N])),
        "corner_nodes": int(np.count_nonzero(is_corner[used])),
        "boundary_faces": len(out_tris),
        "short_rods": short_rods,
        "removed_rods": int(np.count_nonzero(removed)) + int(np.count_nonzero(gone)),
        "repaired_faces": int(repaired),
        "reclassified": reclassified,
    }
    return Grid(
        nodes=pos[used],
        rods=out_rods,
        faces=out_faces,
        R=grid.R,
        rod_rest=out_rest,
        lattice=lattice[used],
        rounds=rounds[used],
        boundary_rods=dup_flag,
        method=grid.method,
        meta=meta,
        boundary_faces=out_tris,
    )


