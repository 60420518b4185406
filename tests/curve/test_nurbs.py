"""NURBS base curves: de Boor sampling against the Cox-de Boor recursion (warpgrid.curve.nurbs)."""

import math

import numpy as np
import pytest
from polylines import polyline_distance

from warpgrid.curve import Curve


def cox_de_boor(i, p, knots, t, last_span):
    """B-spline basis N_{i,p}(t) by the Cox-de Boor recursion (0/0 = 0); the domain end
    t = knots[last_span + 1] counts as inside the last non-empty span."""
    if p == 0:
        inside = knots[i] <= t < knots[i + 1]
        return 1.0 if inside or (i == last_span and t == knots[i + 1]) else 0.0
    left = right = 0.0
    if knots[i + p] > knots[i]:
        left = (t - knots[i]) / (knots[i + p] - knots[i]) * cox_de_boor(i, p - 1, knots, t, last_span)
    if knots[i + p + 1] > knots[i + 1]:
        right = (
            (knots[i + p + 1] - t)
            / (knots[i + p + 1] - knots[i + 1])
            * cox_de_boor(i + 1, p - 1, knots, t, last_span)
        )
    return left + right


def nurbs_reference(ctrl, p, knots, weights, t):
    n = len(ctrl)
    last = max(k for k in range(p, n) if knots[k] < knots[k + 1])
    basis = np.array([[cox_de_boor(i, p, knots, x, last) for i in range(n)] for x in t]) * weights
    return basis @ ctrl / basis.sum(axis=1, keepdims=True)


def test_nurbs_degree_one_is_control_polygon():
    ctrl = np.array([(0, 0, 0), (2, 0, 0), (2, 3, 1), (-1, 3, 1)], dtype=float)
    c = Curve.from_nurbs(ctrl, 1, knots=[0, 0, 0.2, 0.7, 1, 1], weights=[1, 3, 0.5, 2])
    assert polyline_distance(c.points, ctrl).max() < 1e-12
    assert polyline_distance(ctrl, c.points).max() < 1e-12  # the corners are samples
    assert c.length == pytest.approx(np.linalg.norm(np.diff(ctrl, axis=0), axis=1).sum(), rel=1e-12)


def test_nurbs_quarter_circle_is_exact():
    ctrl = [(1, 0, 0), (1, 1, 0), (0, 1, 0)]
    c = Curve.from_nurbs(ctrl, 2, weights=[1, math.sqrt(2) / 2, 1])
    assert len(c.points) >= 200
    assert np.abs(np.linalg.norm(c.points, axis=1) - 1).max() < 1e-12
    np.testing.assert_allclose(c.points[[0, -1]], [(1, 0, 0), (0, 1, 0)], atol=1e-15)
    assert c.length == pytest.approx(math.pi / 2, rel=1e-5)  # chord error of the adaptive sampling


def test_nurbs_clamped_cubic_interpolates_ends():
    rng = np.random.default_rng(3)
    ctrl = rng.normal(size=(7, 3))
    c = Curve.from_nurbs(ctrl, 3, knots=[0, 0, 0, 0, 0.1, 0.5, 0.6, 2, 2, 2, 2])
    np.testing.assert_allclose(c.points[[0, -1]], ctrl[[0, -1]], atol=1e-14)


@pytest.mark.parametrize("seed", range(6))
def test_nurbs_de_boor_matches_cox_de_boor(seed):
    rng = np.random.default_rng(seed)
    p = int(rng.integers(1, 5))
    n = p + int(rng.integers(1, 6))
    ctrl = rng.normal(size=(n, 3))
    weights = rng.uniform(0.2, 3.0, n)
    knots = np.sort(rng.uniform(-1, 2, n + p + 1))
    if seed % 2:  # clamped, with a double interior knot where the degree allows it
        knots[: p + 1], knots[n:] = knots[p], knots[n]
        if p >= 2 and n > p + 2:
            knots[p + 1] = knots[p + 2]
    samples = 37
    c = Curve.from_nurbs(ctrl, p, knots, weights, samples=samples)
    lo, hi = knots[p], knots[n]
    t = np.union1d(np.linspace(lo, hi, samples), knots[(knots > lo) & (knots < hi)])
    np.testing.assert_allclose(c.points, nurbs_reference(ctrl, p, knots, weights, t), atol=1e-10)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(degree=0), "degree must be an integer >= 1"),
        (dict(degree=2.5), "degree must be an integer >= 1"),
        (dict(degree=4), "more than 4 control points"),
        (dict(degree=2, knots=[0, 0, 0, 1, 1]), "n \\+ degree \\+ 1 = 7"),
        (dict(degree=2, knots=[0, 0, 0, 1, 0.5, 1, 1]), "non-decreasing"),
        (dict(degree=2, knots=[0, 0, 0, 0, 0, 0, 0]), "domain .* is empty"),
        (dict(degree=1, knots=[0, 0, 0.5, 0.5, 1, 1]), "repeats 2 times"),
        (dict(degree=2, weights=[1, 1, 0, 1]), "positive"),
        (dict(degree=2, weights=[1, 1, 1]), "positive"),
        (dict(degree=2, samples=1), "samples must be an integer >= 2"),
    ],
)
def test_nurbs_validation(kwargs, match):
    ctrl = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    with pytest.raises(ValueError, match=match):
        Curve.from_nurbs(ctrl, **kwargs)
