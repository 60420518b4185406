"""Rhino .3dm (rhino3dm, the optional extra): read back with rhino3dm."""

import sys

import numpy as np
import pytest

import warpgrid

rhino3dm = pytest.importorskip("rhino3dm", reason="the .3dm export needs rhino3dm: pip install warpgrid[rhino]")


def objects_by_layer(model):
    layers = {model.Layers[i].Index: model.Layers[i] for i in range(len(model.Layers))}
    found = {}
    for obj in model.Objects:
        found.setdefault(layers[obj.Attributes.LayerIndex].FullPath, []).append(obj)
    return found


def test_points_layers_per_type_and_mesh(tmp_path, grid):
    schedule = warpgrid.rod_schedule(grid, 0.01)
    path = warpgrid.export(grid, tmp_path / "grid.3dm", schedule=schedule)
    model = rhino3dm.File3dm.Read(str(path))
    assert model.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Meters
    found = objects_by_layer(model)

    points = sorted(found["nodes"], key=lambda o: int(o.Attributes.Name))
    assert len(points) == len(grid.nodes)
    np.testing.assert_array_equal([[p.Geometry.Location.X, p.Geometry.Location.Y, p.Geometry.Location.Z]
                                   for p in points], grid.nodes)

    type_layers = [name for name in found if name.startswith("rods::")]
    assert len(type_layers) == schedule.types
    for t in range(schedule.types):
        name = next(n for n in type_layers if n.startswith(f"rods::type {t} "))
        assert ("boundary" in name) == bool(schedule.boundary[t])
        ids = sorted(int(o.Attributes.Name) for o in found[name])
        assert ids == np.flatnonzero(schedule.rod_type == t).tolist()
        for line in found[name]:
            i, j = grid.rods[int(line.Attributes.Name)]
            start, end = line.Geometry.PointAtStart, line.Geometry.PointAtEnd
            np.testing.assert_array_equal([[start.X, start.Y, start.Z], [end.X, end.Y, end.Z]], grid.nodes[[i, j]])

    (mesh,) = found["faces"]
    mesh = mesh.Geometry
    assert len(mesh.Vertices) == len(grid.nodes)
    # quads and boundary panels of 3 or 4 nodes as they are, larger panels as k - 2 triangles
    sizes = np.array([len(face) for face in grid.boundary_faces])
    quads, triangles = len(grid.faces) + np.sum(sizes == 4), np.sum(sizes == 3) + np.sum(sizes[sizes > 4] - 2)
    assert np.any(sizes > 4)
    assert (mesh.Faces.QuadCount, mesh.Faces.TriangleCount) == (quads, triangles)
    assert mesh.Faces.Count == quads + triangles


def test_without_rhino3dm_the_error_names_the_extra(tmp_path, grid, monkeypatch):
    monkeypatch.setitem(sys.modules, "rhino3dm", None)
    with pytest.raises(ImportError, match=r"pip install warpgrid\[rhino\]"):
        warpgrid.export(grid, tmp_path / "grid.3dm")
