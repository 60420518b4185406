"""Surface.load: mesh files through trimesh and USD (warpgrid.surface.read)."""


import numpy as np
import pytest
import trimesh
from meshes import euler

from warpgrid.surface import Surface


@pytest.mark.parametrize("suffix", [".obj", ".stl"])
def test_load_trimesh_formats(tmp_path, suffix):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=3.0)
    sphere.apply_translation([10.0, -4.0, 2.0])
    path = tmp_path / f"ball{suffix}"
    sphere.export(path)
    s = Surface.load(path)
    assert s.name == "ball"
    assert len(s.vertices) == len(sphere.vertices) and len(s.faces) == len(sphere.faces)
    assert s.area == pytest.approx(sphere.area, rel=1e-5)
    assert s.boundary_loops == [] and euler(s) == 2
    assert np.all(np.sum(s.vertex_normals * (s.vertices - [10, -4, 2]), axis=1) > 0)


def test_load_usd_units_up_axis_transform(tmp_path):
    from pxr import Gf, Usd, UsdGeom

    path = tmp_path / "patch.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    world = UsdGeom.Xform.Define(stage, "/World")
    world.AddTranslateOp().Set(Gf.Vec3d(100.0, 50.0, 0.0))
    world.AddScaleOp().Set(Gf.Vec3f(2.0, 2.0, 2.0))
    pts = np.array([[0, 0, 0], [100, 0, 0], [100, 0, 100], [0, 0, 100], [200, 0, 0]], float)  # cm, y up
    mesh = UsdGeom.Mesh.Define(stage, "/World/Patch")
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in pts])
    mesh.CreateFaceVertexCountsAttr([4, 3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 1, 4, 2])
    other = UsdGeom.Mesh.Define(stage, "/World/Other")
    other.CreatePointsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(0, 1, 0)])
    other.CreateFaceVertexCountsAttr([3])
    other.CreateFaceVertexIndicesAttr([0, 1, 2])
    UsdGeom.Xform.Define(stage, "/Empty")
    stage.GetRootLayer().Save()

    s = Surface.load(path)
    cm = pts * 2.0 + [100.0, 50.0, 0.0]
    expected = np.c_[cm[:, 0], -cm[:, 2], cm[:, 1]] * 0.01  # Z-up metres
    got = s.vertices[np.lexsort(s.vertices.T[::-1])]
    assert np.allclose(got, expected[np.lexsort(expected.T[::-1])], atol=1e-9)
    assert len(s.faces) == 3 and s.area == pytest.approx(6.0)
    assert np.allclose(s.vertex_normals, [0, 0, 1])

    assert len(Surface.load(path, prim="/World/Other").faces) == 1
    with pytest.raises(ValueError, match="/Empty"):
        Surface.load(path, prim="/Empty")


def test_load_errors(tmp_path):
    from pxr import Usd, UsdGeom

    missing = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        Surface.load(missing)
    path = tmp_path / "empty.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Xform.Define(stage, "/World")
    stage.GetRootLayer().Save()
    with pytest.raises(ValueError, match="no UsdGeom.Mesh"):
        Surface.load(path)
    broken = tmp_path / "broken.usda"
    broken.write_text("#usda 1.0\ndef Mesh {{{\n")
    with pytest.raises(ValueError, match="cannot open"):
        Surface.load(broken)


def test_load_scene_concatenates(tmp_path):
    scene = trimesh.Scene(
        [trimesh.creation.box(), trimesh.creation.icosphere(1).apply_translation([3, 0, 0])]
    )
    scene.export(tmp_path / "two.glb")
    s = Surface.load(tmp_path / "two.glb")
    assert len(s.faces) == 12 + 80 and s.boundary_loops == []
