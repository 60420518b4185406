"""Distances between points and segments, and between two segments.

Segments are given as an array (S, 2, 3) of end points, points as (N, 3), all float64 [m]. The
point-segment distance is the usual one: with ``t = clip((p - a) . (b - a) / |b - a|^2, 0, 1)``
the nearest point of segment ab to p is ``a + t (b - a)``; a degenerate segment (a == b) is its
end point. Every function here computes that formula the same way, so a distance found through
an index equals the brute-force one bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "SegmentIndex",
    "loop_segments",
    "near_any",
    "near_segment_distance",
    "nearest_on_segments",
    "point_segment_distance",
    "segment_distance",
    "segment_pair_closest",
]

_TINY = np.finfo(float).tiny
_CHUNK = 1 << 22  # point-segment pairs evaluated at a time
_BLOCK = 1024  # points per block in near_segment_distance
_BRUTE_PAIRS = 1 << 15  # SegmentIndex: point-segment pairs below which all pairs are measured
_CELL_POINTS = 4  # SegmentIndex: query points per cell, about, at each level
_GATHER_COST = 2  # SegmentIndex: a culled pair costs about this many pairs measured all at once


def loop_segments(loop) -> np.ndarray:
    """The segments (K, 2, 3) of the closed polyline ``loop`` (K, 3): point k to point k + 1, the
    last back to the first."""
    x = np.asarray(loop, dtype=np.float64)
    return np.stack([x, np.roll(x, -1, axis=0)], axis=1)


def near_any(points, targets, radius: float) -> np.ndarray:
    """(N,) bool: which ``points`` (N, 3) lie closer than ``radius`` [m] to some of ``targets``
    (T, 3), all pairs measured in blocks of 256 targets (memory N x 256)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    targets = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(points), dtype=bool)
    for start in range(0, len(targets), 256):
        block = targets[start:start + 256]
        out |= (np.linalg.norm(points[:, None] - block[None], axis=2) < radius).any(axis=1)
    return out


def point_segment_distance(points, a, b) -> np.ndarray:
    """Distance from points to segments ab, pair by pair (broadcasting).

    Parameters
    ----------
    points, a, b : array_like, shape (..., 3)
        Points and segment end points [m]; the leading shapes broadcast.

    Returns
    -------
    ndarray, shape (...), float64
        ``|p - (a + t (b - a))|`` for the clipped parameter t of the module notes.
    """
    p, a, b = (np.asarray(x, dtype=np.float64) for x in (points, a, b))
    ab, ap = b - a, p - a
    t = np.clip(
        np.einsum("...k,...k->...", ap, ab) / np.maximum(np.einsum("...k,...k->...", ab, ab), 1e-300), 0, 1
    )
    return np.linalg.norm(ap - t[..., None] * ab, axis=-1)


def nearest_on_segments(points, segments, *, skip=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nearest of all segments to each point, by brute force (all pairs, in blocks).

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        Query points [m].
    segments : ndarray, shape (S, 2, 3)
        Segment end points [m].
    skip : ndarray of int, shape (N, m), optional
        Per point, segment indices to leave out (e.g. the segments at a point's own vertex).

    Returns
    -------
    distance : ndarray, shape (N,), float64
        Distance to the nearest segment [m]; ``inf`` where there is none.
    index : ndarray, shape (N,), int64
        Its index into ``segments`` (the lowest index among equally near ones); -1 where none.
    t : ndarray, shape (N,), float64
        Parameter of the nearest point on it, in [0, 1] from ``segments[index, 0]``; NaN where none.
    """
    return _scan(np.asarray(points, dtype=np.float64), np.asarray(segments, dtype=np.float64), skip, True)


def segment_distance(points, segments, *, skip=None) -> np.ndarray:
    """Distance from each point to the nearest segment: ``nearest_on_segments(...)[0]``, cheaper.

    Parameters and ``skip`` as for :func:`nearest_on_segments`; returns (N,) float64 [m], ``inf``
    without segments.
    """
    return _scan(np.asarray(points, dtype=np.float64), np.asarray(segments, dtype=np.float64), skip, False)[0]


def near_segment_distance(points, segments, skip, radius: float) -> np.ndarray:
    """:func:`segment_distance` where only distances under ``radius`` matter.

    Points are taken in blocks of 1024; each block is measured against the segments whose
    bounding boxes come within ``radius`` of the block's, so points along a long boundary cost
    about its length, not its square.

    Parameters
    ----------
    points, segments, skip
        As for :func:`nearest_on_segments` (``skip`` required here).
    radius : float
        Distances below it are exact [m].

    Returns
    -------
    ndarray, shape (N,), float64
        The exact distance where it is below ``radius``; otherwise some value >= ``radius``
        (``inf`` where no segment comes near the point's block).
    """
    points = np.asarray(points, dtype=np.float64)
    segments = np.asarray(segments, dtype=np.float64)
    out = np.full(len(points), np.inf)
    if not len(segments):
        return out
    seg_lo, seg_hi = segments.min(axis=1), segments.max(axis=1)
    for s in range(0, len(points), _BLOCK):
        block = points[s : s + _BLOCK]
        lo, hi = block.min(axis=0) - radius, block.max(axis=0) + radius
        pick = np.flatnonzero(np.all((seg_lo <= hi) & (seg_hi >= lo), axis=1))
        if pick.size == 0:
            continue
        local = np.full(len(segments) + 1, pick.size, dtype=np.int64)  # unpicked -> a dummy column
        local[pick] = np.arange(pick.size)
        sub = np.concatenate([segments[pick], np.full((1, 2, 3), 1e100)])  # the dummy is far away
        out[s : s + _BLOCK] = _scan(block, sub, local[skip[s : s + _BLOCK]], False)[0]
    return out


def segment_pair_closest(a0, a1, b0, b1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points of segment pairs a0a1 and b0b1, pair by pair.

    Parameters
    ----------
    a0, a1, b0, b1 : ndarray, shape (N, 3)
        End points of the first and second segment of each pair [m]; neither may be degenerate.

    Returns
    -------
    u, v : ndarray, shape (N,), float64
        Parameters in [0, 1] of the closest points ``a0 + u (a1 - a0)`` and ``b0 + v (b1 - b0)``
        (for parallel segments, one closest pair of the overlap).
    distance : ndarray, shape (N,), float64
        Their distance [m].
    """
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e, b = (np.einsum("ij,ij->i", x, y) for x, y in ((d1, d1), (d2, d2), (d1, d2)))
    c, f = np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    denom = a * e - b * b
    ok = denom > 1e-12 * a * e  # not parallel
    u = np.where(ok, np.clip((b * f - c * e) / np.where(ok, denom, 1.0), 0.0, 1.0), 0.0)
    v = (b * u + f) / e
    u = np.where(v < 0, np.clip(-c / a, 0.0, 1.0), np.where(v > 1, np.clip((b - c) / a, 0.0, 1.0), u))
    v = np.clip(v, 0.0, 1.0)
    dist = np.linalg.norm(a0 + u[:, None] * d1 - b0 - v[:, None] * d2, axis=1)
    return u, v, dist


def _scan(points: np.ndarray, segments: np.ndarray, skip, with_index: bool):
    """All point-segment pairs, in blocks of about _CHUNK: (distance, index, t) of the nearest."""
    n = len(points)
    dist = np.full(n, np.inf)
    index = np.full(n, -1, dtype=np.int64) if with_index else None
    param = np.full(n, np.nan) if with_index else None
    if len(segments) and n:
        a = segments[:, 0].T  # (3, S)
        ab = segments[:, 1].T - a
        inv_ab2 = 1.0 / np.maximum((ab * ab).sum(axis=0), _TINY)
        step = max(1, _CHUNK // a.shape[1])
        for s in range(0, n, step):
            ap = [points[s : s + step, k, None] - a[k] for k in range(3)]  # 3 x (n, S)
            t = np.clip((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) * inv_ab2, 0.0, 1.0)
            d2 = sum((ap[k] - t * ab[k]) ** 2 for k in range(3))
            if skip is not None:
                rows = np.arange(len(d2))[:, None]
                d2[rows, skip[s : s + step]] = np.inf
            if with_index:
                j = np.argmin(d2, axis=1)
                rows = np.arange(len(j))
                dist[s : s + step] = np.sqrt(d2[rows, j])
                index[s : s + step], param[s : s + step] = j, t[rows, j]
            else:
                dist[s : s + step] = np.sqrt(d2.min(axis=1))
        if with_index:  # every segment skipped
            miss = np.isinf(dist)
            index[miss], param[miss] = -1, np.nan
    return dist, index, param


class SegmentIndex:
    """Nearest-segment queries over a fixed set of segments, about linear in the query points.

    The same numbers as :func:`nearest_on_segments` (bit for bit: the same per-pair formula and
    minimum), found by culling instead of measuring every pair. Query points are bucketed in
    cells of about 4 points; the cell centres are queried first (recursively, the same way),
    and since the distance to the segments is 1-Lipschitz, a point within ``rho`` of its cell's
    centre ``c`` can only be nearest to the segments within ``D(c) + 2 rho`` of ``c``: only
    those pairs are measured. Small queries (under 32k pairs) measure all pairs directly.

    Parameters
    ----------
    segments : array_like, shape (S, 2, 3)
        Segment end points [m]; kept as given.

    Examples
    --------
    >>> index = SegmentIndex(surface.boundary_segments)
    >>> distance, segment, t = index.nearest(points)
    """

    def __init__(self, segments):
        seg = np.ascontiguousarray(np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3))
        self.segments = seg
        """(S, 2, 3) float64: the segments [m]."""
        # exactly as _scan makes them (the layout decides how the length sum rounds)
        self._a = seg[:, 0].T  # (3, S)
        self._ab = seg[:, 1].T - self._a
        self._inv_ab2 = 1.0 / np.maximum((self._ab * self._ab).sum(axis=0), _TINY)
        self._a_rows, self._ab_rows = seg[:, 0].copy(), np.ascontiguousarray(self._ab.T)  # (S, 3) for gathers
        extent = np.abs(seg).max() if len(seg) else 0.0
        self._slack = 1e-9 * (1.0 + float(extent))  # rounding margin of the culling bounds

    def __len__(self) -> int:
        return len(self.segments)

    def distance(self, points) -> np.ndarray:
        """Distance from each point (N, 3) to the nearest segment: (N,) float64 [m], ``inf`` without
        segments. Equals :func:`segment_distance` bit for bit."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not len(self.segments) or len(p) * len(self.segments) <= _BRUTE_PAIRS:
            return _scan(p, self.segments, None, False)[0]
        return self._within(p, np.zeros(len(p)))[0]

    def nearest(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nearest segment to each point (N, 3): (distance, index, t) as
        :func:`nearest_on_segments` returns them, bit for bit (the smallest squared distance, ties
        to the lowest index)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not len(self.segments) or len(p) * len(self.segments) <= _BRUTE_PAIRS:
            return _scan(p, self.segments, None, True)
        dist, who, seg, d2 = self._within(p, np.zeros(len(p)))
        low = np.minimum.reduceat(d2, np.searchsorted(who, np.arange(len(p))))
        best = np.flatnonzero(d2 == low[who])
        first = best[np.unique(who[best], return_index=True)[1]]  # lowest segment index of the ties
        index = seg[first]
        return dist, index, self._pairs(p, who[first], index)[1]

    # ------------------------------------------------------------------ internals

    def _pairs(self, points: np.ndarray, i: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Squared distances and parameters of the pairs (points[i], segment k): _scan's formula."""
        ap = (points[i] - self._a_rows[k]).T  # (3, P): the same differences as _scan's
        ab = self._ab_rows[k].T
        t = np.clip((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) * self._inv_ab2[k], 0.0, 1.0)
        d2 = sum((ap[c] - t * ab[c]) ** 2 for c in range(3))
        return d2, t

    def _within(self, points: np.ndarray, slack: np.ndarray):
        """Nearest distance D (N,) of each point and every pair (point, segment) with distance at
        most D + slack (+ a rounding margin), as (D, point (P,), segment (P,), squared distance
        (P,)), pairs sorted by point and, per point, by segment."""
        n, count = len(points), len(self.segments)
        cells = _cells(points, n // _CELL_POINTS) if n * count > _BRUTE_PAIRS else None
        if cells is None or len(cells[0]) > n // 2:  # few pairs, or points too spread to bucket
            return self._within_all(points, slack)
        centres, cell, rho = cells
        cell_slack = 2.0 * rho + np.maximum.reduceat(*_grouped(slack, cell, len(centres)))
        _, ci, ck, _ = self._within(centres, cell_slack)
        # each point takes its cell's candidates (grouped by cell, in segment order)
        start = np.searchsorted(ci, np.arange(len(centres) + 1))
        per = (start[1:] - start[:-1])[cell]
        if per.sum() * _GATHER_COST > n * count:  # culling no longer pays
            return self._within_all(points, slack)
        i = np.repeat(np.arange(n), per)
        k = ck[start[cell][i] + (np.arange(len(i)) - np.repeat(np.cumsum(per) - per, per))]
        return self._keep(points, slack, i, k)

    def _within_all(self, points: np.ndarray, slack: np.ndarray):
        """:meth:`_within` measuring every pair, in blocks (broadcast, as :func:`_scan` does)."""
        n, count = len(points), len(self.segments)
        a, ab, inv = self._a, self._ab, self._inv_ab2
        step = max(1, _CHUNK // count)
        parts = []
        for s in range(0, n, step):
            ap = [points[s : s + step, c, None] - a[c] for c in range(3)]  # 3 x (n, S)
            t = np.clip((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) * inv, 0.0, 1.0)
            d2 = sum((ap[c] - t * ab[c]) ** 2 for c in range(3))
            d = np.sqrt(d2)
            dist = d.min(axis=1)
            i, k = np.nonzero(d <= (dist + slack[s : s + step] + self._slack)[:, None])
            parts.append((dist, i + s, k, d2[i, k]))
        dist, i, k, d2 = (np.concatenate(x) for x in zip(*parts, strict=True))
        return dist, i, k, d2

    def _keep(self, points, slack, i, k):
        """Measure the pairs (i sorted, every point present) and keep those within D + slack."""
        d2 = self._pairs(points, i, k)[0]
        d = np.sqrt(d2)
        dist = np.minimum.reduceat(d, np.searchsorted(i, np.arange(len(points))))
        keep = d <= dist[i] + slack[i] + self._slack
        return dist, i[keep], k[keep], d2[keep]

def _cells(points: np.ndarray, target: int):
    """Points bucketed into about ``target`` cubic cells: (centres (M, 3), cell of each point (N,),
    distance (M,) from each centre to its farthest point), or None for too few points."""
    if target < 2:
        return None
    lo = points.min(axis=0)
    extent = np.sort(np.maximum(points.max(axis=0) - lo, 0.0))[::-1]
    if extent[0] <= 0:
        return None
    h = extent[0] / target
    if extent[1] > h:  # a surface-like spread fills two axes, a cloud three
        h = math.sqrt(extent[0] * extent[1] / target)
        if extent[2] > h:
            h = (extent[0] * extent[1] * extent[2] / target) ** (1.0 / 3.0)
    for _ in range(4):  # points on a curved surface fill fewer cells of its box: shrink them
        key = np.floor((points - lo) / h).astype(np.int64)
        unique, cell = np.unique(key, axis=0, return_inverse=True)
        if len(unique) >= 0.5 * target:
            break
        h *= math.sqrt(len(unique) / target)
    cell = cell.ravel()
    centres = lo + (unique + 0.5) * h
    rho = np.zeros(len(centres))
    np.maximum.at(rho, cell, np.linalg.norm(points - centres[cell], axis=1))
    return centres, cell, rho


def _grouped(values: np.ndarray, group: np.ndarray, count: int):
    """``values`` sorted by group and the start of each group: arguments for a ufunc's reduceat
    (every group 0..count-1 must be present)."""
    order = np.argsort(group, kind="stable")
    return values[order], np.searchsorted(group[order], np.arange(count))
