"""Trimming a grown grid at the true surface boundary (DESIGN.md, "Boundaries").

The grid grows on the surface extended 2-3 R beyond its boundary, so it covers the true surface and
spills over it. :func:`trim` cuts it back at the true boundary, automatically, where the paper
works by hand:

1. every node is classified inside / outside the true surface (:mod:`.classify`: :func:`inside`,
   refined near the boundary by the side of the nearest boundary point);
2. where a rod crosses a boundary loop a boundary node is placed, on the boundary polyline; the rod
   keeps its inside piece(s) (:mod:`.cut`);
3. between consecutive boundary nodes of a loop a boundary rod follows the boundary as a straight
   chord, through a node at every sharp corner of the loop (a square's corner);
4. everything outside is dropped; a face cut by the boundary becomes the polygon of its inside
   part (inside nodes, boundary nodes, corner nodes), kept whole in ``Grid.boundary_faces`` (a
   panel as built: every side a rod; :mod:`.faces` triangulates it only to test it); whole faces
   stay in ``Grid.faces``;
5. boundary nodes closer than ``merge * R`` to a neighbour are merged with it (an inside node snaps
   onto the boundary node), faces that collapse are dropped (:mod:`.merge`).

:mod:`.trimming` runs the steps and assembles the trimmed :class:`~warpgrid.grid.Grid` (with
``boundary_faces`` and ``meta["trim"]``).
"""

from .classify import CORNER_ANGLE, INSIDE_ANGLE, inside
from .trimming import trim

__all__ = ["CORNER_ANGLE", "INSIDE_ANGLE", "inside", "trim"]
