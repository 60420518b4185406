"""The warpgrid USD stage layout: where each part of a grid lives on the stage, and how a new
stage is set up. :mod:`~warpgrid.usd.record` writes this layout, :mod:`~warpgrid.usd.read` reads it.

Prim layout (identical for :class:`~warpgrid.usd.UsdRecorder` and :func:`~warpgrid.usd.write_grid`)::

    /World                 Xform, the stage's defaultPrim
    /World/Surface         Mesh, static (the free-form surface)
    /World/Grid            Xform
    /World/Grid/Nodes      Points        (nodes, constant width)
    /World/Grid/Rods       BasisCurves   (linear, one 2-point curve per rod,
                                          plus int[] ``warpgrid:rodIndices``)
    /World/Grid/Faces      Mesh          (points = nodes)

The stage is Z-up with ``metersPerUnit = 1``: all coordinates are metres. Round metadata lives in
the root layer's ``customLayerData["warpgrid"]``.
"""

from __future__ import annotations

import os

from pxr import Gf, Sdf, Usd, UsdGeom, Vt

__all__ = [
    "EXTENSIONS",
    "FACES_PATH",
    "GRID_PATH",
    "ITERATION_ATTR",
    "METADATA_KEY",
    "NODES_PATH",
    "RODS_PATH",
    "ROD_INDICES_ATTR",
    "SURFACE_PATH",
    "TIME_CODES_PER_SECOND",
    "WORLD_PATH",
    "new_stage",
]

EXTENSIONS = (".usdc", ".usda", ".usd")

WORLD_PATH = "/World"
SURFACE_PATH = "/World/Surface"
GRID_PATH = "/World/Grid"
NODES_PATH = "/World/Grid/Nodes"
RODS_PATH = "/World/Grid/Rods"
FACES_PATH = "/World/Grid/Faces"

ROD_INDICES_ATTR = "warpgrid:rodIndices"
ITERATION_ATTR = "warpgrid:iteration"
METADATA_KEY = "warpgrid"

TIME_CODES_PER_SECOND = 24.0

_SURFACE_COLOR = (0.8, 0.8, 0.8)  # light grey
_NODES_COLOR = (0.9, 0.35, 0.1)
_RODS_COLOR = (0.15, 0.2, 0.3)
_FACES_COLOR = (0.3, 0.6, 0.9)
_FACES_OPACITY = 0.6  # see-through, so the surface under the grid stays visible


def _color(rgb):
    return Vt.Vec3fArray([Gf.Vec3f(*rgb)])


def new_stage(path):
    """Create (overwriting) a stage at ``path`` with the warpgrid prim layout.

    Returns
    -------
    stage : Usd.Stage
    prims : dict
        Schema objects keyed ``"surface" | "grid" | "nodes" | "rods" | "faces"``.
    """
    layer = Sdf.Layer.Find(path)
    if os.path.exists(path):
        os.remove(path)
    if layer is not None:
        # A layer with this identifier is still alive in this process (e.g. a previous
        # recorder or a stage opened for reading); CreateNew would refuse, so reuse it.
        layer.Clear()
        stage = Usd.Stage.Open(layer)
    else:
        stage = Usd.Stage.CreateNew(path)

    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, WORLD_PATH)
    stage.SetDefaultPrim(world.GetPrim())

    surface = UsdGeom.Mesh.Define(stage, SURFACE_PATH)
    grid = UsdGeom.Xform.Define(stage, GRID_PATH)
    nodes = UsdGeom.Points.Define(stage, NODES_PATH)
    rods = UsdGeom.BasisCurves.Define(stage, RODS_PATH)
    faces = UsdGeom.Mesh.Define(stage, FACES_PATH)

    # Polygonal meshes: the USD default (catmullClark) would round off a structural grid.
    surface.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    surface.CreateDoubleSidedAttr(True)
    surface.CreateDisplayColorAttr(_color(_SURFACE_COLOR))

    nodes.CreateWidthsAttr()
    # One width for all nodes: a single value per frame instead of N.
    nodes.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    nodes.CreateDisplayColorAttr(_color(_NODES_COLOR))

    rods.CreateTypeAttr(UsdGeom.Tokens.linear)
    rods.CreateWrapAttr(UsdGeom.Tokens.nonperiodic)
    rods.CreateWidthsAttr()
    rods.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    rods.CreateDisplayColorAttr(_color(_RODS_COLOR))
    rods.GetPrim().CreateAttribute(ROD_INDICES_ATTR, Sdf.ValueTypeNames.IntArray, custom=True)

    faces.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    faces.CreateDoubleSidedAttr(True)
    faces.CreateDisplayColorAttr(_color(_FACES_COLOR))
    faces.CreateDisplayOpacityAttr(Vt.FloatArray([_FACES_OPACITY]))

    prims = {"surface": surface, "grid": grid, "nodes": nodes, "rods": rods, "faces": faces}
    return stage, prims

