"""Rhino ``.3dm`` of a grid through rhino3dm (an optional extra: ``pip install warpgrid[rhino]``):
the nodes as points on layer ``nodes``, the rods as lines with one sub-layer of ``rods`` per rod
type, the faces and boundary faces as one mesh on layer ``faces`` (a Rhino mesh face has 3 or 4
corners: a boundary panel of more is split into triangles there). Model units metres."""

from __future__ import annotations

from pathlib import Path

from ..geometry.polygons import triangulate_polygons

__all__ = ["RHINO_EXTRA", "write_3dm"]

RHINO_EXTRA = "pip install warpgrid[rhino]"
_FILE_VERSION = 7  # opens in Rhino 7 and 8


def _rhino3dm():
    try:
        import rhino3dm
    except ImportError as err:
        raise ImportError(f"writing .3dm needs rhino3dm: {RHINO_EXTRA}") from err
    return rhino3dm


def _layer(model, rhino3dm, name: str, parent=None) -> int:
    layer = rhino3dm.Layer()
    layer.Name = name
    if parent is not None:
        layer.ParentLayerId = model.Layers[parent].Id
    return model.Layers.Add(layer)


def _on_layer(rhino3dm, index: int, name: str):
    attributes = rhino3dm.ObjectAttributes()
    attributes.LayerIndex = index
    attributes.Name = name
    return attributes


def _type_name(schedule, t: int) -> str:
    """``type 3 (2.004 m)``, or ``type 9 boundary (1.210 m)``."""
    kind = " boundary" if schedule.boundary[t] else ""
    return f"type {t}{kind} ({schedule.nominal[t]:.3f} m)"


def _mesh_faces(grid) -> list[list[int]]:
    """The faces, the boundary panels and the seam triangles, of at most 4 corners each (larger
    panels triangulated)."""
    panels = [face.tolist() for face in grid.boundary_faces if len(face) <= 4]
    large = [face for face in grid.boundary_faces if len(face) > 4]
    return [*grid.faces.tolist(), *panels, *triangulate_polygons(grid.nodes, large).tolist(),
            *grid.seam_faces.tolist()]


def write_3dm(grid, path, *, schedule=None) -> Path:
    """Write ``grid`` as a Rhino file.

    Parameters
    ----------
    grid : Grid
        The grid.
    path : str or Path
        The ``.3dm`` to write (folders are made).
    schedule : RodSchedule, keyword-only, optional
        The rod types, one layer each (``rods::type 0 (2.004 m)``, boundary types
        ``rods::type 9 boundary (1.210 m)``); default ``warpgrid.rod_schedule(grid)`` (mu = 0.01 m).

    Returns
    -------
    Path
        ``path``. Points and lines carry the node or rod id as their name; the mesh keeps double
        precision vertices.

    Raises
    ------
    ImportError
        Without rhino3dm.
    OSError
        When rhino3dm cannot write the file.
    """
    from ..quality.schedule import rod_schedule

    rhino3dm = _rhino3dm()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    schedule = rod_schedule(grid) if schedule is None else schedule
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Meters
    nodes_layer, rods_layer, faces_layer = (_layer(model, rhino3dm, name) for name in ("nodes", "rods", "faces"))
    points = [rhino3dm.Point3d(*p) for p in grid.nodes.tolist()]
    for i, point in enumerate(points):
        model.Objects.AddPoint(point, _on_layer(rhino3dm, nodes_layer, str(i)))
    type_layers = [_layer(model, rhino3dm, _type_name(schedule, t), rods_layer) for t in range(schedule.types)]
    for e, ((i, j), t) in enumerate(zip(grid.rods.tolist(), schedule.rod_type.tolist())):
        model.Objects.AddLine(points[i], points[j], _on_layer(rhino3dm, type_layers[t], str(e)))
    mesh = rhino3dm.Mesh()
    mesh.Vertices.UseDoublePrecisionVertices = True
    for x, y, z in grid.nodes.tolist():
        mesh.Vertices.Add(x, y, z)
    for face in _mesh_faces(grid):
        mesh.Faces.AddFace(*face)
    if mesh.Faces.Count:
        model.Objects.AddMesh(mesh, _on_layer(rhino3dm, faces_layer, "faces"))
    if not model.Write(str(path), _FILE_VERSION):
        raise OSError(f"write_3dm: rhino3dm could not write {path}")
    return path
