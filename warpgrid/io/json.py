"""``grid.json``: warpgrid's own file of a grid, everything :class:`~warpgrid.Grid` holds, reloadable.

Schema, version 2 (``schema_version``); one JSON object, lengths in metres, indices 0-based into
``nodes``:

=================  ==========================  ==================================================
key                type, shape                 meaning
=================  ==========================  ==================================================
schema_version     int                         2; a reader refuses a newer version. Files written
                                               before the key existed are version 1.
format             str                         ``"warpgrid.grid/1"`` (a tag for file sniffers)
method             str                         ``"pbpm"``, ``"cbpm"``, ``"mapping"`` or ``""``
R                  float                       the specified rod length [m]
nodes              (N, 3) float                node positions [m], world frame, Z up
rods               (E, 2) int                  the two nodes of each rod
faces              (F, 3) or (F, 4) int        whole triangles or quads, counter-clockwise seen
                                               from the surface normal
rod_rest           (E,) float                  target length of each rod [m] (size control)
lattice            (N, 2) int                  lattice coordinates: axial (q, r) for PBPM, (i, j)
                                               for CBPM
rounds             (N,) int                    ring or front in which each node was born; -1 for
                                               nodes the trimming added
boundary_rods      (E,) bool                   rods along the trimmed surface boundary
boundary_faces     (B,) lists of k >= 3 int    the faces along the trimmed boundary, each a
                                               polygon (a panel as built, every side a rod;
                                               version 1: triangles). Optional: absent in files
                                               from before trimming, read as none
node_ids           (N,) int                    stable id of each node (the growth's, kept by
                                               trimming); optional (version 2), default 0..N-1
seam_faces         (S, 3) int                  triangles of the seams where fronts met (optional:
                                               absent in files from before seams, read as none)
meta               object                      JSON facts about the run (parameters, iteration
                                               counts, warnings); free-form
=================  ==========================  ==================================================

Floats are written with Python's shortest round-trip repr, so :func:`read_json` gives back the
very same float64 values.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import GridError

__all__ = ["FORMAT", "SCHEMA_VERSION", "grid_from_dict", "grid_to_dict", "read_json", "write_json"]

SCHEMA_VERSION = 2
FORMAT = "warpgrid.grid/2"


def grid_to_dict(grid) -> dict:
    """The grid as the JSON object of the schema above (plain lists, ints, floats, str)."""
    return {
        "schema_version": SCHEMA_VERSION,
        "format": FORMAT,
        "method": grid.method,
        "R": grid.R,
        "nodes": grid.nodes.tolist(),
        "rods": grid.rods.tolist(),
        "faces": grid.faces.tolist(),
        "rod_rest": grid.rod_rest.tolist(),
        "lattice": grid.lattice.tolist(),
        "rounds": grid.rounds.tolist(),
        "boundary_rods": grid.boundary_rods.tolist(),
        "boundary_faces": [face.tolist() for face in grid.boundary_faces],
        "node_ids": grid.node_ids.tolist(),
        "seam_faces": grid.seam_faces.tolist(),
        "meta": grid.meta,
    }


def grid_from_dict(data: dict, *, source: str = "grid.json"):
    """A :class:`~warpgrid.Grid` from the JSON object of the schema; GridError naming ``source``
    for another kind of file or a newer schema."""
    from ..grid import Grid

    if not isinstance(data, dict):
        raise GridError(f"Grid.load: {source} is not a warpgrid grid file (not a JSON object)")
    version = data.get("schema_version", 1)
    if not isinstance(version, int) or version > SCHEMA_VERSION:
        raise GridError(f"Grid.load: {source} has schema_version {version!r}; this warpgrid reads up to "
                        f"{SCHEMA_VERSION} (a newer warpgrid wrote it)")
    try:
        return Grid(
            nodes=np.array(data["nodes"], dtype=np.float64),
            rods=np.array(data["rods"], dtype=np.int64),
            faces=np.array(data["faces"], dtype=np.int64),
            R=float(data["R"]),
            rod_rest=np.array(data["rod_rest"], dtype=np.float64),
            lattice=np.array(data["lattice"], dtype=np.int64),
            rounds=np.array(data["rounds"], dtype=np.int64),
            boundary_rods=np.array(data["boundary_rods"], dtype=bool),
            method=data.get("method", ""),
            meta=data.get("meta", {}),
            # files written before trimming existed have no boundary faces, version 1 no node ids
            boundary_faces=[np.array(face, dtype=np.int64) for face in data.get("boundary_faces", [])],
            node_ids=None if "node_ids" not in data else np.array(data["node_ids"], dtype=np.int64),
            seam_faces=np.array(data.get("seam_faces", []), dtype=np.int64).reshape(-1, 3),
        )
    except KeyError as err:
        raise GridError(f"Grid.load: {source} is not a warpgrid grid file (missing {err})") from None


def write_json(grid, path) -> Path:
    """Write ``grid`` to ``path`` as ``grid.json`` (the schema above); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(grid_to_dict(grid)))
    return path


def read_json(path):
    """The :class:`~warpgrid.Grid` of a file :func:`write_json` wrote (any schema version up to
    :data:`SCHEMA_VERSION`)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"Grid.load: no file {path}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise GridError(f"Grid.load: {path} is not a warpgrid grid file ({err})") from None
    return grid_from_dict(data, source=str(path))
