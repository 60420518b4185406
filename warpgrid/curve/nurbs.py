"""(Rational) B-spline curves sampled into polylines: de Boor's algorithm, adaptive sampling."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..checks import finite_array, integer
from ..errors import GridError
from ..geometry.distance import point_segment_distance

__all__ = ["sample_nurbs"]

_NURBS_SPAN_SAMPLES = 50  # initial samples per knot span of an adaptively sampled NURBS
_NURBS_MIN_SAMPLES = 200
_NURBS_TOL_REL = 1e-6  # adaptive NURBS chord error, as a fraction of the control-polygon bbox diagonal
_NURBS_MAX_ROUNDS = 16  # bisection rounds of the adaptive sampling (each halves the flagged intervals)


def sample_nurbs(control_points, degree: int, knots=None, weights=None, *, samples=None, who: str) -> np.ndarray:
    """Points (K, 3) [m] along a (rational) B-spline curve; see :meth:`Curve.from_nurbs
    <warpgrid.curve.Curve.from_nurbs>` for the parameters and the sampling. ``who`` names the
    caller in error messages (GridError)."""
    ctrl = finite_array(control_points, "control_points", who)
    if ctrl.ndim != 2 or ctrl.shape[1] != 3:
        raise GridError(f"{who}: control_points must have shape (n, 3), got {ctrl.shape}")
    degree, n = integer(degree, "degree", who, minimum=1), len(ctrl)
    if n <= degree:
        raise GridError(
            f"{who}: a degree-{degree} curve needs more than {degree} control points, got {n}"
        )
    knots = _knot_vector(knots, n, degree, who)
    w = np.ones(n) if weights is None else finite_array(weights, "weights", who)
    if w.shape != (n,) or np.any(w <= 0):
        raise GridError(f"{who}: weights must be {n} positive values, got shape {w.shape}")
    homogeneous = np.concatenate([ctrl * w[:, None], w[:, None]], axis=1)

    def evaluate(t):
        h = _de_boor(homogeneous, degree, knots, t)
        return h[:, :3] / h[:, 3:]

    lo, hi = knots[degree], knots[n]
    inner = knots[(knots > lo) & (knots < hi)]
    if samples is not None:
        samples = integer(samples, "samples", who, minimum=2)
        return evaluate(np.union1d(np.linspace(lo, hi, samples), inner))
    spans = np.unique(np.r_[lo, inner, hi])
    per_span = max(_NURBS_SPAN_SAMPLES, math.ceil(_NURBS_MIN_SAMPLES / (len(spans) - 1)))
    frac = np.arange(per_span) / per_span
    t = np.r_[(spans[:-1, None] + np.diff(spans)[:, None] * frac).ravel(), hi]
    tol = _NURBS_TOL_REL * np.linalg.norm(np.ptp(ctrl, axis=0))
    return _refine_samples(evaluate, t, tol)


def _knot_vector(knots, n: int, degree: int, who: str) -> np.ndarray:
    """Checked knot vector (n + degree + 1,); clamped uniform on [0, 1] when None."""
    if knots is None:
        return np.r_[np.zeros(degree), np.linspace(0.0, 1.0, n - degree + 1), np.ones(degree)]
    k = finite_array(knots, "knots", who)
    if k.shape != (n + degree + 1,):
        raise GridError(
            f"{who}: knots must have n + degree + 1 = {n + degree + 1} values for {n} control points "
            f"of degree {degree}, got shape {k.shape}"
        )
    if np.any(np.diff(k) < 0):
        raise GridError(f"{who}: knots must be non-decreasing")
    lo, hi = k[degree], k[n]
    if not lo < hi:
        raise GridError(f"{who}: the knot domain [knots[{degree}], knots[{n}]] = [{lo}, {hi}] is empty")
    inner, counts = np.unique(k[(k > lo) & (k < hi)], return_counts=True)
    if np.any(counts > degree):
        raise GridError(
            f"{who}: interior knot {inner[np.argmax(counts)]} repeats {counts.max()} times, more than the "
            f"degree {degree}; the curve would be discontinuous"
        )
    return k


def _de_boor(homogeneous: np.ndarray, degree: int, knots: np.ndarray, t: np.ndarray) -> np.ndarray:
    """de Boor's algorithm, vectorised over t (T,) in the domain: points (T, D) for control points (n, D)."""
    n = len(homogeneous)
    last = np.flatnonzero(knots[degree:n] < knots[degree + 1 : n + 1])[-1] + degree  # last non-empty span
    span = np.where(t >= knots[n], last, np.searchsorted(knots, t, side="right") - 1)
    span = np.clip(span, degree, last)[:, None]
    d = homogeneous[span - degree + np.arange(degree + 1)]  # (T, p + 1, D)
    for r in range(1, degree + 1):
        j = np.arange(r, degree + 1)
        lo, hi = knots[span + j - degree], knots[span + j + 1 - r]
        alpha = ((t[:, None] - lo) / (hi - lo))[..., None]
        d[:, j] = (1.0 - alpha) * d[:, j - 1] + alpha * d[:, j]
    return d[:, degree]


def _refine_samples(evaluate: Callable[[np.ndarray], np.ndarray], t: np.ndarray, tol: float) -> np.ndarray:
    """Curve points at t (sorted), bisecting intervals whose midpoint is farther than tol from the chord."""
    pts = evaluate(t)
    for _ in range(_NURBS_MAX_ROUNDS):
        mid_t = 0.5 * (t[:-1] + t[1:])
        mid = evaluate(mid_t)
        bad = point_segment_distance(mid, pts[:-1], pts[1:]) > tol
        if not bad.any():
            break
        t = np.concatenate([t, mid_t[bad]])
        order = np.argsort(t, kind="stable")
        t, pts = t[order], np.concatenate([pts, mid[bad]])[order]
    return pts
