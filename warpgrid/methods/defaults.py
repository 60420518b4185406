"""The defaults a method takes when the user names no start: PBPM's centre point, CBPM's base curves.

Both look for where a lattice can grow farthest before it meets the boundary (or itself): the
centre is the surface point farthest from the boundary, and the base curves are the two plane
sections through it that stay longest on the surface.
"""

from __future__ import annotations

import numpy as np

from ..curve import Curve
from ..errors import GridError

__all__ = ["default_centre", "default_curves", "SECTION_HEADINGS"]

SECTION_HEADINGS = 12
"""Headings tried for the default plane sections, evenly over 180 degrees."""

_TIE = 1e-3
"""Vertices within this fraction of the largest distance to the boundary tie; the one nearest the
centroid wins, so a symmetric surface gets its symmetric centre whatever its tessellation."""


def default_centre(surface) -> np.ndarray:
    """(3,) world [m]: the surface point farthest from the boundary (Euclidean distance to the
    boundary polylines, over the mesh vertices), of the tied ones the nearest to the centroid; the
    point nearest the centroid on a closed surface.

    A ring grows from here farthest before it meets the boundary. The point nearest the centroid
    can sit on the rim of a hole (an oculus roof's centroid lies in the oculus), where PBPM's
    first rings fall off the surface at once.
    """
    centroid = surface.centroid_point()
    if not surface.boundary_loops:
        return centroid
    x = surface.vertices
    reach = surface.distance_to_boundary(x)
    tied = np.flatnonzero(reach >= reach.max() * (1.0 - _TIE))
    best = tied[np.argmin(np.linalg.norm(x[tied] - centroid, axis=1))]
    if reach[best] <= reach[np.argmin(np.linalg.norm(x - centroid, axis=1))] * (1.0 + _TIE):
        return centroid  # the centroid's point is as far from the boundary: keep it
    return x[best].copy()


def default_curves(surface, *, angle: float = 90.0) -> tuple[Curve, Curve]:
    """The default base curves of CBPM: two vertical plane sections ``angle`` degrees apart through
    :func:`default_centre`, at the heading (of :data:`SECTION_HEADINGS` tried) whose shorter
    section is longest: both curves then cross the surface where it is widest, and their four
    quadrants reach far before they meet the boundary."""
    point = default_centre(surface)
    best, best_length = None, -1.0
    for heading in np.arange(SECTION_HEADINGS) * (180.0 / SECTION_HEADINGS):
        try:
            pair = Curve.plane_sections(surface, point, angle=angle, direction=float(heading))
        except GridError:
            continue
        length = min(c.length for c in pair)
        if length > best_length * (1.0 + 1e-9):
            best, best_length = pair, length
    if best is None:
        raise GridError(f"cbpm: no plane section through the default centre {point.tolist()} meets the surface; "
                        "give curves=(B1, B2)")
    return best
