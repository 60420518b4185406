"""Mesh files: USD through ``pxr``, everything else through trimesh; units and up axis; truncated
and unreadable files told apart from meshes that are merely odd."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import trimesh

from ..errors import GridError, GrowthWarning

__all__ = ["MESH_SUFFIXES", "UNITS", "UP_AXES", "USD_SUFFIXES", "read_mesh"]

USD_SUFFIXES = {".usd", ".usda", ".usdc", ".usdz"}
MESH_SUFFIXES = {".obj", ".stl", ".ply", ".off", ".glb", ".gltf", *USD_SUFFIXES}
"""The mesh formats a surface is read from (trimesh reads a few more by their suffix)."""

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "in": 0.0254, "ft": 0.3048}
"""Metres per unit of the length units a mesh file may be in."""

UP_AXES = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # Y-up (glTF, Blender OBJ) to Z-up
}
"""Rotations taking a mesh with the named up axis to warpgrid's Z up (applied as points @ R.T)."""


def read_mesh(path: Path, prim: str | None, *, units="m", up: str = "z") -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and triangles (F, 3) of a mesh file (see :meth:`Surface.load`).

    ``units`` (a name of :data:`UNITS` or metres per unit) and ``up`` (``"z"`` or ``"y"``) say
    how to read a non-USD file; USD files carry both (``metersPerUnit``, ``upAxis``).

    Raises FileNotFoundError for a missing file and GridError for one that cannot be read as a mesh
    (unknown format, random bytes, a file cut short), holds no triangle mesh, or a ``prim`` given
    for a non-USD file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Surface.load: no such file: {path}" + (" (it is a folder)" if path.is_dir() else ""))
    scale, rotation = _units(units), _up(up)
    if path.suffix.lower() in USD_SUFFIXES:
        if (units, up) != ("m", "z"):
            raise GridError(f"Surface.load: {path.name} is USD, which carries its units and up axis "
                            "(metersPerUnit, upAxis); units and up apply to other formats")
        return _read_usd(path, prim)
    if prim is not None:
        raise GridError(f"Surface.load: prim applies to USD files only, not {path.name}")
    _check_complete(path)
    loaded = _trimesh_load(path)
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.to_geometry() if loaded.geometry else None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise GridError(f"Surface.load: {path} holds no triangle mesh")
    return (np.asarray(loaded.vertices, dtype=np.float64) @ rotation.T) * scale, np.asarray(loaded.faces)


def _units(units) -> float:
    if isinstance(units, str) and units.lower() in UNITS:
        return UNITS[units.lower()]
    if isinstance(units, (int, float)) and not isinstance(units, bool) and 0 < units < float("inf"):
        return float(units)
    raise GridError(f"Surface.load: units must be one of {', '.join(UNITS)} or metres per unit (> 0), got {units!r}")


def _up(up) -> np.ndarray:
    if isinstance(up, str) and up.lower() in UP_AXES:
        return UP_AXES[up.lower()]
    raise GridError(f"Surface.load: up must be 'z' or 'y' (the file's up axis), got {up!r}")


def _trimesh_load(path: Path):
    """trimesh's reading of ``path``; any failure (an unknown format, bytes that are no mesh, a
    missing optional package of trimesh) is a GridError naming the file."""
    if path.suffix.lower() not in MESH_SUFFIXES and path.suffix.lower() not in trimesh.available_formats():
        raise GridError(f"Surface.load: cannot tell the mesh format of {path.name!r} from its suffix; "
                        f"use one of {', '.join(sorted(MESH_SUFFIXES))}")
    try:
        return trimesh.load(str(path))
    except Exception as err:  # trimesh raises anything from a parser, the user needs one message
        kind = path.suffix.lstrip(".").upper()
        raise GridError(f"Surface.load: cannot read {path} as a mesh ({kind}: {type(err).__name__}: {err}); "
                        "is it a mesh file, complete and not corrupt?") from None


def _check_complete(path: Path):
    """GridError for a mesh file cut short (an interrupted copy or download): a binary STL shorter
    than its triangle count says, an ASCII STL without ``endsolid``, a text file (OBJ, OFF, ASCII
    PLY) that stops mid-line. Trimesh would read what is there, and the grid would cover part of
    the surface without a word."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(84)
        f.seek(max(0, size - 256))
        tail = f.read()
    suffix = path.suffix.lower()
    ascii_stl = head[:5].lower() == b"solid"  # some binary STLs start so too: their size tells
    if suffix == ".stl" and size >= 84 and (not ascii_stl or size == 84 + 50 * int.from_bytes(head[80:84], "little")):
        count = int.from_bytes(head[80:84], "little")
        if size < 84 + 50 * count:
            raise GridError(f"Surface.load: {path} is cut short: its header promises {count} triangles "
                            f"({84 + 50 * count} bytes), the file has {size} bytes; copy or export it again")
        return
    text = suffix in {".obj", ".off", ".stl"} or (suffix == ".ply" and b"format ascii" in head)
    if text and tail.isascii() and tail and not tail.rstrip(b" \t").endswith((b"\n", b"\r")):
        last = tail.splitlines()[-1].decode("utf-8", "replace").strip()
        said = f"{path} ends mid-line ({last[-40:]!r}): the file looks cut short"
        if _malformed(last):
            raise GridError(f"Surface.load: {said}; copy or export it again")
        # a last line without its newline may be an exporter's habit: say it, do not refuse
        warnings.warn(f"Surface.load: {said}, or its exporter left out the last newline; if it was cut, the grid "
                      "covers only part of the surface", GrowthWarning, stacklevel=4)
    if suffix == ".stl" and ascii_stl and b"endsolid" not in tail:
        raise GridError(f"Surface.load: {path} has no 'endsolid': the ASCII STL looks cut short; copy or export "
                        "it again")


def _malformed(line: str) -> bool:
    """Whether the last line of an OBJ/OFF/PLY file is visibly cut: a vertex with fewer than three
    coordinates, a face with fewer than three corners, a number or index cut after its sign, point,
    exponent or slash."""
    words = line.split()
    if not words or line.endswith(("/", "-", "+", ".", "e", "E")):
        return True
    if words[0] in ("v", "vn", "f"):
        return len(words) < 4
    return False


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
