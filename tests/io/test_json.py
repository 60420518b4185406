"""grid.json: the versioned schema, read back exactly."""

import json

import numpy as np
import pytest

import warpgrid
from warpgrid.io import json as grid_json


def test_round_trip_is_exact(tmp_path, grid):
    path = warpgrid.export(grid, tmp_path / "grid.json")
    back = warpgrid.Grid.load(path)
    for key in ("nodes", "rods", "faces", "rod_rest", "lattice", "rounds", "boundary_rods", "boundary_faces"):
        got, want = getattr(back, key), getattr(grid, key)
        assert got.dtype == want.dtype, key
        np.testing.assert_array_equal(got, want, err_msg=key)
    assert (back.R, back.method, back.meta) == (grid.R, grid.method, grid.meta)


def test_schema_version_and_documented_keys(tmp_path, tri_grid):
    data = json.loads(warpgrid.export(tri_grid, tmp_path / "g.json").read_text())
    assert data["schema_version"] == grid_json.SCHEMA_VERSION == 1
    assert data["format"] == "warpgrid.grid/1"
    for key in data:  # every key written is in the schema table of the module docstring
        assert f"\n{key} " in grid_json.__doc__, key


def test_files_without_schema_version_still_load(tmp_path, grid):
    data = grid_json.grid_to_dict(grid)
    del data["schema_version"], data["boundary_faces"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    back = warpgrid.Grid.load(tmp_path / "old.json")
    np.testing.assert_array_equal(back.nodes, grid.nodes)
    assert back.boundary_faces.shape == (0, 3)


def test_newer_or_foreign_files_are_refused(tmp_path, grid):
    data = grid_json.grid_to_dict(grid)
    data["schema_version"] = 2
    (tmp_path / "new.json").write_text(json.dumps(data))
    with pytest.raises(warpgrid.GridError, match="schema_version 2; this warpgrid reads up to 1"):
        warpgrid.Grid.load(tmp_path / "new.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="not a warpgrid grid file"):
        warpgrid.Grid.load(tmp_path / "list.json")
    (tmp_path / "junk.json").write_text("{nope")
    with pytest.raises(ValueError, match="not a warpgrid grid file"):
        warpgrid.Grid.load(tmp_path / "junk.json")
    (tmp_path / "other.json").write_text('{"nodes": []}')
    with pytest.raises(ValueError, match="missing 'rods'"):
        warpgrid.Grid.load(tmp_path / "other.json")
    with pytest.raises(FileNotFoundError):
        warpgrid.Grid.load(tmp_path / "none.json")
