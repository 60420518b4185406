"""How a grid looks in a viewer: display widths at the grid's scale, node colours by state, rod
colours by length deviation, the surfaces drawn just behind the grid.

Colours are written as indexed ``primvars:displayColor``: a small palette (the values) and one
index per node or rod, so a frame's colours cost a few bytes of compressed integers; every
reader that flattens primvars (usdview, Blender, ``UsdGeomPrimvar.ComputeFlattened``) sees one
colour per element. The values the colours show are primvars too (``warpgrid:state``,
``warpgrid:round``, ``warpgrid:restLength``), so a user can restyle.

Rod colour (:func:`rod_color_index`): the relative deviation d = (l - l0) / l0 of the rod's length
l from its rest length l0 (R with size control's factors), clamped to +-:data:`DEVIATION_SCALE`
and rounded to :data:`DEVIATION_STEPS` steps a side; :data:`ROD_PALETTE` runs from blue (short,
d <= -scale) through dark grey (d = 0) to red (long, d >= +scale), linearly per channel.
"""

from __future__ import annotations

import numpy as np

from ..grid import rod_lengths

__all__ = [
    "DEVIATION_SCALE",
    "DEVIATION_STEPS",
    "NODE_WIDTH",
    "ROD_PALETTE",
    "ROD_WIDTH",
    "STATE_BOUNDARY",
    "STATE_COLORS",
    "STATE_FIXED",
    "STATE_MOVING",
    "STATE_NAMES",
    "SURFACE_OFFSET",
    "rod_color_index",
    "rod_deviation",
]

NODE_WIDTH = 0.15
"""Node display diameter, times the grid's scale (its rod length R): nodes read as joints."""
ROD_WIDTH = 0.04
"""Rod display width, times the scale: a quarter of a node, thick enough to see at a roof's size."""
SURFACE_OFFSET = ROD_WIDTH
"""The surfaces are drawn this far (times the scale) behind their true place along their vertex
normals, so the rods on them show whole and the faces do not flicker against them; the offset is
stored on the prim (``warpgrid:displayOffset`` [m]) and undone by ``Surface.load``."""

STATE_FIXED, STATE_MOVING, STATE_BOUNDARY = 0, 1, 2
STATE_NAMES = ("fixed", "moving", "boundary")
STATE_COLORS = (
    (0.20, 0.24, 0.33),  # fixed: dark slate
    (1.00, 0.55, 0.00),  # moving (relaxed in this round): orange
    (0.00, 0.62, 0.52),  # boundary (on the trimmed edge): teal
)
"""Node colour by state, indexed by ``STATE_*``."""

DEVIATION_SCALE = 0.05
"""|d| at which a rod's colour saturates (5 % of its rest length)."""
DEVIATION_STEPS = 20
"""Colour steps on each side of d = 0: one per 0.25 % of the rest length."""

_SHORT, _EXACT, _LONG = np.array([0.10, 0.35, 0.95]), np.array([0.16, 0.16, 0.16]), np.array([0.92, 0.12, 0.10])
_RAMP = np.arange(-DEVIATION_STEPS, DEVIATION_STEPS + 1) / DEVIATION_STEPS
ROD_PALETTE = tuple(map(tuple, np.where(_RAMP[:, None] < 0, _EXACT + (_EXACT - _SHORT) * _RAMP[:, None],
                                        _EXACT + (_LONG - _EXACT) * _RAMP[:, None]).round(6)))
"""(2 steps + 1) rod colours, index ``DEVIATION_STEPS`` for d = 0, 0 for the shortest."""


def rod_deviation(nodes: np.ndarray, rods: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(E,) float64 relative deviation (l - l0) / l0 of each rod's length from its rest length.

    Parameters
    ----------
    nodes : (N, 3) float
        Node positions [m].
    rods : (E, 2) int
        Node indices of each rod.
    rest : (E,) float
        Rest (target) length of each rod [m], > 0.
    """
    length = rod_lengths(np.asarray(nodes, dtype=np.float64), np.asarray(rods).reshape(-1, 2))
    return length / np.asarray(rest, dtype=np.float64) - 1.0


def rod_color_index(deviation: np.ndarray) -> np.ndarray:
    """(E,) int32 index into :data:`ROD_PALETTE` of each rod's relative deviation."""
    steps = np.rint(np.asarray(deviation, dtype=np.float64) / DEVIATION_SCALE * DEVIATION_STEPS)
    return (np.clip(steps, -DEVIATION_STEPS, DEVIATION_STEPS) + DEVIATION_STEPS).astype(np.int32)
