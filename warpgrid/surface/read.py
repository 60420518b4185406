"""Mesh files: USD through ``pxr``, everything else through trimesh."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ..errors import GridError

__all__ = ["USD_SUFFIXES", "read_mesh"]

USD_SUFFIXES = {".usd", ".usda", ".usdc", ".usdz"}


def read_mesh(path: Path, prim: str | None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and triangles (F, 3) of a mesh file (see :meth:`Surface.load`).

    Raises FileNotFoundError for a missing file and GridError for one without a triangle mesh
    (or a ``prim`` given for a non-USD file).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Surface.load: no such file: {path}")
    if path.suffix.lower() in USD_SUFFIXES:
        return _read_usd(path, prim)
    if prim is not None:
        raise GridError(f"Surface.load: prim applies to USD files only, not {path.name}")
    loaded = trimesh.load(str(path))
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.to_geometry() if loaded.geometry else None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise GridError(f"Surface.load: {path} holds no triangle mesh")
    return np.asarray(loaded.vertices), np.asarray(loaded.faces)


def _true_points(mesh, time) -> np.ndarray:
    """(V, 3) the mesh's points; a surface warpgrid drew behind its true place (a recording's, with
    ``warpgrid:displayOffset`` [m] along its vertex normals) is moved back."""
    from ..usd.layout import DISPLAY_OFFSET_ATTR

    points = np.asarray(mesh.GetPointsAttr().Get(time) or [], dtype=np.float64).reshape(-1, 3)
    offset = mesh.GetPrim().GetAttribute(DISPLAY_OFFSET_ATTR)
    normals = mesh.GetNormalsAttr().Get(time)
    if offset and offset.Get(time) and normals is not None and len(normals) == len(points):
        points = points + float(offset.Get(time)) * np.asarray(normals, dtype=np.float64)
    return points


def _read_usd(path: Path, prim_path: str | None) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a UsdGeom.Mesh in world metres, Z-up."""
    from pxr import Usd, UsdGeom

    from ..usd import open_stage, to_world_metres

    stage = open_stage(path, "Surface.load")
    if prim_path is not None:
        prim = stage.GetPrimAtPath(prim_path)
        if not prim.IsValid() or not prim.IsA(UsdGeom.Mesh):
            raise GridError(f"Surface.load: {path} has no UsdGeom.Mesh at {prim_path}")
    else:
        prim = next((p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)), None)
        if prim is None:
            raise GridError(f"Surface.load: {path} holds no UsdGeom.Mesh prim")
    mesh = UsdGeom.Mesh(prim)
    time = Usd.TimeCode.Default()
    points = _true_points(mesh, time)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(time) or [], dtype=np.int64)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(time) or [], dtype=np.int64)
    if counts.sum() != len(indices):
        raise GridError(f"Surface.load: {prim.GetPath()} in {path} has inconsistent face vertex counts")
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
        raise GridError(f"Surface.load: {prim.GetPath()} in {path} has no faces")
    return points, faces
