"""The base curve of the curve-based progressive method (CBPM, section 4 of the paper).

CBPM starts from two crossing base curves on the surface. :class:`Curve` holds one as an
ordered polyline in world coordinates (metres, float64) and does what the method asks of it:
build it from a NURBS (:mod:`.nurbs`), a USD curve prim (:mod:`.read`) or a plane section of the
surface (vertical or normal, :mod:`.sections`); pull it onto the surface; extend it past the surface
boundary; split it at the crossing of the two base curves (:func:`~warpgrid.curve.crossing`)
into half base curves running away from the crossing; and divide a half base curve into equal
(or scheduled) chord lengths, the initial point sets q1 and q2.
"""

from __future__ import annotations

import collections
import hashlib
import math

import numpy as np

from ..checks import finite_array, positive
from ..errors import GridError
from ..surface.mesh import frozen
from .nurbs import sample_nurbs
from .read import read_usd_curve
from .sections import section, vertical_section

__all__ = ["Curve", "PLANES"]

PLANES = ("vertical", "normal")
"""The ``planes`` of :meth:`Curve.plane_sections`."""

_DUP_REL = 1e-12  # points closer than this fraction of the bbox diagonal to their predecessor are dropped
_ARC_REL = 1e-9  # arc-length slack of point_at / split_at, as a fraction of the length
PULLED_KEPT = 16  # curves pulled onto one surface kept for its next runs (a CBPM run pulls four)
_BOUNDARY_REL = 1e-6  # pulled points this close to the boundary (fraction of the diagonal) are on it
_EXIT_BISECTIONS = 30  # bisections locating where a pulled curve reaches the boundary
_EXIT_LEVELS = 5  # bisections per surface query: the 31 midpoints of 5 levels pulled at once
_MAX_DIVISIONS = 1_000_000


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
    GridError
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
        p = finite_array(points, "points", "Curve")
        if p.ndim != 2 or p.shape[1] != 3:
            raise GridError(f"Curve: points must have shape (K, 3), got {p.shape}")
        if len(p):
            step = np.linalg.norm(np.diff(p, axis=0), axis=1)
            p = p[np.r_[True, step > _DUP_REL * np.linalg.norm(np.ptp(p, axis=0))]]
        if len(p) < 2:
            raise GridError(f"Curve: needs at least 2 distinct points, got {len(p)}")
        self.points: np.ndarray = frozen(p)
        self.arc: np.ndarray = frozen(np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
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
        GridError
            On a bad degree, control points, knot vector, weights or samples.
        """
        return cls(sample_nurbs(control_points, degree, knots, weights, samples=samples, who="Curve.from_nurbs"))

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
        GridError
            If the stage cannot be opened, holds no NurbsCurves or BasisCurves
            prim (or ``prim`` is none), or the curve data is malformed.
        """
        return cls(read_usd_curve(path, prim, "Curve.from_usd"))

    @classmethod
    def plane_sections(
        cls, surface, point, *, angle: float = 90.0, direction: float = 0.0, planes: str = "vertical"
    ) -> tuple[Curve, Curve]:
        """The two base curves of the paper's case studies: plane sections.

        Each section is the intersection of the surface with a plane through
        ``point``: with ``planes="vertical"`` (the paper's) a vertical plane
        (one containing the global z axis direction), the first containing the
        horizontal direction at ``direction`` degrees from global +x
        (counter-clockwise seen from +z), the second the one at ``direction +
        angle``; with ``planes="normal"`` a plane containing the surface normal
        at the surface point closest to ``point`` (a normal section: it stays
        on an overhanging or steep surface where a vertical plane cuts it
        obliquely), the directions measured in the tangent plane there from
        global +x projected on it, counter-clockwise about the normal
        (``Surface.frame_at``). The plane's segments are chained into
        polylines, the polyline passing nearest ``point`` is kept and oriented
        so that its tangent there runs along the plane's direction. An open
        section runs from boundary to boundary; a closed one is cut open at its
        vertex farthest from ``point``. Where three or more section pieces meet
        (a non-manifold or folded mesh), the pieces are kept apart.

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
            Heading of the first plane [deg].
        planes : "vertical" or "normal", optional
            Vertical planes, or planes through the surface normal.

        Returns
        -------
        (Curve, Curve)
            The sections along ``direction`` and ``direction + angle``.

        Raises
        ------
        GridError
            If ``angle`` is not in (0, 180), ``point`` is not a finite
            point, ``planes`` is unknown, or a plane misses the surface.
        """
        who = "Curve.plane_sections"
        p = finite_array(point, "point", who)
        if p.shape != (3,):
            raise GridError(f"{who}: point must have shape (3,), got {p.shape}")
        angle, direction = float(angle), float(direction)
        if not 0.0 < angle < 180.0:
            raise GridError(f"{who}: angle must lie in (0, 180) degrees, got {angle}")
        if not math.isfinite(direction):
            raise GridError(f"{who}: direction must be finite, got {direction}")
        if planes not in PLANES:
            raise GridError(f"{who}: planes must be one of {PLANES}, got {planes!r}")
        headings = (direction, direction + angle)
        if planes == "vertical":
            return tuple(cls(vertical_section(surface, p, heading, who)) for heading in headings)
        origin, normal, x_axis, y_axis = surface.frame_at(p)
        out = []
        for heading in headings:
            rad = math.radians(heading)
            try:
                out.append(cls(section(surface, origin, math.cos(rad) * x_axis + math.sin(rad) * y_axis, normal)))
            except ValueError:
                raise GridError(f"{who}: the normal plane at {heading:g} deg through {origin.tolist()} misses "
                                "the surface") from None
        return tuple(out)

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
        GridError
            If ``s`` is not finite or lies outside [0, length].
        """
        s, i = self._locate(s, "Curve.point_at")
        frac = (s - self.arc[i]) / (self.arc[i + 1] - self.arc[i])
        return self.points[i] + frac[..., None] * (self.points[i + 1] - self.points[i])

    def tangent_at(self, s) -> np.ndarray:
        """Unit tangent (..., 3) at arc length ``s`` (as for :meth:`point_at`): the direction of the
        segment there; at a vertex the segment that starts there (the last one at ``s == length``)."""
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
        GridError
            If ``spacing`` is not positive, or the pulled curve collapses to
            a point.
        """
        who = "Curve.on_surface"
        spacing = surface.diagonal / 2000.0 if spacing is None else positive(spacing, "spacing", who)
        pulled = surface.derived("pulled curves", collections.OrderedDict)
        key = (hashlib.blake2b(self.points.tobytes(), digest_size=16).digest(), float(spacing))
        if key not in pulled:
            pulled[key] = self._pulled(surface, spacing)
            while len(pulled) > PULLED_KEPT:
                pulled.popitem(last=False)
        pulled.move_to_end(key)
        return pulled[key]

    def _pulled(self, surface, spacing: float) -> Curve:
        """:meth:`on_surface`, computed."""
        s = self._resampled_arc(spacing)
        closest, interior = _pull(surface, self.point_at(s))
        if not interior.any():
            return Curve(closest)
        start, stop = _longest_run(interior)
        ends = [(s[start - 1], s[start])] if start > 0 else []
        ends += [(s[stop], s[stop - 1])] if stop < len(s) else []
        exits = list(self._boundary_exits(surface, *np.array(ends).T)) if ends else []
        head = exits[:1] if start > 0 else []
        tail = exits[-1:] if stop < len(s) else []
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
        GridError
            If ``by`` is negative or not finite.
        """
        by = float(by)
        if not (math.isfinite(by) and by >= 0.0):
            raise GridError(f"Curve.extended: by must be >= 0 and finite, got {by}")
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
        GridError
            If ``s`` is not a finite scalar in [0, length].
        """
        if np.ndim(s) != 0:
            raise GridError(f"Curve.split_at: s must be a scalar, got shape {np.shape(s)}")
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
        GridError
            If a chord length is not positive and finite, or more than one
            million points would be made.
        """
        who = "Curve.divide"
        fixed = None if callable(chord) else positive(chord, "chord", who)
        pts = self.points
        out = [pts[0]]
        seg, t, current = 0, 0.0, pts[0]
        for i in range(1, _MAX_DIVISIONS + 1):
            c = fixed if fixed is not None else positive(chord(i), f"chord({i})", who)
            j = _first_outside(pts, seg + 1, current, c)
            if j is None:
                return np.array(out)
            start = t if j - 1 == seg else 0.0
            seg, t = j - 1, _sphere_exit(pts[j - 1], pts[j], current, c, start)
            current = pts[seg] + t * (pts[seg + 1] - pts[seg])
            out.append(current)
        raise GridError(f"{who}: more than {_MAX_DIVISIONS} points; the chord length is too small")

    def __repr__(self) -> str:
        return f"Curve(points={len(self.points)}, length={self.length:.6g} m)"

    # ------------------------------------------------------------------ internals

    def _locate(self, s, who: str) -> tuple[np.ndarray, np.ndarray]:
        """Arc lengths clipped to [0, length] and the index of the segment of each."""
        s = np.asarray(s, dtype=np.float64)
        eps = _ARC_REL * self.length
        if not np.all(np.isfinite(s)) or np.any(s < -eps) or np.any(s > self.length + eps):
            raise GridError(f"{who}: s must be finite and in [0, {self.length:.6g}] m")
        s = np.clip(s, 0.0, self.length)
        i = np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.points) - 2)
        return s, i

    def _boundary_exits(self, surface, outside: np.ndarray, inside: np.ndarray) -> np.ndarray:
        """Where the pulled curve reaches the boundary between arc lengths `inside` (pulled into the
        interior) and `outside` (pulled onto the boundary), by bisection, all exits at once:
        (E, 3) [m] for E pairs of arc lengths. Each surface query pulls the midpoints of
        ``_EXIT_LEVELS`` levels of the bisection tree below the brackets, then follows the path
        through them: the same midpoints and brackets as halving once per query."""
        exits = np.arange(len(outside))
        for done in range(0, _EXIT_BISECTIONS, _EXIT_LEVELS):
            o, i, mids = outside[None], inside[None], []
            for _ in range(min(_EXIT_LEVELS, _EXIT_BISECTIONS - done)):  # level l: (2^l, E) brackets
                mids.append(0.5 * (o + i))  # the bracket b's children: 2b (mid inside), 2b + 1
                o = np.stack([o, mids[-1]], axis=1).reshape(-1, len(exits))
                i = np.stack([mids[-1], i], axis=1).reshape(-1, len(exits))
            interior = _pull(surface, self.point_at(np.concatenate(mids).ravel()))[1].reshape(-1, len(exits))
            b = np.zeros(len(exits), dtype=np.int64)
            for level, mid in enumerate(mids):
                inner, mid = interior[2**level - 1 + b, exits], mid[b, exits]
                inside, outside = np.where(inner, mid, inside), np.where(inner, outside, mid)
                b = 2 * b + ~inner
        return _pull(surface, self.point_at(outside))[0]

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

