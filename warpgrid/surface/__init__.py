"""The free-form surface a structural grid grows on.

:class:`Surface` (:mod:`.surface`) wraps a cleaned triangle mesh with what the grid methods ask
of it: closest points on a :class:`warp.Mesh`, normals and tangent frames, the boundary,
distances to it and the mean curvature. The rest of the package is how a surface is made and
continued:

- :mod:`.mesh`: cleaning, winding, normals, edges and boundary loops of a triangle mesh;
- :mod:`.tessellate`: height fields and parametric patches to a chord tolerance
  (:class:`SurfaceGenerator` records how), :mod:`.footprint` clips a height field to a polygon;
- :mod:`.read`: mesh files (USD, and whatever trimesh reads);
- :mod:`.extend`: :meth:`Surface.extended`, through the generator (:mod:`.domain`) or a band
  extrapolated from the mesh (:mod:`.band`).

A grid grows on the surface extended beyond its boundary (the paper extends by 2-3 R) and is
trimmed at the true boundary afterwards; the extension keeps the original as
:attr:`Surface.core`, in the same local frame.
"""

from .surface import Surface
from .tessellate import MAX_TRIANGLES, SurfaceGenerator

__all__ = ["MAX_TRIANGLES", "Surface", "SurfaceGenerator"]
