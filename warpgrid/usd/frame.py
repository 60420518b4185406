"""One frame of a grid for a USD stage: :class:`Frame` (the checked arrays and per-node / per-rod
values), built from arrays (:func:`frame`) or from a :class:`~warpgrid.grid.Grid`
(:func:`grid_frame`); and the authoring of surfaces and of the parts of a frame that
:class:`~warpgrid.usd.record.FrameWriter` writes at one time code."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pxr import Gf, Sdf, Vt

from .. import checks
from ..errors import GridError
from ..surface.mesh import vertex_normals
from .layout import DISPLAY_OFFSET_ATTR
from .style import STATE_BOUNDARY, STATE_FIXED, STATE_NAMES

__all__ = ["Frame", "author_surface", "extent", "frame", "grid_frame"]


@dataclass(frozen=True)
class Frame:
    """A grid as written at one time code (all arrays contiguous, in USD's types).

    Attributes
    ----------
    nodes : (N, 3) float32
        Node positions [m].
    rods : (E, 2) int32
        Node indices of each rod.
    face_counts : (F,) int32
        Corners of each face (whole faces, then boundary panels).
    face_indices : (sum of face_counts,) int32
        Node indices of the faces' corners, face after face.
    ids : (N,) int64
        Stable node ids.
    state : (N,) int32
        ``STATE_FIXED``, ``STATE_MOVING`` or ``STATE_BOUNDARY`` (:mod:`~warpgrid.usd.style`).
    rounds : (N,) int32
        Round (ring or front) each node was born in; -1 for nodes added by trimming.
    rest : (E,) float32
        Rest length of each rod [m].
    """

    nodes: np.ndarray
    rods: np.ndarray
    face_counts: np.ndarray
    face_indices: np.ndarray
    ids: np.ndarray
    state: np.ndarray
    rounds: np.ndarray
    rest: np.ndarray

    def same_topology(self, other: Frame | None) -> bool:
        """Whether ``other`` has the same nodes (ids, state, rounds), rods and faces: everything
        but the positions, which a new time code may keep."""
        if other is None:
            return False
        names = ("rods", "face_counts", "face_indices", "ids", "state", "rounds", "rest")
        return all(getattr(self, n) is getattr(other, n) or np.array_equal(getattr(self, n), getattr(other, n))
                   for n in names)


def _faces(faces, where: str, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(counts, indices) of faces given as an (F, k) int array, or a tuple or list of such arrays
    and of single polygons ((k,) int sequences, k >= 3)."""
    if faces is None or isinstance(faces, np.ndarray) or not isinstance(faces, tuple | list):
        blocks = [checks.index_array(faces, "faces", where, count=count, min_width=3)]
    else:
        blocks = []
        for item in faces:
            item = np.asarray(item)
            if item.ndim == 1 and item.size:
                blocks += checks.polygons([item], "faces", where, count=count)
            else:
                blocks.append(checks.index_array(item, "faces", where, count=count, min_width=3))
    blocks = [b.reshape(1, -1) if b.ndim == 1 else b for b in blocks]
    counts = np.concatenate([np.full(len(b), b.shape[1], np.int32) for b in blocks] + [np.zeros(0, np.int32)])
    indices = np.concatenate([b.reshape(-1) for b in blocks] + [np.zeros(0, np.int32)]).astype(np.int32)
    return counts, indices


def _per(value, name: str, where: str, count: int, dtype, fill) -> np.ndarray:
    return np.ascontiguousarray(checks.shaped(value, name, where, shape=(count,), dtype=dtype, fill=fill))


def frame(nodes, rods, faces, *, ids=None, state=None, rounds=None, rest=None, where: str) -> Frame:
    """A checked :class:`Frame` from arrays (numpy, lists or ``wp.array``).

    ``ids`` default to 0..N-1, ``state`` to fixed, ``rounds`` to 0, ``rest`` to 1 m; GridError (a
    ValueError) naming ``where`` for a wrong shape, a bad index, a non-finite node or a state
    outside ``STATE_*``.
    """
    n = checks.point_array(nodes, where, name="nodes", dtype=np.float32)
    r = checks.index_array(rods, "rods", where, count=len(n), widths=(2,))
    counts, indices = _faces(faces, where, len(n))
    ids = np.arange(len(n), dtype=np.int64) if ids is None else _per(ids, "ids", where, len(n), np.int64, 0)
    state = _per(state, "state", where, len(n), np.int32, STATE_FIXED)
    if state.size and (state.min() < 0 or state.max() >= len(STATE_NAMES)):
        raise GridError(f"{where}: state must be 0 ({'), 1 ('.join(STATE_NAMES)}) per node, "
                               f"got values {state.min()}..{state.max()}")
    return Frame(nodes=n, rods=r, face_counts=counts, face_indices=indices, ids=ids, state=state,
                 rounds=_per(rounds, "rounds", where, len(n), np.int32, 0),
                 rest=_per(rest, "rest", where, len(r), np.float32, 1.0))


def grid_frame(grid) -> Frame:
    """The :class:`Frame` of a finished :class:`~warpgrid.grid.Grid`: its faces, boundary panels and
    seam triangles, its node ids and rounds, its rods' rest lengths; nodes on a boundary rod (or
    added by trimming) in state boundary, the others fixed."""
    boundary = np.zeros(len(grid.nodes), dtype=bool)
    boundary[grid.rods[grid.boundary_rods].ravel()] = True
    boundary |= grid.rounds < 0
    state = np.where(boundary, STATE_BOUNDARY, STATE_FIXED)
    return frame(grid.nodes, grid.rods, (grid.faces, *grid.boundary_faces, *grid.seam_faces), ids=grid.node_ids,
                 state=state,
                 rounds=grid.rounds, rest=grid.rod_rest, where="Grid")


def extent(points: np.ndarray, pad: float = 0.0) -> Vt.Vec3fArray:
    """Axis-aligned bounds of (N, 3) points, grown by ``pad`` metres; zeros when empty."""
    if len(points) == 0:
        lo = hi = np.zeros(3, np.float32)
    else:
        lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
    return Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))])


def author_surface(mesh, vertices, faces, *, offset: float, where: str, normals=None):
    """Author a static surface mesh drawn ``offset`` metres behind its true place.

    Parameters
    ----------
    mesh : UsdGeom.Mesh
    vertices : (V, 3) float
        True vertex positions [m].
    faces : (F, k) int
        Faces (triangles), counter-clockwise about the surface normal.
    offset : float, keyword-only
        [m]: the points are ``vertices - offset * normals``; stored as ``warpgrid:displayOffset``
        with the normals, so a reader gets the true vertices back (``Surface.load`` does).
    where : str, keyword-only
        The caller, for error messages.
    normals : (V, 3) float, keyword-only, optional
        Unit vertex normals; default the angle-weighted normals of the first three corners of each
        face (:func:`warpgrid.surface.mesh.vertex_normals`).
    """
    v = checks.point_array(vertices, where, name="vertices", dtype=np.float64)
    f = checks.index_array(faces, "faces", where, count=len(v), min_width=3)
    n = vertex_normals(v, f[:, :3].astype(np.int64)) if normals is None else np.asarray(normals, np.float64)
    n = n.astype(np.float32)
    shown = (v - offset * n).astype(np.float32)
    mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(shown))
    mesh.GetNormalsAttr().Set(Vt.Vec3fArray.FromNumpy(n))
    mesh.SetNormalsInterpolation("vertex")
    mesh.GetFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(np.full(len(f), f.shape[1], np.int32)))
    mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(f.reshape(-1)))
    mesh.GetExtentAttr().Set(extent(shown))
    attr = mesh.GetPrim().CreateAttribute(DISPLAY_OFFSET_ATTR, Sdf.ValueTypeNames.Float, custom=True)
    attr.Set(float(offset))
