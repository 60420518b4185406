"""A front's relaxation: equilibrium reached, the graph and the step-by-step paths agree, seeds decide."""

import numpy as np
import pytest
import warp as wp
from energies import fixed_total

from warpgrid.growth import NODE_FIXED, NODE_FREE, Growth, HexLattice, Relaxer, RelaxSettings


def plane_mesh(device, size=20.0):
    v = np.array([[-size, -size, 0], [size, -size, 0], [size, size, 0], [-size, size, 0]], dtype=np.float32)
    f = np.array([0, 1, 2, 0, 2, 3], dtype=np.int32)
    return wp.Mesh(points=wp.array(v, dtype=wp.vec3, device=device), indices=wp.array(f, dtype=wp.int32, device=device))


def jittered_patch(device, rings=4, R=1.0, jitter=0.15, seed=0):
    """A hex patch on z = 0: the centre and ring 1 fixed where they belong, the outer rings free
    and jittered off their lattice positions."""
    growth = Growth(HexLattice, device=device, capacity=16)
    rng = np.random.default_rng(seed)
    fixed, free = [], []
    for k in range(rings + 1):
        coords = HexLattice.ring_coords(k)
        ids = growth.add(coords, k, R)
        x = np.zeros((len(coords), 3))
        x[:, :2] = HexLattice.planar(coords) * R
        if k > 1:
            x[:, :2] += rng.uniform(-jitter, jitter, size=(len(coords), 2)) * R
        growth.place(ids, x, NODE_FIXED if k <= 1 else NODE_FREE)
        (fixed if k <= 1 else free).append(ids)
    return growth, np.concatenate(fixed), np.concatenate(free)


def relax(device, *, seed=3, record=False, settings=None):
    growth, fixed, free = jittered_patch(device)
    mesh = plane_mesh(device)
    relaxer = Relaxer(growth, mesh, 1.0, np.array([[-20, -20, -1], [20, 20, 1.0]]), settings or RelaxSettings(),
                      seed=seed)
    seen = []
    result = relaxer.relax(free, np.concatenate([fixed, free]), round_index=2,
                           on_iteration=seen.append if record else None)
    return growth, result, relaxer, seen


def rod_errors(growth):
    alive, rods, rest, _ = growth.topology()
    x = growth.positions()[alive]
    return np.abs(np.linalg.norm(x[rods[:, 1]] - x[rods[:, 0]], axis=1) - rest)


def test_a_jittered_patch_relaxes_back_to_equal_rods(device):
    growth, result, _, _ = relax(device)
    assert result.converged and 0 < result.iterations < 400
    assert result.energy_end < 1e-3 * result.energy_start
    assert rod_errors(growth).max() < 0.01
    assert 0 < result.node_iterations <= result.iterations * 48  # 48 free nodes, some at rest early


def test_the_energy_total_kept_by_the_commits_is_the_sum_of_the_movers_energies(device):
    """The plateau test reads a total the commits keep up to date; after a round of a few hundred
    commits it is still the fixed-point sum of the movers' energies, as summing them afresh gives."""
    growth, result, relaxer, _ = relax(device)
    free = np.flatnonzero(growth.rounds[:growth.count] > 1)  # the movers: the jittered rings 2..4 (R = 1)
    assert relaxer.total.numpy()[0] == fixed_total(relaxer.node_energy.numpy()[free], 1.0)  # R = 1
    assert result.iterations > 10


def test_the_graph_and_the_step_by_step_paths_give_the_same_grid(device):
    a, ra, _, _ = relax(device)
    b, rb, _, seen = relax(device, record=True)
    assert seen == list(range(1, rb.iterations + 1))
    assert ra == rb
    np.testing.assert_array_equal(a.positions(), b.positions())


def test_the_seed_decides_and_repeats(device):
    a, ra, _, _ = relax(device, seed=5)
    b, rb, _, _ = relax(device, seed=5)
    c, _, _, _ = relax(device, seed=6)
    np.testing.assert_array_equal(a.positions(), b.positions())
    assert ra == rb
    assert not np.array_equal(a.positions(), c.positions())


def test_rounds_of_one_size_share_a_graph(device):
    growth, fixed, free = jittered_patch(device)
    relaxer = Relaxer(growth, plane_mesh(device), 1.0, np.array([[-20, -20, -1], [20, 20, 1.0]]), RelaxSettings(),
                      seed=0)
    for k in range(3):
        relaxer.relax(free, np.concatenate([fixed, free]), round_index=k)
    assert relaxer.graph_launches >= 3 and len(relaxer._rounds) == 1  # (more: a pause for new lists)


def test_rounds_of_any_split_within_one_launch_size_share_a_graph_and_match_the_eager_path(device):
    """Rounds of 70..120 movers (one launch size; colour classes of 23 to 40, so of two launch
    sizes; contexts of two) replay one graph, and each ends where the same round run eagerly ends."""
    subsets = [slice(0, 120), slice(50, 120), slice(0, 100)]
    grids = []
    for eager in (False, True):
        growth, fixed, free = jittered_patch(device, rings=6)
        relaxer = Relaxer(growth, plane_mesh(device), 1.0, np.array([[-20, -20, -1], [20, 20, 1.0]]),
                          RelaxSettings(), seed=0)
        for k, part in enumerate(subsets):
            context = np.concatenate([fixed, free]) if k != 1 else free
            relaxer.relax(free[part], context, round_index=k, on_iteration=(lambda _: None) if eager else None)
        grids.append(growth.positions())
        if not eager:
            assert len(relaxer._rounds) == 1 and relaxer.graph_launches >= 3
    np.testing.assert_array_equal(grids[0], grids[1])


def test_a_relaxer_follows_its_context_past_a_launch_size_as_a_new_one_does(device):
    """Rounds of one launch size whose context outgrows the context buffers (past 256 nodes): the
    recorded prologue launches follow the new buffers, so the round lists the same neighbours
    (lists long enough to hold the second ring of each node) and ends where it ends on a fresh
    relaxer."""
    settings = RelaxSettings(overlap=0.9, skin=1.0)
    results = []
    for fresh in (False, True):
        growth, fixed, free = jittered_patch(device, rings=10)
        make = lambda growth=growth: Relaxer(growth, plane_mesh(device), 1.0,  # noqa: E731
                                             np.array([[-20, -20, -1], [20, 20, 1.0]]), settings, seed=0)
        relaxer = make()
        rounds = growth.rounds[:growth.count]
        ring9, near = np.flatnonzero(rounds == 9), np.flatnonzero(rounds >= 8)
        relaxer.relax(ring9, near, round_index=0)
        everyone = np.concatenate([fixed, free])
        assert len(everyone) > 256 >= len(near)
        relaxer = make() if fresh else relaxer
        relaxer.relax(ring9, everyone, round_index=1)
        count = relaxer.node_near_count.numpy()[ring9]
        lists = [sorted(row[:c]) for row, c in zip(relaxer.node_near.numpy()[ring9], count, strict=True)]
        results.append((growth.positions(), lists))
    assert sum(len(row) for row in results[1][1]) > len(ring9)  # the lists hold nodes
    np.testing.assert_array_equal(results[0][0], results[1][0])
    assert results[0][1] == results[1][1]


@pytest.mark.parametrize("bad", [{"eta": 0.6}, {"check_every": 0}, {"check_every": 64}, {"patience": 0},
                                 {"skin": 0.0}, {"still": -1.0}, {"rod_tolerance": 0.0}, {"scale": 0.0},
                                 {"band": -0.1}, {"spread": -1.0}, {"cut_weight": 1.5}, {"cut_weight": -0.1}])
def test_settings_out_of_range_are_refused(bad):
    with pytest.raises(ValueError, match="out of range"):
        RelaxSettings(**bad)


def test_an_unknown_objective_is_refused():
    with pytest.raises(ValueError, match="objective"):
        RelaxSettings(objective="cubic")


def test_the_tolerance_objective_relaxes_a_patch_into_the_tolerance(device):
    """A jittered planar patch (whose rods can all be exact) ends with every rod within the
    tolerance, and most near the band where they cost nothing (half the tolerance: the objective
    stops pulling a rod once it is in)."""
    settings = RelaxSettings(objective="tolerance", rod_tolerance=0.01)
    growth, result, _, _ = relax(device, settings=settings)
    errors = rod_errors(growth)
    assert result.converged and result.energy_end < 1e-3 * result.energy_start
    assert errors.max() <= 0.01
    assert np.mean(errors <= 0.006) > 0.9


def test_one_node_at_a_time_reaches_the_same_equilibrium(device):
    growth, result, relaxer, _ = relax(device, settings=RelaxSettings(one_at_a_time=True))
    parallel, presult, _, _ = relax(device)
    assert relaxer.graph_launches == 0  # launched one node at a time, not as a graph
    assert result.converged and presult.converged
    assert rod_errors(growth).max() < 0.01 and rod_errors(parallel).max() < 0.01
    assert not np.array_equal(growth.positions(), parallel.positions())


def test_the_final_settings_are_longer_and_finer():
    """A final relaxation runs longer; the squares' plateau test is finer, the tolerance
    objective's standstill finer and its plateau test coarser; nothing else changes."""
    squares = RelaxSettings(eta=0.3)
    final = squares.final()
    assert final.max_iterations == 2000 and final.tolerance == pytest.approx(0.1 * squares.tolerance)
    assert (final.still, final.eta, final.objective) == (squares.still, 0.3, "squared")
    tolerance = RelaxSettings(objective="tolerance", eta=0.3)
    final = tolerance.final()
    assert final.max_iterations == 2000 and final.tolerance == pytest.approx(3.0 * tolerance.tolerance)
    assert final.still == pytest.approx(0.1 * tolerance.still)
    assert (final.eta, final.objective, final.cut_weight) == (0.3, "tolerance", tolerance.cut_weight)


@pytest.mark.parametrize("objective", ["squared", "tolerance"])
def test_weightless_nodes_neither_move_nor_pull(device, objective):
    """Nodes weighed 0 (PBPM's nodes beyond the boundary at cut_weight=0) keep their places and
    their links pull nobody: the rest relaxes as if they were not there. Weighing drops the round
    graphs captured before (they hold the old parameters)."""
    growth, fixed, free = jittered_patch(device)
    start = growth.positions(free)
    relaxer = Relaxer(growth, plane_mesh(device), 1.0, np.array([[-20, -20, -1], [20, 20, 1.0]]),
                      RelaxSettings(objective=objective), seed=3)
    context = np.concatenate([fixed, free])
    relaxer.relax(free, context, round_index=2)  # a graph captured without weights
    moved = growth.positions(free)
    outer = growth.rounds[free] == 4
    assert np.abs(moved[outer] - start[outer]).max() > 1e-3  # weighing 1: the outer ring relaxes too
    growth.place(free, start, NODE_FREE)
    relaxer.weigh(free[outer], 0.0)
    relaxer.relax(free, context, round_index=2)
    after = growth.positions(free)
    np.testing.assert_array_equal(after[outer], start[outer])
    alive, rods, rest, _ = growth.topology()
    x = growth.positions()[alive]
    inner = ~np.isin(alive[rods], free[outer]).any(axis=1)
    errors = np.abs(np.linalg.norm(x[rods[:, 1]] - x[rods[:, 0]], axis=1) - rest)
    assert errors[inner].max() < 0.01 and errors[~inner].max() > 0.02
