"""CSV node and member tables of a grid, the form structural tools import: Karamba3D builds beams
from a list of lines (LineToBeam), SAP2000 imports joints and frames from tables with the node
coordinates and the two joints of each frame.

- ``nodes.csv``: id, x, y, z, boundary (1 for an end of a boundary rod);
- ``members.csv``: id, node_i, node_j, length, type, boundary (``type`` from the rod schedule);
- ``rods.csv`` and ``types.csv``: the rod schedule (:meth:`warpgrid.quality.RodSchedule.write_csv`).

Ids are 0-based, the indices of the grid's arrays; coordinates and lengths in metres with 9
decimals (nanometres).
"""

from __future__ import annotations

import csv
from pathlib import Path

__all__ = ["write_tables"]


def write_tables(grid, folder, *, schedule=None) -> list[Path]:
    """Write ``nodes.csv``, ``members.csv``, ``rods.csv`` and ``types.csv`` into ``folder``.

    Parameters
    ----------
    grid : Grid
        The grid.
    folder : str or Path
        Where the tables go (made if missing).
    schedule : RodSchedule, keyword-only, optional
        The rod types of ``members.csv``; default ``warpgrid.rod_schedule(grid)`` (mu = 0.01 m).

    Returns
    -------
    list of Path
        The four files.
    """
    from ..quality.schedule import rod_schedule

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    schedule = rod_schedule(grid) if schedule is None else schedule
    boundary_node = schedule.node_boundary[schedule.node_type]
    nodes_csv, members_csv = folder / "nodes.csv", folder / "members.csv"
    with nodes_csv.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["id", "x", "y", "z", "boundary"])
        for i, ((x, y, z), on_boundary) in enumerate(zip(grid.nodes.tolist(), boundary_node.tolist())):
            out.writerow([i, f"{x:.9f}", f"{y:.9f}", f"{z:.9f}", int(on_boundary)])
    with members_csv.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["id", "node_i", "node_j", "length", "type", "boundary"])
        rows = zip(grid.rods.tolist(), schedule.lengths.tolist(), schedule.rod_type.tolist(),
                   grid.boundary_rods.tolist())
        for e, ((i, j), length, kind, on_boundary) in enumerate(rows):
            out.writerow([e, i, j, f"{length:.9f}", kind, int(on_boundary)])
    return [nodes_csv, members_csv, *schedule.write_csv(folder)]
