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
import warp as wp

from ..kernels import segments as _kernels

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
_BRUTE_PAIRS = 1 << 13  # SegmentIndex: point-segment pairs below which all pairs are measured (the kernel,
# its launch and copies included, is as fast from about 30 points on 256 segments, on the CPU)
_CANDIDATES = 8  # SegmentIndex: candidate segments the kernel keeps per point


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
    """Nearest-segment queries over a fixed set of segments, on a Warp device.

    The same numbers as :func:`nearest_on_segments` (bit for bit: the same per-pair formula and
    minimum), found by pruning instead of measuring every pair. A kernel
    (``kernels/segments.py``) finds per point the segments within a rounding margin of its least
    distance, skipping groups of consecutive segments whose bounding balls lie farther; the host
    measures those few pairs in float64 as :func:`_scan` does and keeps the least. Points with
    more than :data:`_CANDIDATES` such segments (near-ties, e.g. a circle's centre), and small
    queries (under 8k pairs), measure all pairs on the host.

    Parameters
    ----------
    segments : array_like, shape (S, 2, 3)
        Segment end points [m]; kept as given.
    device : Warp device or alias, optional
        Where the kernel runs (Warp's default device by default).

    Examples
    --------
    >>> index = SegmentIndex(surface.boundary_segments, device=surface.device)
    >>> distance, segment, t = index.nearest(points)
    """

    def __init__(self, segments, *, device=None):
        seg = np.ascontiguousarray(np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3))
        self.segments = seg
        """(S, 2, 3) float64: the segments [m]."""
        self.device = wp.get_device(device)
        """The Warp device the kernel runs on."""
        # exactly as _scan makes them (the layout decides how the length sum rounds)
        ab = seg[:, 1].T - seg[:, 0].T  # (3, S)
        self._inv_ab2 = 1.0 / np.maximum((ab * ab).sum(axis=0), _TINY)
        self._a_rows, self._ab_rows = seg[:, 0].copy(), np.ascontiguousarray(ab.T)  # (S, 3) for gathers
        self._extent = float(np.abs(seg).max()) if len(seg) else 0.0
        self._arrays = None  # the kernel's inputs on the device, at the first large query

    def __len__(self) -> int:
        return len(self.segments)

    def distance(self, points) -> np.ndarray:
        """Distance from each point (N, 3) to the nearest segment: (N,) float64 [m], ``inf`` without
        segments. Equals :func:`segment_distance` bit for bit."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not len(self.segments) or len(p) * len(self.segments) <= _BRUTE_PAIRS:
            return _scan(p, self.segments, None, False)[0]
        dist = np.empty(len(p))
        rows, rest, start, d2, _, _ = self._candidates(p)
        dist[rows] = np.sqrt(np.minimum.reduceat(d2, start))
        dist[rest] = _scan(p[rest], self.segments, None, False)[0]
        return dist

    def nearest(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nearest segment to each point (N, 3): (distance, index, t) as
        :func:`nearest_on_segments` returns them, bit for bit (the smallest squared distance, ties
        to the lowest index)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not len(self.segments) or len(p) * len(self.segments) <= _BRUTE_PAIRS:
            return _scan(p, self.segments, None, True)
        dist, index, param = np.empty(len(p)), np.empty(len(p), dtype=np.int64), np.empty(len(p))
        rows, rest, start, d2, k, t = self._candidates(p)
        row = np.repeat(np.arange(len(rows)), np.diff(np.append(start, len(d2))))  # of each pair
        at_low = np.flatnonzero(d2 == np.minimum.reduceat(d2, start)[row])
        first = at_low[np.flatnonzero(np.diff(row[at_low], prepend=-1))]  # each row's lowest segment
        dist[rows], index[rows], param[rows] = np.sqrt(d2[first]), k[first], t[first]
        dist[rest], index[rest], param[rest] = _scan(p[rest], self.segments, None, True)
        return dist, index, param

    # ------------------------------------------------------------------ internals

    def _candidates(self, points: np.ndarray):
        """The kernel's candidates, measured exactly: (rows (R,) the points that have at most
        :data:`_CANDIDATES` of them, rest the other points, start (R,) of each row's pairs, and per
        pair (sorted by row, then segment) the squared distance, segment and parameter)."""
        a, ab, inv_ab2, centre, radius, size = self._device_arrays()
        margin = 1e-9 * (1.0 + self._extent + float(np.abs(points).max()))  # far above float64 rounding
        count = wp.zeros(len(points), dtype=wp.int32, device=self.device)
        found = wp.zeros((len(points), _CANDIDATES), dtype=wp.int32, device=self.device)
        wp.launch(
            _kernels.segment_candidates_kernel, dim=len(points), device=self.device,
            inputs=[wp.array(points, dtype=wp.vec3d, device=self.device), a, ab, inv_ab2, centre, radius, size,
                    wp.float64(margin)],
            outputs=[count, found],
        )
        count, found = count.numpy(), found.numpy()
        kept = (count > 0) & (count <= _CANDIDATES)
        rows, rest = np.flatnonzero(kept), np.flatnonzero(~kept)
        per = count[rows]
        row, slot = np.nonzero(np.arange(_CANDIDATES) < per[:, None])
        i, k = rows[row], found[rows[row], slot].astype(np.int64)
        d2, t = self._pairs(points, i, k)
        return rows, rest, np.cumsum(per) - per, d2, k, t

    def _device_arrays(self):
        """The segments and their groups' bounding balls on the device, made once: groups of about
        sqrt(S) consecutive segments, so a point measures about sqrt(S) balls and a few groups."""
        if self._arrays is None:
            size = max(8, round(math.sqrt(len(self.segments))))
            ends = self.segments.reshape(-1, 2 * 3)
            starts = np.arange(0, len(self.segments), size)
            lo = np.minimum.reduceat(np.minimum(ends[:, :3], ends[:, 3:]), starts)
            hi = np.maximum.reduceat(np.maximum(ends[:, :3], ends[:, 3:]), starts)
            centre = 0.5 * (lo + hi)
            far = np.linalg.norm(self.segments - centre[np.arange(len(self.segments)) // size, None], axis=2)
            radius = np.maximum.reduceat(far.max(axis=1), starts) * (1.0 + 1e-12)  # the ball holds its segments
            self._arrays = tuple(
                wp.array(x, dtype=dtype, device=self.device)
                for x, dtype in ((self._a_rows, wp.vec3d), (self._ab_rows, wp.vec3d), (self._inv_ab2, wp.float64),
                                 (centre, wp.vec3d), (radius, wp.float64))
            ) + (size,)
        return self._arrays

    def _pairs(self, points: np.ndarray, i: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Squared distances and parameters of the pairs (points[i], segment k): _scan's formula."""
        ap = (points[i] - self._a_rows[k]).T  # (3, P): the same differences as _scan's
        ab = self._ab_rows[k].T
        t = np.clip((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) * self._inv_ab2[k], 0.0, 1.0)
        d2 = sum((ap[c] - t * ab[c]) ** 2 for c in range(3))
        return d2, t
