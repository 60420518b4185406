"""Spacing the boundary nodes of a trimmed grid along the boundary (warpgrid.boundary.spacing)."""

import itertools

import numpy as np
import pytest
from boundary_cases import signed_areas, squares, surface_named

import warpgrid as wg
from warpgrid.boundary.spacing import _chain_cost, _distances, nearest_gap, rod_cost, space_boundary
from warpgrid.grid import Grid, rod_lengths
from warpgrid.quality import fit_rod_types, rod_schedule


def test_a_rod_costs_one_off_the_tolerance_a_quarter_off_each_wider_one_and_its_error():
    R, mu = 2.0, 0.01
    length = np.array([2.0, 2.009, 1.98, 2.04, 1.93, 2.5])
    cost = rod_cost(length, 2.0, mu, R)
    error_part = 1e-3 * np.minimum(np.abs(length - 2.0) / R, 1.0)
    np.testing.assert_allclose(cost - error_part, [0, 0, 1, 1.25, 1.5, 1.75])
    # with types: one more off every type's nominal (1.93 is a type here, 2.5 is not)
    typed = rod_cost(length, 2.0, mu, R, np.array([1.5, 1.93]))
    np.testing.assert_allclose(typed - cost, [1, 1, 1, 1, 0, 1])


def test_nearest_gap_is_the_distance_to_the_nearest_nominal():
    nominal = np.array([1.0, 1.5, 2.0])
    length = np.array([0.2, 1.2, 1.3, 1.75, 2.6])
    np.testing.assert_allclose(nearest_gap(length, nominal), [0.8, 0.2, 0.2, 0.25, 0.6])
    np.testing.assert_allclose(nearest_gap(length, np.array([1.5])), np.abs(length - 1.5))
    assert np.isinf(nearest_gap(length, np.zeros(0))).all()


def test_distances_are_the_pairwise_ones_and_batch_over_leading_axes():
    """One matrix product per pair of candidate sets, or per leading index of a stack of them (the
    rods along the boundary priced in one batch): the same figures as numpy's pairwise norms."""
    rng = np.random.default_rng(5)
    p, q = rng.normal(size=(4, 6, 3)) + 100.0, rng.normal(size=(4, 7, 3)) + 100.0
    expected = np.linalg.norm(p[:, :, None] - q[:, None], axis=-1)
    np.testing.assert_allclose(_distances(p, q), expected, rtol=0, atol=1e-9)
    for k in range(4):
        np.testing.assert_array_equal(_distances(p[k], q[k]), _distances(p, q)[k])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_chain_program_finds_the_cheapest_placement(seed):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(2, 5, size=4)
    unary = [rng.random(n) for n in sizes]
    pair = [rng.random((a, b)) for a, b in zip(sizes[:-1], sizes[1:])]
    pair[1][0, :] = np.inf  # a forbidden pair of placements

    def total(pick):
        return sum(u[k] for u, k in zip(unary, pick)) + sum(p[a, b] for p, a, b in zip(pair, pick[:-1], pick[1:]))

    best = min(itertools.product(*[range(n) for n in sizes]), key=total)
    cost, pick = _chain_cost(unary, pair)
    assert tuple(pick) == best
    assert cost == pytest.approx(total(best))


def edge_grid(xs, R=2.0, rest=None):
    """Boundary nodes at x = xs along the bottom edge y = -1 of a 10 x 2 plate (its corners at
    x = -5 and 5 among them), joined by boundary rods of rest `rest` (default R), one triangle per
    rod to a held node above (so faces fold if nodes pass each other)."""
    xs = np.asarray(xs, dtype=float)
    n = len(xs)
    nodes = np.concatenate([np.stack([xs, np.full(n, -1.0), np.zeros(n)], 1),
                            [[0.5 * (a + b), 0.9, 0.0] for a, b in zip(xs[:-1], xs[1:])]])
    rods = [(k, k + 1) for k in range(n - 1)]
    faces = [(k, k + 1, n + k) for k in range(n - 1)]
    grid = Grid(nodes=nodes, rods=rods, faces=faces, R=R, boundary_rods=[True] * len(rods),
                rod_rest=np.full(len(rods), R if rest is None else rest), meta={"trim": {"merge": 0.3}})
    return grid, squares(-5.0, 5.0, 10)


def test_boundary_nodes_slide_to_rods_of_length_R_between_fixed_corners():
    plate = squares(-5.0, 5.0, 10)
    plate = wg.Surface(plate.vertices * [1.0, 0.2, 1.0], plate.faces)  # 10 x 2, corners at (+-5, +-1)
    grid, _ = edge_grid([-5.0, -2.6, -1.3, 1.4, 2.7, 5.0])
    spaced, info = space_boundary(grid, plate, tolerance=0.01)
    x = spaced.nodes
    np.testing.assert_allclose(x[[0, 5]], grid.nodes[[0, 5]])  # the corners stay
    np.testing.assert_allclose(x[:6, 1:], grid.nodes[:6, 1:], atol=1e-9)  # still on the edge y = -1
    np.testing.assert_allclose(rod_lengths(x, spaced.rods), 2.0, atol=0.01)  # every rod within 1 cm of R
    np.testing.assert_array_equal(x[6:], grid.nodes[6:])  # the inside nodes are held
    assert info["on_target"] == [0, 5] and info["undone"] == 0
    assert np.all(np.diff(x[:6, 0]) > 0)  # in order along the edge


def test_rod_types_as_a_target_put_rods_off_their_target_into_one_type():
    """Five rods between corners 10 m apart, none able to reach its target: they end in one type
    of 2 m (two of them start there), where the schedule had four types."""
    plate = squares(-5.0, 5.0, 10)
    plate = wg.Surface(plate.vertices * [1.0, 0.2, 1.0], plate.faces)
    grid, _ = edge_grid([-5.0, -3.0, -1.0, 1.3, 2.85, 5.0], rest=100.0)
    assert rod_schedule(grid, 0.01).types == 4
    typed, rounds = fit_rod_types(grid, plate, 0.01)
    assert rod_schedule(typed, 0.01).types == 1
    assert rounds and rounds[0]["types_before"] == 4 and rounds[-1]["types_after"] == 1
    assert rounds[0]["moved"] == 3  # the three rods off the 2 m type joined it
    np.testing.assert_allclose(rod_lengths(typed.nodes, typed.rods), 2.0, atol=0.01)


def footprint_disc():
    angles = np.linspace(0.0, 2 * np.pi, 181)[:-1]
    footprint = np.stack([6.0 * np.cos(angles), 6.0 * np.sin(angles)], axis=1)
    return wg.Surface.height_field(lambda x, y: 0.0 * x, (-6.0, 6.0), (-6.0, 6.0), footprint=footprint)


SURFACES = {"disc": footprint_disc, "square": lambda: surface_named("square"), "holed": lambda: surface_named("holed")}


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_a_spaced_trimmed_grid_stays_on_the_boundary_unfolded_and_covering(name):
    surface = SURFACES[name]()
    grid = wg.pbpm(surface, 1.0, center=[-3.3, 0.2, 0.0], rod_tolerance=None, objective="squared")
    spaced, info = space_boundary(grid, surface, tolerance=0.01)
    rods = grid.rods
    ends = np.unique(rods[grid.boundary_rods].ravel())
    moved = np.flatnonzero(np.any(spaced.nodes != grid.nodes, axis=1))
    assert set(moved) <= set(ends.tolist()) and info["slid"] == len(moved) > 0  # only boundary nodes move
    np.testing.assert_allclose(surface.distance_to_boundary(spaced.nodes[ends]), 0.0, atol=1e-6)
    for corner in [c for c in grid.nodes[ends] if _is_corner(c, name)]:
        assert np.min(np.linalg.norm(spaced.nodes - corner, axis=1)) < 1e-12  # corners stay
    for faces in (spaced.faces, spaced.boundary_faces):
        assert (signed_areas(spaced.nodes, faces) > 0).all()
    short = min(0.3, rod_lengths(grid.nodes, rods).min())
    assert rod_lengths(spaced.nodes, rods).min() >= short - 1e-9
    before, after = info["on_target"]
    assert after > before
    assert wg.evaluate(spaced, surface).coverage >= wg.evaluate(grid, surface).coverage - 0.002


def _is_corner(point, name):
    corners = {"disc": [], "square": [(x, y) for x in (-5, 5) for y in (-5, 5)],
               "holed": [(x, y) for x in (-6, 6, -2, 2) for y in (-6, 6, -2, 2) if (abs(x) == abs(y))]}[name]
    return any(np.hypot(point[0] - x, point[1] - y) < 1e-6 for x, y in corners)
