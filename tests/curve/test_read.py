"""Curve.from_usd: NurbsCurves and BasisCurves prims (warpgrid.curve.read)."""

import math

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from warpgrid.curve import Curve


def _stage(path, meters_per_unit=0.01):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    xform = UsdGeom.Xform.Define(stage, "/World")
    xform.AddTranslateOp().Set(Gf.Vec3d(100.0, 200.0, 0.0))
    xform.AddRotateZOp().Set(90.0)
    return stage


def _to_world(local):
    """The transform of _stage: rotate 90 deg about z, translate, centimetres to metres."""
    local = np.asarray(local, dtype=float)
    return 0.01 * (np.c_[-local[:, 1], local[:, 0], local[:, 2]] + [100.0, 200.0, 0.0])


def test_from_usd_nurbs_quarter_circle(tmp_path):
    path = tmp_path / "nurbs.usda"
    stage = _stage(path)
    UsdGeom.Mesh.Define(stage, "/World/Other")
    curves = UsdGeom.NurbsCurves.Define(stage, "/World/Arc")
    ctrl = [(100, 0, 0), (100, 100, 0), (0, 100, 0)]
    curves.CreatePointsAttr([Gf.Vec3f(*p) for p in ctrl])
    curves.CreateCurveVertexCountsAttr([3])
    curves.CreateOrderAttr([3])
    curves.CreateKnotsAttr([0, 0, 0, 1, 1, 1])
    curves.CreatePointWeightsAttr([1.0, math.sqrt(2) / 2, 1.0])
    stage.Save()
    c = Curve.from_usd(path)
    centre = _to_world([(0, 0, 0)])[0]
    assert np.abs(np.linalg.norm(c.points - centre, axis=1) - 1.0).max() < 1e-6  # float32 points
    np.testing.assert_allclose(c.points[[0, -1]], _to_world([ctrl[0], ctrl[-1]]), atol=1e-9)


def test_from_usd_basis_curves(tmp_path):
    path = tmp_path / "basis.usda"
    stage = _stage(path)
    linear = UsdGeom.BasisCurves.Define(stage, "/World/Linear")
    pts = [(0, 0, 0), (100, 0, 0), (100, 50, 20)]
    linear.CreatePointsAttr(pts)
    linear.CreateCurveVertexCountsAttr([3])
    linear.CreateTypeAttr(UsdGeom.Tokens.linear)
    bezier = UsdGeom.BasisCurves.Define(stage, "/World/Bezier")
    bez = np.array(
        [(0, 0, 0), (0, 100, 0), (100, 100, 0), (100, 0, 0), (100, -100, 0), (200, -100, 0), (200, 0, 0)]
    )
    bezier.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in bez])
    bezier.CreateCurveVertexCountsAttr([7])
    bezier.CreateTypeAttr(UsdGeom.Tokens.cubic)
    bezier.CreateBasisAttr(UsdGeom.Tokens.bezier)
    pinned = UsdGeom.BasisCurves.Define(stage, "/World/Pinned")
    pinned.CreatePointsAttr([Gf.Vec3f(*map(float, p)) for p in bez[:5]])
    pinned.CreateCurveVertexCountsAttr([5])
    pinned.CreateTypeAttr(UsdGeom.Tokens.cubic)
    pinned.CreateBasisAttr(UsdGeom.Tokens.bspline)
    pinned.CreateWrapAttr(UsdGeom.Tokens.pinned)
    stage.Save()

    c = Curve.from_usd(path)  # the first curve prim: /World/Linear
    np.testing.assert_allclose(c.points, _to_world(pts), atol=1e-12)
    c = Curve.from_usd(path, prim="/World/Bezier")
    np.testing.assert_allclose(c.points[[0, -1]], _to_world(bez[[0, -1]]), atol=1e-12)
    mids = _to_world(
        [(bez[0] + 3 * bez[1] + 3 * bez[2] + bez[3]) / 8, (bez[3] + 3 * bez[4] + 3 * bez[5] + bez[6]) / 8]
    )
    assert np.abs(np.linalg.norm(c.points[:, None] - mids[None], axis=2).min(axis=0)).max() < 1e-12
    c = Curve.from_usd(path, prim="/World/Pinned")
    np.testing.assert_allclose(c.points[[0, -1]], _to_world(bez[[0, 4]]), atol=1e-12)


def test_from_usd_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        Curve.from_usd(tmp_path / "missing.usda")
    path = tmp_path / "empty.usda"
    stage = _stage(path)
    UsdGeom.Mesh.Define(stage, "/World/Mesh")
    stage.Save()
    with pytest.raises(ValueError, match="holds no UsdGeom.NurbsCurves or BasisCurves prim"):
        Curve.from_usd(path)
    with pytest.raises(ValueError, match="no UsdGeom.NurbsCurves or BasisCurves prim at /World/Mesh"):
        Curve.from_usd(path, prim="/World/Mesh")
