"""Where two base curves cross (warpgrid.curve.crossing)."""

import math

import numpy as np
import pytest

from warpgrid.curve import Curve, crossing


def test_crossing_of_perpendicular_lines():
    c1 = Curve(np.c_[np.linspace(-3, 5, 9), np.zeros(9), np.zeros(9)])
    c2 = Curve([(1.25, -2, 0), (1.25, 4, 0)])
    point, s1, s2 = crossing(c1, c2, tolerance=1e-9)
    np.testing.assert_allclose(point, (1.25, 0, 0), atol=1e-15)
    assert (s1, s2) == pytest.approx((4.25, 2.0), abs=1e-14)


def test_crossing_without_intersection_raises_with_distance():
    c1 = Curve([(-1, 0, 0), (1, 0, 0)])
    c2 = Curve([(0, -1, 1.5), (0, 1, 1.5)])
    with pytest.raises(ValueError, match=r"do not cross: closest approach 1.5 m > tolerance 0.1 m"):
        crossing(c1, c2, tolerance=0.1)


def test_crossing_chooses_middle_or_near():
    x = np.linspace(0, 4 * math.pi, 4001)
    wave = Curve(np.c_[x, np.sin(x), np.zeros_like(x)])  # crosses the axis at 0, pi, ..., 4 pi
    axis = Curve([(-1, 0, 0), (14, 0, 0)])
    point, s1, _ = crossing(wave, axis, tolerance=1e-6)
    np.testing.assert_allclose(point, (2 * math.pi, 0, 0), atol=1e-6)
    assert s1 == pytest.approx(0.5 * wave.length, rel=1e-6)
    point, _, s2 = crossing(wave, axis, tolerance=1e-6, near=(3.0, 0.5, 0))
    np.testing.assert_allclose(point, (math.pi, 0, 0), atol=1e-6)
    assert s2 == pytest.approx(math.pi + 1, abs=1e-6)


def test_crossing_long_curves_is_fast():
    t = np.linspace(0, 1, 5000)
    c1 = Curve(np.c_[40 * t - 20, 3 * np.sin(5 * t), np.zeros_like(t)])
    c2 = Curve(np.c_[2 * np.cos(4 * t), 30 * t - 15, 0.1 * t])
    point, s1, s2 = crossing(c1, c2, tolerance=0.5)
    np.testing.assert_allclose(c1.point_at(s1), c2.point_at(s2), atol=0.5)
    assert np.linalg.norm(c1.point_at(s1) - c2.point_at(s2)) < 0.1


def _flood_labels(i, j):
    """Per pair, the smallest pair index of its 8-neighbourhood component, by flood fill."""
    where = {(a, b): k for k, (a, b) in enumerate(zip(i.tolist(), j.tolist()))}
    label = np.full(len(i), -1)
    for k in range(len(i)):
        if label[k] >= 0:
            continue
        stack, members = [k], []
        label[k] = k
        while stack:
            m = stack.pop()
            members.append(m)
            for da in (-1, 0, 1):
                for db in (-1, 0, 1):
                    other = where.get((i[m] + da, j[m] + db))
                    if other is not None and label[other] < 0:
                        label[other] = k
                        stack.append(other)
        label[members] = min(members)
    return label


@pytest.mark.parametrize("seed", range(6))
def test_crossing_components_are_the_8_neighbourhood_ones(seed):
    """_components (runs of one i joined across neighbouring i) against a flood fill, on random
    sparse and dense pair sets in random order, one of them a dense block (a pole's 250k pairs in
    small)."""
    from warpgrid.curve.crossing import _components

    rng = np.random.default_rng(seed)
    n1, n2 = rng.integers(5, 40, size=2)
    mask = rng.random((n1, n2)) < rng.uniform(0.05, 0.6)
    if seed == 0:
        mask[:] = False
        mask[3:20, 2:30] = True
    i, j = np.nonzero(mask)
    shuffle = rng.permutation(len(i))
    i, j = i[shuffle], j[shuffle]
    np.testing.assert_array_equal(_components(i, j, int(n2)), _flood_labels(i, j))


def _crossing_measuring_every_pair(c1, c2, tolerance, near=None):
    """crossing written plainly: every segment pair measured, the pairs within tolerance grouped
    by flood fill, each group's closest pair (ties to the first pair, i then j)."""
    from warpgrid.geometry.distance import segment_pair_closest

    p1, p2 = c1.points, c2.points
    i, j = (x.ravel() for x in np.meshgrid(np.arange(len(p1) - 1), np.arange(len(p2) - 1), indexing="ij"))
    u, v, d = segment_pair_closest(p1[i], p1[i + 1], p2[j], p2[j + 1])
    within = d <= tolerance
    if not within.any():
        return None
    i, j, u, v, d = i[within], j[within], u[within], v[within], d[within]
    label = _flood_labels(i, j)
    best = np.array([k[np.argmin(d[k])] for k in (np.flatnonzero(label == g) for g in np.unique(label))])
    i, j, u, v = i[best], j[best], u[best], v[best]
    points = 0.5 * (p1[i] + u[:, None] * (p1[i + 1] - p1[i]) + p2[j] + v[:, None] * (p2[j + 1] - p2[j]))
    s1 = c1.arc[i] + u * (c1.arc[i + 1] - c1.arc[i])
    s2 = c2.arc[j] + v * (c2.arc[j + 1] - c2.arc[j])
    gap = np.linalg.norm(points - near, axis=1) if near is not None else np.abs(s1 - 0.5 * c1.length)
    pick = np.argmin(gap)
    return points[pick], float(s1[pick]), float(s2[pick])


@pytest.mark.parametrize("seed", range(8))
def test_crossing_is_the_one_of_measuring_every_pair(seed):
    """crossing measures only the pairs that could be their crossing's closest (pairs whose
    midpoints lie well within the tolerance are in unmeasured): bit for bit the crossing of
    measuring every pair, on wiggly curves crossing several times, finely cut where they cross
    (many pairs within the tolerance), at tolerances from a few to most segment lengths."""
    rng = np.random.default_rng(seed)
    t = np.sort(np.r_[np.linspace(0.0, 1.0, 150), 0.5 + rng.uniform(-1e-3, 1e-3, 120)])
    c1 = Curve(np.c_[10 * t - 5, 0.6 * np.sin(9 * t + seed), rng.normal(0, 1e-3, len(t))])
    c2 = Curve(np.c_[0.8 * np.sin(7 * t + seed), 8 * t - 4, rng.normal(0, 1e-3, len(t))])
    near = rng.uniform(-3, 3, 3) if seed % 2 else None
    for tolerance in (1e-3, 0.02, 0.3):
        want = _crossing_measuring_every_pair(c1, c2, tolerance, near)
        if want is None:
            with pytest.raises(ValueError, match="do not cross"):
                crossing(c1, c2, tolerance=tolerance, near=near)
            continue
        point, s1, s2 = crossing(c1, c2, tolerance=tolerance, near=near)
        np.testing.assert_array_equal(point, want[0])
        assert (s1, s2) == want[1:]


def _close_pairs_plainly(p1, p2, tolerance):
    """_close_pairs as it was: every segment pair of each visited block pair looked at, whatever
    was found in it."""
    import math

    from warpgrid.curve.crossing import _BATCH, _BLOCK, _block_boxes, _margin, _slack
    from warpgrid.geometry.distance import segment_pair_closest

    sure = tolerance - _margin(p1, p2)
    mid1, mid2 = 0.5 * (p1[:-1] + p1[1:]), 0.5 * (p2[:-1] + p2[1:])
    n1, n2 = len(p1) - 1, len(p2) - 1
    (lo1, hi1), (lo2, hi2) = _block_boxes(p1), _block_boxes(p2)
    box = np.linalg.norm(np.maximum(np.maximum(lo2[None] - hi1[:, None], lo1[:, None] - hi2[None]), 0.0),
                         axis=2).ravel()
    order = np.argsort(box, kind="stable")
    seg1 = np.minimum(p1[:-1], p1[1:]), np.maximum(p1[:-1], p1[1:])
    seg2 = np.minimum(p2[:-1], p2[1:]), np.maximum(p2[:-1], p2[1:])
    offsets = np.arange(_BLOCK)
    found, closest, start = [], math.inf, 0
    while start < order.size:
        limit = _slack(tolerance if found else closest)
        if box[order[start]] > limit:
            break
        batch = order[start : start + (_BATCH if math.isfinite(closest) else 1)]
        start += len(batch)
        batch = batch[box[batch] <= limit]
        b1, b2 = np.divmod(batch, len(lo2))
        i = np.broadcast_to((b1[:, None] * _BLOCK + offsets)[:, :, None], (len(b1), _BLOCK, _BLOCK))
        j = np.broadcast_to((b2[:, None] * _BLOCK + offsets)[:, None, :], (len(b1), _BLOCK, _BLOCK))
        valid = (i < n1) & (j < n2)
        i, j = i[valid], j[valid]
        low = np.linalg.norm(np.maximum(np.maximum(seg2[0][j] - seg1[1][i], seg1[0][i] - seg2[1][j]), 0.0), axis=1)
        close = low <= limit
        i, j, low = i[close], j[close], low[close]
        if not len(i):
            continue
        high = np.linalg.norm(mid1[i] - mid2[j], axis=1)
        ask = np.flatnonzero(high > sure)
        low[ask] = high[ask] = segment_pair_closest(p1[i[ask]], p1[i[ask] + 1], p2[j[ask]], p2[j[ask] + 1])[2]
        closest = min(closest, float(high.min()))
        near = high <= tolerance
        if near.any():
            found.append((i[near], j[near], low[near], high[near]))
    if not found:
        return None, closest
    return [np.concatenate(x) for x in zip(*found, strict=True)], closest


@pytest.mark.parametrize("seed", range(4))
def test_close_pairs_are_those_of_looking_at_every_pair_of_a_block_pair(seed):
    """_close_pairs finds a block pair's segment pairs through the boxes of its parts, and while none
    is within the tolerance looks at those within it first: bit for bit the pairs, bounds and
    closest distance of looking at all of them, on long curves crossing once (the nearest block pair
    then holds pairs within the tolerance and many far off), several times, and not at all."""
    from warpgrid.curve.crossing import _close_pairs

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 700 + 97 * seed)
    p1 = np.c_[30 * t - 15, 2.0 * np.sin(6 * t + seed), rng.normal(0, 1e-3, len(t))]
    p2 = np.c_[1.5 * np.sin(5 * t + seed), 25 * t - 12, rng.normal(0, 1e-3, len(t)) + (3.0 if seed == 3 else 0.0)]
    for tolerance in (1e-3, 0.05, 0.4):
        (i, j, low, high, closest), (want, want_closest) = _close_pairs(p1, p2, tolerance), \
            _close_pairs_plainly(p1, p2, tolerance)
        assert closest == want_closest
        if want is None:
            assert len(i) == 0 and closest > tolerance
            continue
        for got, expected in zip((i, j, low, high), want, strict=True):
            np.testing.assert_array_equal(got, expected)
