"""OpenUSD files of grids: record a growing grid as a time-sampled stage, write one grid, read back.

- :mod:`~warpgrid.usd.layout`: where nodes, rods, faces and the surface live on the stage;
- :mod:`~warpgrid.usd.record`: :class:`UsdRecorder` (one time code per recorded relaxation
  iteration) and :func:`write_grid` (one frame, default values);
- :mod:`~warpgrid.usd.read`: :func:`read_frame`, :func:`read_time_codes`, :func:`read_rounds` read a
  file back without knowing pxr; :func:`open_stage` and :func:`to_world_metres` serve surfaces and
  curves read from USD.

Stages are Z up, metres (``metersPerUnit = 1``).
"""

from .layout import FACES_PATH, GRID_PATH, NODES_PATH, RODS_PATH, SURFACE_PATH, WORLD_PATH
from .read import open_stage, read_frame, read_rounds, read_time_codes, to_world_metres
from .record import UsdRecorder, write_grid

__all__ = [
    "FACES_PATH",
    "GRID_PATH",
    "NODES_PATH",
    "RODS_PATH",
    "SURFACE_PATH",
    "UsdRecorder",
    "WORLD_PATH",
    "open_stage",
    "read_frame",
    "read_rounds",
    "read_time_codes",
    "to_world_metres",
    "write_grid",
]
