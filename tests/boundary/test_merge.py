"""trim()'s merging: boundary nodes closer than merge R to a neighbour are contracted."""

import numpy as np
from boundary_cases import R, check_trimmed, surface_named
from lattices import quad_lattice, tri_lattice

from warpgrid.boundary import trim


def test_merge_zero_keeps_short_rods_and_merge_removes_them():
    surface = surface_named("square")
    grid = tri_lattice(8.0, 17.0, (0.13, 0.29))
    raw = trim(grid, surface, merge=0.0)
    merged = trim(grid, surface, merge=0.3)
    short = raw.rod_lengths < 0.3 * R
    assert short.any() and raw.rod_lengths.min() >= 1e-4 * R  # short, not coincident
    assert merged.rod_lengths.min() >= 0.3 * R
    assert raw.meta["trim"]["merged"] < merged.meta["trim"]["merged"]
    assert len(raw.nodes) > len(merged.nodes)
    # both are valid trimmed grids of the same area
    for out, merge in ((raw, 0.0), (merged, 0.3)):
        check_trimmed(out, grid, surface, merge=merge)


def test_merge_snaps_inside_nodes_onto_the_boundary():
    # nodes 0.1 R inside the edge x = 5 of the square: their rods cross the edge 0.1 R away, so
    # the nodes move onto the edge (keeping index order, lattice and round)
    surface = surface_named("square")
    grid = quad_lattice(8.0, 0.0, (-0.1, 0.37))
    out = trim(grid, surface, merge=0.3)
    on_edge = np.abs(out.nodes[:, 0] - 5.0) < 1e-12
    assert on_edge.sum() > 5 and np.all(out.rounds[on_edge & (np.abs(out.nodes[:, 1]) < 4.5)] == 1)
    assert not np.any((out.nodes[:, 0] > 4.85) & ~on_edge)
    check_trimmed(out, grid, surface)


def test_concave_corner():
    # an inside node just below the hole's edge, its rod to a neighbour passing the hole's corner:
    # snapped onto the edge, that rod would cut across the corner, so it goes and its two faces
    # become one polygon
    surface = surface_named("holed")
    grid = tri_lattice(9.0, -8.624018101120484, (-0.211, -0.535))
    out = trim(grid, surface)
    assert out.meta["trim"]["removed_rods"] >= 1
    check_trimmed(out, grid, surface)
