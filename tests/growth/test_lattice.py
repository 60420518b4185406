"""Lattice bookkeeping (warpgrid.growth.lattice): the coordinate index, 1-D coordinate keys and
the cells as link steps, against plain numpy on small random inputs."""

import numpy as np
import pytest

from warpgrid.growth import HexLattice, QuadLattice
from warpgrid.growth.lattice import LatticeIndex, cell_steps, coord_keys, face_walks, unique_coords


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
    held = np.array(list(truth), dtype=np.int64)  # every query within the table
    np.testing.assert_array_equal(index.get(held[::-1]), np.array(list(truth.values()))[::-1])
    for at in (queries, held):  # around: the queries at offsets from each row, within the table and not
        offsets = rng.integers(-3, 4, size=(7, 2))
        np.testing.assert_array_equal(index.around(at, offsets), index.get(at[None] + offsets[:, None]))


def test_cell_steps_walk_the_links_to_the_cells_and_faces_at_a_node():
    """lattice.cell_steps against the offsets it names: from a node to the anchor node - o_k, from
    the anchor to corner o_k and to each face's corners (cell_faces); none for the quad lattice."""
    to_anchor, to_corner, faces = cell_steps(HexLattice)
    vector = np.vstack([HexLattice.directions, [[0, 0]]])  # direction -1: the node itself
    offsets = unique_coords(HexLattice.cell_faces(np.zeros((1, 2), dtype=np.int64)))
    np.testing.assert_array_equal(vector[to_anchor], -offsets)
    np.testing.assert_array_equal(vector[to_corner], offsets)
    np.testing.assert_array_equal(vector[faces], HexLattice.cell_faces(np.zeros((1, 2), dtype=np.int64)))
    with pytest.raises(ValueError, match="QuadLattice"):
        cell_steps(QuadLattice)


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


@pytest.mark.parametrize("lattice", [HexLattice, QuadLattice])
def test_face_walks_reach_each_face_corner_through_corners_of_the_same_face(lattice):
    walks = face_walks(lattice)
    faces = lattice.cell_faces(np.zeros((1, 2), dtype=np.int64))
    vector = np.vstack([lattice.directions, [[0, 0]]])  # direction -1: no step
    np.testing.assert_array_equal(vector[walks[..., 0]] + vector[walks[..., 1]], faces)
    two = walks[..., 1] >= 0
    for f, c in zip(*np.nonzero(two)):
        assert vector[walks[f, c, 0]].tolist() in faces[f].tolist()
    assert two.any() == (lattice is QuadLattice)


def test_insert_stores_free_distinct_coordinates_or_names_the_first_clash():
    index = LatticeIndex()
    assert index.insert(np.array([[0, 0], [40, -3]]), np.array([0, 1])) == -1  # grows to hold (40, -3)
    np.testing.assert_array_equal(index.get(np.array([[40, -3], [0, 0], [1, 1]])), [1, 0, -1])
    assert index.insert(np.array([[5, 5], [40, -3], [0, 0]]), np.array([2, 3, 4])) == 1
    assert index.insert(np.array([[5, 5], [6, 6], [5, 5]]), np.array([2, 3, 4])) == 0
    np.testing.assert_array_equal(index.get(np.array([[5, 5], [6, 6], [40, -3]])), [-1, -1, 1])
