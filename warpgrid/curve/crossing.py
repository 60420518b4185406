"""Where two base curves cross: the closest approach of two polylines."""

from __future__ import annotations

import math

import numpy as np

from ..checks import finite_array, positive
from ..errors import GridError
from ..geometry.distance import segment_pair_closest
from ..geometry.merging import connected_components
from ..geometry.vectors import norms
from .curve import Curve

__all__ = ["crossing"]

_BLOCK = 64  # segments per bounding box
_PART = 8  # segments per part of a block: a block pair's parts are tested before its segments
_BATCH = 256  # block pairs evaluated at a time


def crossing(c1: Curve, c2: Curve, *, tolerance: float, near=None) -> tuple[np.ndarray, float, float]:
    """Where two base curves cross: the closest approach of the two polylines.

    All segment pairs are compared exactly (closest points of two segments),
    pruned with bounding boxes of 64 segments. Segment pairs closer than
    ``tolerance`` are grouped into crossings (runs of neighbouring segments
    on both curves); each crossing is its closest pair. A pair whose
    midpoints are well within ``tolerance`` is in without its closest points,
    which are measured only where they could be its crossing's closest (two
    curves crossing where both are finely cut give 160k pairs, a few of them
    measured).

    Parameters
    ----------
    c1, c2 : Curve
        The two curves.
    tolerance : float
        Largest closest-approach distance that counts as a crossing [m].
    near : array_like, shape (3,), optional
        If the curves cross more than once, take the crossing nearest this
        point; by default the one nearest the middle (half the arc length)
        of ``c1``.

    Returns
    -------
    point : ndarray, shape (3,)
        Midpoint of the closest pair of points [m].
    s1, s2 : float
        Arc lengths of the closest points on ``c1`` and ``c2`` [m].

    Raises
    ------
    GridError
        If the closest approach is farther than ``tolerance``, or an
        argument is malformed.
    """
    who = "crossing"
    tolerance = positive(tolerance, "tolerance", who)
    if not (isinstance(c1, Curve) and isinstance(c2, Curve)):
        raise GridError(f"{who}: c1 and c2 must be Curve instances")
    if near is not None:
        near = finite_array(near, "near", who)
        if near.shape != (3,):
            raise GridError(f"{who}: near must have shape (3,), got {near.shape}")
    p1, p2 = c1.points, c2.points
    i, j, low, high, closest = _close_pairs(p1, p2, tolerance)
    if closest > tolerance:
        raise GridError(
            f"base curves do not cross: closest approach {closest:.4g} m > tolerance {tolerance:.4g} m"
        )
    label = _components(i, j, len(p2) - 1)
    bound = np.full(len(i), np.inf)
    np.minimum.at(bound, label, high)  # at least each crossing's closest distance
    maybe = low <= bound[label] + _margin(p1, p2)  # the others lie farther than their crossing's closest
    i, j, label = i[maybe], j[maybe], label[maybe]
    u, v, d = segment_pair_closest(p1[i], p1[i + 1], p2[j], p2[j + 1])
    order = np.lexsort((d, label))
    best = order[np.r_[True, np.diff(label[order]) != 0]]  # the closest pair of each crossing
    i, j, u, v = i[best], j[best], u[best], v[best]
    points = 0.5 * (p1[i] + u[:, None] * (p1[i + 1] - p1[i]) + p2[j] + v[:, None] * (p2[j + 1] - p2[j]))
    s1 = c1.arc[i] + u * (c1.arc[i + 1] - c1.arc[i])
    s2 = c2.arc[j] + v * (c2.arc[j + 1] - c2.arc[j])
    pick = (
        np.argmin(np.linalg.norm(points - near, axis=1))
        if near is not None
        else np.argmin(np.abs(s1 - 0.5 * c1.length))
    )
    return points[pick], float(s1[pick]), float(s2[pick])



def _block_boxes(pts: np.ndarray, size: int = _BLOCK) -> tuple[np.ndarray, np.ndarray]:
    """Bounding boxes (lo, hi), each (B, 3), of consecutive blocks of `size` segments."""
    starts = np.arange(0, len(pts) - 1, size)
    lo = np.minimum.reduceat(np.minimum(pts[:-1], pts[1:]), starts, axis=0)
    hi = np.maximum.reduceat(np.maximum(pts[:-1], pts[1:]), starts, axis=0)
    return lo, hi


def _part_boxes(pts: np.ndarray, blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounding boxes (lo, hi), each (blocks * _BLOCK / _PART, 3), of consecutive parts of _PART
    segments, the parts past the last segment empty (lo +inf, hi -inf: no distance reaches them)."""
    lo, hi = _block_boxes(pts, _PART)
    count = blocks * (_BLOCK // _PART)
    return (np.concatenate([lo, np.full((count - len(lo), 3), np.inf)]),
            np.concatenate([hi, np.full((count - len(hi), 3), -np.inf)]))


def _box_distance(lo1, hi1, lo2, hi2) -> np.ndarray:
    """The distances [m] between boxes (lo1, hi1) and (lo2, hi2) (..., 3): a lower bound of the
    distance of what they hold, never above that of boxes they hold (every step rounds up with its
    inputs)."""
    return norms(np.maximum(np.maximum(lo2 - hi1, lo1 - hi2), 0.0))


def _margin(p1: np.ndarray, p2: np.ndarray) -> float:
    """A length far above the rounding of the distances of the curves' points [m]."""
    return 1e-9 * (1.0 + max(float(np.abs(p1).max()), float(np.abs(p2).max())))


def _close_pairs(p1: np.ndarray, p2: np.ndarray, tolerance: float):
    """Segment pairs (i, j) within tolerance, with a lower and an upper bound of each one's
    distance, and the closest distance (an upper bound of it where some pair is within).

    Block pairs are visited by increasing box distance: all with box distance
    <= tolerance, and, while no pair is within tolerance, on until the box
    distance exceeds the closest distance found. Within a block pair only the
    segment pairs whose boxes come that close are looked at (a box distance is
    a lower bound of the distance of what it holds), found through the boxes of
    parts of 8 segments; a pair whose midpoints lie within ``tolerance`` less a
    rounding margin is within (its bounds: the box distance and the midpoints'
    distance), the others are measured (both bounds their distance). While none
    is within, a block pair's segment pairs whose boxes come within the
    tolerance go first: where one of them is within, the others are farther
    than it and not looked at.
    """
    sure = tolerance - _margin(p1, p2)
    mid1, mid2 = 0.5 * (p1[:-1] + p1[1:]), 0.5 * (p2[:-1] + p2[1:])
    n1, n2 = len(p1) - 1, len(p2) - 1
    (lo1, hi1), (lo2, hi2) = _block_boxes(p1), _block_boxes(p2)
    box = _box_distance(lo1[:, None], hi1[:, None], lo2[None], hi2[None]).ravel()
    order = np.argsort(box, kind="stable")
    part1, part2 = _part_boxes(p1, len(lo1)), _part_boxes(p2, len(lo2))
    seg1 = np.minimum(p1[:-1], p1[1:]), np.maximum(p1[:-1], p1[1:])
    seg2 = np.minimum(p2[:-1], p2[1:]), np.maximum(p2[:-1], p2[1:])
    parts = np.arange(_BLOCK // _PART)
    found, closest, start = [], math.inf, 0
    while start < order.size:
        limit = _slack(tolerance if found else closest)
        if box[order[start]] > limit:
            break
        batch = order[start : start + (_BATCH if math.isfinite(closest) else 1)]  # one first, for a bound
        start += len(batch)
        batch = batch[box[batch] <= limit]
        b1, b2 = np.divmod(batch, len(lo2))
        # while none is within: the pairs whose boxes come within the tolerance first; where one of
        # them is within, the others (farther than it) can be neither within nor the closest
        for bound, beyond in ([(limit, -1.0)] if found else [(_slack(tolerance), -1.0), (limit, _slack(tolerance))]):
            i, j = _near_parts(b1, b2, part1, part2, parts, bound)
            keep = (i < n1) & (j < n2)
            i, j = i[keep], j[keep]
            low = _box_distance(*(np.take(end, k, axis=0) for end, k in ((seg1[0], i), (seg1[1], i),
                                                                             (seg2[0], j), (seg2[1], j))))
            keep = (low <= bound) & (low > beyond)
            i, j, low = i[keep], j[keep], low[keep]
            if not len(i):
                continue
            high, low = _bounds(i, j, low, p1, p2, mid1, mid2, sure)
            closest = min(closest, float(high.min()))
            near = high <= tolerance
            if near.any():
                found.append((i[near], j[near], low[near], high[near]))
                break
    if not found:
        empty = np.zeros(0)
        return empty.astype(int), empty.astype(int), empty, empty, closest
    i, j, low, high = (np.concatenate(x) for x in zip(*found, strict=True))
    return i, j, low, high, closest


def _bounds(i, j, low, p1, p2, mid1, mid2, sure: float) -> tuple[np.ndarray, np.ndarray]:
    """(high, low) bounds of the distances of segment pairs (i, j) with box distances `low`: the
    midpoints' distance and the box distance where the midpoints lie within `sure`, both the
    measured distance elsewhere (`low` changed in place)."""
    high = norms(np.take(mid1, i, axis=0) - np.take(mid2, j, axis=0))
    ask = np.flatnonzero(high > sure)
    low[ask] = high[ask] = segment_pair_closest(p1[i[ask]], p1[i[ask] + 1], p2[j[ask]], p2[j[ask] + 1])[2]
    return high, low


def _near_parts(b1, b2, part1, part2, parts, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """The segment pairs (i, j) of the block pairs (b1, b2) whose parts' boxes come within `limit`,
    in the order of all the block pairs' segment pairs (block pair, i, j): every pair whose own
    boxes do (a part's box holds its segments'), few others."""
    k1, k2 = b1[:, None] * len(parts) + parts, b2[:, None] * len(parts) + parts  # (n, P) part indices
    near = _box_distance(part1[0][k1][:, :, None], part1[1][k1][:, :, None],
                         part2[0][k2][:, None], part2[1][k2][:, None]) <= limit  # (n, P, P)
    pair, a, b = np.nonzero(np.repeat(np.repeat(near, _PART, axis=1), _PART, axis=2))
    return b1[pair] * _BLOCK + a, b2[pair] * _BLOCK + b


def _slack(bound: float) -> float:
    """``bound`` widened by a rounding margin, for comparing box distances with it."""
    return bound * (1.0 + 1e-9) + 1e-300


def _components(i: np.ndarray, j: np.ndarray, n2: int) -> np.ndarray:
    """Connected components of segment pairs (i, j) under 8-neighbourhood: per pair, the smallest
    pair index of its component. Found on runs (pairs of one i with consecutive j), joined where
    runs of neighbouring i come within one j: two curves crossing where both are finely cut (a
    pole of a parametric mesh) give 250k pairs but a few hundred runs."""
    n = len(i)
    if not n:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort((j, i))
    si, sj = i[order], j[order]
    new_run = np.r_[True, (si[1:] != si[:-1]) | (sj[1:] - sj[:-1] > 1)]
    run = np.cumsum(new_run) - 1
    starts = np.flatnonzero(new_run)
    row, lo, hi = si[starts], sj[starts], sj[np.r_[starts[1:], n] - 1]
    width = np.int64(n2) + 2  # keys (row, j) in order, with room for j - 1 and j + 1
    first = np.searchsorted(row * width + hi, (row + 1) * width + lo - 1, side="left")
    last = np.searchsorted(row * width + lo, (row + 1) * width + hi + 1, side="right")
    count = np.maximum(last - first, 0)
    a = np.repeat(np.arange(len(starts)), count)
    b = np.repeat(first - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    component = connected_components(len(starts), np.stack([a, b], axis=1))[run]
    low = np.full(len(starts), n, dtype=np.int64)
    np.minimum.at(low, component, order)
    label = np.empty(n, dtype=np.int64)
    label[order] = low[component]
    return label
