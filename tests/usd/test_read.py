"""warpgrid.usd.read: opening stages and placing prim points in world metres, Z up."""

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from warpgrid.errors import GridError
from warpgrid.usd import open_stage, to_world_metres


def stage_with_points(path, *, up=None, metres_per_unit=None, translate=None):
    stage = Usd.Stage.CreateNew(str(path))
    if up is not None:
        UsdGeom.SetStageUpAxis(stage, up)
    if metres_per_unit is not None:
        UsdGeom.SetStageMetersPerUnit(stage, metres_per_unit)
    points = UsdGeom.Points.Define(stage, "/P")
    if translate is not None:
        points.AddTranslateOp().Set(Gf.Vec3d(*translate))
    stage.Save()
    return stage, points.GetPrim()


LOCAL = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])


def test_unauthored_metadata_reads_as_metres_z_up(tmp_path):
    stage, prim = stage_with_points(tmp_path / "plain.usda")
    np.testing.assert_array_equal(to_world_metres(stage, prim, LOCAL, Usd.TimeCode.Default()), LOCAL)


def test_transform_and_centimetres(tmp_path):
    stage, prim = stage_with_points(tmp_path / "cm.usda", metres_per_unit=0.01, translate=(100.0, 0.0, 0.0))
    world = to_world_metres(stage, prim, LOCAL, Usd.TimeCode.Default())
    np.testing.assert_allclose(world, [[1.01, 0.02, 0.03], [1.0, 0.0, 0.0]], rtol=1e-12)


def test_y_up_turns_to_z_up(tmp_path):
    stage, prim = stage_with_points(tmp_path / "y.usda", up=UsdGeom.Tokens.y)
    world = to_world_metres(stage, prim, LOCAL, Usd.TimeCode.Default())
    # Y up -> Z up: (x, y, z) -> (x, -z, y), so the old up axis (y) becomes the new one (z)
    np.testing.assert_array_equal(world, [[1.0, -3.0, 2.0], [0.0, 0.0, 0.0]])


def test_open_stage_names_the_caller(tmp_path):
    stage_with_points(tmp_path / "ok.usda")
    assert open_stage(tmp_path / "ok.usda").GetPrimAtPath("/P").IsValid()
    with pytest.raises(GridError, match="Surface.load: cannot open USD stage"):
        open_stage(tmp_path / "missing.usda", "Surface.load")
    (tmp_path / "junk.usda").write_text("not usd at all")
    with pytest.raises(ValueError, match="cannot open USD stage"):
        open_stage(tmp_path / "junk.usda")
