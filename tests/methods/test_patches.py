"""Where a CBPM patch goes and what it meets (methods.patches), on hand-made quad patches over a
flat plate."""

import numpy as np
import pytest
from lattices import quad_lattice

import warpgrid as wg
from warpgrid.growth import NODE_FIXED, Growth, QuadLattice
from warpgrid.methods.patches import PATCH_CLEARANCE, gap_sites, next_crossing, patch_frontier

R = 1.0


def plate(width=20.0, depth=10.0):
    return wg.Surface.height_field(lambda x, y: np.zeros_like(x), (0.0, width), (0.0, depth), name="plate")


def patch(x0, x1, y0=0.0, y1=10.0):
    """The square lattice of side R over [x0, x1] x [y0, y1] as (nodes, quads)."""
    grid = quad_lattice(20.0, offset=(0.0, 0.0))
    x = grid.nodes
    keep = (x[:, 0] >= x0 - 1e-9) & (x[:, 0] <= x1 + 1e-9) & (x[:, 1] >= y0 - 1e-9) & (x[:, 1] <= y1 + 1e-9)
    remap = np.full(len(x), -1)
    remap[keep] = np.arange(np.count_nonzero(keep))
    faces = remap[grid.faces]
    return x[keep], faces[(faces >= 0).all(axis=1)]


def test_the_next_crossing_is_where_the_uncovered_part_has_most_room():
    surface = plate()
    nodes, faces = patch(0.0, 8.0)  # the left 8 m of a 20 m plate
    point = next_crossing(surface, nodes, faces, R, [])
    assert point is not None
    assert point[0] > 8.0 + PATCH_CLEARANCE * R and 20.0 - point[0] >= PATCH_CLEARANCE * R
    assert PATCH_CLEARANCE * R <= point[1] <= 10.0 - PATCH_CLEARANCE * R
    assert point[0] == pytest.approx(14.0, abs=1.0)  # midway between the grid's edge and the plate's


def test_no_crossing_where_the_gap_is_narrow_or_tried():
    surface = plate()
    nodes, faces = patch(0.0, 16.0)  # 4 m left: no room for 2.5 m on both sides
    assert next_crossing(surface, nodes, faces, R, []) is None
    nodes, faces = patch(0.0, 8.0)
    first = next_crossing(surface, nodes, faces, R, [])
    again = next_crossing(surface, nodes, faces, R, [first])
    assert again is None or np.linalg.norm(again - first) >= PATCH_CLEARANCE * R


@pytest.mark.parametrize("x1, tried", [(8.0, []), (8.0, [np.array([14.0, 5.0, 0.0])]), (16.0, []), (20.0, [])])
def test_the_next_crossing_is_the_one_of_measuring_every_place(x1, tried):
    """next_crossing queries the grid's mesh only at the places no quad corner is near: the same
    crossing (or None) as measuring the room of every place, written plainly here."""
    from warpgrid.methods.patches import SEARCH, _places
    from warpgrid.quality.coverage import grid_offsets

    surface = plate()
    nodes, faces = patch(0.0, x1)
    nodes = np.concatenate([nodes, [[19.0, 5.0, 0.0]]])  # a node in no quad covers nothing
    x = _places(surface, R)
    tris = np.concatenate([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])
    room = np.hypot(*grid_offsets(x, nodes, tris, SEARCH * R, surface.device)[:2])
    for point in tried:
        room = np.minimum(room, np.linalg.norm(x - point, axis=1))
    room = np.minimum(room, surface.distance_to_boundary(x))
    best = int(np.argmax(room))
    got = next_crossing(surface, nodes, faces, R, tried)
    if room[best] >= PATCH_CLEARANCE * R:
        np.testing.assert_array_equal(got, x[best])
    else:
        assert got is None


def test_gap_sites_lie_between_two_patches_only():
    surface = plate()
    a, b = patch(0.0, 8.0), patch(10.0, 20.0)  # a gap 2 m wide at x in (8, 10)
    sites = gap_sites(surface, [a, b], R)
    assert len(sites) >= 8  # about one per metre along the gap
    assert (sites[:, 0] > 8.0).all() and (sites[:, 0] < 10.0).all()
    assert len(np.unique(np.floor(sites / R), axis=0)) == len(sites)  # at most one per cube of side R
    wide = gap_sites(surface, [a, patch(14.0, 20.0)], R)  # 6 m: the middle is beside neither
    assert (np.abs(wide[:, 0] - 11.0) > 1.0).all() if len(wide) else True
    assert len(gap_sites(surface, [a], R)) == 0  # one patch: nothing between patches


GAPS = [((0.0, 8.0), (10.0, 20.0)), ((0.0, 8.0), (14.0, 20.0)), ((0.0, 20.0, 0.0, 4.0), (0.0, 20.0, 5.0, 10.0)),
        ((0.0, 8.0), (8.5, 13.0), (15.0, 20.0))]


@pytest.mark.parametrize("gaps", GAPS)
def test_gap_sites_are_the_ones_of_measuring_every_place(gaps):
    """gap_sites queries the patches' meshes only at the places no quad corner is near: the same
    sites, in the same order, as measuring every place against every patch, written plainly here."""
    from warpgrid.growth.seams import SEAM_WIDTH
    from warpgrid.methods.patches import COVERED, _places
    from warpgrid.quality.coverage import grid_offsets

    surface = plate()
    patches = [patch(*g) for g in gaps]
    x = _places(surface, R)
    near, uncovered = np.zeros(len(x), dtype=np.int64), np.ones(len(x), dtype=bool)
    for nodes, faces in patches:
        tris = np.concatenate([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]])
        gap = np.hypot(*grid_offsets(x, nodes, tris, 2.0 * SEAM_WIDTH * R, surface.device)[:2])
        uncovered &= gap > COVERED * R
        near += gap < SEAM_WIDTH * R
    sites = x[uncovered & (near >= 2)]
    _, first = np.unique(np.floor(sites / R).astype(np.int64), axis=0, return_index=True)
    np.testing.assert_array_equal(gap_sites(surface, patches, R), sites[np.sort(first)])


def test_a_patch_frontier_is_its_edge_and_the_row_inside():
    growth = Growth(QuadLattice, device="cpu", capacity=64)
    i, j = np.meshgrid(np.arange(6), np.arange(5), indexing="ij")
    coords = np.stack([i.ravel(), j.ravel()], axis=1)
    ids = growth.add(coords, 1, R)
    growth.place(ids, np.concatenate([coords * R, np.zeros((len(coords), 1))], axis=1), NODE_FIXED)
    frontier = patch_frontier(growth, ids)
    c = growth.coords[frontier]
    depth = np.minimum.reduce([c[:, 0], 5 - c[:, 0], c[:, 1], 4 - c[:, 1]])
    assert set(depth.tolist()) == {0, 1}
    assert len(frontier) == np.count_nonzero(np.minimum.reduce([i, 5 - i, j, 4 - j]).ravel() <= 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_boundary_is_measured_only_where_it_can_decide_the_next_crossing(seed):
    """_with_boundary_room measures the distance to the boundary at the places whose room (to the
    grid) could still be the largest: its argmax is the one of measuring everywhere, ties (room
    rounded to 0.5 m) included, and it measures far fewer places."""
    from warpgrid.methods.patches import _with_boundary_room

    surface = plate()
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(0.0, 20.0, 3000), rng.uniform(0.0, 10.0, 3000), np.zeros(3000)])
    room = np.round(rng.exponential(1.0, 3000) * 2.0) / 2.0
    full = np.minimum(room, surface.distance_to_boundary(x))
    got = _with_boundary_room(surface, x, room)
    assert int(np.argmax(got)) == int(np.argmax(full))
    measured = got != room
    np.testing.assert_array_equal(got[measured], full[measured])
    assert np.all(got >= full) and measured.sum() < 1000
