"""OpenUSD files of grids: record a growing grid as a time-sampled stage, write one grid, read back.

- :mod:`~warpgrid.usd.layout`: where nodes, rods, faces and the surfaces live on the stage;
- :mod:`~warpgrid.usd.style`: widths, node colours by state, rod colours by length deviation;
- :mod:`~warpgrid.usd.frame`: one frame's arrays, checked; surfaces drawn just behind the grid;
- :mod:`~warpgrid.usd.keys`: the time codes at which rods are written (within a tolerance);
- :mod:`~warpgrid.usd.record`: :class:`UsdRecorder` (one time code per recorded relaxation
  iteration, the final grid as default values), :func:`write_final_grid` (a run's static
  ``grid_final.usdc``) and :func:`write_grid` (one frame from arrays);
- :mod:`~warpgrid.usd.read`: :func:`read_frame`, :func:`read_node_ids`, :func:`read_time_codes`,
  :func:`read_rounds`, :func:`read_metadata` read a file back without knowing pxr;
  :func:`open_stage` and :func:`to_world_metres` serve surfaces and curves read from USD.

Stages are Z up, metres (``metersPerUnit = 1``).
"""

from .layout import FACES_PATH, GRID_PATH, GROWTH_SURFACE_PATH, NODES_PATH, RODS_PATH, SURFACE_PATH, WORLD_PATH
from .read import open_stage, read_frame, read_metadata, read_node_ids, read_rounds, read_time_codes, to_world_metres
from .record import UsdRecorder, write_final_grid, write_grid

__all__ = [
    "FACES_PATH",
    "GRID_PATH",
    "GROWTH_SURFACE_PATH",
    "NODES_PATH",
    "RODS_PATH",
    "SURFACE_PATH",
    "UsdRecorder",
    "WORLD_PATH",
    "open_stage",
    "read_frame",
    "read_metadata",
    "read_node_ids",
    "read_rounds",
    "read_time_codes",
    "to_world_metres",
    "write_final_grid",
    "write_grid",
]
