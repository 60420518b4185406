"""Static USD: the final grid as default values, read back with pxr."""

import numpy as np
from pxr import Usd, UsdGeom

import warpgrid
from warpgrid.usd import read_frame


def test_static_stage_reads_back(tmp_path, grid, cap):
    path = warpgrid.export(grid, tmp_path / "grid.usdc", surface=cap)
    stage = Usd.Stage.Open(str(path))
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            assert attr.GetNumTimeSamples() == 0, attr.GetPath()
    points = np.asarray(UsdGeom.Points.Get(stage, "/World/Grid/Nodes").GetPointsAttr().Get())
    np.testing.assert_array_equal(points, grid.nodes.astype(np.float32))
    rods = np.asarray(stage.GetPrimAtPath("/World/Grid/Rods").GetAttribute("warpgrid:rodIndices").Get())
    np.testing.assert_array_equal(rods.reshape(-1, 2), grid.rods)
    mesh = UsdGeom.Mesh.Get(stage, "/World/Grid/Faces")
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
    assert counts.tolist() == [4] * len(grid.faces) + [len(face) for face in grid.boundary_faces]
    surface = UsdGeom.Mesh.Get(stage, "/World/Surface")
    assert len(surface.GetPointsAttr().Get()) == len(cap.vertices)
    _, _, faces = read_frame(path)
    assert len(faces) == len(grid.faces) + len(grid.boundary_faces)
