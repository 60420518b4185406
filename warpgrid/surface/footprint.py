"""A height field's footprint: the polygon check, and the parameter grid clipped to it exactly.

:func:`footprint_polygon` checks a user's footprint (simple, inside the rectangle, not
degenerate) and winds it counter-clockwise; :func:`clipped_grid` is the
:func:`~warpgrid.surface.tessellate.grid` of a height field cut along that polygon, its cut
cells ear-clipped.
"""

from __future__ import annotations

import numpy as np

from ..arrays import distinct
from ..errors import GridError
from ..geometry.polygons import ear_clip, self_intersection

__all__ = ["clipped_grid", "footprint_polygon"]



def footprint_polygon(footprint, x_range, y_range, who: str) -> np.ndarray:
    """Counter-clockwise polygon (K, 2) without repeated points."""
    poly = np.asarray(footprint, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or not np.all(np.isfinite(poly)):
        raise GridError(f"{who}: footprint must be a finite (K, 2) polygon, got shape {poly.shape}")
    poly = poly[np.any(poly != np.roll(poly, 1, axis=0), axis=1)]
    if len(poly) < 3:
        raise GridError(f"{who}: footprint needs at least 3 distinct points")
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    span = max(x_range[1] - x_range[0], y_range[1] - y_range[0])
    if abs(area2) <= 1e-12 * span**2:
        raise GridError(f"{who}: footprint has zero area")
    eps = 1e-9 * span
    if (
        x.min() < x_range[0] - eps
        or x.max() > x_range[1] + eps
        or y.min() < y_range[0] - eps
        or y.max() > y_range[1] + eps
    ):
        raise GridError(f"{who}: footprint must lie inside x_range x y_range")
    crossing = self_intersection(poly)
    if crossing is not None:
        raise GridError(
            f"{who}: footprint must be a simple polygon; edges {crossing[0]} and {crossing[1]} meet"
        )
    return poly if area2 > 0 else poly[::-1].copy()


def clipped_grid(poly, x_range, y_range, nx: int, ny: int):
    """The regular grid clipped to the polygon: parameters (P, 2), triangles, cell size.

    Cells the polygon does not touch are kept whole or dropped; each
    triangle of a touched cell is intersected with the polygon exactly and
    the pieces ear-clipped. Crossings are computed identically from both
    sides of a grid edge, so the pieces conform once duplicates are merged.
    """
    hx, hy = (x_range[1] - x_range[0]) / nx, (y_range[1] - y_range[0]) / ny
    ox, oy = _grid_offset(poly, x_range[0], y_range[0], hx, hy)
    mx, my = nx + 1, ny + 1  # one spare cell: the grid is shifted to avoid polygon vertices on grid lines
    xs = x_range[0] - ox * hx + hx * np.arange(mx + 1)
    ys = y_range[0] - oy * hy + hy * np.arange(my + 1)
    inside = _inside_columns(poly, xs, ys)
    vid = np.arange((mx + 1) * (my + 1)).reshape(mx + 1, my + 1)
    cell, edge = _touched_cells(poly, xs[0], ys[0], hx, hy, mx, my)
    touched = np.zeros(mx * my, dtype=bool)
    touched[cell] = True
    whole = (~touched.reshape(mx, my)) & inside[:-1, :-1]
    v00, v10, v11, v01 = (vid[:-1, :-1][whole], vid[1:, :-1][whole], vid[1:, 1:][whole], vid[:-1, 1:][whole])
    faces = [np.stack([v00, v10, v11], -1), np.stack([v00, v11, v01], -1)]
    points = [np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)]
    n_points = len(points[0])
    poly_list = [tuple(p) for p in poly.tolist()]
    xl, yl = xs.tolist(), ys.tolist()
    splits = np.flatnonzero(np.diff(cell)) + 1
    for c, edges in zip(cell[np.r_[0, splits]].tolist(), np.split(edge, splits), strict=True):
        i, j = divmod(c, my)
        p00, p10, p11, p01 = (xl[i], yl[j]), (xl[i + 1], yl[j]), (xl[i + 1], yl[j + 1]), (xl[i], yl[j + 1])
        # each side: corner-to-corner edge as (canonical start, canonical end, sign of the inside)
        triangles = (
            (
                (p00, p10, p11),
                ((p00, p10, 1.0), (p10, p11, 1.0), (p00, p11, -1.0)),
                (vid[i, j], vid[i + 1, j], vid[i + 1, j + 1]),
            ),
            (
                (p00, p11, p01),
                ((p00, p11, 1.0), (p01, p11, -1.0), (p00, p01, -1.0)),
                (vid[i, j], vid[i + 1, j + 1], vid[i, j + 1]),
            ),
        )
        for corners, sides, ids in triangles:
            loops = _clip_triangle(corners, sides, poly_list, edges.tolist())
            if loops is None:
                if inside[i, j]:  # untouched: all corners share the status of p00
                    faces.append(np.array([ids]))
                continue
            for loop in loops:
                tris = ear_clip(loop, pick="first", stuck="largest", coincident_blocks=False)
                if tris:
                    points.append(np.array(loop))
                    faces.append(np.array(tris) + n_points)
                    n_points += len(loop)
    uv, faces = np.concatenate(points), np.concatenate(faces).astype(np.int64)
    used = distinct(faces)
    return uv[used], np.searchsorted(used, faces), (hx, hy)


def _grid_offset(poly, x0, y0, hx, hy) -> tuple[float, float]:
    """Grid shift (fractions of a cell) keeping polygon vertices off the grid lines."""
    best, best_clear = (0.5, 0.5), -1.0
    for k in range(1, 17):  # R2 low-discrepancy sequence
        ox, oy = (0.5 + k * 0.7548776662466927) % 1.0, (0.5 + k * 0.5698402909980532) % 1.0
        fx, fy = (poly[:, 0] - x0) / hx + ox, (poly[:, 1] - y0) / hy + oy
        clear = min(np.abs(t - np.round(t)).min() for t in (fx, fy, fx - fy))
        if clear > best_clear:
            best, best_clear = (ox, oy), clear
    return best


def _inside_columns(poly, xs, ys) -> np.ndarray:
    """Even-odd point-in-polygon for the grid points (len(xs), len(ys))."""
    p, q = poly, np.roll(poly, -1, axis=0)
    out = np.zeros((len(xs), len(ys)), dtype=bool)
    for i, x in enumerate(xs):
        span = (p[:, 0] <= x) != (q[:, 0] <= x)
        a, b = p[span], q[span]
        yc = np.sort(a[:, 1] + (x - a[:, 0]) * (b[:, 1] - a[:, 1]) / (b[:, 0] - a[:, 0]))
        out[i] = np.searchsorted(yc, ys) % 2 == 1
    return out


def _touched_cells(poly, gx0, gy0, hx, hy, mx, my) -> tuple[np.ndarray, np.ndarray]:
    """(cell, polygon edge) pairs, sorted by cell, of every cell an edge may touch."""
    p = (poly - (gx0, gy0)) / (hx, hy)
    q = np.roll(p, -1, axis=0)
    pieces = np.maximum(1, np.ceil(2.0 * np.abs(q - p).max(axis=1)).astype(np.int64))  # <= half a cell each
    edge = np.repeat(np.arange(len(p)), pieces)
    k = np.arange(len(edge)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t0, t1 = (k / pieces[edge])[:, None], ((k + 1) / pieces[edge])[:, None]
    a, b = p[edge] + t0 * (q - p)[edge], p[edge] + t1 * (q - p)[edge]
    lo = np.floor(np.minimum(a, b) - 1e-6).astype(np.int64)
    hi = np.floor(np.maximum(a, b) + 1e-6).astype(np.int64)
    cells, owners = [], []
    for di in (0, 1):
        for dj in (0, 1):
            ok = (lo[:, 0] + di <= hi[:, 0]) & (lo[:, 1] + dj <= hi[:, 1])
            ci = np.clip(lo[ok, 0] + di, 0, mx - 1)
            cj = np.clip(lo[ok, 1] + dj, 0, my - 1)
            cells.append(ci * my + cj)
            owners.append(edge[ok])
    pairs = np.unique(np.stack([np.concatenate(cells), np.concatenate(owners)], axis=1), axis=0)
    return pairs[:, 0], pairs[:, 1]


def _clip_triangle(corners, sides, poly, edge_ids):
    """Intersection of a CCW triangle with the CCW polygon, as CCW loops of (x, y).

    ``sides[k]`` describes triangle edge k (corner k to k + 1) by its
    canonical endpoints and the sign that makes the edge function positive
    inside. ``edge_ids`` lists the polygon edges that may touch the
    triangle. Returns None when the polygon boundary misses the triangle.
    """
    n = len(poly)
    cache: dict[int, tuple[float, float, float]] = {}

    def dist(i):
        if i not in cache:
            x, y = poly[i]
            cache[i] = tuple(
                s * ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) for (ax, ay), (bx, by), s in sides
            )
        return cache[i]

    def along(pt, k):
        (ax, ay), (bx, by) = corners[k], corners[(k + 1) % 3]
        dx, dy = bx - ax, by - ay
        return k + min(1.0, max(0.0, ((pt[0] - ax) * dx + (pt[1] - ay) * dy) / (dx * dx + dy * dy)))

    edge_ids = sorted(edge_ids)
    first = next((k for k, e in enumerate(edge_ids) if min(dist(e)) <= 0.0), None)
    if first is None:
        return [list(poly)]  # the whole polygon lies inside the triangle
    chains, current = [], None
    for e in edge_ids[first:] + edge_ids[:first]:
        dp, dq = dist(e), dist((e + 1) % n)
        t0, t1, k_in, k_out = 0.0, 1.0, -1, -1
        for k in range(3):
            a, b = dp[k], dq[k]
            if a <= 0.0 and b <= 0.0:
                break
            if a <= 0.0:
                t = a / (a - b)
                if k_in < 0 or t > t0:
                    t0, k_in = t, k
            elif b <= 0.0:
                t = a / (a - b)
                if k_out < 0 or t < t1:
                    t1, k_out = t, k
        else:
            if t0 >= t1:
                continue
            (px, py), (qx, qy) = poly[e], poly[(e + 1) % n]
            if k_in >= 0:
                pt = (px + t0 * (qx - px), py + t0 * (qy - py))
                current = (along(pt, k_in), [pt])
            if k_out >= 0:
                pt = (px + t1 * (qx - px), py + t1 * (qy - py))
                current[1].append(pt)
                chains.append((current[0], along(pt, k_out), current[1]))
                current = None
            else:
                current[1].append((qx, qy))
    if not chains:
        return None
    used = [False] * len(chains)
    loops = []
    for start in range(len(chains)):
        if used[start]:
            continue
        loop, c = [], start
        while True:
            used[c] = True
            loop.extend(chains[c][2])
            s_out = chains[c][1]
            gaps = [
                ((s_in - s_out) % 3.0, j)
                for j, (s_in, _, _) in enumerate(chains)
                if j == start or not used[j]
            ]
            gap, c = min(gaps)
            loop.extend(
                corners[k]
                for k in sorted(range(3), key=lambda k: (k - s_out) % 3.0)
                if 0.0 < (k - s_out) % 3.0 < gap
            )
            if c == start:
                break
        loops.append(loop)
    return loops
