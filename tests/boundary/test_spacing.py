"""Spacing the boundary nodes of a trimmed grid along the boundary (warpgrid.boundary.spacing)."""

import itertools

import numpy as np
import pytest
from boundary_cases import signed_areas, squares, surface_named

import warpgrid as wg
from warpgrid.boundary.spacing import OffTypes, _chain_cost, nearest_gap, rod_cost, space_boundary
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


@pytest.mark.parametrize("tolerance", [0.0, 0.01, 0.0333])
def test_a_rods_cost_adds_its_steps_at_once_as_one_by_one(tolerance):
    """rod_cost adds the quarters of the wider tolerances a rod is outside at once: bit for bit the
    sum of 1 and each quarter added one by one, on random lengths and on every switch point and
    its float neighbours (with and without types)."""
    from warpgrid.boundary.spacing import ERROR_WEIGHT, WIDER, WIDER_WEIGHT

    R, rest = 2.0, 2.0
    rng = np.random.default_rng(3)
    switches = rest + np.outer([-1, 1], [tolerance * w for w in (1.0, *WIDER)]).ravel()
    length = np.concatenate([rng.uniform(0.5, 3.5, 4000), switches, np.nextafter(switches, 0.0),
                             np.nextafter(switches, 9.0), [rest, np.inf, 3.0 * R, 0.0]])
    types = np.array([1.93, 2.2])
    for typed in (None, types):
        error = np.abs(length - rest)
        plain = (error > tolerance) + ERROR_WEIGHT * np.minimum(error / R, 1.0)
        for wider in WIDER:
            plain = plain + WIDER_WEIGHT * (error > wider * tolerance)
        if typed is not None:
            plain = plain + (nearest_gap(length, typed) > tolerance)
        np.testing.assert_array_equal(rod_cost(length, rest, tolerance, R, typed), plain)
        np.testing.assert_array_equal(rod_cost(length.reshape(-1, 2), rest, tolerance, R, typed), plain.reshape(-1, 2))


def test_nearest_gap_is_the_distance_to_the_nearest_nominal():
    nominal = np.array([1.0, 1.5, 2.0])
    length = np.array([0.2, 1.2, 1.3, 1.75, 2.6])
    np.testing.assert_allclose(nearest_gap(length, nominal), [0.8, 0.2, 0.2, 0.25, 0.6])
    np.testing.assert_allclose(nearest_gap(length, np.array([1.5])), np.abs(length - 1.5))
    assert np.isinf(nearest_gap(length, np.zeros(0))).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_chain_program_finds_the_cheapest_placement(seed):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(2, 5, size=4)
    unary = [rng.random(n) for n in sizes]
    pair = [rng.random((b, a)) for a, b in zip(sizes[:-1], sizes[1:])]  # a row per candidate of the later node
    pair[1][:, 0] = np.inf  # a forbidden pair of placements

    def total(pick):
        return sum(u[k] for u, k in zip(unary, pick)) + sum(p[b, a] for p, a, b in zip(pair, pick[:-1], pick[1:]))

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


def test_off_types_answers_as_the_nearest_gap_does_even_on_the_switch_points():
    """OffTypes against nearest_gap on random lengths, every switch point and its float neighbours;
    one OffTypes asked again and again keeps and widens its table of bins (down and up, past its
    size limit too) and still answers the same."""
    rng = np.random.default_rng(4)
    mu = 0.01
    nominal = np.sort(rng.uniform(1.5, 2.5, size=12))
    switches = np.concatenate([nominal - mu, nominal + mu])
    length = np.concatenate([rng.uniform(1.0, 3.0, size=20000), switches, np.nextafter(switches, 0.0),
                             np.nextafter(switches, 9.0), nominal])
    kept = OffTypes(nominal, mu)
    for lengths in (length, length.reshape(-1, 2)[:, ::-1], length[:1], np.full(5, 2.0), length[length > 2.2],
                    np.concatenate([length, [0.0, 0.5]]), length * 20.0, np.array([np.inf, 2.0])):
        expected = nearest_gap(lengths, nominal) > mu
        np.testing.assert_array_equal(OffTypes(nominal, mu)(lengths), expected)
        np.testing.assert_array_equal(kept(lengths), expected)
    assert OffTypes(np.zeros(0), mu)(length).all()


def test_a_run_is_placed_where_the_cheapest_of_all_placements_is():
    """_place_run, which prices every rod over all candidate pairs at once, against trying every
    combination of candidates and pricing each rod by itself: rods along the run, to held nodes,
    a second rod between two nodes, and one across the run (priced with its far end held). Each
    kind of rod changes the best placement here, so dropping any kind would fail."""
    from warpgrid.boundary.classify import BoundaryLoops
    from warpgrid.boundary.spacing import MOVE_WEIGHT, _place_run, _Pricing, _RunRods, _runs

    plate = squares(-5.0, 5.0, 10)
    plate = wg.Surface(plate.vertices * [1.0, 0.2, 1.0], plate.faces)
    grid, _ = edge_grid([-5.0, -3.05, -0.9, 1.1, 3.05, 5.0])
    x = grid.nodes
    rods = np.concatenate([grid.rods, [[1, 6], [7, 2], [3, 8], [2, 3], [1, 3]]])
    kinds = {"chain": (1, 2, 3), "held": (0, 4, 5, 6, 7), "double": (8,), "across": (9,)}
    fixed = np.zeros(len(x), bool)
    fixed[[0, 5]] = True
    (run,) = _runs(BoundaryLoops(plate, 60.0, 0.5), x, np.arange(6), fixed)
    rng = np.random.default_rng(5)
    rests = np.concatenate([grid.rod_rest, rng.uniform(1.8, 2.3, 3), [2.0 + rng.uniform(-0.1, 0.1)],
                            [4.0 + rng.uniform(0.0, 0.2)]])
    cands = [s + np.sort(rng.choice(np.arange(-0.12, 0.121, 0.03), size=5, replace=False)) for s in run.arc]
    for types in (None, [np.array([2.0]), np.array([1.31, 2.4])]):
        pricing = _Pricing(x, rods, rests, (np.arange(len(rods)) < len(grid.rods)).astype(np.int64), 2.0, 0.3, types)

        def total(arcs, skip=(), pricing=pricing):
            if np.any(np.diff(arcs) < 0.3):
                return np.inf
            at = x.copy()
            at[run.nodes] = run.loop.point(np.asarray(arcs))
            far = at.copy()
            far[3] = x[3]  # the rod across the run (1-3) is priced with node 3 held
            cost = MOVE_WEIGHT * np.abs(np.asarray(arcs) - run.arc).sum() / 2.0
            for e, (i, j) in enumerate(rods):
                p = far if (i, j) == (1, 3) else at
                if e not in skip:
                    cost += pricing.cost(np.array([np.linalg.norm(p[i] - p[j])]), np.array([e]), 0.02)[0]
            return cost

        best = min(itertools.product(*cands), key=total)
        np.testing.assert_allclose(_place_run(run, _RunRods.of(run, rods), np.array(cands), pricing, 0.02), best)
        if types is None:
            for kind, skip in kinds.items():
                assert min(itertools.product(*cands), key=lambda a, s=skip: total(a, s)) != best, kind


def test_held_rods_add_to_their_nodes_in_order_as_np_add_at_does():
    """_Pricing.add_held adds a node's rods to held nodes a round of distinct nodes at a time: bit
    for bit np.add.at of the costs at the numpy norms (a node with one rod, two, five, none)."""
    from types import SimpleNamespace

    from warpgrid.boundary.spacing import _Pricing, _RunRods

    rng = np.random.default_rng(8)
    x = rng.uniform(-3.0, 3.0, (30, 3))
    at = np.array([0, 1, 1, 3, 3, 3, 3, 3, 6, 1, 0])  # run nodes 0..6 (node k is grid node k)
    rods = np.stack([at, 10 + np.arange(len(at))], axis=1)
    rods[1::2] = rods[1::2, ::-1]  # either end may be the run's
    run = SimpleNamespace(nodes=np.arange(7), closed=False)
    for types in (None, [np.array([2.5, 4.0]), np.array([3.0])]):
        pricing = _Pricing(x, rods, rng.uniform(1.0, 5.0, len(rods)), np.zeros(len(rods), dtype=np.int64), 2.0,
                           0.3, types)
        points = rng.uniform(-3.0, 3.0, (7, 5, 3))
        unary = rng.random((7, 5))
        expected = unary.copy()
        length = np.linalg.norm(points[at] - x[10 + np.arange(len(at))][:, None], axis=2)
        np.add.at(expected, at, pricing.cost(length, np.arange(len(at)), 0.05))
        pricing.add_held(unary, points, _RunRods.of(run, rods), 0.05)
        np.testing.assert_array_equal(unary, expected)


def test_a_loop_point_is_the_plain_formula_bit_for_bit():
    """_Loop.point takes np.mod only of positions outside the loop's length: the same points as
    the formula written plainly, for positions inside, on vertices, at 0 and the length, below
    and beyond."""
    from warpgrid.boundary.spacing import _Loop

    rng = np.random.default_rng(9)
    P = np.cumsum(rng.normal(size=(20, 3)), axis=0)
    D = np.roll(P, -1, axis=0) - P
    loop = _Loop.__new__(_Loop)
    loop.P, loop.D = P, D
    loop.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(D, axis=1))])
    loop.length = float(loop.arc[-1])
    s = np.concatenate([rng.uniform(-loop.length, 2.0 * loop.length, 500), loop.arc, -loop.arc, [0.0, -0.0]])

    def plainly(s):
        s = np.mod(s, loop.length)
        k = np.clip(np.searchsorted(loop.arc, s, side="right") - 1, 0, len(P) - 1)
        t = (s - loop.arc[k]) / np.maximum(loop.arc[k + 1] - loop.arc[k], 1e-300)
        return P[k] + t[..., None] * D[k]

    for positions in (s, s[(s > 0) & (s < loop.length)], s.reshape(-1, 2)):
        got, want = loop.point(positions), plainly(positions)
        assert got.shape == want.shape
        assert got.tobytes() == want.tobytes()  # bit for bit, signed zeros too


def test_a_closed_run_picks_as_solving_it_twice_does():
    """_pick_closed spares the second solve where the open one answers it: on small integer costs
    (ties everywhere), with forbidden pairs and a gap the closing rod must keep, it picks exactly
    as the two solves written plainly do, on instances of every kind: the open chain wins again,
    every open path starts at the held candidate (the closing rod picks another last one), and
    neither (the second solve runs)."""
    from types import SimpleNamespace

    from warpgrid.boundary.spacing import _pick_closed

    def plainly(run, arcs, unary, pair, closing, gap):
        _, open_pick = _chain_cost(unary, pair)
        c0 = open_pick[0]
        first = np.full(len(unary[0]), np.inf)
        first[c0] = unary[0][c0]
        last = np.where(arcs[0, c0] + run.loop.length - arcs[-1] < gap, np.inf, unary[-1] + closing[c0])
        return _chain_cost([first, *unary[1:-1], last], pair)[1], open_pick

    def coalesced(unary, pair, c0):  # every best open path to the last node starts at c0
        starts = [{a} for a in range(len(unary[0]))]
        total = np.array(unary[0])
        for k in range(1, len(unary)):
            through = pair[k - 1] + total  # a row per candidate of node k
            best = through.argmin(axis=1)
            starts = [starts[best[j]] for j in range(len(best))]
            total = through.min(axis=1) + unary[k]
        return all(s == {c0} for s in starts)

    kinds = {"open wins": 0, "coalesced": 0, "solved": 0}
    for seed in range(300):
        rng = np.random.default_rng(seed)
        K, S = int(rng.integers(3, 7)), int(rng.integers(2, 5))
        unary = rng.integers(0, 3, (K, S)).astype(float)
        pair = rng.integers(0, 3, (K - 1, S, S)).astype(float)
        pair[rng.random(pair.shape) < 0.15] = np.inf
        closing = rng.integers(0, 4, (S, S)).astype(float)  # a row per candidate of the first node
        arcs = np.sort(rng.uniform(0.0, 10.0, (K, S)), axis=0)
        run = SimpleNamespace(loop=SimpleNamespace(length=10.0 + rng.uniform(0.0, 2.0)))
        expected, open_pick = plainly(run, arcs, list(unary), pair, closing, 1.0)
        assert _pick_closed(run, arcs, list(unary), pair, closing, 1.0) == expected
        kind = ("open wins" if expected == open_pick else
                "coalesced" if coalesced(unary, pair, open_pick[0]) else "solved")
        kinds[kind] += 1
    assert min(kinds.values()) > 10, kinds


@pytest.mark.parametrize("closed, limit", [(False, 0.45), (True, 0.45), (True, 5.0)])
def test_candidates_are_each_nodes_grid_points_within_its_limits(closed, limit):
    """_candidates, all nodes at once, against filtering each node's grid by itself: the same
    positions in the same order, NaN-padded to the longest row, and a node left none keeps its
    centre (nodes near the run's ends lose candidates to the gap; the last one all of them); with
    a limit none reaches, every node's whole grid."""
    from types import SimpleNamespace

    from warpgrid.boundary.spacing import _candidates

    rng = np.random.default_rng(7)
    arc = np.sort(rng.uniform(1.0, 9.0, 12))
    run = SimpleNamespace(arc=arc, lo=0.0, hi=float(arc[-1]) - 0.2, closed=closed)
    centre = arc + rng.uniform(-0.2, 0.2, len(arc))
    reach, step, gap = 0.6, 0.07, 0.3
    offsets = np.arange(-np.floor(reach / step), np.floor(reach / step) + 1) * step
    rows = []
    for s, s0 in zip(centre, arc):
        c = s + offsets
        c = c[np.abs(c - s0) <= limit + 1e-12]
        if not closed:
            c = c[(c > run.lo + gap) & (c < run.hi - gap)]
        rows.append(c if len(c) else np.array([s]))
    expected = np.full((len(rows), max(len(c) for c in rows)), np.nan)
    for k, c in enumerate(rows):
        expected[k, :len(c)] = c
    assert closed or len(rows[-1]) == 1
    np.testing.assert_array_equal(_candidates(run, centre, reach, step, limit, gap), expected)


def test_fitting_rod_types_keeps_the_plain_rounds_grids_and_history():
    """fit_rod_types groups each grid once, measures again only the rods at boundary nodes and makes
    one grid at the end: the same nodes, bit for bit, and the same history as the rounds written
    plainly (every rod measured, grouped and placed afresh each round)."""
    from warpgrid.quality.schedule import rod_types, type_nominals

    def plainly(grid, surface, tolerance, rounds=3):
        history = []
        for _ in range(rounds):
            lengths, flags = rod_lengths(grid.nodes, grid.rods), grid.boundary_rods
            before_type, before_nominal, _ = rod_types(lengths, flags, tolerance)
            aimed = type_nominals(lengths, flags, tolerance)
            moved_grid, _ = space_boundary(grid, surface, tolerance=tolerance, types=aimed)
            after_type, after_nominal, _ = rod_types(rod_lengths(moved_grid.nodes, moved_grid.rods), flags, tolerance)
            if len(after_nominal) >= len(before_nominal):
                break
            moved = np.abs(after_nominal[after_type] - before_nominal[before_type]) > tolerance
            history.append({"types_before": len(before_nominal), "types_after": len(after_nominal),
                            "moved": int(moved.sum()), "aimed": int(len(aimed[0]) + len(aimed[1]))})
            grid = moved_grid
        return grid, history

    rounds_seen = 0
    for name in ("disc", "holed"):
        surface = SURFACES[name]()
        grid = wg.pbpm(surface, 1.0, center=[-3.3, 0.2, 0.0], rod_tolerance=None, objective="squared")
        grid, _ = space_boundary(grid, surface, tolerance=0.01)
        for tolerance in (0.01, 0.03):
            typed, history = fit_rod_types(grid, surface, tolerance)
            expected, expected_history = plainly(grid, surface, tolerance)
            np.testing.assert_array_equal(typed.nodes, expected.nodes)
            assert history == expected_history
            rounds_seen += len(history)
    assert rounds_seen >= 2
