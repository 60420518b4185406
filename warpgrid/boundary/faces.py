"""Face polygons of a cut grid as cycles of node ids: triangulating them in their plane, and the
repairs merging needs (joining two faces across a side, slivers, pinched and repeated vertices).

The plane geometry is :mod:`warpgrid.geometry.polygons`; here a polygon is a list of node ids
into ``pos`` (M, 3) [m], seen from a reference ``normal`` (its face's Newell normal).
"""

from __future__ import annotations

import math

import numpy as np

# the tangent frame of to_plane, kept per normal (the same arithmetic, or the projections move by rounding)
from ..geometry.polygons import _tangent_frame, crossings, signed_area, to_plane, triangulate
from ..geometry.vectors import norms

__all__ = [
    "AREA_ROUNDING",
    "CONVEX_MARGIN",
    "SLIVER_QUOTIENT",
    "Projected",
    "Triangulations",
    "area_below",
    "clearly_convex",
    "dedupe",
    "dissolve",
    "distinct",
    "is_thin",
    "project",
    "sliver_chord",
    "splice",
    "split_pinched",
    "triangulate_ids",
]

SLIVER_QUOTIENT = 0.01
"""A polygon with isoperimetric quotient 4 pi area / perimeter^2 under this (1 %) is a sliver."""

_PINCH = 1e-3  # corners closer than this fraction of the perimeter are about to merge: one corner


def project(ids, pos, normal):
    """The polygon ``ids`` in the plane normal to ``normal``: (K, 2) list of [x, y] [m] and its
    signed area [m^2]."""
    xy = to_plane(pos[ids], normal).tolist()
    return xy, signed_area(xy)


def triangulate_ids(ids, pos, normal, tol_area: float):
    """Triangles (node id triples) of the polygon ``ids`` seen from ``normal``, the worst as good
    as can be (:func:`warpgrid.geometry.polygons.triangulate`); None when it repeats a node or is
    not a simple counter-clockwise polygon of area above ``tol_area`` [m^2]."""
    if len(ids) < 3:
        return None
    return _triangles(ids, *project(ids, pos, normal), pos[ids].tolist(), tol_area)


def _triangles(ids, xy, area: float, points, tol_area: float):
    """:func:`triangulate_ids` of the polygon ``ids`` (3 or more) from its :func:`project`
    (``xy``, ``area``) and its (K, 3) ``points``."""
    if area <= tol_area or not distinct(ids):
        return None
    if len(ids) == 3:
        return [tuple(ids)]
    tris = triangulate(xy, min_area=tol_area, points=points)
    return None if tris is None else [(ids[a], ids[b], ids[c]) for a, b, c in tris]


class Projected:
    """A polygon seen from its normal, as :class:`Triangulations` remembers it: ``xy`` and
    ``area`` as :func:`project` gives them, its (K, 3) ``points`` [m], and its ``triangles``
    (:func:`triangulate_ids`'s answer; ``Projected.UNSET`` until asked for)."""

    UNSET = object()
    __slots__ = ("xy", "area", "points", "triangles")

    def __init__(self, xy, area: float, points):
        self.xy, self.area, self.points, self.triangles = xy, area, points, Projected.UNSET


class Triangulations:
    """:func:`triangulate_ids` and :func:`project` with a memory: a polygon asked about again with
    the same nodes at the same positions, seen from the same normal, gets the same answer without
    the work (merging asks about the faces round a node at every contraction it tries, for their
    area and their triangles, and again at the end).

    Parameters
    ----------
    tol_area : float
        [m^2], as for :func:`triangulate_ids`.
    """

    def __init__(self, tol_area: float):
        self.tol_area = tol_area
        self._memo = {}  # (ids, their positions' bytes, normal's bytes) -> Projected
        self._frames = {}  # normal's bytes -> its tangent frame: a polygon's normal is its face's, met again and again

    def __call__(self, ids, pos, normal):
        """:func:`triangulate_ids` of the polygon, remembered; a triangle (three distinct nodes) told
        from its cross product (:func:`area_below`) wherever that settles it."""
        if len(ids) == 3 and distinct(ids):
            small = area_below(pos.take(ids, axis=0).tolist(), np.asarray(normal, dtype=np.float64).tolist(),
                               self.tol_area)
            if small is not None:
                return None if small else [tuple(ids)]
        return self.triangles(self.polygon(ids, pos, normal), ids)

    def area(self, ids, pos, normal) -> float:
        """The signed area [m^2] of the polygon ``ids`` seen from ``normal`` (:func:`project`'s)."""
        return self.polygon(ids, pos, normal).area

    def polygon(self, ids, pos, normal) -> Projected:
        """The polygon ``ids`` seen from ``normal``, remembered (the same arithmetic as
        :func:`project`: the tangent frame is to_plane's)."""
        points = pos[ids]
        nkey = np.asarray(normal, dtype=np.float64).tobytes()
        key = (tuple(ids), points.tobytes(), nkey)
        got = self._memo.get(key)
        if got is None:
            frame = self._frames.get(nkey)
            if frame is None:
                frame = self._frames[nkey] = _tangent_frame(normal)
            xy = ((points - points[0]) @ frame.T).tolist()
            got = self._memo[key] = Projected(xy, signed_area(xy), points)
        return got

    def triangles(self, polygon: Projected, ids):
        """:func:`triangulate_ids` of the polygon ``ids`` that :meth:`polygon` gave, remembered there."""
        if polygon.triangles is Projected.UNSET:
            polygon.triangles = None if len(ids) < 3 else _triangles(ids, polygon.xy, polygon.area,
                                                                      polygon.points.tolist(), self.tol_area)
        return polygon.triangles


AREA_ROUNDING = 1e-13
"""How far :func:`area_below`'s estimate of a triangle's area and :class:`Triangulations`' can part
by rounding, relative to ``|u|^2 + |v|^2`` (u, v its sides from its first corner): both take the
same u and v; the projection then rounds in two dot products with the tangent frame, two products
and a difference, the estimate in a cross product and a dot product with the normal (which the
frame's e1 x e2 is to a few ulp): some 20 ulp in all (under 1 ulp measured), kept 900."""


def area_below(points, normal, bound: float):
    """Whether the triangle ``points`` ((3, 3) list [m]) seen from the unit ``normal`` ((3,) list)
    has a signed area below ``bound`` [m^2], as :meth:`Triangulations.area` computes it, told from
    its cross product (no tangent frame, no projection): True or False; None when that lies within
    its rounding of ``bound`` (:data:`AREA_ROUNDING`) or the normal is no unit vector."""
    (ax, ay, az), (bx, by, bz), (cx, cy, cz) = points
    nx, ny, nz = normal
    if abs(nx * nx + ny * ny + nz * nz - 1.0) > 1e-9:
        return None
    ux, uy, uz, vx, vy, vz = bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az
    area = 0.5 * (nx * (uy * vz - uz * vy) + ny * (uz * vx - ux * vz) + nz * (ux * vy - uy * vx))
    slack = AREA_ROUNDING * (ux * ux + uy * uy + uz * uz + vx * vx + vy * vy + vz * vz)
    if area < bound - slack:
        return True
    if area > bound + slack:
        return False
    return None


CONVEX_MARGIN = 1e-6
""":func:`clearly_convex`'s margin on each corner's cross product, relative to the summed squared
sides: far above the rounding of any float64 evaluation of it (some 1e-13 of those), and enough
area for triangulate's check of its triangles' total (1e-6 of the area)."""


def clearly_convex(points, normal, tol: float) -> bool:
    """The quadrilateral ``points`` ((4, 3) list [m]) seen from the unit ``normal`` ((3,) list)
    turns left at every corner by a cross product (twice the corner triangle's area) above ``tol``
    [m^2] by a margin (:data:`CONVEX_MARGIN`), told from its sides in 3D. Then, of four distinct
    nodes, :func:`triangulate_ids` with ``tol_area = tol / 2`` gives triangles: each predicate it
    evaluates on the projection (the area, the two pairs of opposite sides, both diagonals' cones
    and triangles) is one of these four cross products, or a sum of two, evaluated otherwise."""
    nx, ny, nz = normal
    if len(points) != 4 or abs(nx * nx + ny * ny + nz * nz - 1.0) > 1e-9:
        return False
    sides = [(bx - ax, by - ay, bz - az) for (ax, ay, az), (bx, by, bz) in zip(points, points[1:] + points[:1])]
    bound = tol + CONVEX_MARGIN * sum(x * x + y * y + z * z for x, y, z in sides)
    for (ux, uy, uz), (vx, vy, vz) in zip(sides[-1:] + sides[:-1], sides):  # into and out of each corner
        if not nx * (uy * vz - uz * vy) + ny * (uz * vx - ux * vz) + nz * (ux * vy - uy * vx) > bound:  # NaN: no
            return False
    return True


def distinct(ids) -> bool:
    """The polygon ``ids`` visits no node twice."""
    return len(set(ids)) == len(ids)


def _unions(ids, i, other):
    """Each union of polygon ``ids`` (side a -> b at i) and ``other`` across a side b -> a of it:
    ``ids`` up to a, ``other`` from a round to b, ``ids`` on from b."""
    k, m = len(ids), len(other)
    a, b = ids[i], ids[(i + 1) % k]
    for j in range(m):
        if other[j] == b and other[(j + 1) % m] == a:
            path = [other[(j + 1 + t) % m] for t in range(1, m - 1)]
            yield ids[: i + 1] + path + ids[i + 1 :]


def splice(ids, i, other):
    """The union of polygon ``ids`` and ``other`` across side i of ``ids`` (see :func:`_unions`),
    or None when ``other`` does not hold that side reversed."""
    return next(_unions(ids, i, other), None)


def dissolve(p, polys: dict, pos, normal, tol_area: float, is_boundary_rod):
    """Repair polygon ``p`` (one loop in ``polys[p]``) that a merge made cross itself.

    Typically an inside node snapped onto the boundary beside a concave corner, whose rod to a
    neighbour now cuts across the corner. Find a crossing side that is not a boundary rod, shared
    (reversed) with another polygon of ``polys`` (polygon -> list of loops); the union of the two,
    without that side, replaces them when it is a simple polygon of positive area.

    Returns
    -------
    (other polygon, union, (a, b)) or None
        ``(a, b)`` the side that goes.
    """
    ids = polys[p][0]
    xy, _ = project(ids, pos, normal)
    k = len(ids)
    sides = sorted({i for pair in crossings(xy) for i in pair})
    for i in sides:
        a, b = ids[i], ids[(i + 1) % k]
        if is_boundary_rod(a, b):
            continue
        for q, pieces in polys.items():
            if q == p or len(pieces) != 1:
                continue
            for union in _unions(ids, i, pieces[0]):
                if triangulate_ids(union, pos, normal, tol_area) is not None:
                    return q, union, (a, b)
    return None


def _turned(a, k: int):
    """The rows of ``a`` (K, 3) from row k on, round: ``np.roll(a, -k, axis=0)`` for k = 1 or -1,
    without its overhead (this runs once or twice per polygon a merge judges)."""
    return np.concatenate((a[k:], a[:k]))


def _distinct_corners(pts, perimeter: float) -> list[int]:
    """Indices of the corners of a polygon (K, 3) with those within ``_PINCH`` of the perimeter of
    the previous kept one (or, at the end, of the first) dropped."""
    keep = [0]
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > _PINCH * perimeter:
            keep.append(i)
    while len(keep) > 1 and np.linalg.norm(pts[keep[-1]] - pts[keep[0]]) <= _PINCH * perimeter:
        keep.pop()
    return keep


def sliver_chord(ids, pos, *, loose: bool = False):
    """The side a sliver along the boundary hangs from.

    A sliver has two sharp ends (interior angle under 90 degrees), the other corners nearly
    straight; when the ends are neighbours, the side between them is the chord. Corners a hair
    apart (closer than 1e-3 of the perimeter, about to merge) count as one.

    Returns
    -------
    int or None
        Index i of the chord (side ``ids[i] -> ids[i + 1]``); None for a folded sliver; with
        ``loose``, -1 for a sliver whose ends are neighbours only once hair-close corners merge
        (or a pinched one).
    """
    pts = pos[ids]
    k = len(ids)
    perimeter = float(norms(pts - _turned(pts, 1)).sum())
    keep = _distinct_corners(pts, perimeter)
    if len(keep) < 3:
        return -1 if loose else None
    q = pts[keep]
    close = norms(q[:, None] - q[None]) <= _PINCH * perimeter
    if close.sum() > len(keep):  # pinched: two corners about to merge split it
        return -1 if loose else None
    prev, nxt = _turned(q, -1) - q, _turned(q, 1) - q
    cos = np.einsum("ij,ij->i", prev, nxt) / np.maximum(
        norms(prev) * norms(nxt), 1e-300)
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


def is_thin(ids, pos, area: float) -> bool:
    """The polygon ``ids`` of signed ``area`` [m^2] is a sliver (:data:`SLIVER_QUOTIENT`)."""
    pts = pos[ids]
    perimeter = float(norms(pts - _turned(pts, 1)).sum())
    return 4.0 * math.pi * abs(area) < SLIVER_QUOTIENT * perimeter * perimeter


def split_pinched(ids, s):
    """A cyclic vertex list in which ``s`` may now occur more than once (two of its corners were
    merged): the loops it pinches into, those of at least 3 vertices."""
    if ids.count(s) <= 1:  # the usual case, told without walking the list in Python
        return [ids] if len(ids) >= 3 else []
    occ = [i for i, w in enumerate(ids) if w == s]
    k = len(ids)
    loops = [dedupe([ids[m % k] for m in range(a, b)]) for a, b in zip(occ, occ[1:] + [occ[0] + k], strict=True)]
    return [lp for lp in loops if len(lp) >= 3]


def dedupe(ids):
    """Drop consecutive repeats of a cyclic vertex list."""
    return [v for i, v in enumerate(ids) if v != ids[i - 1]] if len(ids) > 1 else list(ids)
