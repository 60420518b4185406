"""The warpgrid USD stage layout: where each part of a grid lives on the stage, how it is styled,
and how a new stage is set up. :mod:`~warpgrid.usd.record` writes this layout, :mod:`~warpgrid.usd.read`
reads it.

Prim layout (identical for :class:`~warpgrid.usd.UsdRecorder` and :func:`~warpgrid.usd.write_grid`)::

    /World                 Xform, the stage's defaultPrim
    /World/Surface         Mesh, static: the true surface, translucent, drawn a rod width behind
                           its true place (``warpgrid:displayOffset`` [m], along ``normals``)
    /World/GrowthSurface   Mesh, static: the band the grid grew on beyond the true edge (the
                           extended surface less the true one), shown until the final grid
    /World/Grid            Xform, ``warpgrid:iteration`` (int): the iteration a time code shows
    /World/Grid/Nodes      Points: ``ids`` (stable node ids), widths; primvars displayColor (by
                           state), ``warpgrid:state`` (0 fixed, 1 moving, 2 boundary),
                           ``warpgrid:round`` (ring or front of birth, -1 added by trimming)
    /World/Grid/Rods       BasisCurves, linear, one 2-point curve per rod; ``warpgrid:rodIndices``
                           (int[], node index pairs); primvars displayColor (by (l - l0) / l0,
                           uniform), ``warpgrid:restLength`` (uniform) [m]
    /World/Grid/Faces      Mesh (points = nodes; faces and boundary panels, any polygon size)
    /World/Looks           UsdPreviewSurface materials: translucent surfaces, the grid coloured
                           by its displayColor

The stage is Z-up with ``metersPerUnit = 1``: all coordinates are metres. Round metadata lives in
the root layer's ``customLayerData["warpgrid"]``.
"""

from __future__ import annotations

import os

from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from .style import ROD_PALETTE, STATE_COLORS

__all__ = [
    "DISPLAY_OFFSET_ATTR",
    "EXTENSIONS",
    "FACES_PATH",
    "GRID_PATH",
    "GROWTH_SURFACE_PATH",
    "ITERATION_ATTR",
    "LOOKS_PATH",
    "METADATA_KEY",
    "NODES_PATH",
    "REST_PRIMVAR",
    "ROD_INDICES_ATTR",
    "RODS_PATH",
    "ROUND_PRIMVAR",
    "STATE_PRIMVAR",
    "SURFACE_PATH",
    "TIME_CODES_PER_SECOND",
    "WORLD_PATH",
    "new_stage",
]

EXTENSIONS = (".usdc", ".usda", ".usd")

WORLD_PATH = "/World"
SURFACE_PATH = "/World/Surface"
GROWTH_SURFACE_PATH = "/World/GrowthSurface"
GRID_PATH = "/World/Grid"
NODES_PATH = "/World/Grid/Nodes"
RODS_PATH = "/World/Grid/Rods"
FACES_PATH = "/World/Grid/Faces"
LOOKS_PATH = "/World/Looks"

ROD_INDICES_ATTR = "warpgrid:rodIndices"
ITERATION_ATTR = "warpgrid:iteration"
DISPLAY_OFFSET_ATTR = "warpgrid:displayOffset"
STATE_PRIMVAR = "warpgrid:state"
ROUND_PRIMVAR = "warpgrid:round"
REST_PRIMVAR = "warpgrid:restLength"
METADATA_KEY = "warpgrid"

TIME_CODES_PER_SECOND = 24.0

# (colour, opacity) of the looks; the grid's colour comes from its displayColor primvar
_LOOKS = {
    "Surface": ((0.80, 0.80, 0.78), 0.45),  # light warm grey, see-through: the grid reads on it
    "GrowthSurface": ((0.55, 0.70, 0.90), 0.25),  # pale blue: the extension, clearly not the roof
    "Grid": (None, 1.0),
    "Faces": ((0.30, 0.60, 0.90), 0.30),  # panels tinted, the surface visible through them
}


def _colors(rgbs):
    return Vt.Vec3fArray([Gf.Vec3f(*rgb) for rgb in rgbs])


def _look(stage, name: str) -> UsdShade.Material:
    """A UsdPreviewSurface material ``/World/Looks/<name>``: a fixed colour, or (colour None) the
    prim's ``displayColor`` through a primvar reader; opacity below 1 makes it translucent."""
    color, opacity = _LOOKS[name]
    material = UsdShade.Material.Define(stage, f"{LOOKS_PATH}/{name}")
    shader = UsdShade.Shader.Define(stage, f"{LOOKS_PATH}/{name}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    diffuse = shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    if color is None:
        reader = UsdShade.Shader.Define(stage, f"{LOOKS_PATH}/{name}/DisplayColor")
        reader.CreateIdAttr("UsdPrimvarReader_float3")
        reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("displayColor")
        reader.CreateInput("fallback", Sdf.ValueTypeNames.Float3).Set(Gf.Vec3f(0.5, 0.5, 0.5))
        diffuse.ConnectToSource(reader.ConnectableAPI(), "result", UsdShade.AttributeType.Output,
                                Sdf.ValueTypeNames.Float3)
    else:
        diffuse.Set(Gf.Vec3f(*color))
    shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(float(opacity))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


def _bind(prim, material):
    UsdShade.MaterialBindingAPI.Apply(prim.GetPrim()).Bind(material)


def _mesh(stage, path: str, color, opacity: float) -> UsdGeom.Mesh:
    """A polygonal (not subdivided), double-sided mesh with a constant display colour."""
    mesh = UsdGeom.Mesh.Define(stage, path)
    # Polygonal meshes: the USD default (catmullClark) would round off a structural grid.
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateDisplayColorAttr(_colors([color]))
    mesh.CreateDisplayOpacityAttr(Vt.FloatArray([opacity]))
    return mesh


def _indexed_color(prim, palette, interpolation):
    """``primvars:displayColor`` as a palette (the values, constant over time) and an index per
    element (written with each frame's topology)."""
    primvar = UsdGeom.PrimvarsAPI(prim).CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray, interpolation)
    primvar.Set(_colors(palette))
    primvar.CreateIndicesAttr()
    return primvar


def new_stage(path):
    """Create (overwriting) a stage at ``path`` with the warpgrid prim layout and looks.

    Returns
    -------
    stage : Usd.Stage
    prims : dict
        Schema objects keyed ``"surface" | "growth_surface" | "grid" | "nodes" | "rods" | "faces"``,
        and the primvars ``"node_color" | "node_state" | "node_round" | "rod_color" | "rod_rest"``.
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
    looks = {name: _look(stage, name) for name in _LOOKS}

    surface = _mesh(stage, SURFACE_PATH, *_LOOKS["Surface"])
    growth_surface = _mesh(stage, GROWTH_SURFACE_PATH, *_LOOKS["GrowthSurface"])
    grid = UsdGeom.Xform.Define(stage, GRID_PATH)
    nodes = UsdGeom.Points.Define(stage, NODES_PATH)
    rods = UsdGeom.BasisCurves.Define(stage, RODS_PATH)
    faces = _mesh(stage, FACES_PATH, *_LOOKS["Faces"])
    for prim, look in ((surface, "Surface"), (growth_surface, "GrowthSurface"), (nodes, "Grid"), (rods, "Grid"),
                       (faces, "Faces")):
        _bind(prim, looks[look])

    nodes.CreateWidthsAttr()
    nodes.SetWidthsInterpolation(UsdGeom.Tokens.constant)  # one width for all nodes
    rods.CreateTypeAttr(UsdGeom.Tokens.linear)
    rods.CreateWrapAttr(UsdGeom.Tokens.nonperiodic)
    rods.CreateWidthsAttr()
    rods.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    rods.GetPrim().CreateAttribute(ROD_INDICES_ATTR, Sdf.ValueTypeNames.IntArray, custom=True)

    node_vars, rod_vars = UsdGeom.PrimvarsAPI(nodes), UsdGeom.PrimvarsAPI(rods)
    prims = {
        "surface": surface, "growth_surface": growth_surface, "grid": grid, "nodes": nodes, "rods": rods,
        "faces": faces,
        "node_color": _indexed_color(nodes, STATE_COLORS, UsdGeom.Tokens.vertex),
        "node_state": node_vars.CreatePrimvar(STATE_PRIMVAR, Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.vertex),
        "node_round": node_vars.CreatePrimvar(ROUND_PRIMVAR, Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.vertex),
        "rod_color": _indexed_color(rods, ROD_PALETTE, UsdGeom.Tokens.uniform),
        "rod_rest": rod_vars.CreatePrimvar(REST_PRIMVAR, Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.uniform),
    }
    return stage, prims
