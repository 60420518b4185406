"""Planar polygons: projection onto a plane, orientation, self-crossings, triangle shape, triangulation.

A polygon is a sequence of K points, closed implicitly: edge ``i`` runs from point ``i`` to point
``i + 1`` (mod K). The plane routines take 2D points ``xy`` as a (K, 2) sequence (a list of
``[x, y]`` pairs is fastest; a numpy array works too) and work in float64 with scalar Python
arithmetic: the polygons here are small (a grid face cut by a boundary, a footprint), and every
predicate is evaluated by one function in one way, so two callers asking the same question get the
same answer, bit for bit.

Orientation is counter-clockwise positive: ``cross2(o, a, b) > 0`` when ``b`` lies left of the
line from ``o`` to ``a``, and a counter-clockwise polygon has a positive :func:`signed_area`.

Units: whatever the points are in (metres in warpgrid); areas in those units squared.

Example
-------
>>> square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
>>> signed_area(square), is_simple(square)
(1.0, True)
>>> triangulate(square, min_area=0.0)
[(0, 1, 3), (1, 2, 3)]
"""

from __future__ import annotations

import math

import numpy as np

from .vectors import cross

__all__ = [
    "best_triangulation",
    "cross2",
    "crossings",
    "ear_clip",
    "is_simple",
    "newell_normal",
    "newell_vectors",
    "self_intersection",
    "signed_area",
    "to_plane",
    "triangle_quality",
    "triangulate",
    "triangulate_polygons",
]


# ---- projection ---------------------------------------------------------------------------------


def _tangent_frame(normal) -> np.ndarray:
    """(2, 3): unit vectors e1, e2 with (e1, e2, normal) right-handed; ``normal`` a unit (3,).

    A private copy of the tangent frame (``warpgrid.geometry.vectors`` will hold the shared one;
    switching needs the same arithmetic, or the projected polygons move by rounding)."""
    nx, ny, nz = (float(c) for c in normal)
    hx, hy, hz = (1.0, 0.0, 0.0) if abs(nx) < 0.9 else (0.0, 1.0, 0.0)
    ax, ay, az = hy * nz - hz * ny, hz * nx - hx * nz, hx * ny - hy * nx
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / norm, ay / norm, az / norm
    return np.array([[ax, ay, az], [ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax]])


def to_plane(points, normal) -> np.ndarray:
    """A 3D polygon seen from ``normal``: its points in a plane frame, relative to the first one.

    Parameters
    ----------
    points : (K, 3) array_like
        The polygon [m].
    normal : (3,) array_like
        Unit normal of the plane to project on; the polygon is counter-clockwise in the result
        when it turns counter-clockwise about ``normal``.

    Returns
    -------
    (K, 2) float64 ndarray
        Plane coordinates [m]; point 0 at the origin.
    """
    points = np.asarray(points, dtype=np.float64)
    return (points - points[0]) @ _tangent_frame(normal).T


def newell_vectors(points) -> np.ndarray:
    """(..., 3) the Newell vectors of polygons (..., K, 3) (twice their vector areas): the sums of
    the cross products of consecutive corners, bit for bit
    ``np.cross(p, np.roll(p, -1, axis=-2)).sum(axis=-2)``."""
    p = np.asarray(points, dtype=np.float64)
    k = p.shape[-2]
    return cross(p, np.take(p, (np.arange(k) + 1) % k, axis=-2)).sum(axis=-2)


def newell_normal(points) -> np.ndarray:
    """Unit normal of a 3D polygon (K, 3) by Newell's method (exact for planar polygons, the mean
    plane of a warped one); (0, 0, 1) for a degenerate polygon of zero area."""
    n = newell_vectors(points)
    norm = np.linalg.norm(n)
    return n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])


# ---- orientation, area, crossings ---------------------------------------------------------------


def cross2(o, a, b) -> float:
    """Twice the signed area of the triangle (o, a, b) in the plane: > 0 counter-clockwise."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def signed_area(xy) -> float:
    """Signed area of the polygon (shoelace formula): > 0 counter-clockwise."""
    k = len(xy)
    return 0.5 * sum(xy[i][0] * xy[(i + 1) % k][1] - xy[(i + 1) % k][0] * xy[i][1] for i in range(k))


def _segments_meet(a, b, c, d) -> bool:
    """Segments ab and cd cross or touch: neither has both ends strictly on one side of the other's
    line, and their bounding boxes overlap (which settles the collinear case)."""
    o1, o2 = cross2(a, b, c), cross2(a, b, d)
    o3, o4 = cross2(c, d, a), cross2(c, d, b)
    if ((o1 > 0) != (o2 > 0) or o1 == 0 or o2 == 0) and ((o3 > 0) != (o4 > 0) or o3 == 0 or o4 == 0):
        return (min(a[0], b[0]) <= max(c[0], d[0]) and min(c[0], d[0]) <= max(a[0], b[0])
                and min(a[1], b[1]) <= max(c[1], d[1]) and min(c[1], d[1]) <= max(a[1], b[1]))
    return False


def crossings(xy, *, first_only: bool = False) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, of non-adjacent edges of the closed polygon ``xy`` that cross or touch.

    Exact predicates on the float64 coordinates (no tolerance): edges that only touch count, so a
    vertex lying on another edge is a crossing. In order of (i, j); with ``first_only`` the first
    pair only. Adjacent edges are not tested (see :func:`self_intersection` for an edge folding
    back onto its neighbour). Polygons of 3 points have no non-adjacent edges: []. Small polygons
    (a trimmed face) are tested pair by pair, large ones (a footprint) in numpy blocks, with the
    same arithmetic.
    """
    k = len(xy)
    found = []
    if k <= 3:
        return found
    if k > _SCALAR_CROSSINGS:
        return _crossings_blocked(np.asarray(xy, dtype=np.float64), first_only)
    for i in range(k):
        a, b = xy[i], xy[(i + 1) % k]
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue
            if _segments_meet(a, b, xy[j], xy[(j + 1) % k]):
                found.append((i, j))
                if first_only:
                    return found
    return found


_SCALAR_CROSSINGS = 32  # polygons with more vertices are tested in numpy blocks
_BLOCK_PAIRS = 1 << 20  # edge pairs per numpy block


def _cross2_array(o, a, b) -> np.ndarray:
    """:func:`cross2` over broadcast arrays (..., 2), the same operations in the same order."""
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _crossings_blocked(xy: np.ndarray, first_only: bool) -> list[tuple[int, int]]:
    """:func:`crossings` for a large polygon: the rule of :func:`_segments_meet`, vectorised."""
    k = len(xy)
    a, b = xy, np.roll(xy, -1, axis=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    j = np.arange(k)
    found = []
    step = max(1, _BLOCK_PAIRS // k)
    for s in range(0, k, step):
        i = np.arange(s, min(k, s + step))[:, None]
        o1, o2 = _cross2_array(a[i], b[i], a[None]), _cross2_array(a[i], b[i], b[None])
        o3, o4 = _cross2_array(a[None], b[None], a[i]), _cross2_array(a[None], b[None], b[i])
        meet = (((o1 > 0) != (o2 > 0)) | (o1 == 0) | (o2 == 0)) & (((o3 > 0) != (o4 > 0)) | (o3 == 0) | (o4 == 0))
        meet &= np.all((lo[i] <= hi[None]) & (lo[None] <= hi[i]), axis=-1)
        meet &= (j[None, :] >= i + 2) & ~((i == 0) & (j[None, :] == k - 1))
        rows, cols = np.nonzero(meet)
        found += [(int(s + r), int(c)) for r, c in zip(rows, cols)]
        if first_only and found:
            return found[:1]
    return found


def is_simple(xy) -> bool:
    """No two non-adjacent edges of the closed polygon meet (see :func:`crossings`)."""
    return not crossings(xy, first_only=True)


def self_intersection(xy) -> tuple[int, int] | None:
    """The first pair of edges that makes ``xy`` not simple, or None.

    First an edge folding straight back onto the next one (the two collinear, turning by 180
    degrees: ``(k, k + 1)``), then the first pair of :func:`crossings`. This is the test for a
    user polygon (a footprint): repeated consecutive points should be dropped before, as a
    zero-length edge makes its neighbours touch.
    """
    k = len(xy)
    for i in range(k):
        a, b, c = xy[i], xy[(i + 1) % k], xy[(i + 2) % k]
        if cross2(a, b, c) == 0 and (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]) < 0:
            return i, (i + 1) % k
    found = crossings(xy, first_only=True)
    return found[0] if found else None


# ---- triangles ----------------------------------------------------------------------------------

_QT_SCALE = 2.0 * math.sqrt(3.0)  # Qt = 4 sqrt(3) area / sum of squares, area = |cross| / 2


def triangle_quality(p, q, r) -> float:
    """Shape quality Qt = 4 sqrt(3) area / (sum of squared sides) of a 3D triangle (three (3,)
    points): 1 for an equilateral triangle, 0 for a flat one (or one of zero size)."""
    u0, u1, u2 = q[0] - p[0], q[1] - p[1], q[2] - p[2]
    v0, v1, v2 = r[0] - p[0], r[1] - p[1], r[2] - p[2]
    w0, w1, w2 = r[0] - q[0], r[1] - q[1], r[2] - q[2]
    cx, cy, cz = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
    sq = (u0 * u0 + u1 * u1 + u2 * u2) + (v0 * v0 + v1 * v1 + v2 * v2) + (w0 * w0 + w1 * w1 + w2 * w2)
    return _QT_SCALE * math.sqrt(cx * cx + cy * cy + cz * cz) / sq if sq > 0 else 0.0


def _in_ear(xy, i0, i1, i2, p, tol) -> bool:
    """Point p inside the triangle (i0, i1, i2) of ``xy`` or within ``tol`` (of cross2) of it."""
    return cross2(xy[i0], xy[i1], p) >= -tol and cross2(xy[i1], xy[i2], p) >= -tol and cross2(xy[i2], xy[i0], p) >= -tol


def ear_clip(xy, *, tol: float = 0.0, points=None, pick: str = "best", stuck: str = "fail",
             coincident_blocks: bool = True) -> list[tuple[int, int, int]] | None:
    """Triangulate a counter-clockwise simple polygon by clipping ears.

    Parameters
    ----------
    xy : (K, 2) sequence of float
        The polygon, counter-clockwise, K >= 3.
    tol : float, keyword-only
        Tolerance on ``cross2`` (twice a triangle's area, [m^2]): an ear needs ``cross2 > tol``;
        another vertex blocks it when it lies inside it or within ``tol`` of its sides (all three
        ``cross2 >= -tol``). 0: exact tests, a vertex on an ear's side blocks it.
    points : (K, 3) sequence, keyword-only
        3D positions of the vertices for the shape quality of ``pick="best"``; default the plane
        points at z = 0.
    pick : {"best", "first"}, keyword-only
        Which ear goes first: the best shaped of all ears at hand (:func:`triangle_quality`, the
        first of equals), so points along a curved side do not end up in a sliver of their own; or
        the first ear in vertex order (cheaper, no qualities).
    stuck : {"fail", "largest"}, keyword-only
        When rounding (or a polygon that is not simple and counter-clockwise) hides every ear:
        ``"fail"`` returns None, and the last three vertices make a triangle only when
        ``cross2 > tol`` (else they are left out and the triangles' area falls short, which a
        caller may check); ``"largest"`` clips the candidate of largest ``cross2`` anyway and
        always returns K - 2 triangles, some possibly degenerate.
    coincident_blocks : bool, keyword-only
        True: every other vertex may block an ear, also one at the same coordinates as an ear's
        corner (a polygon touching itself there); False: a vertex equal to one of the ear's corners
        (a pinched polygon visiting one point twice) does not block it.

    Returns
    -------
    list of (i, j, k) or None
        Local index triples, counter-clockwise; None only with ``stuck="fail"``.
    """
    xy = [(float(x), float(y)) for x, y in xy]
    pts = [(x, y, 0.0) for x, y in xy] if points is None else points
    idx = list(range(len(xy)))
    tris = []
    while len(idx) > 3:
        m = len(idx)
        chosen, best_q, largest, largest_area = None, -1.0, 0, -math.inf
        for a in range(m):
            i0, i1, i2 = idx[a - 1], idx[a], idx[(a + 1) % m]
            area = cross2(xy[i0], xy[i1], xy[i2])
            if area > largest_area:
                largest, largest_area = a, area
            if area <= tol:
                continue
            corners = (xy[i0], xy[i1], xy[i2])
            if any(_in_ear(xy, i0, i1, i2, xy[j], tol) for j in idx
                   if j not in (i0, i1, i2) and (coincident_blocks or xy[j] not in corners)):
                continue
            if pick == "first":
                chosen = a
                break
            q = triangle_quality(pts[i0], pts[i1], pts[i2])
            if q > best_q:
                chosen, best_q = a, q
        if chosen is None:
            if stuck == "fail":
                return None
            chosen = largest
        tris.append((idx[chosen - 1], idx[chosen], idx[(chosen + 1) % m]))
        idx.pop(chosen)
    if len(idx) == 3 and (stuck == "largest" or cross2(xy[idx[0]], xy[idx[1]], xy[idx[2]]) > tol):
        tris.append(tuple(idx))
    return tris


# ---- the best triangulation ---------------------------------------------------------------------


def _in_cone(xy, a, b) -> bool:
    """The segment from vertex a towards vertex b starts into the polygon's interior at a."""
    k = len(xy)
    a0, a1 = (a - 1) % k, (a + 1) % k
    if cross2(xy[a], xy[a1], xy[a0]) >= 0.0:  # a convex (or flat) vertex
        return cross2(xy[a], xy[b], xy[a0]) > 0.0 and cross2(xy[b], xy[a], xy[a1]) > 0.0
    return not (cross2(xy[a], xy[b], xy[a1]) >= 0.0 and cross2(xy[b], xy[a], xy[a0]) >= 0.0)


def _is_diagonal(xy, a, b) -> bool:
    """Vertices a and b see each other inside the polygon (a side counts): no edge crosses the
    segment ab and no vertex lies on it."""
    k = len(xy)
    if (b - a) % k in (1, k - 1):
        return True
    if not (_in_cone(xy, a, b) and _in_cone(xy, b, a)):
        return False
    pa, pb = xy[a], xy[b]
    for i in range(k):
        j = (i + 1) % k
        if i in (a, b) or j in (a, b):
            continue
        pc, pd = xy[i], xy[j]
        o1, o2 = cross2(pa, pb, pc), cross2(pa, pb, pd)
        o3, o4 = cross2(pc, pd, pa), cross2(pc, pd, pb)
        if (o1 > 0) != (o2 > 0) and (o3 > 0) != (o4 > 0):
            return False
        if o1 == 0 or o2 == 0:  # a vertex on the diagonal's line: on the diagonal itself?
            for q, o in ((pc, o1), (pd, o2)):
                if o == 0 and min(pa[0], pb[0]) <= q[0] <= max(pa[0], pb[0]) \
                        and min(pa[1], pb[1]) <= q[1] <= max(pa[1], pb[1]):
                    return False
    return True


def _best_split(xy, tol, pts, ok, best, a, b):
    """(worst quality, apex) of the best triangulation of the chain a..b closed by the diagonal
    ab, from those of its sub-chains (``best``); None when the chain cannot be triangulated."""
    top = None
    for m in range(a + 1, b):
        if not (ok[a][m] and ok[m][b]) or cross2(xy[a], xy[m], xy[b]) <= tol:
            continue
        worst = triangle_quality(pts[a], pts[m], pts[b])
        for lo, hi in ((a, m), (m, b)):
            if hi - lo >= 2:
                if best[lo][hi] is None:
                    worst = None
                    break
                worst = min(worst, best[lo][hi][0])
        if worst is not None and (top is None or worst > top[0]):
            top = (worst, m)
    return top


def _best_quad(xy, tol: float, pts) -> list[tuple[int, int, int]] | None:
    """:func:`best_triangulation` of a quadrilateral, its dynamic programming written out (a merge
    asks about thousands of quads): apex 1 across diagonal 1-3 first, then apex 2 across 0-2 where
    strictly better, with the same predicates (every side of a quad has an end on each diagonal,
    so :func:`_is_diagonal` tests the two cones only), the same qualities and the same ``min``."""
    top = None
    if (_in_cone(xy, 1, 3) and _in_cone(xy, 3, 1) and not cross2(xy[0], xy[1], xy[3]) <= tol
            and not cross2(xy[1], xy[2], xy[3]) <= tol):
        top = (min(triangle_quality(pts[0], pts[1], pts[3]), triangle_quality(pts[1], pts[2], pts[3])), 1)
    if (_in_cone(xy, 0, 2) and _in_cone(xy, 2, 0) and not cross2(xy[0], xy[2], xy[3]) <= tol
            and not cross2(xy[0], xy[1], xy[2]) <= tol):
        worst = min(triangle_quality(pts[0], pts[2], pts[3]), triangle_quality(pts[0], pts[1], pts[2]))
        if top is None or worst > top[0]:
            top = (worst, 2)
    if top is None:
        return None
    return [(0, 1, 3), (1, 2, 3)] if top[1] == 1 else [(0, 2, 3), (0, 1, 2)]


def best_triangulation(xy, tol: float, points) -> list[tuple[int, int, int]] | None:
    """Triangulate a counter-clockwise simple polygon so that its worst triangle is as good as can be.

    Dynamic programming over the diagonals, O(K^3) (Klincsek's minimax triangulation; written out
    for a quadrilateral, :func:`_best_quad`): every triangle (a, m, b) uses sides or diagonals
    only, has ``cross2 > tol`` and the smallest :func:`triangle_quality` of ``points`` over the
    triangles is maximal (the first apex of equals).

    Parameters
    ----------
    xy : (K, 2) sequence of float
        The polygon, counter-clockwise, simple, K >= 3.
    tol : float
        Tolerance on ``cross2`` [m^2]: flatter triangles are not used.
    points : (K, 3) sequence
        3D positions of the vertices [m], for the shape quality.

    Returns
    -------
    list of (i, j, k) or None
        Local index triples, counter-clockwise; None when no such triangulation exists.
    """
    return _best_quad(xy, tol, points) if len(xy) == 4 else _minimax(xy, tol, points)


def _minimax(xy, tol: float, points) -> list[tuple[int, int, int]] | None:
    """:func:`best_triangulation` by the dynamic programming, for any K >= 3."""
    k = len(xy)
    # only a < b is ever asked for (chains run forward): the lower half stays False
    ok = [[a < b and _is_diagonal(xy, a, b) for b in range(k)] for a in range(k)]
    best = [[None] * k for _ in range(k)]  # (worst quality, apex) of the chain a..b
    for span in range(2, k):
        for a in range(0, k - span):
            if ok[a][a + span]:
                best[a][a + span] = _best_split(xy, tol, points, ok, best, a, a + span)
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


def triangulate(xy, *, min_area: float, points=None) -> list[tuple[int, int, int]] | None:
    """Triangles of a simple counter-clockwise polygon, the worst as good as can be.

    :func:`best_triangulation`, with :func:`ear_clip` (best ear first) as the fallback, both with
    ``tol = 2 min_area`` on ``cross2``; the triangles' area must add up to the polygon's (to 1e-6).

    Parameters
    ----------
    xy : (K, 2) sequence of float
        The polygon in its plane [m].
    min_area : float, keyword-only
        [m^2]: a polygon of no more signed area (clockwise, flat) is refused, and triangles
        flatter than that are not used.
    points : (K, 3) sequence, keyword-only
        3D positions of the vertices for the shape quality; default the plane points at z = 0.

    Returns
    -------
    list of (i, j, k) or None
        Local index triples; None when the polygon is not simple, not counter-clockwise with
        area above ``min_area``, or cannot be triangulated so.
    """
    area = signed_area(xy)
    if area <= min_area:
        return None
    if len(xy) == 3:
        return [(0, 1, 2)]
    if not is_simple(xy):
        return None
    points = [(x, y, 0.0) for x, y in xy] if points is None else points
    tris = best_triangulation(xy, 2.0 * min_area, points) or ear_clip(xy, tol=2.0 * min_area, points=points)
    if tris is None:
        return None
    total = sum(0.5 * cross2(xy[a], xy[b], xy[c]) for a, b, c in tris)
    if abs(total - area) > 1e-6 * area:
        return None
    return tris


def triangulate_polygons(points, polygons) -> np.ndarray:
    """Triangles of 3D polygons (faces of a grid, clipped boundary panels), for areas and coverage.

    Each polygon is seen from its :func:`newell_normal` and split by :func:`triangulate` (the worst
    triangle as good as can be); one that it refuses (folded, flat) is split as a fan from its
    first vertex, so the triangles always cover every polygon.

    Parameters
    ----------
    points : (N, 3) array_like
        Vertex positions [m].
    polygons : sequence of (k,) int sequences, or an (F, k) int array
        Vertex indices of each polygon, k >= 3.

    Returns
    -------
    (T, 3) int64 ndarray
        Vertex index triples, polygon after polygon, each with its polygon's orientation.
    """
    points = np.asarray(points, dtype=np.float64)
    tris = []
    for ids in polygons:
        ids = [int(i) for i in ids]
        if len(ids) == 3:
            tris.append(ids)
            continue
        p = points[ids]
        local = triangulate(to_plane(p, newell_normal(p)).tolist(), min_area=0.0, points=p.tolist())
        local = local or [(0, k, k + 1) for k in range(1, len(ids) - 1)]
        tris += [[ids[a], ids[b], ids[c]] for a, b, c in local]
    return np.array(tris, dtype=np.int64).reshape(-1, 3)
