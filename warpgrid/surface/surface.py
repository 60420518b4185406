"""The surface model: a cleaned triangle mesh and the queries the grid methods ask of it.

:class:`Surface` wraps a cleaned triangle mesh (world coordinates, metres, float64) with
closest-point queries on a :class:`warp.Mesh`, interpolated normals and tangent frames, the
boundary polylines, distances to the boundary and an estimate of the mean curvature.

Warp works in float32, so the mesh goes to Warp recentred on :attr:`Surface.origin` (the box
centre): a roof placed at x = 1e5 m keeps micrometre precision. A surface lives on one Warp device
(:attr:`Surface.device`); every query runs there; :meth:`Surface.on` gives it on another device.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
import trimesh
import warp as wp

from warpgrid.kernels.closest import closest_point_kernel

from ..checks import points as checked_points
from ..checks import positive, value_range
from ..errors import GridError
from ..geometry.distance import SegmentIndex
from .extend import HOLES, METHODS, Extension, extend
from .footprint import clipped_grid, footprint_polygon
from .mesh import barycentric, boundary_loops, clean_oriented, face_areas, frozen, vertex_curvature, vertex_normals
from .read import read_mesh
from .tessellate import MAX_TRIANGLES, SurfaceGenerator, grid, refine

__all__ = ["Surface"]


class _Shared:
    """What the views of one surface (:meth:`Surface.on`) share: the Warp meshes per device, the
    views themselves, the extensions made, and data computed on first use."""

    __slots__ = ("derived", "extensions", "mean_abs_curvature", "segment_index", "vertex_curvature", "views",
                 "wp_meshes")

    def __init__(self):
        self.wp_meshes: dict[str, tuple[wp.Mesh, wp.array, wp.array]] = {}
        self.views: dict[str, Surface] = {}
        self.extensions: dict[tuple[float, str, str], Surface] = {}
        self.vertex_curvature: np.ndarray | None = None
        self.mean_abs_curvature: float | None = None
        self.segment_index: dict[str, SegmentIndex] = {}  # by device alias
        self.derived: dict = {}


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
    device : warp device-like, optional
        Where the queries run (:attr:`device`); Warp's default device by default.

    Raises
    ------
    GridError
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

    def __init__(self, vertices, faces, *, name: str = "surface", origin=None, device=None):
        self._setup(*clean_oriented(vertices, faces), name, origin, device, None, None, (None, None))

    @classmethod
    def from_clean(
        cls,
        vertices,
        faces,
        *,
        name: str = "surface",
        origin=None,
        device=None,
        generator: SurfaceGenerator | None = None,
        extension: Extension | None = None,
        vertex_normals=None,
        boundary_vertex_loops=None,
    ) -> Surface:
        """A surface from arrays that are already clean and consistently oriented.

        Nothing is merged, dropped or re-wound: for meshes this package cleaned itself (the
        tessellations, an extension). ``generator`` records how the mesh was tessellated,
        ``extension`` which surface it extends (its :attr:`core`) and how; ``vertex_normals``
        and ``boundary_vertex_loops``, where the caller has them, are those that
        :func:`.mesh.vertex_normals` and :func:`.mesh.boundary_loops` give for these arrays
        (computed here otherwise); the other parameters are the class's.
        """
        surface = cls.__new__(cls)
        vertices, faces = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
        known = (vertex_normals, boundary_vertex_loops)
        surface._setup(vertices, faces, name, origin, device, generator, extension, known)
        return surface

    def _setup(self, vertices: np.ndarray, faces: np.ndarray, name, origin, device, generator, extension, known):
        self.name = str(name)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        self.bounds: np.ndarray = frozen(np.stack([lo, hi]))
        """(2, 3) float64: min and max corners of the bounding box [m]."""
        self.diagonal: float = float(np.linalg.norm(hi - lo))
        """Bounding-box diagonal [m]."""
        if origin is None:
            origin = 0.5 * (lo + hi)
        else:
            origin = np.asarray(origin, dtype=np.float64)
            if origin.shape != (3,) or not np.all(np.isfinite(origin)):
                raise GridError(f"Surface: origin must be a finite (3,) point, got {origin!r}")
        self.origin: np.ndarray = frozen(origin.copy())
        """(3,) float64: recentring offset [m], local = world - origin (the bounding-box
        centre unless given)."""
        self.vertices: np.ndarray = frozen(vertices)
        """(V, 3) float64: vertex positions, world [m]."""
        self.vertices_local: np.ndarray = frozen((vertices - self.origin).astype(np.float32))
        """(V, 3) float32: vertex positions relative to :attr:`origin` [m]."""
        self.faces: np.ndarray = frozen(faces.astype(np.int32))
        """(F, 3) int32: triangle vertex indices."""
        self.face_areas: np.ndarray = frozen(face_areas(vertices, faces))
        """(F,) float64: triangle areas [m^2]."""
        self.area: float = float(self.face_areas.sum())
        """Total area [m^2]."""
        normals, loops = known
        self.vertex_normals: np.ndarray = frozen(vertex_normals(vertices, faces) if normals is None else normals)
        """(V, 3) float64: unit angle-weighted vertex normals."""
        loops = boundary_loops(faces, len(vertices)) if loops is None else loops
        self.boundary_vertex_loops: list[np.ndarray] = [frozen(lp) for lp in loops]
        """Vertex indices (K,) int64 of each boundary loop, in the order of :attr:`boundary_loops`."""
        self.boundary_loops: list[np.ndarray] = [frozen(vertices[lp]) for lp in self.boundary_vertex_loops]
        """Boundary polylines, each (K, 3) float64 world [m]; closed: the last
        point connects back to the first. Empty for a closed surface. Each runs with the surface
        on its left (seen from the normal)."""
        self.boundary_segments: np.ndarray = frozen(np.concatenate(
            [np.stack([lp, np.roll(lp, -1, axis=0)], axis=1) for lp in self.boundary_loops]
        ) if self.boundary_loops else np.zeros((0, 2, 3)))
        """(S, 2, 3) float64: the segments of all boundary loops, loop after loop, segment k of a
        loop from its point k to point k + 1 [m]."""
        self.mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
        """:class:`trimesh.Trimesh` of the cleaned surface, world coordinates."""
        self.mesh.vertex_normals = self.vertex_normals
        self._device = wp.get_device(device)
        self._generator = generator
        self._extension = extension
        self._shared = _Shared()
        self._shared.views[self._device.alias] = self

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_trimesh(cls, mesh: trimesh.Trimesh, *, name: str = "surface", device=None) -> Surface:
        """Clean a :class:`trimesh.Trimesh` (see the class notes) into a surface.

        Parameters
        ----------
        mesh : trimesh.Trimesh
            Any triangle mesh, coordinates in metres; it is not modified.
        name : str, optional
            Label used in messages and ``repr``.
        device : warp device-like, optional
            Where the queries run; Warp's default device by default.
        """
        if not isinstance(mesh, trimesh.Trimesh):
            raise TypeError(f"Surface.from_trimesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), name=name, device=device)

    @classmethod
    def load(cls, path, *, prim: str | None = None, name: str | None = None, device=None, units="m",
             up: str = "z") -> Surface:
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
        device : warp device-like, optional
            Where the queries run; Warp's default device by default.
        units : {"m", "cm", "mm", "km", "in", "ft"} or float, optional
            Length unit of a non-USD file (or metres per unit); its points are scaled to metres.
        up : {"z", "y"}, optional
            Up axis of a non-USD file; a Y-up file (glTF, many OBJ exporters) is turned Z-up.

        Raises
        ------
        FileNotFoundError
            If ``path`` does not exist.
        GridError
            If the file cannot be read as a mesh (unknown format, corrupt, cut short), holds no
            triangle mesh, ``prim`` is not a mesh, or ``units``/``up`` are unknown.
        """
        vertices, faces = read_mesh(path, prim, units=units, up=up)
        return cls(vertices, faces, name=Path(path).stem if name is None else name, device=device)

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
        device=None,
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
        device : warp device-like, optional
            Where the queries run; Warp's default device by default.

        Raises
        ------
        GridError
            On bad ranges or footprint, non-finite heights, or when
            ``chord_tol`` needs more than ``max_triangles`` triangles.
        """
        who = "Surface.height_field"
        if not callable(f):
            raise TypeError(f"{who}: f must be callable")
        (x0, x1), (y0, y1) = value_range(x_range, "x_range", who), value_range(y_range, "y_range", who)
        chord_tol = positive(chord_tol, "chord_tol", who)

        def fn(x, y):
            z = np.broadcast_to(np.asarray(f(x, y), dtype=np.float64), np.shape(x))
            return np.stack([x, y, z], axis=-1)

        lx, ly = x1 - x0, y1 - y0
        nx, ny = max(2, round(8 * lx / max(lx, ly))), max(2, round(8 * ly / max(lx, ly)))
        if footprint is None:
            build = partial(grid, (x0, x1), (y0, y1))
        else:
            poly = footprint_polygon(footprint, (x0, x1), (y0, y1), who)
            build = partial(clipped_grid, poly, (x0, x1), (y0, y1))
        xyz, faces, resolution = refine(fn, build, nx, ny, chord_tol, max_triangles, who)
        generator = SurfaceGenerator("height_field", fn, (x0, x1), (y0, y1), resolution, chord_tol, int(max_triangles),
                                     height=f, footprint=None if footprint is None else frozen(poly))
        return cls.from_clean(*clean_oriented(xyz, faces), name=name, device=device, generator=generator)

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
        device=None,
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
        chord_tol, max_triangles, name, device : optional
            As for :meth:`height_field`.

        Raises GridError on bad ranges, non-finite or wrongly shaped ``fn`` output, or when
        ``chord_tol`` needs more than ``max_triangles`` triangles.
        """
        who = "Surface.parametric"
        if not callable(fn):
            raise TypeError(f"{who}: fn must be callable")
        u_range, v_range = value_range(u_range, "u_range", who), value_range(v_range, "v_range", who)
        chord_tol = positive(chord_tol, "chord_tol", who)
        xyz, faces, resolution = refine(fn, partial(grid, u_range, v_range), 8, 8, chord_tol, max_triangles, who)
        generator = SurfaceGenerator("parametric", fn, u_range, v_range, resolution, chord_tol, int(max_triangles))
        return cls.from_clean(*clean_oriented(xyz, faces), name=name, device=device, generator=generator)

    # ------------------------------------------------------------------ device, Warp

    @property
    def device(self) -> wp.context.Device:
        """The Warp device the queries run on (set at construction, or by :meth:`on`)."""
        return self._device

    def on(self, device) -> Surface:
        """This surface with its queries on ``device``.

        Cheap: the result shares every array, the generator, the core, the extensions and the
        Warp meshes (one per device) with this surface; asking twice for one device gives the
        same object, and asking for :attr:`device` gives ``self``.

        Parameters
        ----------
        device : warp device-like
            ``"cpu"``, ``"cuda:0"``, a :class:`warp.context.Device`; None for Warp's default.
        """
        device = wp.get_device(device)
        view = self._shared.views.get(device.alias)
        if view is None:
            view = copy.copy(self)
            view._device = device
            self._shared.views[device.alias] = view
        return view

    def wp_mesh(self, device=None) -> wp.Mesh:
        """The surface as a :class:`warp.Mesh` in local coordinates.

        Built once per device and cached, together with its point and index
        arrays; views (:meth:`on`) share the cache.

        Parameters
        ----------
        device : warp device-like, optional
            Defaults to :attr:`device`.
        """
        device = self._device if device is None else wp.get_device(device)
        entry = self._shared.wp_meshes.get(device.alias)
        if entry is None:
            points = wp.array(self.vertices_local, dtype=wp.vec3, device=device)
            indices = wp.array(self.faces.ravel(), dtype=wp.int32, device=device)
            entry = (wp.Mesh(points=points, indices=indices), points, indices)
            self._shared.wp_meshes[device.alias] = entry
        return entry[0]

    def to_local(self, points) -> np.ndarray:
        """World to local coordinates: ``points - origin``, float64 [m]."""
        return np.asarray(points, dtype=np.float64) - self.origin

    def to_world(self, points) -> np.ndarray:
        """Local to world coordinates: ``points + origin``, float64 [m]."""
        return np.asarray(points, dtype=np.float64) + self.origin

    # ------------------------------------------------------------------ queries

    def closest_point(self, points, *, max_dist: float | None = None):
        """Closest surface point to each query point (on :attr:`device`).

        Parameters
        ----------
        points : array_like, shape (..., 3)
            Query points, world [m].
        max_dist : float, optional
            Search radius [m]; the bounding-box diagonal by default.

        Returns
        -------
        closest : ndarray, shape (..., 3), float64
            Closest points, world [m]; NaN for a miss.
        distance : ndarray, shape (...), float64
            Distances [m]; ``inf`` for a miss.
        face : ndarray, shape (...), int64
            Face indices; -1 for a miss.
        """
        p, closest, face = self._closest(points, max_dist, "Surface.closest_point")
        return closest, np.where(face < 0, np.inf, np.linalg.norm(closest - p, axis=-1)), face

    def distance_to_boundary(self, points) -> np.ndarray:
        """Euclidean distance [m], shape (...), from each point (..., 3) world [m] to the nearest
        boundary segment; ``inf`` on a closed surface."""
        p = checked_points(points, "Surface.distance_to_boundary")
        return self.boundary_index.distance(p.reshape(-1, 3)).reshape(p.shape[:-1])

    def derived(self, key: str, make: Callable[[], object]):
        """``make()``, computed once per surface (its views share it) and kept under `key`: facts derived
        from the surface alone (the default centre), so a second run on it does not pay for them again."""
        if key not in self._shared.derived:
            self._shared.derived[key] = make()
        return self._shared.derived[key]

    @property
    def boundary_index(self) -> SegmentIndex:
        """:class:`~warpgrid.geometry.distance.SegmentIndex` of :attr:`boundary_segments`, built once, for
        nearest boundary points (``boundary_index.nearest(points) -> (distance, segment, t)``), one per device."""
        alias = self._device.alias
        if alias not in self._shared.segment_index:
            self._shared.segment_index[alias] = SegmentIndex(self.boundary_segments, device=self._device)
        return self._shared.segment_index[alias]

    def mean_curvature(self, points) -> np.ndarray:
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

        Returns
        -------
        ndarray, shape (...), float64
            |H| [1/m].
        """
        _, face, bary = self._project(points, math.inf, "Surface.mean_curvature")
        return np.einsum("...k,...k->...", self._vertex_curvature[self.faces[face]], bary)

    @property
    def mean_abs_curvature(self) -> float:
        """Area-weighted average of the absolute mean curvature over the surface [1/m] (the
        reference of the curvature-driven size schedule); computed once."""
        if self._shared.mean_abs_curvature is None:
            per_face = self._vertex_curvature[self.faces].mean(axis=1)
            self._shared.mean_abs_curvature = float(per_face @ self.face_areas / self.area)
        return self._shared.mean_abs_curvature

    def frame_at(self, point):
        """Tangent frame at the surface point closest to ``point``.

        Parameters
        ----------
        point : array_like, shape (3,)
            World [m].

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
        GridError
            If ``point`` is not a single point.
        """
        p = checked_points(point, "Surface.frame_at")
        if p.shape != (3,):
            raise GridError(f"Surface.frame_at: point must have shape (3,), got {p.shape}")
        closest, face, bary = self._project(p, math.inf, "Surface.frame_at")
        normal = bary @ self.vertex_normals[self.faces[face]]
        normal /= np.linalg.norm(normal)
        x_axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        if np.linalg.norm(x_axis) < 1e-3:
            x_axis = np.array([0.0, 1.0, 0.0]) - normal[1] * normal
        x_axis /= np.linalg.norm(x_axis)
        return closest, normal, x_axis, np.cross(normal, x_axis)

    def centroid_point(self) -> np.ndarray:
        """The surface point closest to the area-weighted centroid, (3,) world [m]."""
        centroid = (self.face_areas @ self.vertices[self.faces].mean(axis=1)) / self.area
        return self._project(centroid, math.inf, "Surface.centroid_point")[0]

    # ------------------------------------------------------------------ extension

    @property
    def generator(self) -> SurfaceGenerator | None:
        """How :meth:`height_field` or :meth:`parametric` made this surface; None otherwise."""
        return self._generator

    @property
    def core(self) -> Surface:
        """The true surface: the one this :meth:`extended` surface extends, else ``self``.

        Its :attr:`boundary_loops` are the true boundary, where a grid grown on
        the extension is trimmed. It runs its queries on this surface's :attr:`device`.
        """
        return self if self._extension is None else self._extension.core.on(self._device)

    @property
    def extension_margin(self) -> float:
        """How far [m] this surface reaches beyond :attr:`core`'s boundary; 0 for a core."""
        return 0.0 if self._extension is None else self._extension.margin

    @property
    def extension_method(self) -> str | None:
        """How the extension was made: ``"domain"`` (the generator's parameter rectangle
        grown), ``"footprint"`` (a height field's footprint offset), ``"band"``
        (extrapolated from the mesh), ``"none"`` (closed core); None for a core."""
        return None if self._extension is None else self._extension.method

    @property
    def core_faces(self) -> np.ndarray:
        """(F,) bool: which faces belong to :attr:`core` (all, for a core).

        The core's faces come first, in the core's order and winding, so
        ``face < len(core.faces)`` tells the same.
        """
        mask = np.zeros(len(self.faces), dtype=bool)
        mask[: len(self.core.faces)] = True
        return mask

    def extended(self, margin: float, *, method: str = "auto", holes: str = "auto") -> Surface:
        """This surface continued ``margin`` metres beyond each boundary loop.

        A grid grows on the extension (the paper extends by 2-3 R) and is
        trimmed at :attr:`core`'s true boundary afterwards. The result keeps
        this surface's vertices and faces unchanged, first and in order
        (:attr:`core_faces`), shares its :attr:`origin` (one local float32
        frame for both) and its :attr:`device`, and adds an extension attached
        along the boundary, tangent-continuous with it. Extending an extension
        extends its core.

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

        What is left of a hole is either capped (a fan from its centroid: a grid
        grows across it, the lattice running on as if the hole were not there,
        and is trimmed at the rim) or left open (a grid grows round it, and where
        it meets itself on the far side a seam closes it). ``holes="auto"`` caps
        a hole whose wall is gentle and leaves open one whose wall leaves the rim
        steeper than :data:`~warpgrid.surface.extend.STEEP_WALL` degrees (an
        oculus: a cap there would crease the growth surface).

        Parameters
        ----------
        margin : float
            Extension width [m], typically 2-3 R.
        method : {"auto", "domain", "band"}, optional
            ``"auto"`` uses the generator where there is one and it works,
            else the band; ``"domain"`` raises instead of falling back;
            ``"band"`` always extrapolates the mesh.
        holes : {"auto", "open", "cap"}, optional
            Whether the holes are capped for growth (see above).

        Returns
        -------
        Surface
            With :attr:`core` this surface, :attr:`extension_margin`,
            :attr:`extension_method` and :attr:`core_faces` set. Made once per
            margin and method and kept (with its Warp meshes): asking again,
            from this surface or any view of it, returns the same extension.

        Raises
        ------
        GridError
            On a bad ``margin``, ``method`` or ``holes``, or when ``method="domain"``
            and the generator cannot extend the surface.
        """
        if self._extension is not None:
            return self._extension.core.extended(margin, method=method, holes=holes).on(self._device)
        margin = positive(margin, "margin", "Surface.extended")
        if method not in METHODS:
            raise GridError(f"Surface.extended: method must be 'auto', 'domain' or 'band', got {method!r}")
        if holes not in HOLES:
            raise GridError(f"Surface.extended: holes must be 'auto', 'open' or 'cap', got {holes!r}")
        ext = self._shared.extensions.get((margin, method, holes))
        if ext is None:
            ext = self._shared.extensions[margin, method, holes] = extend(self, margin, method, holes)
        return ext.on(self._device)

    def __repr__(self) -> str:
        return (f"Surface(name={self.name!r}, vertices={len(self.vertices)}, faces={len(self.faces)}, "
                f"area={self.area:.4g} m^2, boundary_loops={len(self.boundary_loops)})")

    # ------------------------------------------------------------------ internals

    @property
    def _vertex_curvature(self) -> np.ndarray:
        """|H| per vertex from a least-squares fit of the second fundamental form; computed once."""
        if self._shared.vertex_curvature is None:
            self._shared.vertex_curvature = vertex_curvature(self.vertices, self.vertex_normals, self.faces,
                                                             self.boundary_vertex_loops)
        return self._shared.vertex_curvature

    def closest_face(self, points) -> np.ndarray:
        """(...) the face of the closest surface point to each point (..., 3) world [m], -1 for a
        miss within the diagonal: :meth:`closest_point`'s faces, without its closest points."""
        p = checked_points(points, "Surface.closest_face")
        flat = self.to_local(p.reshape(-1, 3))
        face = self._query(flat, self.diagonal)[1] if len(flat) else np.zeros(0, dtype=np.int32)
        return face.reshape(p.shape[:-1])

    def _query(self, flat, max_dist) -> tuple[wp.array, np.ndarray]:
        """Warp closest-point query of local points (N, 3): (closest local (N,) vec3, face (N,))."""
        mesh = self.wp_mesh()
        out_p = wp.empty(len(flat), dtype=wp.vec3, device=mesh.device)
        out_f = wp.empty(len(flat), dtype=wp.int32, device=mesh.device)
        wp.launch(closest_point_kernel, dim=len(flat), device=mesh.device,
                  inputs=[mesh.id, wp.array(flat.astype(np.float32), dtype=wp.vec3, device=mesh.device),
                          float(max_dist)], outputs=[out_p, out_f])
        return out_p, out_f.numpy()

    def _closest(self, points, max_dist, who):
        """Warp closest-point query: (the points checked, closest world (..., 3), face (...)); NaN, -1 a miss."""
        p = checked_points(points, who)
        max_dist = self.diagonal if max_dist is None else positive(max_dist, "max_dist", who, allow_inf=True)
        flat = self.to_local(p.reshape(-1, 3))
        face, closest = np.full(len(flat), -1, dtype=np.int64), np.full((len(flat), 3), np.nan)
        if len(flat):
            out_p, face[:] = self._query(flat, max_dist)
            hit = face >= 0
            closest[hit] = out_p.numpy()[hit].astype(np.float64) + self.origin
        return p, closest.reshape(*p.shape[:-1], 3), face.reshape(p.shape[:-1])

    def _project(self, points, max_dist, who):
        """:meth:`_closest` and the barycentric coordinates (..., 3) of the closest points (NaN for a miss)."""
        _, closest, face = self._closest(points, max_dist, who)
        hit, bary = face >= 0, np.full(closest.shape, np.nan)
        bary[hit] = barycentric(closest[hit], self.vertices[self.faces[face[hit]]])
        return closest, face, bary
