"""The free-form surface a structural grid grows on.

:class:`Surface` wraps a cleaned triangle mesh (world coordinates, metres,
float64) with what the grid algorithm asks of it: closest-point queries on a
:class:`warp.Mesh`, interpolated normals and tangent frames, the boundary
polylines, distances to the boundary and an estimate of the mean curvature.

Warp works in float32, so the mesh is handed to Warp recentred on
:attr:`Surface.origin` (the bounding-box centre): a roof 40 m wide placed at
x = 1e5 m keeps micrometre precision in Warp instead of centimetres.

A grid grows on the surface extended beyond its boundary (the paper extends
by 2-3 R) and is trimmed at the true boundary afterwards:
:meth:`Surface.extended` continues the surface, through the generator of
:meth:`Surface.height_field` and :meth:`Surface.parametric` surfaces (a
:class:`SurfaceGenerator`) or by extrapolating the mesh, and keeps the
original as :attr:`Surface.core`, in the same local frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, partial
from pathlib import Path

import numpy as np
import trimesh
import warp as wp

from warpgrid.kernels.closest import closest_point_kernel

__all__ = ["Surface", "SurfaceGenerator"]

MAX_TRIANGLES = 2_000_000
"""Default cap on the triangles of a tessellated surface."""

_MERGE_REL = 1e-9  # vertices closer than this fraction of the bbox diagonal are merged
_AREA_REL = 1e-12  # faces with area below this fraction of diagonal**2 are degenerate
_USD_SUFFIXES = {".usd", ".usda", ".usdc", ".usdz"}
_CHUNK = 1 << 22  # elements per block in the vectorised point/segment distances


@dataclass(frozen=True, eq=False)
class SurfaceGenerator:
    """How :meth:`Surface.height_field` or :meth:`Surface.parametric` made a surface.

    :meth:`Surface.extended` grows the generator's domain instead of
    extrapolating the mesh.
    """

    kind: str
    """``"height_field"`` or ``"parametric"``."""
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    """``fn(u, v) -> (N, 3)`` xyz [m] for 1-d arrays; for a height field ``(x, y, f(x, y))``."""
    u_range: tuple[float, float]
    """Parameter (or x) range of the tessellated rectangle."""
    v_range: tuple[float, float]
    """Parameter (or y) range of the tessellated rectangle."""
    resolution: tuple[int, int]
    """Grid cells (nu, nv) of the final tessellation of the rectangle."""
    chord_tol: float
    """Chord tolerance the surface was tessellated to [m]."""
    max_triangles: int
    """Resolution cap it was tessellated with."""
    height: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    """The height function ``f(x, y)`` of a height field; None for a parametric patch."""
    footprint: np.ndarray | None = None
    """Counter-clockwise footprint polygon (K, 2) of a clipped height field, else None."""

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid lines (nu + 1,), (nv + 1,) of the tessellation (rectangle, no footprint)."""
        return (
            np.linspace(*self.u_range, self.resolution[0] + 1),
            np.linspace(*self.v_range, self.resolution[1] + 1),
        )

    def evaluate(self, u, v) -> np.ndarray:
        """``fn`` at broadcast parameter arrays of any shape: (..., 3) float64."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        xyz = np.asarray(self.fn(u.ravel(), v.ravel()), dtype=np.float64)
        if xyz.shape != (u.size, 3):
            raise ValueError(f"SurfaceGenerator: fn returned shape {xyz.shape} for {u.size} samples")
        return xyz.reshape(*u.shape, 3)


class Surface:
    """A cleaned, consistently oriented triangle mesh in world coordinates.

    Build one with :meth:`from_trimesh`, :meth:`load`, :meth:`height_field`
    or :meth:`parametric`. Calling the class directly cleans the arrays the
    same way as :meth:`from_trimesh`.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        Vertex positions [m].
    faces : array_like, shape (F, 3)
        Triangle vertex indices.
    name : str, optional
        Label used in messages and ``repr``.
    origin : array_like, shape (3,), optional
        The recentring offset of the local float32 frame [m]; the
        bounding-box centre by default. Surfaces that must share one local
        frame (a surface and its :meth:`extended` copy) pass the same origin.

    Raises
    ------
    ValueError
        If the mesh is empty, malformed, or has no faces left after cleaning.

    Notes
    -----
    Cleaning merges vertices closer than 1e-9 of the bounding-box diagonal
    (this closes the seams and poles of parametric surfaces), drops degenerate
    (near-zero area) and duplicate faces, and removes unreferenced vertices.
    The winding is then made consistent over each connected component; a
    closed component is oriented outwards, an open one so that its mean
    normal points to +z (left as is when the mean normal is horizontal).
    """

    def __init__(self, vertices, faces, *, name: str = "surface", origin=None):
        vertices, faces = _clean(vertices, faces)
        faces = _orient(vertices, faces)
        self._setup(vertices, faces, name, origin)

    @classmethod
    def _from_clean(cls, vertices, faces, name: str, origin) -> Surface:
        """A surface from arrays that are already clean and consistently oriented."""
        surface = cls.__new__(cls)
        surface._setup(
            np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64), name, origin
        )
        return surface

    def _setup(self, vertices: np.ndarray, faces: np.ndarray, name: str, origin) -> None:
        self.name = str(name)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        self.bounds: np.ndarray = _frozen(np.stack([lo, hi]))
        """(2, 3) float64: min and max corners of the bounding box [m]."""
        self.diagonal: float = float(np.linalg.norm(hi - lo))
        """Bounding-box diagonal [m]."""
        if origin is None:
            origin = 0.5 * (lo + hi)
        else:
            origin = np.asarray(origin, dtype=np.float64)
            if origin.shape != (3,) or not np.all(np.isfinite(origin)):
                raise ValueError(f"Surface: origin must be a finite (3,) point, got {origin!r}")
        self.origin: np.ndarray = _frozen(origin.copy())
        """(3,) float64: recentring offset [m], local = world - origin (the bounding-box
        centre unless given)."""
        self.vertices: np.ndarray = _frozen(vertices)
        """(V, 3) float64: vertex positions, world [m]."""
        self.vertices_local: np.ndarray = _frozen((vertices - self.origin).astype(np.float32))
        """(V, 3) float32: vertex positions relative to :attr:`origin` [m]."""
        self.faces: np.ndarray = _frozen(faces.astype(np.int32))
        """(F, 3) int32: triangle vertex indices."""
        self.face_areas: np.ndarray = _frozen(_face_areas(vertices, faces))
        """(F,) float64: triangle areas [m^2]."""
        self.area: float = float(self.face_areas.sum())
        """Total area [m^2]."""
        self.vertex_normals: np.ndarray = _frozen(_vertex_normals(vertices, faces))
        """(V, 3) float64: unit angle-weighted vertex normals."""
        self._boundary_vertex_loops = _boundary_loops(faces, len(vertices))
        self.boundary_loops: list[np.ndarray] = [_frozen(vertices[lp]) for lp in self._boundary_vertex_loops]
        """Boundary polylines, each (K, 3) float64 world [m]; closed: the last
        point connects back to the first. Empty for a closed surface."""
        self.mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
        """:class:`trimesh.Trimesh` of the cleaned surface, world coordinates."""
        self.mesh.vertex_normals = self.vertex_normals
        self._segments = (
            np.concatenate([np.stack([lp, np.roll(lp, -1, axis=0)], axis=1) for lp in self.boundary_loops])
            if self.boundary_loops
            else np.zeros((0, 2, 3))
        )
        self._wp_meshes: dict[str, tuple[wp.Mesh, wp.array, wp.array]] = {}
        self._generator: SurfaceGenerator | None = None
        self._core: Surface | None = None
        self._margin = 0.0
        self._extension_method: str | None = None
        self._core_face_count = len(faces)

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_trimesh(cls, mesh: trimesh.Trimesh, *, name: str = "surface") -> Surface:
        """Clean a :class:`trimesh.Trimesh` (see the class notes) into a surface.

        Parameters
        ----------
        mesh : trimesh.Trimesh
            Any triangle mesh, coordinates in metres; it is not modified.
        name : str, optional
            Label used in messages and ``repr``.
        """
        if not isinstance(mesh, trimesh.Trimesh):
            raise TypeError(f"Surface.from_trimesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), name=name)

    @classmethod
    def load(cls, path, *, prim: str | None = None, name: str | None = None) -> Surface:
        """Read a mesh file.

        USD files (``.usd``, ``.usda``, ``.usdc``, ``.usdz``) are read with
        ``pxr``: the first ``UsdGeom.Mesh`` prim (or the one at ``prim``),
        polygons fan-triangulated, its local-to-world transform applied,
        scaled to metres by the stage's authored ``metersPerUnit`` and rotated
        to Z-up when the stage's authored ``upAxis`` is Y. Unauthored metadata
        is taken as metres and Z-up. Every other format goes through
        :func:`trimesh.load` (all geometry of a scene is concatenated) and is
        taken as metres, Z-up.

        Parameters
        ----------
        path : str or os.PathLike
            The file.
        prim : str, optional
            USD prim path of the mesh to read (USD files only).
        name : str, optional
            Label; the file stem by default.

        Raises
        ------
        FileNotFoundError
            If ``path`` does not exist.
        ValueError
            If the file holds no triangle mesh, or ``prim`` is not a mesh.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"Surface.load: no such file: {path}")
        name = path.stem if name is None else name
        if path.suffix.lower() in _USD_SUFFIXES:
            vertices, faces = _read_usd(path, prim)
            return cls(vertices, faces, name=name)
        if prim is not None:
            raise ValueError(f"Surface.load: prim applies to USD files only, not {path.name}")
        loaded = trimesh.load(str(path))
        if isinstance(loaded, trimesh.Scene):
            loaded = loaded.to_geometry() if loaded.geometry else None
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise ValueError(f"Surface.load: {path} holds no triangle mesh")
        return cls.from_trimesh(loaded, name=name)

    @classmethod
    def height_field(
        cls,
        f: Callable[[np.ndarray, np.ndarray], np.ndarray],
        x_range: tuple[float, float],
        y_range: tuple[float, float],
        *,
        footprint=None,
        chord_tol: float = 0.005,
        max_triangles: int = MAX_TRIANGLES,
        name: str = "height_field",
    ) -> Surface:
        """Tessellate the graph z = f(x, y) to a chord tolerance.

        A regular grid over the rectangle is refined, x and y resolutions
        doubled independently, until the chord error (the largest
        ``|f(p) - linear interpolation|`` at edge midpoints and face
        centroids) is at most ``chord_tol``.

        Parameters
        ----------
        f : callable
            ``f(x, y) -> z``, vectorised over numpy arrays [m].
        x_range, y_range : (float, float)
            The rectangle [m].
        footprint : array_like, shape (K, 2), optional
            A simple closed polygon in xy inside the rectangle (last point
            need not repeat the first). The grid is clipped to it exactly, so
            the boundary follows the polygon; ``f`` is only evaluated inside.
        chord_tol : float, optional
            Chord tolerance [m].
        max_triangles : int, optional
            Resolution cap.
        name : str, optional
            Label.

        Raises
        ------
        ValueError
            On bad ranges or footprint, non-finite heights, or when
            ``chord_tol`` needs more than ``max_triangles`` triangles.
        """
        who = "Surface.height_field"
        if not callable(f):
            raise TypeError(f"{who}: f must be callable")
        (x0, x1), (y0, y1) = _range(x_range, "x_range", who), _range(y_range, "y_range", who)
        chord_tol = _positive(chord_tol, "chord_tol", who)

        def fn(x, y):
            z = np.broadcast_to(np.asarray(f(x, y), dtype=np.float64), np.shape(x))
            return np.stack([x, y, z], axis=-1)

        lx, ly = x1 - x0, y1 - y0
        nx, ny = max(2, round(8 * lx / max(lx, ly))), max(2, round(8 * ly / max(lx, ly)))
        if footprint is None:
            build = partial(_grid, (x0, x1), (y0, y1))
        else:
            poly = _footprint(footprint, (x0, x1), (y0, y1), who)
            build = partial(_clipped_grid, poly, (x0, x1), (y0, y1))
        xyz, faces, resolution = _refine(fn, build, nx, ny, chord_tol, max_triangles, who)
        surface = cls(xyz, faces, name=name)
        surface._generator = SurfaceGenerator(
            kind="height_field",
            fn=fn,
            u_range=(x0, x1),
            v_range=(y0, y1),
            resolution=resolution,
            chord_tol=chord_tol,
            max_triangles=int(max_triangles),
            height=f,
            footprint=None if footprint is None else _frozen(poly),
        )
        return surface

    @classmethod
    def parametric(
        cls,
        fn: Callable[[np.ndarray, np.ndarray], np.ndarray],
        u_range: tuple[float, float],
        v_range: tuple[float, float],
        *,
        chord_tol: float = 0.005,
        max_triangles: int = MAX_TRIANGLES,
        name: str = "parametric",
    ) -> Surface:
        """Tessellate a parametric patch xyz = fn(u, v) to a chord tolerance.

        A regular (u, v) grid is refined, u and v resolutions doubled
        independently, until the chord error (distance between ``fn`` at the
        parameter midpoint and the linear interpolation of the corner points,
        at edge midpoints and face centroids) is at most ``chord_tol``.
        Poles (a grid row mapped to one point) and seams (v = 0 and v = 2 pi
        mapped together) are closed by the vertex merge of the cleaning step.

        Parameters
        ----------
        fn : callable
            ``fn(u, v) -> (..., 3)`` xyz [m], vectorised over numpy arrays.
        u_range, v_range : (float, float)
            Parameter ranges.
        chord_tol : float, optional
            Chord tolerance [m].
        max_triangles : int, optional
            Resolution cap.
        name : str, optional
            Label.

        Raises
        ------
        ValueError
            On bad ranges, non-finite or wrongly shaped ``fn`` output, or when
            ``chord_tol`` needs more than ``max_triangles`` triangles.
        """
        who = "Surface.parametric"
        if not callable(fn):
            raise TypeError(f"{who}: fn must be callable")
        u_range, v_range = _range(u_range, "u_range", who), _range(v_range, "v_range", who)
        chord_tol = _positive(chord_tol, "chord_tol", who)
        xyz, faces, resolution = _refine(
            fn, partial(_grid, u_range, v_range), 8, 8, chord_tol, max_triangles, who
        )
        surface = cls(xyz, faces, name=name)
        surface._generator = SurfaceGenerator(
            kind="parametric",
            fn=fn,
            u_range=u_range,
            v_range=v_range,
            resolution=resolution,
            chord_tol=chord_tol,
            max_triangles=int(max_triangles),
        )
        return surface

    # ------------------------------------------------------------------ Warp

    def wp_mesh(self, device=None) -> wp.Mesh:
        """The surface as a :class:`warp.Mesh` in local coordinates.

        Built once per device and cached, together with its point and index
        arrays.

        Parameters
        ----------
        device : warp device-like, optional
            Defaults to Warp's current device.
        """
        device = wp.get_device(device)
        entry = self._wp_meshes.get(device.alias)
        if entry is None:
            points = wp.array(self.vertices_local, dtype=wp.vec3, device=device)
            indices = wp.array(self.faces.ravel(), dtype=wp.int32, device=device)
            entry = (wp.Mesh(points=points, indices=indices), points, indices)
            self._wp_meshes[device.alias] = entry
        return entry[0]

    def to_local(self, points) -> np.ndarray:
        """World to local coordinates: ``points - origin``, float64 [m]."""
        return np.asarray(points, dtype=np.float64) - self.origin

    def to_world(self, points) -> np.ndarray:
        """Local to world coordinates: ``points + origin``, float64 [m]."""
        return np.asarray(points, dtype=np.float64) + self.origin

    # ------------------------------------------------------------------ queries

    def closest_point(self, points, *, max_dist: float | None = None, device=None):
        """Closest surface point to each query point.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            Query points, world [m].
        max_dist : float, optional
            Search radius [m]; the bounding-box diagonal by default.
        device : warp device-like, optional
            Where the Warp query runs.

        Returns
        -------
        closest : ndarray, shape (..., 3), float64
            Closest points, world [m]; NaN for a miss.
        distance : ndarray, shape (...), float64
            Distances [m]; ``inf`` for a miss.
        face : ndarray, shape (...), int64
            Face indices; -1 for a miss.
        """
        closest, face, _ = self._project(points, max_dist, device, "Surface.closest_point")
        p = np.asarray(points, dtype=np.float64)
        distance = np.where(face < 0, np.inf, np.linalg.norm(closest - p, axis=-1))
        return closest, distance, face

    def distance_to_boundary(self, points) -> np.ndarray:
        """Distance from each point to the nearest boundary segment.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            World [m].

        Returns
        -------
        ndarray, shape (...), float64
            Euclidean distance [m] to the boundary polylines; ``inf`` on a
            closed surface.
        """
        p = _points(points, "Surface.distance_to_boundary")
        return _segment_distance(p.reshape(-1, 3), self._segments).reshape(p.shape[:-1])

    def mean_curvature(self, points, *, device=None) -> np.ndarray:
        """Approximate absolute mean curvature at the closest surface points.

        Per vertex, the normal curvature along each incident edge ij is
        estimated from the vertex normals as
        ``(n_j - n_i) . (x_j - x_i) / |x_j - x_i|^2`` (exact on a sphere), a
        second fundamental form is fitted to these by least squares and
        H = (k1 + k2) / 2 is half its trace (the plain average of the edge
        curvatures where the edge directions are too few to fit). The
        absolute value is interpolated barycentrically at the closest point.
        Boundary normals are one-sided, so interior vertices ignore edges to
        the boundary and boundary vertices take the mean of their interior
        neighbours.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            World [m].
        device : warp device-like, optional
            Where the closest-point query runs.

        Returns
        -------
        ndarray, shape (...), float64
            |H| [1/m].
        """
        _, face, bary = self._project(points, math.inf, device, "Surface.mean_curvature")
        return np.einsum("...k,...k->...", self._vertex_curvature[self.faces[face]], bary)

    @cached_property
    def mean_abs_curvature(self) -> float:
        """Area-weighted average of the absolute mean curvature over the surface [1/m] (the
        reference of the curvature-driven size schedule); computed once."""
        per_face = self._vertex_curvature[self.faces].mean(axis=1)
        return float(per_face @ self.face_areas / self.area)

    def frame_at(self, point, *, device=None):
        """Tangent frame at the surface point closest to ``point``.

        Parameters
        ----------
        point : array_like, shape (3,)
            World [m].
        device : warp device-like, optional
            Where the closest-point query runs.

        Returns
        -------
        origin : ndarray, shape (3,)
            Closest surface point, world [m].
        normal : ndarray, shape (3,)
            Unit normal, barycentric interpolation of the vertex normals.
        x_axis : ndarray, shape (3,)
            Global +X projected on the tangent plane, normalised (global +Y
            where X is nearly normal to the surface).
        y_axis : ndarray, shape (3,)
            ``normal x x_axis``.

        Raises
        ------
        ValueError
            If ``point`` is not a single point.
        """
        p = _points(point, "Surface.frame_at")
        if p.shape != (3,):
            raise ValueError(f"Surface.frame_at: point must have shape (3,), got {p.shape}")
        closest, face, bary = self._project(p, math.inf, device, "Surface.frame_at")
        normal = bary @ self.vertex_normals[self.faces[face]]
        normal /= np.linalg.norm(normal)
        x_axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        if np.linalg.norm(x_axis) < 1e-3:
            x_axis = np.array([0.0, 1.0, 0.0]) - normal[1] * normal
        x_axis /= np.linalg.norm(x_axis)
        return closest, normal, x_axis, np.cross(normal, x_axis)

    def centroid_point(self, *, device=None) -> np.ndarray:
        """The surface point closest to the area-weighted centroid, (3,) world [m]."""
        tri = self.vertices[self.faces]
        centroid = (self.face_areas @ tri.mean(axis=1)) / self.area
        return self._project(centroid, math.inf, device, "Surface.centroid_point")[0]

    # ------------------------------------------------------------------ extension

    @property
    def generator(self) -> SurfaceGenerator | None:
        """How :meth:`height_field` or :meth:`parametric` made this surface; None otherwise."""
        return self._generator

    @property
    def core(self) -> Surface:
        """The true surface: the one this :meth:`extended` surface extends, else ``self``.

        Its :attr:`boundary_loops` are the true boundary, where a grid grown on
        the extension is trimmed.
        """
        return self if self._core is None else self._core

    @property
    def extension_margin(self) -> float:
        """How far [m] this surface reaches beyond :attr:`core`'s boundary; 0 for a core."""
        return self._margin

    @property
    def extension_method(self) -> str | None:
        """How the extension was made: ``"domain"`` (the generator's parameter rectangle
        grown), ``"footprint"`` (a height field's footprint offset), ``"band"``
        (extrapolated from the mesh), ``"none"`` (closed core); None for a core."""
        return self._extension_method

    @property
    def core_faces(self) -> np.ndarray:
        """(F,) bool: which faces belong to :attr:`core` (all, for a core).

        The core's faces come first, in the core's order and winding, so
        ``face < len(core.faces)`` tells the same.
        """
        mask = np.zeros(len(self.faces), dtype=bool)
        mask[: self._core_face_count] = True
        return mask

    def extended(self, margin: float, *, method: str = "auto") -> Surface:
        """This surface continued ``margin`` metres beyond each boundary loop.

        A grid grows on the extension (the paper extends by 2-3 R) and is
        trimmed at :attr:`core`'s true boundary afterwards. The result keeps
        this surface's vertices and faces unchanged, first and in order
        (:attr:`core_faces`), shares its :attr:`origin` (one local float32
        frame for both) and adds an extension attached along the boundary,
        tangent-continuous with it. Extending an extension extends its core.

        How the extension is made:

        * ``"domain"``: a surface from :meth:`height_field` over a rectangle or
          from :meth:`parametric` grows its parameter rectangle on the sides that
          are mesh boundaries (not seams, not poles): a height field by
          ``margin`` in x and y, a parametric patch per grid line by ``margin``
          divided by the parametric speed, refined until the points reach
          ``margin`` from the boundary. The extension is the same analytic
          surface, tessellated on the same grid lines (its rows meet
          ``chord_tol`` along the extension direction; across, the spacing is
          the boundary's).
        * ``"footprint"``: a height field over a footprint polygon offsets the
          footprint outward by ``margin`` in xy (round joins at convex
          corners, mitred concave ones) and evaluates ``f`` there.
        * ``"band"``: any other mesh, and the fallback when the generator
          returns non-finite values beyond its domain or the result creases or
          folds: rows of vertices out to ``margin`` along each boundary
          vertex's outward tangent (perpendicular to the boundary and to the
          normal), bent by the normal curvature across the boundary from a
          local quadric fit (second-order continuation, capped so the band
          turns at most 45 degrees), straight where the fit is ill-posed. Row
          spacing is about the boundary edge length, between margin/32 and
          margin/4; convex corners get a fan of rays, concave ones a mitred ray.

        Holes (a loop whose enclosed area faces against the surface normal)
        are extended into the hole by at most half of the hole's inradius
        estimate (the smaller of 2 area / perimeter and the centroid's
        distance to the loop), so the band never closes over itself. A band
        ray is also cut where it would come closer to another part of the
        boundary than to its own vertex (concave corners, narrow bays); the
        band does not overlap itself for convex and mildly concave boundaries
        but can for strongly concave ones. On a closed surface the result is a
        copy with method ``"none"``.

        Parameters
        ----------
        margin : float
            Extension width [m], typically 2-3 R.
        method : {"auto", "domain", "band"}, optional
            ``"auto"`` uses the generator where there is one and it works,
            else the band; ``"domain"`` raises instead of falling back;
            ``"band"`` always extrapolates the mesh.

        Returns
        -------
        Surface
            With :attr:`core` this surface, :attr:`extension_margin`,
            :attr:`extension_method` and :attr:`core_faces` set.

        Raises
        ------
        ValueError
            On a bad ``margin`` or ``method``, or when ``method="domain"`` and
            the generator cannot extend the surface.
        """
        if self._core is not None:
            return self._core.extended(margin, method=method)
        who = "Surface.extended"
        margin = _positive(margin, "margin", who)
        if method not in ("auto", "domain", "band"):
            raise ValueError(f"{who}: method must be 'auto', 'domain' or 'band', got {method!r}")
        name = f"{self.name}+{margin:g}m"
        if not self.boundary_loops:
            return _finish_extension(self, self.vertices, self.faces, name, margin, "none")
        widths = _loop_widths(self, margin)
        problem = "it has no generator"
        if method != "band" and self._generator is not None:
            gen = self._generator
            kind = "footprint" if gen.kind == "height_field" and gen.footprint is not None else "domain"
            part = None
            with np.errstate(all="ignore"):
                try:
                    part = (_footprint_band if kind == "footprint" else _domain_extension)(self, gen, widths)
                except _NoExtension as err:
                    problem = str(err)
                except (ArithmeticError, ValueError) as err:  # the generator fails beyond its domain
                    problem = f"its generator fails beyond the domain ({err})"
            if part is not None:
                vertices, faces = _attach(self, *part)
                problem = _extension_problem(self, vertices, faces, widths, check_reach=kind == "domain")
                if problem is None:
                    return _finish_extension(self, vertices, faces, name, margin, kind)
        if method == "domain":
            raise ValueError(f"{who}: cannot extend {self.name!r} through its generator: {problem}")
        vertices, faces = _attach(self, *_mesh_band(self, widths))
        return _finish_extension(self, vertices, faces, name, margin, "band")

    def __repr__(self) -> str:
        return (
            f"Surface(name={self.name!r}, vertices={len(self.vertices)}, faces={len(self.faces)}, "
            f"area={self.area:.4g} m^2, boundary_loops={len(self.boundary_loops)})"
        )

    # ------------------------------------------------------------------ internals

    @cached_property
    def _vertex_curvature(self) -> np.ndarray:
        """|H| per vertex from a least-squares fit of the second fundamental form."""
        edges, _ = _unique_edges(self.faces.astype(np.int64))
        i = np.concatenate([edges[:, 0], edges[:, 1]])
        j = np.concatenate([edges[:, 1], edges[:, 0]])
        x, n = self.vertices, self.vertex_normals
        d = x[j] - x[i]
        kappa = np.einsum("ij,ij->i", n[j] - n[i], d) / np.einsum("ij,ij->i", d, d)
        # tangent frame per vertex, and each edge's direction in it
        helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        e1 = np.cross(n, helper)
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(n, e1)
        c, s = np.einsum("ij,ij->i", d, e1[i]), np.einsum("ij,ij->i", d, e2[i])
        r = np.hypot(c, s)
        c, s = c / r, s / r
        rows = np.stack([c * c, 2.0 * c * s, s * s], axis=1)  # kappa = [a, b, c] . rows
        nv = len(x)
        # boundary normals are one-sided: interior vertices ignore edges to the boundary, and
        # boundary vertices take the mean of their interior neighbours
        boundary = np.zeros(nv, dtype=bool)
        boundary[np.concatenate(self._boundary_vertex_loops or [np.zeros(0, int)])] = True
        w = (~boundary[j] | boundary[i]).astype(np.float64)
        ata = np.stack(
            [np.bincount(i, w * rows[:, p] * rows[:, q], nv) for p in range(3) for q in range(3)], axis=1
        ).reshape(nv, 3, 3)
        atb = np.stack([np.bincount(i, w * rows[:, p] * kappa, nv) for p in range(3)], axis=1)
        mean = np.bincount(i, w * kappa, nv) / np.maximum(np.bincount(i, w, nv), 1.0)
        eig = np.linalg.eigvalsh(ata)
        ok = eig[:, 0] > 1e-6 * np.maximum(eig[:, 2], np.finfo(float).tiny)
        fit = np.linalg.solve(ata[ok], atb[ok][:, :, None])[:, :, 0]
        h = mean.copy()  # too few edge directions to fit: plain average of the edge curvatures
        h[ok] = 0.5 * (fit[:, 0] + fit[:, 2])
        h = np.abs(h)
        inner = ~boundary[j]
        total, count = np.bincount(i, np.where(inner, h[j], 0.0), nv), np.bincount(i, inner, nv)
        fix = boundary & (count > 0)
        h[fix] = total[fix] / count[fix]
        corner = boundary & (count == 0)  # e.g. a patch corner: mean of all its neighbours
        h[corner] = (np.bincount(i, h[j], nv) / np.maximum(np.bincount(i, minlength=nv), 1))[corner]
        return h

    def _project(self, points, max_dist, device, who):
        """Warp closest-point query: (closest world (...,3), face (...), barycentric (...,3))."""
        p = _points(points, who)
        max_dist = self.diagonal if max_dist is None else _positive(max_dist, "max_dist", who, allow_inf=True)
        flat = self.to_local(p.reshape(-1, 3))
        n = len(flat)
        face = np.full(n, -1, dtype=np.int64)
        closest = np.full((n, 3), np.nan)
        bary = np.full((n, 3), np.nan)
        if n:
            mesh = self.wp_mesh(device)
            q = wp.array(flat.astype(np.float32), dtype=wp.vec3, device=mesh.device)
            out_p = wp.empty(n, dtype=wp.vec3, device=mesh.device)
            out_f = wp.empty(n, dtype=wp.int32, device=mesh.device)
            wp.launch(
                closest_point_kernel,
                dim=n,
                inputs=[mesh.id, q, float(max_dist)],
                outputs=[out_p, out_f],
                device=mesh.device,
            )
            face[:] = out_f.numpy()
            hit = face >= 0
            closest[hit] = out_p.numpy()[hit].astype(np.float64) + self.origin
            bary[hit] = _barycentric(closest[hit], self.vertices[self.faces[face[hit]]])
        shape = p.shape[:-1]
        return closest.reshape(*shape, 3), face.reshape(shape), bary.reshape(*shape, 3)


# ---------------------------------------------------------------------- argument checks


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def _points(points, who: str) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise ValueError(f"{who}: points must have shape (..., 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{who}: points must be finite")
    return p


def _positive(x, label: str, who: str, *, allow_inf: bool = False) -> float:
    x = float(x)
    if not (x > 0 and (allow_inf or math.isfinite(x))):
        raise ValueError(f"{who}: {label} must be > 0{'' if allow_inf else ' and finite'}, got {x}")
    return x


def _range(r, label: str, who: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in r)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: {label} must be a pair (min, max), got {r!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"{who}: {label} must be finite with min < max, got {r!r}")
    return lo, hi


# ---------------------------------------------------------------------- cleaning


def _clean(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Merge close vertices, drop degenerate/duplicate faces and unused vertices."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.size == 0:
        raise ValueError("Surface: mesh has no vertices")
    if f.size == 0:
        raise ValueError("Surface: mesh has no faces")
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"Surface: vertices must have shape (V, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"Surface: faces must be integer with shape (F, 3), got {f.dtype} {f.shape}")
    f = f.astype(np.int64)
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"Surface: face indices must lie in [0, {len(v)})")
    used = np.unique(f)
    if not np.all(np.isfinite(v[used])):
        raise ValueError("Surface: vertices must be finite")
    v, f = v[used], np.searchsorted(used, f)
    lo, hi = v.min(axis=0), v.max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    if diagonal > 0:
        rep = _merge_close(v - 0.5 * (lo + hi), _MERGE_REL * diagonal)
        f = rep[f]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    f = f[_face_areas(v, f) > _AREA_REL * diagonal**2]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    f = f[np.sort(first)]
    if len(f) == 0:
        raise ValueError("Surface: mesh has no faces left after cleaning (all degenerate)")
    used = np.unique(f)
    return v[used], np.searchsorted(used, f)


def _merge_close(v: np.ndarray, tol: float) -> np.ndarray:
    """Representative index of each vertex, merging vertices within ~tol.

    Vertices sharing a cell of either of two grids of pitch ``tol`` (the
    second offset by half a cell) are merged, transitively; the offset grid
    catches near-duplicates that straddle a cell boundary of the first.
    """
    n = len(v)
    groups = [
        np.unique(np.floor(v / tol + off).astype(np.int64), axis=0, return_inverse=True)[1].ravel()
        for off in (0.0, 0.5)
    ]
    rep = np.arange(n)
    while True:
        prev = rep
        for g in groups:
            low = np.full(g.max() + 1, n)
            np.minimum.at(low, g, rep)
            rep = low[g]
        rep = rep[rep]
        if np.array_equal(rep, prev):
            return rep


def _face_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    tri = v[f]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def _unique_edges(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges (E, 2) and the edge index of each face side (F, 3)."""
    a, b = f, np.roll(f, -1, axis=1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * (int(f.max()) + 1) + hi
    _, first, inv = np.unique(key.ravel(), return_index=True, return_inverse=True)
    return np.stack([lo.ravel()[first], hi.ravel()[first]], axis=1), inv.reshape(f.shape)


def _orient(v: np.ndarray, f: np.ndarray, *, components: bool = False):
    """Consistent winding per connected component; closed outwards, open towards +z.

    With ``components``, also returns the component label of each face.
    """
    nf = len(f)
    a, b = f.ravel(), np.roll(f, -1, axis=1).ravel()
    key = np.minimum(a, b) * len(v) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    _, start, count = np.unique(key[order], return_index=True, return_counts=True)
    s1, s2 = order[start[count == 2]], order[start[count == 2] + 1]
    nbr = np.full(3 * nf, -1)
    nbr[s1], nbr[s2] = s2 // 3, s1 // 3
    same = np.zeros(3 * nf, dtype=bool)  # neighbour traverses the shared edge the same way: flip it
    same[s1] = same[s2] = a[s1] == a[s2]
    nbr, same = nbr.reshape(nf, 3), same.reshape(nf, 3)

    comp = np.full(nf, -1)
    flip = np.zeros(nf, dtype=bool)
    n_comp, seed = 0, 0
    while seed < nf:
        if comp[seed] >= 0:  # skip to the next unvisited face, a window at a time
            window = np.flatnonzero(comp[seed : seed + 4096] < 0)
            seed += int(window[0]) if window.size else 4096
            continue
        comp[seed], frontier = n_comp, np.array([seed])
        while frontier.size:
            nb = nbr[frontier]
            fl = flip[frontier, None] ^ same[frontier]
            keep = nb >= 0
            nb, fl = nb[keep], fl[keep]
            keep = comp[nb] < 0
            nb, idx = np.unique(nb[keep], return_index=True)
            comp[nb], flip[nb] = n_comp, fl[keep][idx]
            frontier = nb
        n_comp += 1

    f = np.where(flip[:, None], f[:, ::-1], f)
    tri = v[f] - v.mean(axis=0)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    closed = np.bincount(comp, (nbr < 0).any(axis=1), n_comp) == 0
    volume = np.bincount(comp, np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])), n_comp)
    up = np.bincount(comp, cross[:, 2], n_comp)
    area2 = np.bincount(comp, np.linalg.norm(cross, axis=1), n_comp)
    reverse = np.where(closed, volume < 0, up < -1e-6 * area2)
    f = np.where(reverse[comp][:, None], f[:, ::-1], f)
    return (f, comp) if components else f


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    tri = v[f]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    acc = np.zeros((len(v), 3))
    for k in range(3):
        e1, e2 = tri[:, (k + 1) % 3] - tri[:, k], tri[:, (k + 2) % 3] - tri[:, k]
        angle = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), np.einsum("ij,ij->i", e1, e2))
        for c in range(3):
            acc[:, c] += np.bincount(f[:, k], angle * fn[:, c], len(v))
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    # a vertex no face uses keeps a zero normal rather than NaN
    return np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 0)


def _boundary_loops(f: np.ndarray, n_vertices: int) -> list[np.ndarray]:
    """Vertex indices of each boundary loop, chained along the face winding."""
    a, b = f.ravel().astype(np.int64), np.roll(f, -1, axis=1).ravel().astype(np.int64)
    key = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    _, inv, count = np.unique(key, return_inverse=True, return_counts=True)
    edge = count[inv] == 1
    start, end = a[edge].tolist(), b[edge].tolist()
    outgoing: dict[int, list[int]] = {}
    for i, s in enumerate(start):
        outgoing.setdefault(s, []).append(i)
    used = [False] * len(start)
    loops = []
    for i0 in range(len(start)):
        if used[i0]:
            continue
        loop, i = [], i0
        while True:
            used[i] = True
            loop.append(start[i])
            nxt = [j for j in outgoing.get(end[i], ()) if not used[j]]
            if end[i] == start[i0] or not nxt:
                break
            i = nxt[0]
        loops.append(np.array(loop))
    return loops


def _barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (N, 3) of points p (N, 3) projected on triangles (N, 3, 3)."""
    e1, e2, d = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], p - tri[:, 0]
    d11, d12, d22 = (np.einsum("ij,ij->i", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    d1, d2 = np.einsum("ij,ij->i", d, e1), np.einsum("ij,ij->i", d, e2)
    det = d11 * d22 - d12 * d12
    u, w = (d22 * d1 - d12 * d2) / det, (d11 * d2 - d12 * d1) / det
    bary = np.clip(np.stack([1.0 - u - w, u, w], axis=1), 0.0, None)
    return bary / bary.sum(axis=1, keepdims=True)


# ---------------------------------------------------------------------- tessellation


def _evaluate(fn, uv: np.ndarray, who: str) -> np.ndarray:
    xyz = np.asarray(fn(uv[:, 0], uv[:, 1]), dtype=np.float64)
    if xyz.shape != (len(uv), 3):
        raise ValueError(
            f"{who}: the surface function must return shape (N, 3) for N samples, got {xyz.shape}"
        )
    if not np.all(np.isfinite(xyz)):
        raise ValueError(f"{who}: the surface function returned non-finite values")
    return xyz


def _refine(fn, build, nu: int, nv: int, chord_tol: float, max_triangles: int, who: str):
    """Double the grid resolution per axis until the chord error is under tolerance.

    Returns the points, the triangles and the final grid resolution (nu, nv).
    """
    while True:
        if 2 * nu * nv > max_triangles:
            raise ValueError(
                f"{who}: chord_tol={chord_tol:g} m needs more than max_triangles={max_triangles:,} "
                "triangles; raise chord_tol or max_triangles"
            )
        uv, faces, h = build(nu, nv)
        xyz = _evaluate(fn, uv, who)
        refine_u, refine_v = _refine_axes(fn, uv, xyz, faces, h, chord_tol, who)
        if not (refine_u or refine_v):
            return xyz, faces, (nu, nv)
        nu, nv = nu * (2 if refine_u else 1), nv * (2 if refine_v else 1)


def _refine_axes(fn, uv, xyz, faces, h, chord_tol, who) -> tuple[bool, bool]:
    """Which parameter axes to refine, from edge-midpoint and centroid chord errors.

    Edges running mostly along one axis (in cells) measure that axis' error;
    an axis is refined when its edges fail. When only the mixed samples
    (diagonals, centroids) fail, the axis or axes with the larger edge error
    are refined, or both when the error is mostly twist.
    """
    edges, _ = _unique_edges(faces)
    i, j = edges[:, 0], edges[:, 1]
    edge_err = np.linalg.norm(_evaluate(fn, 0.5 * (uv[i] + uv[j]), who) - 0.5 * (xyz[i] + xyz[j]), axis=1)
    centre_err = np.linalg.norm(_evaluate(fn, uv[faces].mean(axis=1), who) - xyz[faces].mean(axis=1), axis=1)
    if max(edge_err.max(), centre_err.max()) <= chord_tol:
        return False, False
    extent = np.abs(uv[j] - uv[i]) / np.asarray(h)
    err_u = edge_err[extent[:, 0] >= 2.0 * extent[:, 1]].max(initial=0.0)
    err_v = edge_err[extent[:, 1] >= 2.0 * extent[:, 0]].max(initial=0.0)
    if err_u > chord_tol or err_v > chord_tol:
        return err_u > chord_tol, err_v > chord_tol
    top = max(err_u, err_v)
    if top < 0.25 * max(edge_err.max(), centre_err.max()):
        return True, True
    return err_u >= 0.5 * top, err_v >= 0.5 * top


def _grid(u_range, v_range, nu: int, nv: int):
    """Regular grid: parameters (P, 2), triangles (F, 3), cell size (2,)."""
    u = np.linspace(*u_range, nu + 1)
    v = np.linspace(*v_range, nv + 1)
    uv = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1).reshape(-1, 2)
    vid = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    v00, v10, v11, v01 = vid[:-1, :-1], vid[1:, :-1], vid[1:, 1:], vid[:-1, 1:]
    faces = np.concatenate(
        [np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)]
    )
    return uv, faces, ((u_range[1] - u_range[0]) / nu, (v_range[1] - v_range[0]) / nv)


# ---------------------------------------------------------------------- footprint clipping


def _footprint(footprint, x_range, y_range, who: str) -> np.ndarray:
    """Counter-clockwise polygon (K, 2) without repeated points."""
    poly = np.asarray(footprint, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or not np.all(np.isfinite(poly)):
        raise ValueError(f"{who}: footprint must be a finite (K, 2) polygon, got shape {poly.shape}")
    poly = poly[np.any(poly != np.roll(poly, 1, axis=0), axis=1)]
    if len(poly) < 3:
        raise ValueError(f"{who}: footprint needs at least 3 distinct points")
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    span = max(x_range[1] - x_range[0], y_range[1] - y_range[0])
    if abs(area2) <= 1e-12 * span**2:
        raise ValueError(f"{who}: footprint has zero area")
    eps = 1e-9 * span
    if (
        x.min() < x_range[0] - eps
        or x.max() > x_range[1] + eps
        or y.min() < y_range[0] - eps
        or y.max() > y_range[1] + eps
    ):
        raise ValueError(f"{who}: footprint must lie inside x_range x y_range")
    crossing = _self_intersection(poly)
    if crossing is not None:
        raise ValueError(
            f"{who}: footprint must be a simple polygon; edges {crossing[0]} and {crossing[1]} meet"
        )
    return poly if area2 > 0 else poly[::-1].copy()


def _self_intersection(poly) -> tuple[int, int] | None:
    """Two polygon edges that cross, touch or fold back on each other, or None."""
    n = len(poly)
    a, b = poly, np.roll(poly, -1, axis=0)

    def orient(p, q, r):
        return np.sign(
            (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
            - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
        )

    def within(p, q, r):  # r in the bounding box of segment pq
        return np.all((np.minimum(p, q) <= r) & (r <= np.maximum(p, q)), axis=-1)

    # consecutive edges folding back on themselves
    c = np.roll(poly, -2, axis=0)
    fold = (orient(a, b, c) == 0) & (np.einsum("ij,ij->i", b - a, c - b) < 0)
    if fold.any():
        k = int(np.argmax(fold))
        return k, (k + 1) % n
    j = np.arange(n)
    step = max(1, _CHUNK // (8 * n))
    for s in range(0, n, step):
        i = np.arange(s, min(n, s + step))[:, None]
        ai, bi, aj, bj = a[i], b[i], a[None, :], b[None, :]
        o1, o2, o3, o4 = orient(aj, bj, ai), orient(aj, bj, bi), orient(ai, bi, aj), orient(ai, bi, bj)
        meet = ((o1 * o2 < 0) & (o3 * o4 < 0)) | (
            ((o1 == 0) & within(aj, bj, ai))
            | ((o2 == 0) & within(aj, bj, bi))
            | ((o3 == 0) & within(ai, bi, aj))
            | ((o4 == 0) & within(ai, bi, bj))
        )
        meet &= (j[None, :] > i + 1) & ~((i == 0) & (j[None, :] == n - 1))
        if meet.any():
            r, c = np.argwhere(meet)[0]
            return int(s + r), int(c)
    return None


def _clipped_grid(poly, x_range, y_range, nx: int, ny: int):
    """The regular grid clipped to the polygon: parameters (P, 2), triangles, cell size.

    Cells the polygon does not touch are kept whole or dropped; each
    triangle of a touched cell is intersected with the polygon exactly and
    the pieces ear-clipped. Crossings are computed identically from both
    sides of a grid edge, so the pieces conform once duplicates are merged.
    """
    hx, hy = (x_range[1] - x_range[0]) / nx, (y_range[1] - y_range[0]) / ny
    ox, oy = _grid_offset(poly, x_range[0], y_range[0], hx, hy)
    mx, my = nx + 1, ny + 1  # one spare cell: the grid is shifted to avoid polygon vertices on grid lines
    xs = x_range[0] - ox * hx + hx * np.arange(mx + 1)
    ys = y_range[0] - oy * hy + hy * np.arange(my + 1)
    inside = _inside_columns(poly, xs, ys)
    vid = np.arange((mx + 1) * (my + 1)).reshape(mx + 1, my + 1)
    cell, edge = _touched_cells(poly, xs[0], ys[0], hx, hy, mx, my)
    touched = np.zeros(mx * my, dtype=bool)
    touched[cell] = True
    whole = (~touched.reshape(mx, my)) & inside[:-1, :-1]
    v00, v10, v11, v01 = (vid[:-1, :-1][whole], vid[1:, :-1][whole], vid[1:, 1:][whole], vid[:-1, 1:][whole])
    faces = [np.stack([v00, v10, v11], -1), np.stack([v00, v11, v01], -1)]
    points = [np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)]
    n_points = len(points[0])
    poly_list = [tuple(p) for p in poly.tolist()]
    xl, yl = xs.tolist(), ys.tolist()
    splits = np.flatnonzero(np.diff(cell)) + 1
    for c, edges in zip(cell[np.r_[0, splits]].tolist(), np.split(edge, splits), strict=True):
        i, j = divmod(c, my)
        p00, p10, p11, p01 = (xl[i], yl[j]), (xl[i + 1], yl[j]), (xl[i + 1], yl[j + 1]), (xl[i], yl[j + 1])
        # each side: corner-to-corner edge as (canonical start, canonical end, sign of the inside)
        triangles = (
            (
                (p00, p10, p11),
                ((p00, p10, 1.0), (p10, p11, 1.0), (p00, p11, -1.0)),
                (vid[i, j], vid[i + 1, j], vid[i + 1, j + 1]),
            ),
            (
                (p00, p11, p01),
                ((p00, p11, 1.0), (p01, p11, -1.0), (p00, p01, -1.0)),
                (vid[i, j], vid[i + 1, j + 1], vid[i, j + 1]),
            ),
        )
        for corners, sides, ids in triangles:
            loops = _clip_triangle(corners, sides, poly_list, edges.tolist())
            if loops is None:
                if inside[i, j]:  # untouched: all corners share the status of p00
                    faces.append(np.array([ids]))
                continue
            for loop in loops:
                tris = _ear_clip(loop)
                if tris:
                    points.append(np.array(loop))
                    faces.append(np.array(tris) + n_points)
                    n_points += len(loop)
    uv, faces = np.concatenate(points), np.concatenate(faces).astype(np.int64)
    used = np.unique(faces)
    return uv[used], np.searchsorted(used, faces), (hx, hy)


def _grid_offset(poly, x0, y0, hx, hy) -> tuple[float, float]:
    """Grid shift (fractions of a cell) keeping polygon vertices off the grid lines."""
    best, best_clear = (0.5, 0.5), -1.0
    for k in range(1, 17):  # R2 low-discrepancy sequence
        ox, oy = (0.5 + k * 0.7548776662466927) % 1.0, (0.5 + k * 0.5698402909980532) % 1.0
        fx, fy = (poly[:, 0] - x0) / hx + ox, (poly[:, 1] - y0) / hy + oy
        clear = min(np.abs(t - np.round(t)).min() for t in (fx, fy, fx - fy))
        if clear > best_clear:
            best, best_clear = (ox, oy), clear
    return best


def _inside_columns(poly, xs, ys) -> np.ndarray:
    """Even-odd point-in-polygon for the grid points (len(xs), len(ys))."""
    p, q = poly, np.roll(poly, -1, axis=0)
    out = np.zeros((len(xs), len(ys)), dtype=bool)
    for i, x in enumerate(xs):
        span = (p[:, 0] <= x) != (q[:, 0] <= x)
        a, b = p[span], q[span]
        yc = np.sort(a[:, 1] + (x - a[:, 0]) * (b[:, 1] - a[:, 1]) / (b[:, 0] - a[:, 0]))
        out[i] = np.searchsorted(yc, ys) % 2 == 1
    return out


def _touched_cells(poly, gx0, gy0, hx, hy, mx, my) -> tuple[np.ndarray, np.ndarray]:
    """(cell, polygon edge) pairs, sorted by cell, of every cell an edge may touch."""
    p = (poly - (gx0, gy0)) / (hx, hy)
    q = np.roll(p, -1, axis=0)
    pieces = np.maximum(1, np.ceil(2.0 * np.abs(q - p).max(axis=1)).astype(np.int64))  # <= half a cell each
    edge = np.repeat(np.arange(len(p)), pieces)
    k = np.arange(len(edge)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t0, t1 = (k / pieces[edge])[:, None], ((k + 1) / pieces[edge])[:, None]
    a, b = p[edge] + t0 * (q - p)[edge], p[edge] + t1 * (q - p)[edge]
    lo = np.floor(np.minimum(a, b) - 1e-6).astype(np.int64)
    hi = np.floor(np.maximum(a, b) + 1e-6).astype(np.int64)
    cells, owners = [], []
    for di in (0, 1):
        for dj in (0, 1):
            ok = (lo[:, 0] + di <= hi[:, 0]) & (lo[:, 1] + dj <= hi[:, 1])
            ci = np.clip(lo[ok, 0] + di, 0, mx - 1)
            cj = np.clip(lo[ok, 1] + dj, 0, my - 1)
            cells.append(ci * my + cj)
            owners.append(edge[ok])
    pairs = np.unique(np.stack([np.concatenate(cells), np.concatenate(owners)], axis=1), axis=0)
    return pairs[:, 0], pairs[:, 1]


def _clip_triangle(corners, sides, poly, edge_ids):
    """Intersection of a CCW triangle with the CCW polygon, as CCW loops of (x, y).

    ``sides[k]`` describes triangle edge k (corner k to k + 1) by its
    canonical endpoints and the sign that makes the edge function positive
    inside. ``edge_ids`` lists the polygon edges that may touch the
    triangle. Returns None when the polygon boundary misses the triangle.
    """
    n = len(poly)
    cache: dict[int, tuple[float, float, float]] = {}

    def dist(i):
        if i not in cache:
            x, y = poly[i]
            cache[i] = tuple(
                s * ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) for (ax, ay), (bx, by), s in sides
            )
        return cache[i]

    def along(pt, k):
        (ax, ay), (bx, by) = corners[k], corners[(k + 1) % 3]
        dx, dy = bx - ax, by - ay
        return k + min(1.0, max(0.0, ((pt[0] - ax) * dx + (pt[1] - ay) * dy) / (dx * dx + dy * dy)))

    edge_ids = sorted(edge_ids)
    first = next((k for k, e in enumerate(edge_ids) if min(dist(e)) <= 0.0), None)
    if first is None:
        return [list(poly)]  # the whole polygon lies inside the triangle
    chains, current = [], None
    for e in edge_ids[first:] + edge_ids[:first]:
        dp, dq = dist(e), dist((e + 1) % n)
        t0, t1, k_in, k_out = 0.0, 1.0, -1, -1
        for k in range(3):
            a, b = dp[k], dq[k]
            if a <= 0.0 and b <= 0.0:
                break
            if a <= 0.0:
                t = a / (a - b)
                if k_in < 0 or t > t0:
                    t0, k_in = t, k
            elif b <= 0.0:
                t = a / (a - b)
                if k_out < 0 or t < t1:
                    t1, k_out = t, k
        else:
            if t0 >= t1:
                continue
            (px, py), (qx, qy) = poly[e], poly[(e + 1) % n]
            if k_in >= 0:
                pt = (px + t0 * (qx - px), py + t0 * (qy - py))
                current = (along(pt, k_in), [pt])
            if k_out >= 0:
                pt = (px + t1 * (qx - px), py + t1 * (qy - py))
                current[1].append(pt)
                chains.append((current[0], along(pt, k_out), current[1]))
                current = None
            else:
                current[1].append((qx, qy))
    if not chains:
        return None
    used = [False] * len(chains)
    loops = []
    for start in range(len(chains)):
        if used[start]:
            continue
        loop, c = [], start
        while True:
            used[c] = True
            loop.extend(chains[c][2])
            s_out = chains[c][1]
            gaps = [
                ((s_in - s_out) % 3.0, j)
                for j, (s_in, _, _) in enumerate(chains)
                if j == start or not used[j]
            ]
            gap, c = min(gaps)
            loop.extend(
                corners[k]
                for k in sorted(range(3), key=lambda k: (k - s_out) % 3.0)
                if 0.0 < (k - s_out) % 3.0 < gap
            )
            if c == start:
                break
        loops.append(loop)
    return loops


def _ear_clip(loop) -> list[tuple[int, int, int]]:
    """Triangulate a simple CCW polygon given as a list of (x, y)."""

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    idx = list(range(len(loop)))
    tris = []
    while len(idx) > 3:
        m = len(idx)
        pick, best = None, -math.inf
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = loop[i0], loop[i1], loop[i2]
            area = cross(a, b, c)
            if area > best:
                pick, best = k, area  # fallback when rounding hides every ear
            if area <= 0.0:
                continue
            if not any(
                loop[j] not in (a, b, c)
                and cross(a, b, loop[j]) >= 0
                and cross(b, c, loop[j]) >= 0
                and cross(c, a, loop[j]) >= 0
                for j in idx
                if j not in (i0, i1, i2)
            ):
                pick = k
                break
        tris.append((idx[pick - 1], idx[pick], idx[(pick + 1) % m]))
        idx.pop(pick)
    if len(idx) == 3:
        tris.append(tuple(idx))
    return tris


# ---------------------------------------------------------------------- extension

_FAN_MIN = math.radians(35.0)  # convex turns above this get a fan of rays (round join)
_FAN_STEP = math.radians(22.5)  # largest angle between two rays of a fan
_MITER_CAP = 2.0  # longest mitred ray, in widths
_VORONOI = (
    1.0 - 1e-3
)  # a band ray stops where it gets closer to another part of the boundary than this x its row distance
_MAX_ROWS = 64
_SMOOTH_TURN = math.radians(2.0)  # vertices turning less than this are smooth, not corners


class _NoExtension(Exception):
    """A generator cannot extend its surface; the message says why."""


def _finite(points: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(points)):
        raise _NoExtension("its generator returns non-finite points beyond the domain")
    return points


def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), np.finfo(float).tiny)


def _segment_distance(points: np.ndarray, segments: np.ndarray, skip: np.ndarray | None = None) -> np.ndarray:
    """Distance from each point (N, 3) to the nearest segment (S, 2, 3); inf without segments.

    ``skip`` (N, m) lists, per point, segment indices to leave out.
    """
    out = np.full(len(points), np.inf)
    if len(segments) and len(points):
        a = segments[:, 0].T  # (3, S)
        ab = segments[:, 1].T - a
        inv_ab2 = 1.0 / np.maximum((ab * ab).sum(axis=0), np.finfo(float).tiny)
        step = max(1, _CHUNK // a.shape[1])
        for s in range(0, len(points), step):
            ap = [points[s : s + step, k, None] - a[k] for k in range(3)]  # 3 x (n, S)
            t = np.clip((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) * inv_ab2, 0.0, 1.0)
            d2 = sum((ap[k] - t * ab[k]) ** 2 for k in range(3))
            if skip is not None:
                rows = np.arange(len(d2))[:, None]
                d2[rows, skip[s : s + step]] = np.inf
            out[s : s + step] = np.sqrt(d2.min(axis=1))
    return out


def _near_segment_distance(points: np.ndarray, segments: np.ndarray, skip: np.ndarray, radius: float):
    """:func:`_segment_distance` where only distances under ``radius`` matter (others: >= radius).

    Points are taken in blocks of 1024; each block is measured against the
    segments whose bounding boxes come within ``radius`` of the block's, so
    a band along a long boundary costs about its length, not its square.
    """
    out = np.full(len(points), np.inf)
    if not len(segments):
        return out
    seg_lo, seg_hi = segments.min(axis=1), segments.max(axis=1)
    for s in range(0, len(points), 1024):
        block = points[s : s + 1024]
        lo, hi = block.min(axis=0) - radius, block.max(axis=0) + radius
        pick = np.flatnonzero(np.all((seg_lo <= hi) & (seg_hi >= lo), axis=1))
        if pick.size == 0:
            continue
        local = np.full(len(segments) + 1, pick.size, dtype=np.int64)  # unpicked -> a dummy column
        local[pick] = np.arange(pick.size)
        sub = np.concatenate([segments[pick], np.full((1, 2, 3), 1e100)])  # the dummy is far away
        out[s : s + 1024] = _segment_distance(block, sub, local[skip[s : s + 1024]])
    return out


def _loop_segments(x: np.ndarray) -> np.ndarray:
    return np.stack([x, np.roll(x, -1, axis=0)], axis=1)


def _loop_widths(core: Surface, margin: float) -> np.ndarray:
    """Band width per boundary loop: ``margin``, or at most half a hole's inradius estimate.

    A loop is a hole when its vector area points against the mean normal
    along it (boundary loops run with the surface on their left). The
    inradius estimate is the smaller of 2 area / perimeter and the distance
    from the loop's centroid to the loop.
    """
    widths = []
    for loop in core._boundary_vertex_loops:
        x = core.vertices[loop]
        c = x.mean(axis=0)
        area_vec = 0.5 * np.cross(x - c, np.roll(x, -1, axis=0) - c).sum(axis=0)
        mean_normal = core.vertex_normals[loop].mean(axis=0)
        area, nn = float(np.linalg.norm(area_vec)), float(np.linalg.norm(mean_normal))
        width = margin
        if len(x) >= 3 and area > 0 and nn > 0.3 and area_vec @ mean_normal < -0.25 * area * nn:
            perimeter = float(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1).sum())
            inradius = min(2.0 * area / perimeter, float(_segment_distance(c[None], _loop_segments(x))[0]))
            width = min(margin, 0.5 * inradius)
        widths.append(width)
    return np.array(widths)


def _turns(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Signed turn [rad] of the closed loop x (K, 3) at each vertex, about the normals n (K, 3)."""
    e_prev, e_next = x - np.roll(x, 1, axis=0), np.roll(x, -1, axis=0) - x
    o_prev, o_next = np.cross(e_prev, n), np.cross(e_next, n)
    return np.arctan2(
        np.einsum("ij,ij->i", np.cross(o_prev, o_next), n), np.einsum("ij,ij->i", o_prev, o_next)
    )


def _band_columns(x: np.ndarray, n: np.ndarray):
    """Rays of a band along the closed loop x (K, 3) with unit normals n (K, 3).

    Returns, per ray, the loop index of its vertex, its unit direction in the
    tangent plane (outward: the loop runs with the surface on its left) and
    its length factor: convex turns over ``_FAN_MIN`` get a fan of rays from
    one edge normal to the other, other vertices one ray along the bisector,
    mitred (factor 1 / cos(turn / 2), at most ``_MITER_CAP``); at smooth
    vertices (turning under ``_SMOOTH_TURN``) the ray is normal to the
    tangent of the parabola through the vertex and its two neighbours.
    """

    def tangential(a):
        return _unit(a - np.einsum("ij,ij->i", a, n)[:, None] * n)

    e_prev, e_next = x - np.roll(x, 1, axis=0), np.roll(x, -1, axis=0) - x
    o_prev, o_next = tangential(np.cross(e_prev, n)), tangential(np.cross(e_next, n))
    turn = np.arctan2(
        np.einsum("ij,ij->i", np.cross(o_prev, o_next), n), np.einsum("ij,ij->i", o_prev, o_next)
    )
    count = np.where(turn > _FAN_MIN, np.ceil(turn / _FAN_STEP).astype(np.int64) + 1, 1)
    vert = np.repeat(np.arange(len(x)), count)
    j = np.arange(len(vert)) - np.repeat(np.cumsum(count) - count, count)
    fan = count[vert] > 1
    alpha = np.where(fan, turn[vert] * j / np.maximum(count[vert] - 1, 1), 0.0)[:, None]
    op, nv = o_prev[vert], n[vert]
    rotated = np.cos(alpha) * op + np.sin(alpha) * np.cross(nv, op)
    mid = o_prev + o_next
    mid = _unit(np.where(np.linalg.norm(mid, axis=1, keepdims=True) > 1e-6, mid, o_next))
    miter = np.minimum(1.0 / np.maximum(np.cos(0.5 * turn), 1e-9), _MITER_CAP)
    # where the loop is smooth, the ray is normal to the tangent of the quadratic through the
    # vertex and its neighbours: with uneven spacing the plain bisector of two chords of very
    # different length is off by a fraction of their angle, and close rays would cross
    h_prev = np.linalg.norm(e_prev, axis=1, keepdims=True)
    h_next = np.linalg.norm(e_next, axis=1, keepdims=True)
    tangent = (h_next * _unit(e_prev) + h_prev * _unit(e_next)) / np.maximum(h_prev + h_next, 1e-300)
    smooth = np.abs(turn) <= _SMOOTH_TURN
    mid = np.where(smooth[:, None], tangential(np.cross(tangent, n)), mid)
    miter = np.where(smooth, 1.0, miter)
    direction = np.where(fan[:, None], rotated, mid[vert])
    factor = np.where(fan, 1.0, miter[vert])
    return vert, _unit(direction), factor


def _band_rows(x: np.ndarray, width: float) -> int:
    """Rows of a band: spacing about the boundary edge length, between width/32 and width/4."""
    h = float(np.median(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)))
    return int(np.clip(math.ceil(width / max(h, 1e-12)), 4, 32))


def _build_band(core: Surface, widths, normals, place, *, planar: bool, chord_tol: float | None = None):
    """Triangle strips from every boundary loop outward: (points (P, 3), faces into [core; points]).

    ``place(vertex ids (C,), directions (C, 3), distances (C, R)) -> (C, R, 3)``
    positions the rows; ``planar`` measures rays and distances in xy. With
    ``chord_tol`` the rows are doubled until the midpoints along each ray
    are within it. Raises :class:`_NoExtension` when ``place`` gives
    non-finite points.
    """
    base = len(core.vertices)
    flatten = np.array([1.0, 1.0, 0.0]) if planar else np.ones(3)
    segments = core._segments * flatten
    points, faces, offset = [], [], 0  # offset: the loop's first segment in core._segments
    for loop, width in zip(core._boundary_vertex_loops, widths, strict=True):
        if len(loop) < 3 or width <= 0:
            offset += len(loop)
            continue
        x = core.vertices[loop]
        vert, direction, factor = _band_columns(x * flatten, normals[loop])
        ids = loop[vert]
        rows = _band_rows(x * flatten, width)
        while True:
            t = width * np.arange(1, rows + 1) / rows
            dist = factor[:, None] * t[None, :]
            pos = _finite(place(ids, direction, dist))
            if chord_tol is None or rows >= _MAX_ROWS:
                break
            mid = _finite(place(ids, direction, dist - 0.5 * factor[:, None] * (width / rows)))
            inner = np.concatenate([x[vert][:, None], pos[:, :-1]], axis=1)
            if np.linalg.norm(mid - 0.5 * (inner + pos), axis=-1).max() <= chord_tol:
                break
            rows *= 2
        # stop each ray where it comes closer to another part of the boundary (the segments at
        # its own vertex left out) than its row distance: it crosses a Voronoi edge there
        own = offset + vert
        skip = np.stack([own, offset + (vert - 1) % len(loop)], axis=1)
        reach = _near_segment_distance(
            (pos * flatten).reshape(-1, 3), segments, np.repeat(skip, rows, axis=0), width
        ).reshape(pos.shape[:2])
        bad = reach < _VORONOI * t[None, :]
        if bad.any():
            cut = np.flatnonzero(bad.any(axis=1))
            k = np.argmax(bad[cut], axis=1)  # first bad row, 0-based
            lo, hi = k / rows, (k + 1) / rows  # in widths: ok at lo, bad at hi
            for _ in range(40):  # bisect the crossing
                mid = 0.5 * (lo + hi)
                p = _finite(place(ids[cut], direction[cut], (factor[cut] * width * mid)[:, None]))
                near = _near_segment_distance(p[:, 0] * flatten, segments, skip[cut], width)
                ok = near >= _VORONOI * width * mid
                lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
            stop = np.full(len(ids), np.inf)  # in widths from the boundary
            stop[cut] = (
                0.99 * lo
            )  # a hair short of the crossing: the bands facing it leave a gap, never overlap
            pos = _finite(place(ids, direction, np.minimum(dist, (factor * width * stop)[:, None])))
            # a ray on the Voronoi edge itself (a concave corner's bisector) ends where its
            # nearer neighbour meets it, on that neighbour's last point
            left, right = np.roll(stop, 1), np.roll(stop, -1)
            ridge = np.flatnonzero((left < stop) & (right < stop))
            if ridge.size:
                near = np.where(left[ridge] <= right[ridge], (ridge - 1) % len(ids), (ridge + 1) % len(ids))
                beyond = t[None, :] > width * stop[near][:, None]
                pos[ridge] = np.where(beyond[..., None], pos[near, -1][:, None], pos[ridge])
        first = base + sum(len(p) for p in points)
        grid = np.empty((len(ids), rows + 1), dtype=np.int64)
        grid[:, 0] = ids
        grid[:, 1:] = first + np.arange(len(ids) * rows).reshape(len(ids), rows)
        a, b = grid, np.roll(grid, -1, axis=0)
        strip = np.concatenate(
            [
                np.stack([b[:, :-1], a[:, :-1], a[:, 1:]], axis=-1),
                np.stack([b[:, :-1], a[:, 1:], b[:, 1:]], axis=-1),
            ],
            axis=1,
        )  # (C, 2 rows, 3)
        # drop the slivers that come out inverted where clipped rays meet
        coords = np.concatenate([core.vertices, np.zeros((first - base, 3)), pos.reshape(-1, 3)])
        tri = coords[np.where(strip >= base, strip - base + len(core.vertices), strip)]
        facing = np.einsum(
            "cfk,ck->cf",
            np.cross(tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :]),
            normals[ids],
        )
        faces.append(strip[facing > 0])
        points.append(pos.reshape(-1, 3))
        offset += len(loop)
    if not points:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(points), np.concatenate(faces)


def _footprint_band(core: Surface, gen: SurfaceGenerator, widths):
    """A clipped height field's footprint offset outward in xy, heights from f."""
    normals = np.tile([0.0, 0.0, 1.0], (len(core.vertices), 1))

    def place(ids, direction, dist):
        xy = core.vertices[ids, None, :2] + dist[..., None] * direction[:, None, :2]
        return gen.evaluate(xy[..., 0], xy[..., 1])

    return _build_band(core, widths, normals, place, planar=True, chord_tol=gen.chord_tol)


def _smooth_along(values: np.ndarray, x: np.ndarray, half: float) -> np.ndarray:
    """Values (K, ...) on the closed loop x (K, 3) averaged twice over +-half of arc length."""
    step = np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)
    total = float(step.sum())
    half = min(half, 0.25 * total)
    if half <= 0 or len(x) < 3:
        return values
    own = 0.5 * (step + np.roll(step, 1))  # arc length each vertex stands for
    at = np.concatenate([[0.0], np.cumsum(step)[:-1]])
    at3 = np.concatenate([at - total, at, at + total])
    own3 = np.tile(own, 3)
    mass = np.concatenate([[0.0], np.cumsum(own3)])
    lo, hi = np.searchsorted(at3, at - half), np.searchsorted(at3, at + half, side="right")
    out = values.reshape(len(x), -1)
    for _ in range(2):
        acc = np.concatenate(
            [np.zeros((1, out.shape[1])), np.cumsum(np.tile(out, (3, 1)) * own3[:, None], axis=0)]
        )
        out = (acc[hi] - acc[lo]) / np.maximum(mass[hi] - mass[lo], np.finfo(float).tiny)[:, None]
    return out.reshape(values.shape)


def _mesh_band(core: Surface, widths):
    """A band extrapolated from the mesh along each boundary's outward tangent.

    Normals and curvatures come from :func:`_boundary_quadrics`; the
    curvature tensors are then averaged along each loop over +-3 boundary
    edge lengths, so neighbouring rays bend alike.
    """
    normals, e1, e2, quad = _boundary_quadrics(core)
    tensor = _quadric_tensor(quad, e1, e2)  # world axes, so that they can be averaged along a loop
    verts = core.vertices
    cap = np.full(len(verts), np.inf)  # slope 2 q s at most 1 at the band's width: it turns <= 45 deg
    for loop, width in zip(core._boundary_vertex_loops, widths, strict=True):
        x = verts[loop]
        tensor[loop] = _smooth_along(
            tensor[loop], x, 3.0 * float(np.median(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)))
        )
        cap[loop] = 0.5 / max(width, 1e-12)

    def place(ids, direction, dist):
        q = np.clip(np.einsum("ij,ijk,ik->i", direction, tensor[ids], direction), -cap[ids], cap[ids])
        return (
            verts[ids, None]
            + dist[..., None] * direction[:, None]
            + (q[:, None] * dist**2)[..., None] * normals[ids, None]
        )

    return _build_band(core, widths, normals, place, planar=False)


def _tangent_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _boundary_quadrics(core: Surface):
    """Normals and height quadrics at the boundary vertices, from a local least-squares fit.

    At each boundary vertex the vertices within a ball of radius rho are
    fitted with h = a x^2 + b x y + c y^2 + d x + e y in the tangent frame of
    the vertex normal, least-squares weights (1 - r^2 / rho^2)^2; the normal is tilted
    by the fitted gradient and the fit repeated in the new frame. rho is one
    per loop (2.5 boundary edge lengths, grown by half until every vertex
    has at least 6 vertices off the boundary within 0.7 rho). The fit is
    made at anchors about rho / 2 apart along the loop and interpolated
    linearly in arc length in between, so normals and curvatures change no
    faster than the surface from one boundary vertex to the next, however
    close two of them are.
    Returns normals (V, 3) (vertex normals away from the boundary), frames
    e1, e2 (V, 3) and (a, b, c) (V, 3); where the fit is ill-posed (too few
    or collinear neighbours) the vertex normal is kept and the quadric is
    zero (first-order continuation).
    """
    v, nv = core.vertices, len(core.vertices)
    normals = core.vertex_normals.copy()
    e1, e2, quad = np.zeros((nv, 3)), np.zeros((nv, 3)), np.zeros((nv, 3))
    edges, _ = _unique_edges(core.faces.astype(np.int64))
    both = np.concatenate([edges, edges[:, ::-1]])
    both = both[np.argsort(both[:, 0], kind="stable")]
    start = np.searchsorted(both[:, 0], np.arange(nv + 1))
    nbr = both[:, 1]
    is_rim = np.zeros(nv, dtype=bool)
    is_rim[np.concatenate(core._boundary_vertex_loops)] = True

    def ball(i, rho):
        """Vertices within rho of vertex i (found ring by ring), without i."""
        ring, frontier = np.array([i]), np.array([i])
        for _ in range(64):
            reached = np.unique(np.concatenate([nbr[start[k] : start[k + 1]] for k in frontier.tolist()]))
            frontier = np.setdiff1d(reached, ring)
            if frontier.size == 0:
                break
            ring = np.union1d(ring, frontier)
            if np.linalg.norm(v[frontier] - v[i], axis=1).min() > rho:
                break
        ring = ring[ring != i]
        return ring[np.linalg.norm(v[ring] - v[i], axis=1) < rho]

    for loop in core._boundary_vertex_loops:
        x = v[loop]
        rho = 2.5 * float(np.median(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)))
        for _ in range(8):
            if all(
                np.count_nonzero(~is_rim[b] & (np.linalg.norm(v[b] - v[i], axis=1) < 0.7 * rho)) >= 6
                for i in loop[:: max(1, len(loop) // 64)].tolist()
                for b in (ball(i, rho),)
            ):
                break
            rho *= 1.5
        # fit at anchors about rho / 2 apart along the loop (corners always) and interpolate in
        # between: normals then turn no faster than the surface does, however close two
        # boundary vertices are
        kink = np.abs(_turns(x, normals[loop])) > _SMOOTH_TURN
        first = int(np.argmax(kink))  # start at a corner if there is one
        order = np.roll(np.arange(len(loop)), -first)
        step = np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)[order]
        arc = np.concatenate([[0.0], np.cumsum(step)])  # from the first anchor, once round
        anchors, last = [0], 0.0
        for j in range(1, len(loop)):
            if kink[order[j]] or (arc[j] - last >= 0.5 * rho and arc[-1] - arc[j] >= 0.25 * rho):
                anchors.append(j)
                last = arc[j]
        anchors = order[np.array(anchors)]  # loop positions
        for i in loop[anchors].tolist():
            d = v[ball(i, rho)] - v[i]
            weight = 1.0 - np.einsum("ij,ij->i", d, d) / rho**2
            n, fit = normals[i], None
            for it in range(2):
                f1, f2 = _tangent_frame(n)
                px, py, pz = d @ f1 / rho, d @ f2 / rho, d @ n
                if len(d) < 6:
                    break
                a = np.stack([px * px, px * py, py * py, px, py], axis=1) * weight[:, None]
                sol, _, rank, sv = np.linalg.lstsq(a, pz * weight, rcond=None)
                if rank < 5 or sv[-1] < 1e-3 * sv[0]:
                    break
                sol = sol / np.array([rho**2, rho**2, rho**2, rho, rho])
                if it == 0:
                    n = _unit(n - sol[3] * f1 - sol[4] * f2)
                else:
                    fit = (n, f1, f2, sol[:3])
            if fit is None:
                e1[i], e2[i] = _tangent_frame(normals[i])
            else:
                normals[i], e1[i], e2[i], quad[i] = fit
        if len(anchors) < len(loop):
            a_ids = loop[anchors]
            tensor = _quadric_tensor(quad[a_ids], e1[a_ids], e2[a_ids])
            seat = np.empty(len(loop), dtype=np.int64)  # place of each loop vertex in `order`
            seat[order] = np.arange(len(loop))
            pos = np.concatenate([arc[seat[anchors]], [arc[-1]]])  # the first anchor again at the end
            here = arc[seat]  # arc position of every loop vertex
            k = np.clip(np.searchsorted(pos, here, side="right") - 1, 0, len(anchors) - 1)
            w = ((here - pos[k]) / (pos[k + 1] - pos[k]))[:, None]
            nxt = (k + 1) % len(anchors)
            normals[loop] = _unit((1 - w) * normals[a_ids[k]] + w * normals[a_ids[nxt]])
            blend = (1 - w[:, :, None]) * tensor[k] + w[:, :, None] * tensor[nxt]
            for j, i in enumerate(loop.tolist()):  # back to a frame of the blended normal
                e1[i], e2[i] = _tangent_frame(normals[i])
                quad[i] = (e1[i] @ blend[j] @ e1[i], 2.0 * e1[i] @ blend[j] @ e2[i], e2[i] @ blend[j] @ e2[i])
    return normals, e1, e2, quad


def _quadric_tensor(quad: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """Height quadrics a x^2 + b x y + c y^2 in frames (e1, e2) as symmetric world tensors (N, 3, 3)."""
    return (
        quad[:, 0, None, None] * e1[:, :, None] * e1[:, None, :]
        + 0.5 * quad[:, 1, None, None] * (e1[:, :, None] * e2[:, None, :] + e2[:, :, None] * e1[:, None, :])
        + quad[:, 2, None, None] * e2[:, :, None] * e2[:, None, :]
    )


def _domain_extension(core: Surface, gen: SurfaceGenerator, widths):
    """The generator's rectangle grown on its boundary sides: (points, faces into [core; points]).

    Each boundary side (its grid points all on the mesh boundary: no seam,
    no pole) grows by K rows; a height field by its loop's width in x or y,
    a parametric patch per grid line by the width over the parametric
    speed, corrected until the far row reaches the width from the boundary.
    The u sides grow first; a v side is then fitted along the u lines of the
    grown rectangle, corner blocks included. Rows are doubled (up to 64)
    until the chord error along them meets the generator's tolerance.
    Raises :class:`_NoExtension` when no side is a boundary or the
    generator gives non-finite points.
    """
    us, vs = gen.coordinates()
    nu, nv = len(us) - 1, len(vs) - 1
    tol = 1e-7 * core.diagonal
    loop_segments = [_loop_segments(core.vertices[lp]) for lp in core._boundary_vertex_loops]

    def at(axis, value, other):
        return _finite(gen.evaluate(value, other) if axis == 0 else gen.evaluate(other, value))

    def is_boundary(axis, c):
        other = vs if axis == 0 else us
        edge = at(axis, np.full(len(other), c), other)
        return bool(core.distance_to_boundary(edge).max() <= tol), edge

    def grow(axis, end, other, edge):
        """Extension lengths along the lines ``other`` of the other axis, and the row count."""
        coords = us if axis == 0 else vs
        c, inner, sign = (coords[-1], coords[-2], 1.0) if end else (coords[0], coords[1], -1.0)
        loop = int(np.argmin([_segment_distance(edge[len(edge) // 2][None], sg)[0] for sg in loop_segments]))
        width = float(widths[loop])
        base = at(axis, np.full(len(other), c), other)
        if gen.kind == "height_field":
            delta = np.full(len(other), width)
        else:
            h = 1e-4 * (coords[-1] - coords[0])
            speed = np.linalg.norm(base - at(axis, np.full(len(other), c - sign * h), other), axis=1) / h
            if speed.max() <= 0:
                raise _NoExtension("a boundary side of its parameter rectangle collapses to a point")
            delta = width / np.maximum(speed, 0.25 * np.median(speed))
            for _ in range(8):
                far = at(axis, c + sign * delta, other)
                ratio = np.clip(1.02 * width / np.maximum(core.distance_to_boundary(far), 1e-12), 0.5, 2.0)
                delta = delta * ratio
                if np.abs(ratio - 1.0).max() < 0.01:
                    break
        spacing = float(
            np.median(np.linalg.norm(edge - at(axis, np.full(len(edge), inner), edge_other(axis)), axis=1))
        )
        rows = int(np.clip(math.ceil(width / max(spacing, 1e-12)), 4, 32))
        while True:
            t = np.arange(rows + 1) / rows
            pts = at(axis, c + sign * t[:, None] * delta[None, :], other[None, :])
            mid = at(axis, c + sign * (t[:-1, None] + 0.5 / rows) * delta[None, :], other[None, :])
            err = np.linalg.norm(mid - 0.5 * (pts[1:] + pts[:-1]), axis=-1).max()
            if rows >= _MAX_ROWS or err <= gen.chord_tol:
                return delta, rows
            rows *= 2

    def edge_other(axis):
        return vs if axis == 0 else us

    sides = {}
    for end in (0, 1):  # u sides, along the v grid lines
        c = us[-1] if end else us[0]
        ok, edge = is_boundary(0, c)
        if ok:
            sides[0, end] = grow(0, end, vs, edge)
    k_u0, k_u1 = sides.get((0, 0), (None, 0))[1], sides.get((0, 1), (None, 0))[1]
    for end in (0, 1):  # v sides, along the u lines of the grown rectangle at that side's corners
        c = vs[-1] if end else vs[0]
        ok, edge = is_boundary(1, c)
        if ok:
            corner = nv if end else 0
            lines = [us]
            if (0, 0) in sides:
                lines.insert(0, us[0] - np.arange(k_u0, 0, -1) / k_u0 * sides[0, 0][0][corner])
            if (0, 1) in sides:
                lines.append(us[-1] + np.arange(1, k_u1 + 1) / k_u1 * sides[0, 1][0][corner])
            sides[1, end] = grow(1, end, np.concatenate(lines), edge)
    if not sides:
        raise _NoExtension("no side of its parameter rectangle is a boundary of the mesh")
    k_v0, k_v1 = sides.get((1, 0), (None, 0))[1], sides.get((1, 1), (None, 0))[1]
    ii, jj = np.meshgrid(np.arange(-k_u0, nu + k_u1 + 1), np.arange(-k_v0, nv + k_v1 + 1), indexing="ij")
    ic, jc = np.clip(ii, 0, nu), np.clip(jj, 0, nv)
    u, v = us[ic], vs[jc]
    for end in (0, 1):
        if (0, end) in sides:  # delta per v grid line, corner blocks on the corner line's
            delta, rows = sides[0, end]
            out = ii > nu if end else ii < 0
            step = (ii[out] - nu) if end else ii[out]
            u[out] += step / rows * delta[jc[out]]
    for end in (0, 1):
        if (1, end) in sides:  # delta per u line of the grown rectangle
            delta, rows = sides[1, end]
            out = jj > nv if end else jj < 0
            step = (jj[out] - nv) if end else jj[out]
            v[out] += step / rows * delta[ii[out] + k_u0]
    ids = np.arange(ii.size).reshape(ii.shape)
    ci, cj = ii[:-1, :-1], jj[:-1, :-1]
    band = ~((ci >= 0) & (ci < nu) & (cj >= 0) & (cj < nv))
    v00, v10, v11, v01 = ids[:-1, :-1][band], ids[1:, :-1][band], ids[1:, 1:][band], ids[:-1, 1:][band]
    faces = np.concatenate([np.stack([v00, v10, v11], -1), np.stack([v00, v11, v01], -1)])
    used = np.unique(faces)
    points = _finite(gen.evaluate(u.ravel()[used], v.ravel()[used]))
    return points, np.searchsorted(used, faces) + len(core.vertices)


def _attach(core: Surface, points: np.ndarray, faces: np.ndarray):
    """The core with extension points and faces (indices into [core; points]) attached.

    Extension points on the core's boundary vertices are snapped to them
    and coincident points merged; degenerate and duplicate faces are
    dropped, unused points removed. The core's vertices and faces come
    first and unchanged; the extension is wound consistently with them.
    """
    base, n_core = len(core.vertices), len(core.faces)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(core._boundary_vertex_loops):
        rim = np.unique(np.concatenate(core._boundary_vertex_loops))
    else:
        rim = np.zeros(0, dtype=np.int64)
    rep = _merge_close(np.concatenate([core.vertices[rim], points]) - core.origin, _MERGE_REL * core.diagonal)
    target = np.where(rep < len(rim), rim[np.minimum(rep, max(len(rim) - 1, 0))], base + rep - len(rim))
    remap = np.concatenate([np.arange(base), target[len(rim) :]])
    f = remap[faces]
    every = np.concatenate([core.vertices, points])
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    keep &= _face_areas(every, f) > _AREA_REL * core.diagonal**2
    f = f[keep]
    keys = np.sort(np.concatenate([core.faces.astype(np.int64), f]), axis=1)
    _, first = np.unique(keys, axis=0, return_index=True)
    fresh = np.zeros(len(keys), dtype=bool)
    fresh[first] = True
    f = f[fresh[n_core:]]
    used = np.unique(f[f >= base])
    lookup = np.full(len(every), -1, dtype=np.int64)
    lookup[:base] = np.arange(base)
    lookup[used] = base + np.arange(len(used))
    vertices = np.concatenate([core.vertices, every[used]])
    all_faces = np.concatenate([core.faces.astype(np.int64), lookup[f]])
    oriented, comp = _orient(vertices, all_faces, components=True)
    flipped = np.any(oriented[:n_core] != core.faces, axis=1)
    flip_comp = np.zeros(comp.max() + 1, dtype=bool)
    flip_comp[comp[:n_core][flipped]] = True
    oriented = np.where(flip_comp[comp][:, None], oriented[:, ::-1], oriented)
    oriented[:n_core] = core.faces  # unchanged, whatever the extension does
    return vertices, oriented


def _edge_table(faces: np.ndarray, n_vertices: int):
    """Undirected edge key, directed key and face of every face side."""
    faces = np.asarray(faces, dtype=np.int64)
    a, b = faces.ravel(), np.roll(faces, -1, axis=1).ravel()
    return (
        np.minimum(a, b) * n_vertices + np.maximum(a, b),
        a * n_vertices + b,
        np.repeat(np.arange(len(faces)), 3),
    )


def _face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = vertices[faces]
    return _unit(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))


def _dihedrals(vertices: np.ndarray, faces: np.ndarray):
    """Interior edges: their undirected keys, both faces and the angle between the face normals [rad]."""
    key, _, face = _edge_table(faces, len(vertices))
    order = np.argsort(key, kind="stable")
    key, face = key[order], face[order]
    pair = np.flatnonzero(key[1:] == key[:-1])  # edges of two faces (callers check there are no more)
    fa, fb = face[pair], face[pair + 1]
    normals = _face_normals(vertices, faces)
    cos = np.clip(np.einsum("ij,ij->i", normals[fa], normals[fb]), -1.0, 1.0)
    return key[pair], fa, fb, np.arccos(cos)


def _extension_problem(core: Surface, vertices, faces, widths, *, check_reach: bool) -> str | None:
    """Why an extension is unusable, or None: open core edges, bad winding, short reach, creases, folds."""
    n_core, nv = len(core.faces), len(vertices)
    key, directed, _ = _edge_table(faces, nv)
    _, count = np.unique(key, return_counts=True)
    if count.max() > 2:
        return "the extension makes non-manifold edges"
    if len(np.unique(directed)) != len(directed):
        return "the extension is not wound consistently with the surface"
    core_key, _, _ = _edge_table(core.faces.astype(np.int64), nv)
    keys, counts = np.unique(key, return_counts=True)
    rim = np.unique(core_key)[np.unique(core_key, return_counts=True)[1] == 1]
    if np.any(counts[np.searchsorted(keys, rim)] != 2):
        return "part of the boundary is not extended"
    if check_reach:
        loops = _boundary_loops(faces, nv)
        outer = vertices[np.unique(np.concatenate(loops))] if loops else np.zeros((0, 3))
        dist = np.stack(
            [
                _segment_distance(outer, _loop_segments(core.vertices[lp]))
                for lp in core._boundary_vertex_loops
            ]
        )
        need = 0.9 * np.asarray(widths)[np.argmin(dist, axis=0)]
        if np.any(dist.min(axis=0) < need - 1e-9 * core.diagonal):
            return (
                f"the extension reaches only {float((dist.min(axis=0) / need * 0.9).min()):.2f} of its width"
            )
    edge, fa, fb, angle = _dihedrals(vertices, faces)
    inside = (fa < n_core) & (fb < n_core)
    crease = max(math.radians(10.0), 2.0 * float(angle[inside].max(initial=0.0)))
    across = np.isin(edge, rim)
    if angle[across].max(initial=0.0) > crease:
        return f"the extension creases at the boundary ({math.degrees(angle[across].max()):.1f} deg)"
    outside = (fa >= n_core) & (fb >= n_core)
    if angle[outside].max(initial=0.0) > max(math.radians(30.0), crease):
        return f"the extension folds ({math.degrees(angle[outside].max()):.1f} deg between faces)"
    return None


def _finish_extension(core: Surface, vertices, faces, name: str, margin: float, method: str) -> Surface:
    vertices, faces = _cap_holes(np.asarray(vertices, dtype=np.float64), np.asarray(faces))
    ext = Surface._from_clean(vertices, faces, name, core.origin)
    ext._core, ext._margin, ext._extension_method = core, float(margin), method
    ext._core_face_count = len(core.faces)
    return ext


def _cap_holes(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Close the holes the band could not fill with a fan from each hole's centroid.

    A grid must grow across a hole (an oculus) to reach the far side; the cap only carries it
    there and is trimmed away with the rest of the extension. A loop is a hole when its vector
    area points against the mean normal along it (boundary loops run with the surface on their
    left). Fans suit convex-ish holes, which is what a band leaves of a hole it shrank.
    """
    normals = _vertex_normals(vertices, faces)
    new_vertices, new_faces = [vertices], [faces]
    count = len(vertices)
    for loop in _boundary_loops(faces, len(vertices)):
        x = vertices[loop]
        c = x.mean(axis=0)
        area = 0.5 * np.cross(x - c, np.roll(x, -1, axis=0) - c).sum(axis=0)
        mean_normal = normals[loop].mean(axis=0)
        if len(loop) < 3 or area @ mean_normal >= -0.25 * np.linalg.norm(area) * np.linalg.norm(mean_normal):
            continue
        new_vertices.append(c[None])
        # the loop runs with the surface on its left, so the cap (on its right) runs backwards
        new_faces.append(np.stack([np.roll(loop, -1), loop, np.full(len(loop), count)], axis=1))
        count += 1
    if len(new_vertices) == 1:
        return vertices, faces
    return np.concatenate(new_vertices), np.concatenate(new_faces).astype(faces.dtype)


# ---------------------------------------------------------------------- USD


def _read_usd(path: Path, prim_path: str | None) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a UsdGeom.Mesh in world metres, Z-up."""
    from pxr import Usd, UsdGeom

    from .usd import open_stage, to_world_metres

    stage = open_stage(path, "Surface.load")
    if prim_path is not None:
        prim = stage.GetPrimAtPath(prim_path)
        if not prim.IsValid() or not prim.IsA(UsdGeom.Mesh):
            raise ValueError(f"Surface.load: {path} has no UsdGeom.Mesh at {prim_path}")
    else:
        prim = next((p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)), None)
        if prim is None:
            raise ValueError(f"Surface.load: {path} holds no UsdGeom.Mesh prim")
    mesh = UsdGeom.Mesh(prim)
    time = Usd.TimeCode.Default()
    points = np.asarray(mesh.GetPointsAttr().Get(time) or [], dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(time) or [], dtype=np.int64)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(time) or [], dtype=np.int64)
    if counts.sum() != len(indices):
        raise ValueError(f"Surface.load: {prim.GetPath()} in {path} has inconsistent face vertex counts")
    first = np.cumsum(counts) - counts
    n_tri = np.maximum(counts - 2, 0)
    poly = np.repeat(np.arange(len(counts)), n_tri)
    k = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    start = first[poly]
    faces = np.stack([indices[start], indices[start + k], indices[start + k + 1]], axis=1)
    if mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded:
        faces = faces[:, ::-1]
    points = to_world_metres(stage, prim, points, time)
    if len(faces) == 0:
        raise ValueError(f"Surface.load: {prim.GetPath()} in {path} has no faces")
    return points, faces
