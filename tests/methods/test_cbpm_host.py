"""CBPM's host bookkeeping against plain versions written out here: the fronts' coordinates (their
order is the order the nodes are made in), each front's context without a lattice look-up, the
size factors' tables and the quads reused while no node changed."""

from types import SimpleNamespace

import numpy as np
import pytest
from meshes import grid_patch

from warpgrid.growth import NODE_FIXED, NODE_UNBORN, Growth, QuadLattice
from warpgrid.methods.cbpm import _Factors, _front_coords, _Fronts, _Patch
from warpgrid.sizing import arithmetic
from warpgrid.surface import Surface


def plain_front(k):
    out = [[si * a, sj * (k - a)] for si in (1, -1) for sj in (1, -1) for a in range(1, k)]
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def plain_band(k):
    out = []
    for m in range(max(0, k - 2), k + 1):
        out += plain_front(m).tolist()
        out += [[m, 0], [-m, 0], [0, m], [0, -m]] if m > 0 else [[0, 0]]
    return np.array(out, dtype=np.int64)


@pytest.mark.parametrize("k", [0, 1, 2, 3, 7, 40])
def test_front_coords_are_the_plain_list_in_order(k):
    got, want = _front_coords(k), plain_front(k)
    assert got.dtype == np.int64 and np.array_equal(got, want.reshape(got.shape))


def cbpm_like(device, seed: int, fronts: int, offset):
    """A growth made as CBPM makes one patch: O, base curve nodes of random reach, then fronts
    2 .. `fronts` in `_front_coords` order, a random few of each left out (incomplete or off the
    surface). Returns the growth, the patch (axes and centre set) and each front's ids."""
    rng = np.random.default_rng(seed)
    growth = Growth(QuadLattice, device=device, capacity=8)
    patch = _Patch(0, np.asarray(offset), None, None, np.zeros(0, np.int64), np.zeros((0, 3)))
    patch.centre = int(growth.add(patch.offset[None], 0, 1.0)[0])
    for col, step in enumerate(([1, 0], [-1, 0], [0, 1], [0, -1])):
        n = np.arange(1, rng.integers(0, fronts + 2))
        patch.axes[col] = growth.add(np.asarray(step) * n[:, None] + patch.offset, n, 1.0)
    made = {}
    for k in range(2, fronts + 1):
        coords = _front_coords(k)
        made[k] = growth.add(coords[rng.random(len(coords)) < 0.8] + patch.offset, k, 1.0)
    return growth, patch, made


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_fronts_band_is_the_lattice_look_up_of_its_coordinates(device, seed):
    offset = [0, 0] if seed == 0 else [40, 3]
    growth, patch, made = cbpm_like(device, seed, 12, offset)
    for k in range(2, 13):
        got = patch.band(k, made[k])
        nearby = growth.index.get(plain_band(k) + np.asarray(offset))
        assert got.dtype == np.int64 and np.array_equal(got, nearby[nearby >= 0])


def test_factor_tables_are_the_schedules_factors_in_order():
    factors = _Factors(arithmetic(0.1), None, 2.0)
    want = [1.0] + [arithmetic(0.1).factor(n) for n in range(1, 31)]
    for n in (3, 1, 10, 10, 30, 0):
        table = factors.table(n)
        assert table.dtype == np.float64 and np.array_equal(table, want[: n + 1])
        assert not table.flags.writeable
    assert factors(7) == want[7]


def plain_quads(run):
    alive, _, _, faces = run.growth.topology()
    return run.surface.to_world(run.growth.positions(alive)), faces


def test_quads_are_remade_whenever_nodes_are_added_or_dropped(device):
    """The quads reused between asks are the ones the growth has at each ask (nodes added, moved
    by their front, dropped)."""
    v, f = grid_patch(8, 8.0)
    surface = Surface(v, f, device=device)
    growth = Growth(QuadLattice, device=device, capacity=8)
    run = SimpleNamespace(growth=growth, surface=surface)
    fronts = _Fronts(run, None, None, 15.0, None, patch_starts=[0])
    coords = np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3), indexing="ij"), axis=-1).reshape(-1, 2)
    rng = np.random.default_rng(0)

    def place(c):
        ids = growth.add(c, 0, 1.0)
        growth.place(ids, np.c_[4.0 + c + rng.uniform(-0.1, 0.1, c.shape), np.zeros(len(c))], NODE_FIXED)
        return ids

    ids = place(coords)
    steps = [lambda: None, lambda: growth.set_state(ids[:1], NODE_UNBORN),
             lambda: place(np.array([[3, 0], [3, 1], [4, 0]])), lambda: fronts.drop_faceless()]
    for step in steps:
        step()
        nodes, faces = fronts.quads()
        want_nodes, want_faces = plain_quads(run)
        assert np.array_equal(nodes, want_nodes) and np.array_equal(faces, want_faces)
        [(patch_nodes, patch_faces)] = fronts.patch_quads()
        assert np.array_equal(patch_nodes, want_nodes) and np.array_equal(patch_faces, want_faces)
    assert len(fronts.quads()[1]) == 16 - 1 + 1  # the dropped corner's quad gone, one quad added
    assert growth.alive_count == 25 - 1 + 2  # node (4, 0), in no quad, dropped
