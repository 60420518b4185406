"""Files of a grid for other tools: :func:`export` writes a :class:`~warpgrid.Grid` in the format its
path names.

============  ====================  ==========================================================
``to``        suffix                what (module)
============  ====================  ==========================================================
``"json"``    ``.json``             everything, reloadable with ``Grid.load`` (:mod:`.json`,
                                    versioned schema)
``"obj"``     ``.obj``              nodes, faces, rods as lines (:mod:`.obj`)
``"csv"``     a folder              nodes.csv, members.csv, rods.csv, types.csv (:mod:`.tables`)
``"3dm"``     ``.3dm``              Rhino: points, one layer per rod type, a mesh (:mod:`.rhino`,
                                    needs ``pip install warpgrid[rhino]``)
``"usd"``     ``.usd[a|c]``         one frame, no time samples (:func:`warpgrid.usd.write_grid`)
============  ====================  ==========================================================
"""

from __future__ import annotations

from pathlib import Path

from ..errors import GridError
from .json import SCHEMA_VERSION, read_json, write_json
from .obj import write_obj
from .rhino import write_3dm
from .tables import write_tables

__all__ = ["FORMATS", "SCHEMA_VERSION", "export", "read_json", "write_3dm", "write_json", "write_obj",
           "write_tables", "write_usd"]

# The format each suffix names; a folder (no suffix) needs to="csv".
FORMATS = {".json": "json", ".obj": "obj", ".3dm": "3dm", ".usd": "usd", ".usda": "usd", ".usdc": "usd"}


def write_usd(grid, path, *, surface=None) -> Path:
    """Write ``grid`` as a static USD stage (the final grid as default values, no time samples:
    :func:`warpgrid.usd.write_final_grid`): whole faces, boundary panels and seam triangles in one mesh, stable
    node ids, colours by node state and rod length deviation; ``surface`` (a Surface) under
    ``/World/Surface`` when given."""
    from ..usd import write_final_grid

    write_final_grid(path, grid, surface=surface)
    return Path(path)


def export(grid, path, *, to: str | None = None, schedule=None, surface=None) -> Path:
    """Write ``grid`` to ``path`` in the format of ``to`` or, without it, of the path's suffix.

    Parameters
    ----------
    grid : Grid
        The grid.
    path : str or Path
        The file to write; for ``to="csv"`` the folder of the tables. Folders are made.
    to : {"json", "obj", "csv", "3dm", "usd"}, keyword-only, optional
        The format (see the module's table); default from the suffix.
    schedule : RodSchedule, keyword-only, optional
        Rod types of the CSV and .3dm files; default ``warpgrid.rod_schedule(grid)`` (mu = 0.01 m).
    surface : Surface, keyword-only, optional
        Written with the grid into a USD stage.

    Returns
    -------
    Path
        ``path``, the file (or folder of tables) written.

    Raises
    ------
    GridError
        An unknown ``to`` or suffix.
    ImportError
        ``.3dm`` without rhino3dm.

    Examples
    --------
    >>> wg.export(grid, "out/grid.json")                         # doctest: +SKIP
    >>> wg.export(grid, "out/tables", to="csv")                  # doctest: +SKIP
    """
    path = Path(path)
    kind = FORMATS.get(path.suffix.lower()) if to is None else to
    if kind is None:
        raise GridError(f"export: cannot tell the format of {path} (suffixes {', '.join(FORMATS)}; a folder of "
                        f"CSV tables needs to='csv')")
    if kind == "json":
        write_json(grid, path)
    elif kind == "obj":
        write_obj(grid, path)
    elif kind == "csv":
        write_tables(grid, path, schedule=schedule)
    elif kind == "3dm":
        write_3dm(grid, path, schedule=schedule)
    elif kind == "usd":
        write_usd(grid, path, surface=surface)
    else:
        raise GridError(f"export: to must be one of json, obj, csv, 3dm, usd; got {to!r}")
    return path
