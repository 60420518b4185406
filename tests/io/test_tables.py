"""CSV tables: nodes.csv and members.csv as a structural tool reads them, in metres."""

import csv

import numpy as np

import warpgrid


def read(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_nodes_and_members(tmp_path, grid):
    schedule = warpgrid.rod_schedule(grid, 0.03)
    written = warpgrid.export(grid, tmp_path / "tables", to="csv", schedule=schedule)
    assert sorted(p.name for p in written.iterdir()) == ["members.csv", "nodes.csv", "rods.csv", "types.csv"]

    nodes = read(written / "nodes.csv")
    assert list(nodes[0]) == ["id", "x", "y", "z", "boundary"]
    assert [int(r["id"]) for r in nodes] == list(range(len(grid.nodes)))
    np.testing.assert_allclose([[float(r[k]) for k in "xyz"] for r in nodes], grid.nodes, atol=5e-10)
    boundary_nodes = np.zeros(len(grid.nodes), dtype=bool)
    boundary_nodes[grid.rods[grid.boundary_rods].ravel()] = True
    np.testing.assert_array_equal([r["boundary"] == "1" for r in nodes], boundary_nodes)

    members = read(written / "members.csv")
    assert list(members[0]) == ["id", "node_i", "node_j", "length", "type", "boundary"]
    assert [int(r["id"]) for r in members] == list(range(len(grid.rods)))
    np.testing.assert_array_equal([[int(r["node_i"]), int(r["node_j"])] for r in members], grid.rods)
    np.testing.assert_allclose([float(r["length"]) for r in members], grid.rod_lengths, atol=5e-10)
    np.testing.assert_array_equal([int(r["type"]) for r in members], schedule.rod_type)
    np.testing.assert_array_equal([r["boundary"] == "1" for r in members], grid.boundary_rods)
    # the lengths agree with the coordinates in the tables themselves, to the nanometre
    xyz = np.array([[float(r[k]) for k in "xyz"] for r in nodes])
    ends = np.array([[int(r["node_i"]), int(r["node_j"])] for r in members])
    np.testing.assert_allclose(np.linalg.norm(xyz[ends[:, 1]] - xyz[ends[:, 0]], axis=1),
                               [float(r["length"]) for r in members], atol=2e-9)

    types = read(written / "types.csv")
    assert len(types) == schedule.types
    assert sum(int(t["count"]) for t in types) == len(grid.rods)


def test_default_schedule_is_one_centimetre(tmp_path, tri_grid):
    warpgrid.export(tri_grid, tmp_path, to="csv")
    members = read(tmp_path / "members.csv")
    np.testing.assert_array_equal([int(r["type"]) for r in members], warpgrid.rod_schedule(tri_grid, 0.01).rod_type)
