"""The rod schedule: the fewest length types (checked against brute force), every rod within
tolerance of its type, boundary rods apart, node types by valence and angles, and the CSV files."""

import csv
from types import SimpleNamespace

import meshes
import numpy as np
import pytest

from warpgrid.quality import rod_schedule
from warpgrid.quality.figures import TOLERANCE_SLACK
from warpgrid.quality.schedule import angle_signatures, length_types


def set_partitions(items):
    """Every partition of a list into non-empty blocks (Bell(n) of them)."""
    if not items:
        yield []
        return
    first, rest = items[0], items[1:]
    for partition in set_partitions(rest):
        for k in range(len(partition)):
            yield partition[:k] + [[first, *partition[k]]] + partition[k + 1:]
        yield [[first], *partition]


def fewest_types_brute_force(lengths, tolerance):
    """The fewest blocks of any partition (not only runs of the sorted lengths) in which every block
    has a nominal within tolerance of all its members, i.e. spans at most 2 tolerance (with the
    schedule's nanometre slack)."""
    width = 2.0 * tolerance + TOLERANCE_SLACK
    return min(len(p) for p in set_partitions(list(lengths))
               if all(max(block) - min(block) <= width for block in p))


def test_set_partitions_counts_bell_numbers():
    assert [sum(1 for _ in set_partitions(list(range(n)))) for n in range(7)] == [1, 1, 2, 5, 15, 52, 203]


@pytest.mark.parametrize("seed", range(40))
def test_length_types_are_optimal_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    tolerance = float(rng.choice([0.0, 0.005, 0.01, 0.03]))
    # lengths on a coarse 5 mm grid around 2 m, so ties and exact 2 mu spans occur often
    lengths = 2.0 + 0.005 * rng.integers(-8, 9, n)
    labels, nominal = length_types(lengths, tolerance)
    assert len(nominal) == fewest_types_brute_force(lengths, tolerance)
    assert np.all(np.abs(lengths - nominal[labels]) <= tolerance + TOLERANCE_SLACK)
    assert np.all(np.diff(nominal) > 0)  # numbered by increasing nominal


def greedy_types(lengths, tolerance):
    """The greedy of length_types written plainly: the shortest ungrouped length starts a type
    that takes every length up to it + 2 tolerance (+ slack), one type at a time."""
    order = np.argsort(lengths, kind="stable")
    labels, nominal, start = np.empty(len(lengths), dtype=np.int64), [], 0
    while start < len(order):
        end = start
        while end < len(order) and lengths[order[end]] <= lengths[order[start]] + 2.0 * tolerance + TOLERANCE_SLACK:
            end += 1
        labels[order[start:end]] = len(nominal)
        nominal.append(0.5 * (lengths[order[start]] + lengths[order[end - 1]]))
        start = end
    return labels, np.array(nominal)


@pytest.mark.parametrize("seed", range(6))
def test_length_types_groups_as_the_plain_greedy_does(seed):
    """The types' starts found by a search a type: the same labels and nominals, bit for bit, as
    taking one length at a time (lengths on a grid, so spans of exactly 2 mu occur)."""
    rng = np.random.default_rng(seed)
    tolerance = float(rng.choice([0.0, 0.005, 0.01]))
    lengths = np.concatenate([2.0 + 0.005 * rng.integers(-30, 31, 300), rng.uniform(1.0, 3.0, 300)])
    for kind in (float, np.float32):  # a float32 tolerance too: the sums stay float64
        labels, nominal = length_types(lengths, kind(tolerance))
        plain_labels, plain_nominal = greedy_types(lengths, kind(tolerance))
        np.testing.assert_array_equal(labels, plain_labels)
        np.testing.assert_array_equal(nominal, plain_nominal)


def test_length_types_hand_case():
    labels, nominal = length_types([2.0, 2.015, 2.03, 1.99, 2.5], 0.01)
    assert labels.tolist() == [0, 1, 1, 0, 2]
    np.testing.assert_allclose(nominal, [1.995, 2.0225, 2.5])
    assert length_types([], 0.01)[1].shape == (0,)


def test_schedule_keeps_boundary_rods_apart_and_within_tolerance():
    nodes, rods, tris = meshes.hex_patch(3, side=2.0)
    rng = np.random.default_rng(4)
    nodes = nodes + rng.normal(0.0, 0.02, nodes.shape)
    flagged = np.zeros(len(rods), dtype=bool)
    flagged[::7] = True
    grid = SimpleNamespace(nodes=nodes, rods=rods, faces=tris, boundary_rods=flagged)
    for mu in (0.0, 0.01, 0.03, 0.05):
        s = rod_schedule(grid, mu)
        lengths = np.linalg.norm(nodes[rods[:, 1]] - nodes[rods[:, 0]], axis=1)
        np.testing.assert_array_equal(s.lengths, lengths)
        assert np.all(np.abs(lengths - s.nominal[s.rod_type]) <= mu + TOLERANCE_SLACK)
        # a type is all boundary rods or all interior rods, interior types first
        np.testing.assert_array_equal(s.boundary[s.rod_type], flagged)
        assert not np.any(np.diff(s.boundary.astype(int)) < 0)
        # each kind has the fewest types: the 1-D greedy on its own rods
        assert s.interior_types == len(length_types(lengths[~flagged], mu)[1])
        assert s.boundary_types == len(length_types(lengths[flagged], mu)[1])
        np.testing.assert_array_equal(s.count, np.bincount(s.rod_type))
        for t in range(s.types):
            members = lengths[s.rod_type == t]
            assert (s.min_length[t], s.max_length[t]) == (members.min(), members.max())
    assert rod_schedule(grid, 0.05).types < rod_schedule(grid, 0.01).types


def test_perfect_lattice_has_one_rod_type_and_node_types_by_valence():
    nodes, rods, tris = meshes.hex_patch(2, side=2.0)
    s = rod_schedule(SimpleNamespace(nodes=nodes, rods=rods), 0.01)
    assert s.types == 1 and s.nominal[0] == pytest.approx(2.0)
    # hex patch of radius 2: 7 inner nodes of valence 6, 6 corners of valence 3, 6 edge nodes of valence 4
    assert sorted(zip(s.node_valence.tolist(), s.node_count.tolist())) == [(3, 6), (4, 6), (6, 7)]
    six = s.node_angles[int(np.flatnonzero(s.node_valence == 6)[0])]
    np.testing.assert_allclose(six, [60.0] * 6 + [120.0] * 6 + [180.0] * 3, atol=1e-9)


def test_angle_signatures_by_hand():
    # a right-angled corner with a diagonal: angles 45, 45, 90
    nodes = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    rods = np.array([[0, 1], [2, 0], [0, 3]])
    signatures = angle_signatures(nodes, rods)
    np.testing.assert_allclose(signatures[0], [45.0, 45.0, 90.0])
    assert all(len(s) == 0 for s in signatures[1:])  # valence 1


def test_node_types_respect_the_angle_tolerance():
    nodes, rods, _ = meshes.hex_patch(3, side=2.0)
    nodes = nodes + np.random.default_rng(8).normal(0.0, 0.03, nodes.shape)
    grid = SimpleNamespace(nodes=nodes, rods=rods)
    signatures = angle_signatures(nodes, rods)
    valence = np.bincount(rods.ravel(), minlength=len(nodes))
    for tol in (0.0, 0.5, 2.0, 10.0):
        s = rod_schedule(grid, 0.01, angle_tolerance=tol)
        for i, t in enumerate(s.node_type):
            assert s.node_valence[t] == valence[i]
            assert np.all(np.abs(signatures[i] - s.node_angles[t]) <= tol + TOLERANCE_SLACK)
    assert rod_schedule(grid, angle_tolerance=10.0).node_types < rod_schedule(grid, angle_tolerance=0.5).node_types


def test_schedule_csv_files(tmp_path):
    nodes, rods, _ = meshes.hex_patch(2, side=2.0)
    nodes[0, 2] += 0.5  # lift the centre: its six rods get 6 cm longer, a second type
    s = rod_schedule(SimpleNamespace(nodes=nodes, rods=rods), 0.01)
    rods_csv, types_csv = s.write_csv(tmp_path / "out")
    with rods_csv.open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["id", "node_i", "node_j", "length", "type"]
    assert [int(r["id"]) for r in rows] == list(range(len(rods)))
    np.testing.assert_array_equal([[int(r["node_i"]), int(r["node_j"])] for r in rows], rods)
    np.testing.assert_allclose([float(r["length"]) for r in rows], s.lengths, atol=5e-10)
    np.testing.assert_array_equal([int(r["type"]) for r in rows], s.rod_type)
    with types_csv.open() as f:
        types = list(csv.DictReader(f))
    assert list(types[0]) == ["type", "nominal", "count", "min", "max", "boundary"]
    assert len(types) == s.types == 2
    assert sum(int(t["count"]) for t in types) == len(rods)
    np.testing.assert_allclose([float(t["nominal"]) for t in types], s.nominal, atol=5e-10)


def test_bad_arguments():
    nodes, rods, _ = meshes.hex_patch(1)
    grid = SimpleNamespace(nodes=nodes, rods=rods)
    with pytest.raises(ValueError, match="tolerance must be"):
        rod_schedule(grid, -0.01)
    with pytest.raises(ValueError, match="angle_tolerance must be"):
        rod_schedule(grid, angle_tolerance=float("nan"))
    with pytest.raises(ValueError, match="boundary_rods must have shape"):
        rod_schedule(SimpleNamespace(nodes=nodes, rods=rods, boundary_rods=[True]))
