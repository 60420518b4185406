"""The defaults a method takes when the user names no start: PBPM's centre point, CBPM's base curves.

Both look for where a lattice can grow farthest before it meets the boundary (or itself): the
centre is the surface point farthest from the boundary, and the base curves are the two normal
plane sections through it along its principal directions of curvature (or, where none stands out,
those that stay longest on the surface).
"""

from __future__ import annotations

import math

import numpy as np

from ..curve import Curve
from ..errors import GridError

__all__ = ["ANISOTROPY", "default_centre", "default_curves", "principal_heading", "SECTION_HEADINGS"]

SECTION_HEADINGS = 12
"""Headings tried for the default plane sections where no principal direction stands out, evenly
over 180 degrees."""

CENTRE_CELLS = 2000
""":func:`default_centre` measures one vertex per cell of about this many, then only the cells
that could hold the farthest one (a distance moves no faster than the point: a cell's vertices lie
within its radius of what its first one measured). The benchmark cap's 65k vertices cost 2 s
measured in full."""

_LAST_CELLS = 64
"""The cells that could hold the farthest vertex are bucketed again, in cells of about 8 vertices
(at least this many cells), until under twice this many vertices are left or no cell drops out;
those are all measured."""

ANISOTROPY = 0.2
"""The principal curvatures must differ by this share of the larger for their directions to set the
default base curves."""

FIT_RADIUS = 0.1
"""Share of the surface's diagonal: the vertices this near the centre fit its curvature."""

FIT_MIN_VERTICES = 12

_TIE = 1e-3
"""Vertices within this fraction of the largest distance to the boundary tie; the one nearest the
centroid wins, so a symmetric surface gets its symmetric centre whatever its tessellation."""


def default_centre(surface) -> np.ndarray:
    """(3,) world [m]: the mesh vertex farthest from the boundary (Euclidean distance to the
    boundary polylines), of the tied ones the nearest to the centroid; the point nearest the
    centroid on a closed surface (or where it is as far from the boundary).

    A ring grows from here farthest before it meets the boundary. The point nearest the centroid
    can sit on the rim of a hole (an oculus roof's centroid lies in the oculus), where PBPM's
    first rings fall off the surface at once.
    """
    return surface.derived("default_centre", lambda: _farthest_from_boundary(surface)).copy()


def _farthest_from_boundary(surface) -> np.ndarray:
    """:func:`default_centre`, computed: the same answer as measuring every vertex."""
    centroid = surface.centroid_point()
    if not surface.boundary_loops:
        return centroid
    vertices = surface.vertices
    nearest = vertices[np.argmin(np.linalg.norm(vertices - centroid, axis=1))]
    x = np.concatenate([vertices[_may_be_farthest(surface, vertices)], nearest[None]])
    reach = surface.distance_to_boundary(x)
    tied = np.flatnonzero(reach >= reach.max() * (1.0 - _TIE))
    best = tied[np.argmin(np.linalg.norm(x[tied] - centroid, axis=1))]
    if reach[best] <= reach[-1] * (1.0 + _TIE):
        return centroid  # the centroid's point is as far from the boundary: keep it
    return x[best].copy()


def _may_be_farthest(surface, vertices: np.ndarray) -> np.ndarray:
    """(V,) bool: the vertices that can be as far from the boundary as the farthest one, or tie
    with it (within ``_TIE``). The vertices are bucketed in cells (about :data:`CENTRE_CELLS`),
    each cell's first vertex measured, and only the cells whose first vertex's distance plus the
    cell's radius reaches ``(1 - _TIE)`` of the largest distance measured so far stay; the cells
    that stay are bucketed again, finer, while that still rules vertices out. Every vertex that
    ties stays, since distance is 1-Lipschitz."""
    slack = 1e-9 * (1.0 + float(np.abs(vertices).max()))  # rounding of the measured distances
    maybe, top, cells = np.arange(len(vertices)), -np.inf, CENTRE_CELLS
    while len(maybe) > 2 * _LAST_CELLS:
        x = vertices[maybe]
        lo = x.min(axis=0)
        extent = np.sort(x.max(axis=0) - lo)[::-1]
        side = math.sqrt(extent[0] * extent[1] / cells) if extent[1] > 0 else extent[0] / cells
        if not side > 0:
            break
        ijk = np.floor((x - lo) / side).astype(np.int64)
        size = ijk.max(axis=0) + 1
        _, first, cell = np.unique((ijk[:, 0] * size[1] + ijk[:, 1]) * size[2] + ijk[:, 2], return_index=True,
                                   return_inverse=True)
        radius = np.zeros(len(first))
        np.maximum.at(radius, cell, np.linalg.norm(x - x[first][cell], axis=1))
        reach = surface.distance_to_boundary(x[first])
        top = max(top, float(reach.max()))
        keep = (reach + radius + slack >= top * (1.0 - _TIE))[cell]
        if keep.all():
            break
        maybe, cells = maybe[keep], max(_LAST_CELLS, len(maybe[keep]) // 8)
    out = np.zeros(len(vertices), dtype=bool)
    out[maybe] = True
    return out


def default_curves(surface, point=None, *, angle: float = 90.0) -> tuple[Curve, Curve]:
    """The default base curves of CBPM: two normal plane sections (planes through the surface
    normal, ``Curve.plane_sections(planes="normal")``) ``angle`` degrees apart through ``point``
    (default :func:`default_centre`).

    The first runs along a principal direction of curvature there (:func:`principal_heading`):
    lines of curvature are where a quad net stays nearest to square, and the sections are then
    the surface's symmetry planes on a symmetric shape. Where the curvature is nearly the same in
    every direction (a sphere's cap, a plane), the heading (of :data:`SECTION_HEADINGS` tried)
    whose shorter section is longest: both curves then cross the surface where it is widest.
    Normal sections stay on a steep or overhanging surface, where a vertical plane cuts it
    obliquely (on a height field's top the two are the same). Computed once per surface, point
    and angle (``Surface.derived``)."""
    point = default_centre(surface) if point is None else np.asarray(point, dtype=np.float64).reshape(-1)
    key = f"default curves {point.tobytes().hex()} {float(angle)!r}"
    return surface.derived(key, lambda: _widest_sections(surface, point, float(angle)))


def _widest_sections(surface, point: np.ndarray, angle: float) -> tuple[Curve, Curve]:
    """:func:`default_curves`, computed."""
    heading = principal_heading(surface, point)
    headings = [heading] if heading is not None else np.arange(SECTION_HEADINGS) * (180.0 / SECTION_HEADINGS)
    best, best_length = None, -1.0
    for h in headings:
        try:
            pair = Curve.plane_sections(surface, point, angle=angle, direction=float(h), planes="normal")
        except GridError:
            continue
        length = min(c.length for c in pair)
        if length > best_length * (1.0 + 1e-9):
            best, best_length = pair, length
    if best is None:
        raise GridError(f"cbpm: no plane section through the default centre {point.tolist()} meets the surface; "
                        "give curves=(B1, B2)")
    return best


def principal_heading(surface, point) -> float | None:
    """The heading [degrees, in [0, 90)] of a principal direction of curvature at the surface
    point closest to ``point``, measured in its tangent frame (``Surface.frame_at``: from global +x
    projected on the tangent plane, counter-clockwise about the normal); None where the two
    principal curvatures differ by less than :data:`ANISOTROPY` of the larger (no direction
    stands out).

    The surface near the point, the mesh vertices within :data:`FIT_RADIUS` of the surface's
    diagonal, is fitted by a quadric height w = a u^2 + 2 b u v + c v^2 + d u + e v + f over its
    tangent plane; the principal directions are the eigenvectors of [[a, b], [b, c]]."""
    origin, normal, x_axis, y_axis = surface.frame_at(point)
    d = surface.vertices - origin
    near = np.linalg.norm(d, axis=1) < FIT_RADIUS * surface.diagonal
    if np.count_nonzero(near) < FIT_MIN_VERTICES:
        near = np.argsort(np.linalg.norm(d, axis=1))[:FIT_MIN_VERTICES]
    u, v, w = d[near] @ x_axis, d[near] @ y_axis, d[near] @ normal
    terms = np.stack([u * u, 2.0 * u * v, v * v, u, v, np.ones_like(u)], axis=1)
    a, b, c = np.linalg.lstsq(terms, w, rcond=None)[0][:3]
    k, vectors = np.linalg.eigh(np.array([[a, b], [b, c]]))
    if abs(k[1] - k[0]) <= ANISOTROPY * max(abs(k[0]), abs(k[1])) or not np.any(k):
        return None
    first = vectors[:, 0]
    return float(round(float(np.degrees(np.arctan2(first[1], first[0]))), 6) % 90.0)  # 89.9999999 is 0
