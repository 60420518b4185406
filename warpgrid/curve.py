"""Base curves of the curve-based progressive method (CBPM, section 4 of the paper).

CBPM starts from two crossing base curves on the surface. :class:`Curve` holds
one as an ordered polyline in world coordinates (metres, float64) and does
what the method asks of it: build it from a NURBS (evaluated here with de
Boor's algorithm), a USD curve prim or a vertical plane section of the
surface; pull it onto the surface; extend it past the surface boundary; split
it at the crossing of the two base curves (:func:`crossing`) into half base
curves running away from the crossing; and divide a half base curve into
equal (or scheduled) chord lengths, the initial point sets q1 and q2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

from warpgrid.surface import _merge_close

__all__ = ["Curve", "crossing"]

_DUP_REL = 1e-12  # points closer than this fraction of the bbox diagonal to their predecessor are dropped
_ARC_REL = 1e-9  # arc-length slack of point_at / split_at, as a fraction of the length
_BOUNDARY_REL = 1e-6  # pulled points this close to the boundary (fraction of the diagonal) are on it
_EXIT_BISECTIONS = 30  # bisections locating where a pulled curve reaches the boundary
_NURBS_SPAN_SAMPLES = 50  # initial samples per knot span of an adaptively sampled NURBS
_NURBS_MIN_SAMPLES = 200
_NURBS_TOL_REL = 1e-6  # adaptive NURBS chord error, as a fraction of the control-polygon bbox diagonal
_NURBS_MAX_ROUNDS = 16  # bisection rounds of the adaptive sampling (each halves the flagged intervals)
_CUBIC_SAMPLES = 64  # samples per segment of a cubic USD BasisCurves
_WELD_REL = 1e-9  # plane-section endpoints closer than this fraction of the surface diagonal are one node
_BLOCK = 64  # segments per bounding box in crossing()
_BATCH = 256  # block pairs evaluated at a time in crossing()
_MAX_DIVISIONS = 1_000_000

# cubic segment basis matrices: point(t) = [1, t, t^2, t^3] @ M @ (P0, P1, P2, P3)
_CUBIC_BASIS = {
    "bezier": np.array([[1, 0, 0, 0], [-3, 3, 0, 0], [3, -6, 3, 0], [-1, 3, -3, 1]]) / 1.0,
    "bspline": np.array([[1, 4, 1, 0], [-3, 0, 3, 0], [3, -6, 3, 0], [-1, 3, -3, 1]]) / 6.0,
    "catmullRom": np.array([[0, 2, 0, 0], [-1, 0, 1, 0], [2, -5, 4, -1], [-1, 3, -3, 1]]) / 2.0,
}


class Curve:
    """A base curve: an ordered polyline in world coordinates.

    Parameters
    ----------
    points : array_like, shape (K, 3)
        Vertices in order [m]. Consecutive duplicates (closer than 1e-12 of
        the bounding-box diagonal to their predecessor) are removed; at least
        two distinct points must remain.

    Raises
    ------
    ValueError
        If ``points`` is not a finite (K, 3) array with two distinct points.

    Attributes
    ----------
    points : ndarray, shape (K, 3), float64
        Vertices [m] (read-only).
    arc : ndarray, shape (K,), float64
        Cumulative arc length at each vertex [m]; ``arc[0] == 0`` (read-only).
    length : float
        Total length [m].
    """

    def __init__(self, points):
        p = _finite(points, "points", "Curve")
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"Curve: points must have shape (K, 3), got {p.shape}")
        if len(p):
            step = np.linalg.norm(np.diff(p, axis=0), axis=1)
            p = p[np.r_[True, step > _DUP_REL * np.linalg.norm(np.ptp(p, axis=0))]]
        if len(p) < 2:
            raise ValueError(f"Curve: needs at least 2 distinct points, got {len(p)}")
        self.points: np.ndarray = _frozen(p)
        self.arc: np.ndarray = _frozen(np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        self.length: float = float(self.arc[-1])

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_polyline(cls, points) -> Curve:
        """The polyline through ``points`` (K, 3) [m]; same as ``Curve(points)``."""
        return cls(points)

    @classmethod
    def from_nurbs(cls, control_points, degree: int, knots=None, weights=None, *, samples=None) -> Curve:
        """Sample a (rational) B-spline curve into a polyline.

        Points are evaluated with de Boor's algorithm in homogeneous
        coordinates (w x, w y, w z, w), so weights give exact conics.

        Parameters
        ----------
        control_points : array_like, shape (n, 3)
            Control points [m], n > degree.
        degree : int
            Polynomial degree p >= 1.
        knots : array_like, shape (n + p + 1,), optional
            Non-decreasing knot vector; interior knots (strictly inside the
            domain ``[knots[p], knots[n]]``) may repeat at most p times. By
            default clamped uniform on [0, 1], so the curve starts at the first
            control point and ends at the last.
        weights : array_like, shape (n,), optional
            Positive weights; all ones (a polynomial B-spline) by default.
        samples : int, optional
            Sample the domain at ``samples`` evenly spaced parameters, plus
            every knot inside it (so kinks at knots are kept). By default the
            sampling is adaptive: 50 evenly spaced parameters per knot span
            (at least 200 in all), then intervals are bisected until each
            one's chord error (distance of the curve point at the parameter
            midpoint to the chord) is at most 1e-6 of the control polygon's
            bounding-box diagonal.

        Raises
        ------
        ValueError
            On a bad degree, control points, knot vector, weights or samples.
        """
        who = "Curve.from_nurbs"
        ctrl = _finite(control_points, "control_points", who)
        if ctrl.ndim != 2 or ctrl.shape[1] != 3:
            raise ValueError(f"{who}: control_points must have shape (n, 3), got {ctrl.shape}")
        degree, n = _integer(degree, "degree", who, minimum=1), len(ctrl)
        if n <= degree:
            raise ValueError(
                f"{who}: a degree-{degree} curve needs more than {degree} control points, got {n}"
            )
        knots = _knot_vector(knots, n, degree, who)
        w = np.ones(n) if weights is None else _finite(weights, "weights", who)
        if w.shape != (n,) or np.any(w <= 0):
            raise ValueError(f"{who}: weights must be {n} positive values, got shape {w.shape}")
        homogeneous = np.concatenate([ctrl * w[:, None], w[:, None]], axis=1)

        def evaluate(t):
            h = _de_boor(homogeneous, degree, knots, t)
            return h[:, :3] / h[:, 3:]

        lo, hi = knots[degree], knots[n]
        inner = knots[(knots > lo) & (knots < hi)]
        if samples is not None:
            samples = _integer(samples, "samples", who, minimum=2)
            return cls(evaluate(np.union1d(np.linspace(lo, hi, samples), inner)))
        spans = np.unique(np.r_[lo, inner, hi])
        per_span = max(_NURBS_SPAN_SAMPLES, math.ceil(_NURBS_MIN_SAMPLES / (len(spans) - 1)))
        frac = np.arange(per_span) / per_span
        t = np.r_[(spans[:-1, None] + np.diff(spans)[:, None] * frac).ravel(), hi]
        tol = _NURBS_TOL_REL * np.linalg.norm(np.ptp(ctrl, axis=0))
        return cls(_refine_samples(evaluate, t, tol))

    @classmethod
    def from_usd(cls, path, prim: str | None = None) -> Curve:
        """Read a curve prim of a USD file.

        The first curve of a ``UsdGeom.NurbsCurves`` or ``UsdGeom.BasisCurves``
        prim (the one at ``prim``, or the first such prim of the stage) is
        read at the default time code, with its local-to-world transform,
        scaled to metres by the stage's authored ``metersPerUnit`` and rotated
        to Z-up when the stage's authored ``upAxis`` is Y (unauthored: metres,
        Z-up; as :meth:`Surface.load <warpgrid.surface.Surface.load>`).

        * NurbsCurves: ``order``, ``knots``, ``points`` and the optional
          ``pointWeights`` go to :meth:`from_nurbs` (adaptive sampling over
          the full knot domain; authored ``ranges`` are ignored).
        * BasisCurves, type linear: the points as a polyline (closed when
          ``wrap`` is periodic).
        * BasisCurves, type cubic: each segment of the ``bezier``, ``bspline``
          or ``catmullRom`` basis sampled at 64 parameters, honouring
          ``wrap`` (nonperiodic, periodic, or pinned with the phantom end
          points of the USD schema).

        Parameters
        ----------
        path : str or os.PathLike
            The USD file.
        prim : str, optional
            Prim path of the curve to read.

        Raises
        ------
        FileNotFoundError
            If ``path`` does not exist.
        ValueError
            If the stage cannot be opened, holds no NurbsCurves or BasisCurves
            prim (or ``prim`` is none), or the curve data is malformed.
        """
        from pxr import Usd, UsdGeom

        from .usd import open_stage, to_world_metres

        who = "Curve.from_usd"
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{who}: no such file: {path}")
        stage = open_stage(path, who)
        curve_prim = _curve_prim(stage, path, prim, who)
        time = Usd.TimeCode.Default()
        if curve_prim.IsA(UsdGeom.NurbsCurves):
            local = _usd_nurbs(UsdGeom.NurbsCurves(curve_prim), time, f"{who}: {curve_prim.GetPath()}")
        else:
            local = _usd_basis(UsdGeom.BasisCurves(curve_prim), time, f"{who}: {curve_prim.GetPath()}")
        return cls(to_world_metres(stage, curve_prim, local, time))

    @classmethod
    def plane_sections(
        cls, surface, point, *, angle: float = 90.0, direction: float = 0.0
    ) -> tuple[Curve, Curve]:
        """The two base curves of the paper's case studies: vertical plane sections.

        Each section is the intersection of the surface with a vertical plane
        (one containing the global z axis direction) through ``point``; the
        first plane contains the horizontal direction at ``direction``
        degrees from global +x (counter-clockwise seen from +z), the second
        the one at ``direction + angle``. The plane's segments are chained
        into polylines, the polyline passing nearest ``point`` is kept and
        oriented so that its tangent there runs along the plane's horizontal
        direction. An open section runs from boundary to boundary; a closed
        one is cut open at its vertex farthest from ``point``. Where three or
        more section pieces meet (a non-manifold or folded mesh), the pieces
        are kept apart.

        Parameters
        ----------
        surface : Surface
            The surface.
        point : array_like, shape (3,)
            A point on (or above or below) the surface where the two curves
            cross [m].
        angle : float, optional
            Angle between the two planes [deg], in (0, 180).
        direction : float, optional
            Heading of the first plane from global +x [deg].

        Returns
        -------
        (Curve, Curve)
            The sections along ``direction`` and ``direction + angle``.

        Raises
        ------
        ValueError
            If ``angle`` is not in (0, 180), ``point`` is not a finite
            point, or a plane misses the surface.
        """
        who = "Curve.plane_sections"
        p = _finite(point, "point", who)
        if p.shape != (3,):
            raise ValueError(f"{who}: point must have shape (3,), got {p.shape}")
        angle, direction = float(angle), float(direction)
        if not 0.0 < angle < 180.0:
            raise ValueError(f"{who}: angle must lie in (0, 180) degrees, got {angle}")
        if not math.isfinite(direction):
            raise ValueError(f"{who}: direction must be finite, got {direction}")
        first, second = (
            cls(_vertical_section(surface, p, heading, who)) for heading in (direction, direction + angle)
        )
        return first, second

    # ------------------------------------------------------------------ queries

    def point_at(self, s) -> np.ndarray:
        """Point at arc length ``s``.

        Parameters
        ----------
        s : float or array_like, shape (...)
            Arc length from the start [m], in [0, length].

        Returns
        -------
        ndarray, shape (..., 3)
            Points on the polyline [m].

        Raises
        ------
        ValueError
            If ``s`` is not finite or lies outside [0, length].
        """
        s, i = self._locate(s, "Curve.point_at")
        frac = (s - self.arc[i]) / (self.arc[i + 1] - self.arc[i])
        return self.points[i] + frac[..., None] * (self.points[i + 1] - self.points[i])

    def tangent_at(self, s) -> np.ndarray:
        """Unit tangent at arc length ``s``: the direction of the segment there.

        At a vertex the segment that starts there is used (the last segment
        at ``s == length``).

        Parameters
        ----------
        s : float or array_like, shape (...)
            Arc length from the start [m], in [0, length].

        Returns
        -------
        ndarray, shape (..., 3)
            Unit vectors.

        Raises
        ------
        ValueError
            If ``s`` is not finite or lies outside [0, length].
        """
        _, i = self._locate(s, "Curve.tangent_at")
        d = self.points[i + 1] - self.points[i]
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    # ------------------------------------------------------------------ derived curves

    def on_surface(self, surface, *, spacing: float | None = None) -> Curve:
        """The curve pulled onto the surface.

        The curve is resampled at (about) ``spacing`` arc length, keeping its
        own vertices, and every sample is replaced by its closest surface
        point. Where the curve runs past the surface boundary its samples
        would slide along the boundary; instead the curve is cut where it
        leaves the surface: the longest run of samples pulled into the
        interior is kept, and ends where the pulled curve comes within 1e-6
        of the surface diagonal of the boundary (located by bisection between
        samples; a curve pulled
        entirely onto the boundary, such as a boundary chosen as base curve,
        is kept whole). Extend the surface to keep an extended curve.

        Parameters
        ----------
        surface : Surface
            The surface.
        spacing : float, optional
            Sample spacing along the curve [m]; ``surface.diagonal / 2000``
            by default.

        Raises
        ------
        ValueError
            If ``spacing`` is not positive, or the pulled curve collapses to
            a point.
        """
        who = "Curve.on_surface"
        spacing = surface.diagonal / 2000.0 if spacing is None else _positive(spacing, "spacing", who)
        s = self._resampled_arc(spacing)
        closest, interior = _pull(surface, self.point_at(s))
        if not interior.any():
            return Curve(closest)
        start, stop = _longest_run(interior)
        head = [self._boundary_exit(surface, s[start - 1], s[start])] if start > 0 else []
        tail = [self._boundary_exit(surface, s[stop], s[stop - 1])] if stop < len(s) else []
        return Curve(np.vstack([*head, closest[start:stop], *tail]))

    def extended(self, by: float) -> Curve:
        """The curve continued straight past both ends.

        Used to run base curves past the surface boundary (the paper extends
        surface and base curves by 2 to 3 rod lengths); pull the result onto
        the extended surface with :meth:`on_surface`.

        Parameters
        ----------
        by : float
            Extension at each end [m], >= 0, along the end tangents
            (:meth:`tangent_at` at 0 and at ``length``).

        Raises
        ------
        ValueError
            If ``by`` is negative or not finite.
        """
        by = float(by)
        if not (math.isfinite(by) and by >= 0.0):
            raise ValueError(f"Curve.extended: by must be >= 0 and finite, got {by}")
        t0, t1 = self.tangent_at(np.array([0.0, self.length]))
        return Curve(np.vstack([self.points[0] - by * t0, self.points, self.points[-1] + by * t1]))

    def split_at(self, s: float) -> tuple[Curve | None, Curve | None]:
        """The two halves of the curve on either side of arc length ``s``.

        Both halves start at the split point and run away from it: the first
        is the part before ``s``, reversed; the second the part after.

        Parameters
        ----------
        s : float
            Arc length of the split [m], in [0, length].

        Returns
        -------
        (Curve or None, Curve or None)
            A half of length below 1e-9 of the curve's length is None.

        Raises
        ------
        ValueError
            If ``s`` is not a finite scalar in [0, length].
        """
        if np.ndim(s) != 0:
            raise ValueError(f"Curve.split_at: s must be a scalar, got shape {np.shape(s)}")
        s = float(self._locate(s, "Curve.split_at")[0])
        eps = _ARC_REL * self.length
        split = self.point_at(s)
        before = self.points[self.arc < s - eps][::-1]
        after = self.points[self.arc > s + eps]
        return tuple(Curve(np.vstack([split, part])) if len(part) else None for part in (before, after))

    def divide(self, chord) -> np.ndarray:
        """Points along the curve at given straight-line distances from each other.

        From the start, point i (i = 1, 2, ...) is the first point of the
        polyline beyond point i - 1 at chord (Euclidean) distance
        ``chord(i)`` from it: the exact exit of the polyline from the sphere
        of that radius. The division stops when the rest of the curve stays
        inside the next sphere (the last partial step is not added).

        Parameters
        ----------
        chord : float or callable
            The chord length [m], > 0, or a function ``i -> length`` of the
            1-based step index (e.g. ``lambda i: R * k(i)`` for eq. 17).

        Returns
        -------
        ndarray, shape (M + 1, 3)
            The start point, then the M division points [m].

        Raises
        ------
        ValueError
            If a chord length is not positive and finite, or more than one
            million points would be made.
        """
        who = "Curve.divide"
        fixed = None if callable(chord) else _positive(chord, "chord", who)
        pts = self.points
        out = [pts[0]]
        seg, t, current = 0, 0.0, pts[0]
        for i in range(1, _MAX_DIVISIONS + 1):
            c = fixed if fixed is not None else _positive(chord(i), f"chord({i})", who)
            j = _first_outside(pts, seg + 1, current, c)
            if j is None:
                return np.array(out)
            start = t if j - 1 == seg else 0.0
            seg, t = j - 1, _sphere_exit(pts[j - 1], pts[j], current, c, start)
            current = pts[seg] + t * (pts[seg + 1] - pts[seg])
            out.append(current)
        raise ValueError(f"{who}: more than {_MAX_DIVISIONS} points; the chord length is too small")

    def __repr__(self) -> str:
        return f"Curve(points={len(self.points)}, length={self.length:.6g} m)"

    # ------------------------------------------------------------------ internals

    def _locate(self, s, who: str) -> tuple[np.ndarray, np.ndarray]:
        """Arc lengths clipped to [0, length] and the index of the segment of each."""
        s = np.asarray(s, dtype=np.float64)
        eps = _ARC_REL * self.length
        if not np.all(np.isfinite(s)) or np.any(s < -eps) or np.any(s > self.length + eps):
            raise ValueError(f"{who}: s must be finite and in [0, {self.length:.6g}] m")
        s = np.clip(s, 0.0, self.length)
        i = np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.points) - 2)
        return s, i

    def _boundary_exit(self, surface, outside: float, inside: float) -> np.ndarray:
        """Where the pulled curve reaches the boundary between arc lengths `inside` (pulled into the
        interior) and `outside` (pulled onto the boundary), by bisection: (3,) [m]."""
        for _ in range(_EXIT_BISECTIONS):
            mid = 0.5 * (outside + inside)
            if _pull(surface, self.point_at(mid)[None])[1][0]:
                inside = mid
            else:
                outside = mid
        return _pull(surface, self.point_at(outside)[None])[0][0]

    def _resampled_arc(self, spacing: float) -> np.ndarray:
        """Arc lengths every ~spacing plus the inner vertices (samples within spacing/4 of one dropped)."""
        even = np.linspace(0.0, self.length, max(1, math.ceil(self.length / spacing)) + 1)
        inner = self.arc[1:-1]
        if inner.size:
            k = np.searchsorted(inner, even)
            gap = np.minimum(
                np.abs(even - inner[np.maximum(k - 1, 0)]),
                np.abs(even - inner[np.minimum(k, inner.size - 1)]),
            )
            keep = gap >= 0.25 * spacing
            keep[[0, -1]] = True
            even = even[keep]
        return np.union1d(even, inner)


def crossing(c1: Curve, c2: Curve, *, tolerance: float, near=None) -> tuple[np.ndarray, float, float]:
    """Where two base curves cross: the closest approach of the two polylines.

    All segment pairs are compared exactly (closest points of two segments),
    pruned with bounding boxes of 64 segments. Segment pairs closer than
    ``tolerance`` are grouped into crossings (runs of neighbouring segments
    on both curves); each crossing is its closest pair.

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
    ValueError
        If the closest approach is farther than ``tolerance``, or an
        argument is malformed.
    """
    who = "crossing"
    tolerance = _positive(tolerance, "tolerance", who)
    if not (isinstance(c1, Curve) and isinstance(c2, Curve)):
        raise ValueError(f"{who}: c1 and c2 must be Curve instances")
    if near is not None:
        near = _finite(near, "near", who)
        if near.shape != (3,):
            raise ValueError(f"{who}: near must have shape (3,), got {near.shape}")
    i, j, d, u, v, closest = _close_pairs(c1.points, c2.points, tolerance)
    if closest > tolerance:
        raise ValueError(
            f"base curves do not cross: closest approach {closest:.4g} m > tolerance {tolerance:.4g} m"
        )
    label = _components(i, j, len(c2.points) - 1)
    order = np.lexsort((d, label))
    best = order[np.r_[True, np.diff(label[order]) != 0]]  # the closest pair of each crossing
    i, j, u, v = i[best], j[best], u[best], v[best]
    p1, p2 = c1.points, c2.points
    points = 0.5 * (p1[i] + u[:, None] * (p1[i + 1] - p1[i]) + p2[j] + v[:, None] * (p2[j + 1] - p2[j]))
    s1 = c1.arc[i] + u * (c1.arc[i + 1] - c1.arc[i])
    s2 = c2.arc[j] + v * (c2.arc[j + 1] - c2.arc[j])
    pick = (
        np.argmin(np.linalg.norm(points - near, axis=1))
        if near is not None
        else np.argmin(np.abs(s1 - 0.5 * c1.length))
    )
    return points[pick], float(s1[pick]), float(s2[pick])


# ---------------------------------------------------------------------- argument checks


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.flags.writeable = False
    return a


def _finite(x, label: str, who: str) -> np.ndarray:
    try:
        a = np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {label} must be numeric, got {type(x).__name__}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who}: {label} must be finite")
    return a


def _integer(x, label: str, who: str, *, minimum: int) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < minimum:
        raise ValueError(f"{who}: {label} must be an integer >= {minimum}, got {x!r}")
    return int(x)


def _positive(x, label: str, who: str) -> float:
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {label} must be a number, got {x!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{who}: {label} must be > 0 and finite, got {x}")
    return x


# ---------------------------------------------------------------------- surface


def _pull(surface, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest surface points (N, 3) and whether each lies off the boundary (N,)."""
    closest, _, _ = surface.closest_point(points, max_dist=math.inf)
    return closest, surface.distance_to_boundary(closest) > _BOUNDARY_REL * surface.diagonal


def _longest_run(mask: np.ndarray) -> tuple[int, int]:
    """(start, stop) of the longest run of True in a mask with at least one True."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    starts, stops = edges[::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


# ---------------------------------------------------------------------- NURBS


def _knot_vector(knots, n: int, degree: int, who: str) -> np.ndarray:
    """Checked knot vector (n + degree + 1,); clamped uniform on [0, 1] when None."""
    if knots is None:
        return np.r_[np.zeros(degree), np.linspace(0.0, 1.0, n - degree + 1), np.ones(degree)]
    k = _finite(knots, "knots", who)
    if k.shape != (n + degree + 1,):
        raise ValueError(
            f"{who}: knots must have n + degree + 1 = {n + degree + 1} values for {n} control points "
            f"of degree {degree}, got shape {k.shape}"
        )
    if np.any(np.diff(k) < 0):
        raise ValueError(f"{who}: knots must be non-decreasing")
    lo, hi = k[degree], k[n]
    if not lo < hi:
        raise ValueError(f"{who}: the knot domain [knots[{degree}], knots[{n}]] = [{lo}, {hi}] is empty")
    inner, counts = np.unique(k[(k > lo) & (k < hi)], return_counts=True)
    if np.any(counts > degree):
        raise ValueError(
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
        bad = _point_segment_distance(mid, pts[:-1], pts[1:]) > tol
        if not bad.any():
            break
        t = np.concatenate([t, mid_t[bad]])
        order = np.argsort(t, kind="stable")
        t, pts = t[order], np.concatenate([pts, mid[bad]])[order]
    return pts


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points p to segments ab, all (N, 3) (broadcasting)."""
    ab, ap = b - a, p - a
    t = np.clip(
        np.einsum("...k,...k->...", ap, ab) / np.maximum(np.einsum("...k,...k->...", ab, ab), 1e-300), 0, 1
    )
    return np.linalg.norm(ap - t[..., None] * ab, axis=-1)


# ---------------------------------------------------------------------- USD


def _curve_prim(stage, path: Path, prim_path: str | None, who: str):
    from pxr import UsdGeom

    def is_curve(p):
        return p.IsValid() and (p.IsA(UsdGeom.NurbsCurves) or p.IsA(UsdGeom.BasisCurves))

    if prim_path is not None:
        prim = stage.GetPrimAtPath(prim_path)
        if not is_curve(prim):
            raise ValueError(f"{who}: {path} has no UsdGeom.NurbsCurves or BasisCurves prim at {prim_path}")
        return prim
    prim = next((p for p in stage.Traverse() if is_curve(p)), None)
    if prim is None:
        raise ValueError(f"{who}: {path} holds no UsdGeom.NurbsCurves or BasisCurves prim")
    return prim


def _first_curve(curves, time, where: str) -> tuple[np.ndarray, int]:
    """Points (all curves of the prim) and the vertex count of its first curve."""
    points = np.asarray(curves.GetPointsAttr().Get(time) or [], dtype=np.float64).reshape(-1, 3)
    counts = list(curves.GetCurveVertexCountsAttr().Get(time) or [])
    if not counts or counts[0] < 2 or counts[0] > len(points):
        raise ValueError(f"{where}: curveVertexCounts {counts[:4]} do not fit its {len(points)} points")
    return points, int(counts[0])


def _usd_nurbs(curves, time, where: str) -> np.ndarray:
    points, count = _first_curve(curves, time, where)
    order = list(curves.GetOrderAttr().Get(time) or [])
    knots = np.asarray(curves.GetKnotsAttr().Get(time) or [], dtype=np.float64)
    weights = np.asarray(curves.GetPointWeightsAttr().Get(time) or [], dtype=np.float64)
    if not order:
        raise ValueError(f"{where}: NurbsCurves has no order")
    if len(knots) < count + order[0]:
        raise ValueError(f"{where}: needs {count + order[0]} knots for its first curve, has {len(knots)}")
    try:
        return Curve.from_nurbs(
            points[:count], order[0] - 1, knots[: count + order[0]], weights[:count] if len(weights) else None
        ).points
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def _usd_basis(curves, time, where: str) -> np.ndarray:
    points, count = _first_curve(curves, time, where)
    points = points[:count]
    kind, basis, wrap = (
        str(a.Get(time)) for a in (curves.GetTypeAttr(), curves.GetBasisAttr(), curves.GetWrapAttr())
    )
    if kind == "linear":
        return np.vstack([points, points[:1]]) if wrap == "periodic" else points
    if basis not in _CUBIC_BASIS:
        raise ValueError(f"{where}: unsupported cubic basis {basis!r}")
    windows = _cubic_windows(points, basis, wrap)
    if not len(windows):
        raise ValueError(f"{where}: too few points ({count}) for a {wrap} cubic {basis} curve")
    t = np.linspace(0.0, 1.0, _CUBIC_SAMPLES + 1)
    powers = t[:, None] ** np.arange(4)  # (S, 4)
    samples = np.einsum("sa,ab,wbk->wsk", powers, _CUBIC_BASIS[basis], windows)  # (W, S, 3)
    return np.vstack([samples[:, :-1].reshape(-1, 3), samples[-1, -1]])


def _cubic_windows(points: np.ndarray, basis: str, wrap: str) -> np.ndarray:
    """The four control points of each cubic segment, (W, 4, 3), following the USD wrap rules."""
    if basis == "bezier":
        p = np.vstack([points, points[:1]]) if wrap == "periodic" else points
        starts = np.arange(0, len(p) - 3, 3)
    else:
        if wrap == "periodic":
            p = np.vstack([points, points[:3]])
        elif wrap == "pinned":
            p = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
        else:
            p = points
        starts = np.arange(len(p) - 3)
    return p[starts[:, None] + np.arange(4)]


# ---------------------------------------------------------------------- plane sections


def _vertical_section(surface, point: np.ndarray, heading: float, who: str) -> np.ndarray:
    """The section polyline (K, 3) of the vertical plane at `heading` degrees through point."""
    rad = math.radians(heading)
    along = np.array([math.cos(rad), math.sin(rad), 0.0])
    segments = trimesh.intersections.mesh_plane(surface.mesh, np.array([-along[1], along[0], 0.0]), point)
    if len(segments) == 0:
        raise ValueError(
            f"{who}: the vertical plane at {heading:g} deg through {point.tolist()} misses the surface"
        )
    chains = _chains(np.asarray(segments, dtype=np.float64) - surface.origin, _WELD_REL * surface.diagonal)
    chains = [c + surface.origin for c in chains]
    gaps = [_point_segment_distance(point, c[:-1], c[1:]) for c in chains]
    best = int(np.argmin([g.min() for g in gaps]))
    chain, nearest = chains[best], int(np.argmin(gaps[best]))
    if len(chain) > 2 and np.array_equal(
        chain[0], chain[-1]
    ):  # closed: cut at the vertex farthest from point
        far = int(np.argmax(np.linalg.norm(chain[:-1] - point, axis=1)))
        nearest = (nearest - far) % (len(chain) - 1)
        chain = np.roll(chain[:-1], -far, axis=0)
        chain = np.vstack([chain, chain[:1]])
    return chain if np.dot(chain[nearest + 1] - chain[nearest], along) >= 0 else chain[::-1]


def _chains(segments: np.ndarray, tol: float) -> list[np.ndarray]:
    """Chain segments (S, 2, 3) into polylines; endpoints within ~tol are welded.

    Chains end where a node has one or more than two segments; a closed
    chain repeats its first point at the end.
    """
    flat = segments.reshape(-1, 3)
    node = _merge_close(flat, tol).reshape(-1, 2)
    edges = np.unique(np.sort(node[node[:, 0] != node[:, 1]], axis=1), axis=0).tolist()
    incident: dict[int, list[int]] = {}
    for e, (a, b) in enumerate(edges):
        incident.setdefault(a, []).append(e)
        incident.setdefault(b, []).append(e)
    used = [False] * len(edges)
    ends = [v for v, es in incident.items() if len(es) != 2]
    paths = []
    for v0 in ends + list(incident):  # open chains from their ends first, then the loops
        for e0 in incident[v0]:
            if used[e0]:
                continue
            path, v, e = [v0], v0, e0
            while True:
                used[e] = True
                v = edges[e][0] + edges[e][1] - v
                path.append(v)
                if len(incident[v]) != 2:
                    break
                e = next((f for f in incident[v] if not used[f]), None)
                if e is None:
                    break
            paths.append(flat[path])
    return paths


# ---------------------------------------------------------------------- divide


def _first_outside(pts: np.ndarray, j0: int, center: np.ndarray, radius: float) -> int | None:
    """Index of the first vertex from j0 on at distance >= radius from center, or None."""
    width = 64
    while j0 < len(pts):
        d2 = np.sum((pts[j0 : j0 + width] - center) ** 2, axis=1)
        hit = np.flatnonzero(d2 >= radius * radius)
        if hit.size:
            return j0 + int(hit[0])
        j0, width = j0 + width, 2 * width
    return None


def _sphere_exit(a: np.ndarray, b: np.ndarray, center: np.ndarray, radius: float, start: float) -> float:
    """Largest t in [start, 1] with |a + t (b - a) - center| = radius (the segment leaves the sphere)."""
    d, f = b - a, a - center
    qa, qb, qc = float(d @ d), float(d @ f), float(f @ f) - radius * radius
    root = math.sqrt(max(qb * qb - qa * qc, 0.0))
    t = (root - qb) / qa if qb <= 0 else qc / (-qb - root)  # the larger root, without cancellation
    return min(max(t, start), 1.0)


# ---------------------------------------------------------------------- crossing


def _segment_closest(a0, a1, b0, b1):
    """Closest points of segment pairs (N, 3): parameters u, v in [0, 1] and the distance."""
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


def _block_boxes(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding boxes (lo, hi), each (B, 3), of consecutive blocks of _BLOCK segments."""
    starts = np.arange(0, len(pts) - 1, _BLOCK)
    lo = np.minimum.reduceat(np.minimum(pts[:-1], pts[1:]), starts, axis=0)
    hi = np.maximum.reduceat(np.maximum(pts[:-1], pts[1:]), starts, axis=0)
    return lo, hi


def _close_pairs(p1: np.ndarray, p2: np.ndarray, tolerance: float):
    """Segment pairs (i, j) within tolerance, with distance and parameters, and the closest distance.

    Block pairs are visited by increasing box distance: all with box distance
    <= tolerance, and, while no pair is within tolerance, on until the box
    distance exceeds the closest distance found.
    """
    n1, n2 = len(p1) - 1, len(p2) - 1
    (lo1, hi1), (lo2, hi2) = _block_boxes(p1), _block_boxes(p2)
    gap = np.maximum(np.maximum(lo2[None] - hi1[:, None], lo1[:, None] - hi2[None]), 0.0)
    box = np.linalg.norm(gap, axis=2).ravel()
    order = np.argsort(box, kind="stable")
    offsets = np.arange(_BLOCK)
    found, closest = [], math.inf
    for start in range(0, order.size, _BATCH):
        if box[order[start]] > (tolerance if found else closest):
            break
        b1, b2 = np.divmod(order[start : start + _BATCH], len(lo2))
        i = np.broadcast_to((b1[:, None] * _BLOCK + offsets)[:, :, None], (len(b1), _BLOCK, _BLOCK))
        j = np.broadcast_to((b2[:, None] * _BLOCK + offsets)[:, None, :], (len(b1), _BLOCK, _BLOCK))
        valid = (i < n1) & (j < n2)
        i, j = i[valid], j[valid]
        u, v, d = _segment_closest(p1[i], p1[i + 1], p2[j], p2[j + 1])
        closest = min(closest, float(d.min()))
        near = d <= tolerance
        if near.any():
            found.append((i[near], j[near], d[near], u[near], v[near]))
    if not found:
        empty = np.zeros(0)
        return empty.astype(int), empty.astype(int), empty, empty, empty, closest
    i, j, d, u, v = (np.concatenate(x) for x in zip(*found, strict=True))
    return i, j, d, u, v, closest


def _components(i: np.ndarray, j: np.ndarray, n2: int) -> np.ndarray:
    """Connected components of segment pairs (i, j) under 8-neighbourhood: a label per pair."""
    key = i * n2 + j
    order = np.argsort(key)
    key_sorted = key[order]
    n = len(key)
    neighbours = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            jj = j + dj
            target = (i + di) * n2 + jj
            pos = np.minimum(np.searchsorted(key_sorted, target), n - 1)
            hit = (key_sorted[pos] == target) & (jj >= 0) & (jj < n2)
            neighbours.append(np.where(hit, order[pos], np.arange(n)))
    neighbours = np.stack(neighbours)
    label = np.arange(n)
    while True:
        new = label[neighbours].min(axis=0)
        new = new[new]
        if np.array_equal(new, label):
            return label
        label = new
