"""grid.json: the versioned schema, read back exactly."""

import json

import numpy as np
import pytest

import warpgrid
from warpgrid.io import json as grid_json


def test_round_trip_is_exact(tmp_path, grid):
    path = warpgrid.export(grid, tmp_path / "grid.json")
    back = warpgrid.Grid.load(path)
    for key in ("nodes", "rods", "faces", "rod_rest", "lattice", "rounds", "boundary_rods", "node_ids"):
        got, want = getattr(back, key), getattr(grid, key)
        assert got.dtype == want.dtype, key
        np.testing.assert_array_equal(got, want, err_msg=key)
    assert len(back.boundary_faces) == len(grid.boundary_faces) > 0
    for got, want in zip(back.boundary_faces, grid.boundary_faces, strict=True):
        assert got.dtype == want.dtype == np.int64
        np.testing.assert_array_equal(got, want)
    assert (back.R, back.method, back.meta) == (grid.R, grid.method, grid.meta)


def test_schema_version_and_documented_keys(tmp_path, tri_grid):
    data = json.loads(warpgrid.export(tri_grid, tmp_path / "g.json").read_text())
    assert data["schema_version"] == grid_json.SCHEMA_VERSION == 2
    assert data["format"] == "warpgrid.grid/2"
    for key in data:  # every key written is in the schema table of the module docstring
        assert f"\n{key} " in grid_json.__doc__, key


def test_files_without_schema_version_still_load(tmp_path, grid):
    data = grid_json.grid_to_dict(grid)
    del data["schema_version"], data["boundary_faces"], data["node_ids"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    back = warpgrid.Grid.load(tmp_path / "old.json")
    np.testing.assert_array_equal(back.nodes, grid.nodes)
    assert back.boundary_faces == []
    np.testing.assert_array_equal(back.node_ids, np.arange(len(grid.nodes)))


def test_version_1_boundary_triangles_load(tmp_path, grid):
    data = grid_json.grid_to_dict(grid)
    data["schema_version"], data["boundary_faces"] = 1, [[0, 1, 2], [1, 2, 3]]
    del data["node_ids"]
    (tmp_path / "v1.json").write_text(json.dumps(data))
    back = warpgrid.Grid.load(tmp_path / "v1.json")
    assert [f.tolist() for f in back.boundary_faces] == [[0, 1, 2], [1, 2, 3]]


def test_newer_or_foreign_files_are_refused(tmp_path, grid):
    data = grid_json.grid_to_dict(grid)
    data["schema_version"] = 3
    (tmp_path / "new.json").write_text(json.dumps(data))
    with pytest.raises(warpgrid.GridError, match="schema_version 3; this warpgrid reads up to 2"):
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
