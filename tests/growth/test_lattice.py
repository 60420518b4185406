"""Lattice bookkeeping (warpgrid.growth.lattice, Growth.face_anchors): the coordinate index, 1-D
coordinate keys and the cells of the faces at a set of nodes, against plain numpy on small random
inputs."""

import numpy as np
import pytest

from warpgrid.growth import NODE_FIXED, NODE_UNBORN, Growth, HexLattice, QuadLattice
from warpgrid.growth.lattice import LatticeIndex, coord_keys, unique_coords


def test_unique_coords_is_numpys_row_unique_and_keys_sort_as_rows():
    rng = np.random.default_rng(3)
    for span in (3, 40, 1 << 20):
        coords = rng.integers(-span, span, size=(500, 2))
        np.testing.assert_array_equal(unique_coords(coords), np.unique(coords, axis=0))
        order = np.argsort(coord_keys(coords), kind="stable")
        np.testing.assert_array_equal(order, np.lexsort((coords[:, 1], coords[:, 0])))
    assert unique_coords(np.zeros((0, 2), np.int64)).shape == (0, 2)


def test_lattice_index_grows_to_hold_any_coordinate_and_answers_minus_one_elsewhere():
    rng = np.random.default_rng(4)
    index, truth = LatticeIndex(), {}
    for batch in range(6):
        coords = unique_coords(rng.integers(-30 * (batch + 1), 30 * (batch + 1), size=(50, 2)))
        coords = coords[[tuple(c) not in truth for c in coords.tolist()]]
        ids = np.arange(len(truth), len(truth) + len(coords))
        index.set(coords, ids)
        truth.update({tuple(c): i for c, i in zip(coords.tolist(), ids.tolist())})
    queries = rng.integers(-250, 250, size=(2000, 2))
    want = np.array([truth.get(tuple(q), -1) for q in queries.tolist()])
    np.testing.assert_array_equal(index.get(queries), want)
    np.testing.assert_array_equal(index.get(queries.reshape(40, 50, 2)), want.reshape(40, 50))


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_face_anchors_are_the_placed_cells_of_the_faces_at_the_nodes(lattice):
    """Growth.face_anchors against numpy's row-unique of every (node - corner offset) pair, kept
    where a placed node is, on a random patch of nodes (some dropped) and a random subset of them;
    the faces of those cells with every corner placed are the faces at the nodes, each once."""
    rng = np.random.default_rng(5)
    growth = Growth(lattice, device="cpu", capacity=8)
    coords = unique_coords(rng.integers(-6, 7, size=(120, 2)))
    ids = growth.add(coords, 0, 1.0)
    growth.place(ids, rng.normal(size=(len(ids), 3)), NODE_FIXED)
    growth.set_state(rng.choice(ids, 15, replace=False), NODE_UNBORN)
    offsets = np.unique(lattice.cell_faces(np.zeros((1, 2), dtype=np.int64)).reshape(-1, 2), axis=0)
    for pick in (ids, rng.choice(ids, 25, replace=False), np.concatenate([ids[:5], ids[:5]])):
        cells = np.unique((growth.coords[pick][:, None] - offsets[None]).reshape(-1, 2), axis=0)
        want = growth.placed(cells)
        got = growth.face_anchors(pick)
        np.testing.assert_array_equal(got, np.sort(want[want >= 0]))
        members = growth.placed(lattice.cell_faces(growth.coords[got]))
        faces = {tuple(f) for f in members[(members >= 0).all(axis=1)].tolist()}
        every = growth.placed(lattice.cell_faces(cells))  # the old way: every cell, placed or not
        assert faces == {tuple(f) for f in every[(every >= 0).all(axis=1)].tolist()}
        at = set(pick.tolist())
        assert faces >= {tuple(f) for f in every.tolist() if min(f) >= 0 and at & set(f)}


@pytest.mark.parametrize("k", [1, 2, 5, 37])
def test_ring_k_is_the_6k_cells_k_steps_out_walked_counter_clockwise_from_k_0(k):
    ring = HexLattice.ring_coords(k)
    assert ring.shape == (6 * k, 2) and ring.dtype == np.int64
    np.testing.assert_array_equal(ring[0], [k, 0])
    assert (HexLattice.steps(ring, np.zeros(2, np.int64)) == k).all()
    assert len(unique_coords(ring)) == 6 * k
    step = np.diff(np.vstack([ring, ring[:1]]), axis=0)  # round the ring, back to the start
    assert (HexLattice.steps(step, np.zeros(2, np.int64)) == 1).all()
    planar = HexLattice.planar(ring)
    after = np.roll(planar, -1, axis=0)
    assert (planar[:, 0] * after[:, 1] - planar[:, 1] * after[:, 0] > 0).all()  # counter-clockwise
