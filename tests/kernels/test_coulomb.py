"""The relaxation kernels against plain numpy references, on small random inputs, on every device."""

import numpy as np
import pytest
import warp as wp
from energies import fixed_total
from warpgrid.kernels.buffers import (
    COUNT_SLOTS,
    NODE_FREE,
    NODE_UNBORN,
    SLOT_ALL,
    SLOT_CONTEXT,
    SLOT_ROUND,
    Interactions,
)
from warpgrid.kernels.closest import project_kernel
from warpgrid.kernels.coulomb import (
    LOSS_SQUARED,
    LOSS_TOLERANCE,
    NEVER_MOVED,
    PRECONDITION_MAX,
    MoveParameters,
    commit_kernel,
    coulomb_move_kernel,
    energy_kernel,
    link_cost,
    mix_seed,
)
from warpgrid.kernels.mirror import mirror_predict_kernel
from warpgrid.kernels.neighbours import (
    FLAG_EDGE,
    FLAG_NEAR,
    FLAG_OVERLAP,
    gather_context_kernel,
    neighbour_list_kernel,
    overlap_kernel,
    ring_flags_kernel,
)

from warpgrid.surface.mesh import boundary_sides

NEAR = 16


def plane_mesh(device, size=10.0):
    """A square z=0 of side 2*size, as a wp.Mesh."""
    v = np.array([[-size, -size, 0], [size, -size, 0], [size, size, 0], [-size, size, 0]], dtype=np.float32)
    f = np.array([0, 1, 2, 0, 2, 3], dtype=np.int32)
    points = wp.array(v, dtype=wp.vec3, device=device)
    return wp.Mesh(points=points, indices=wp.array(f, dtype=wp.int32, device=device))


def random_system(rng, n=40, links=6, extent=4.0):
    """Random planar nodes with random links and rest lengths, some unborn."""
    x = np.zeros((n, 3), dtype=np.float32)
    x[:, :2] = rng.uniform(-extent, extent, size=(n, 2))
    link = np.full((n, links), -1, dtype=np.int32)
    rest = np.zeros((n, links), dtype=np.float32)
    for i in range(n):
        for k in range(links):
            if rng.random() < 0.6:
                link[i, k] = rng.integers(n)
                rest[i, k] = rng.uniform(0.8, 1.2)
        link[i][link[i] == i] = -1
    state = np.where(rng.random(n) < 0.1, NODE_UNBORN, NODE_FREE).astype(np.int32)
    return x, link, rest, state


def near_reference(i, x, link, state, context, radius):
    """Unlinked placed context nodes within radius of node i (as a set)."""
    return {int(j) for j in context if j != i and state[j] != NODE_UNBORN and j not in link[i]
            and np.linalg.norm(x[j] - x[i]) < radius}


class Objective:
    """A link's cost in numpy: squares (eq. 7) or the tolerance objective (band, scale [m], spread
    [m^2]: the squares' share of a link of rest r is spread / r^2)."""

    def __init__(self, tolerance=False, band=0.0, scale=1.0, spread=0.0):
        self.tolerance, self.band, self.scale, self.spread = tolerance, band, scale, spread

    def cost(self, x, rest=1.0):
        """(cost, pull, weight) of a link of rest `rest` off it by x."""
        if not self.tolerance:
            return x * x, x, 1.0
        share = min(self.spread / rest**2, 1.0)
        excess = max(abs(x) - self.band, 0.0)
        u2 = (excess / self.scale) ** 2
        cost = self.scale**2 * np.log1p(u2) + share * x * x
        pull = np.sign(x) * excess / (1.0 + u2) + share * x
        return cost, pull, (pull / x if x != 0 else share)

    def parameters(self, step, device=None, weights=None):
        step.loss = int(LOSS_TOLERANCE) if self.tolerance else int(LOSS_SQUARED)
        step.band, step.scale, step.spread = self.band, self.scale, self.spread
        step.weight = wp.array(np.zeros(0) if weights is None else weights, dtype=float, device=device)
        return step


def link_weight(weights, i, j):
    """The numpy link weight: the smaller of the two nodes' (1 without weights)."""
    return 1.0 if weights is None else min(weights[i], weights[j])


SQUARED = Objective()


def energy_reference(i, p, x, link, rest, state, near, r_o, objective=SQUARED, weights=None):
    e = 0.0
    for k in range(link.shape[1]):
        j = link[i, k]
        if j >= 0 and state[j] != NODE_UNBORN:
            l = np.linalg.norm(p - x[j])
            e += link_weight(weights, i, j) * objective.cost(l - rest[i, k], rest[i, k])[0]
    for j in near:
        l = np.linalg.norm(p - x[j])
        if l < r_o:
            e += (l - r_o) ** 2
    return e


def direction_reference(i, p, x, link, rest, state, near, r_o, objective=SQUARED, weights=None):
    d = np.zeros(3)
    weights_sum = stiffness = 0.0
    for k in range(link.shape[1]):
        j = link[i, k]
        if j >= 0 and state[j] != NODE_UNBORN:
            delta = x[j] - p
            l = np.linalg.norm(delta)
            _, pull, weight = objective.cost(l - rest[i, k], rest[i, k])
            w = link_weight(weights, i, j) * (rest[i, k] / l) ** 2
            d += w * pull * delta / l
            weights_sum, stiffness = weights_sum + w, stiffness + w * max(weight, 0.0)
    for j in near:
        delta = x[j] - p
        l = np.linalg.norm(delta)
        if 0 < l < r_o:
            w = (r_o / l) ** 2
            d += w * (l - r_o) * delta / l
            weights_sum, stiffness = weights_sum + w, stiffness + w
    if objective.tolerance:  # the reweighted step, capped
        d *= min(weights_sum / max(stiffness, weights_sum / PRECONDITION_MAX), PRECONDITION_MAX)
    return d


class System:
    """Device arrays of a random system, its movers and context, and neighbour lists built by the
    kernels (hash grid over the context, then the list kernel)."""

    def __init__(self, seed, device, r_o=0.9, skin=0.3):
        rng = np.random.default_rng(seed)
        self.device = d = device
        self.x, self.link, self.rest, self.state = random_system(rng)
        n = len(self.x)
        self.context = np.flatnonzero(self.state != NODE_UNBORN).astype(np.int32)
        self.movers = self.context[rng.permutation(len(self.context))[:15]].astype(np.int32)
        self.r_o, self.list_radius = r_o, r_o + skin
        self.node_x = wp.array(self.x, dtype=wp.vec3, device=d)
        self.node_anchor = wp.array(self.x, dtype=wp.vec3, device=d)
        self.node_link = wp.array(self.link, dtype=wp.int32, device=d)
        self.node_rest = wp.array(self.rest, dtype=float, device=d)
        self.node_state = wp.array(self.state, dtype=wp.int32, device=d)
        self.node_near = wp.full((n, NEAR), -1, dtype=wp.int32, device=d)
        self.node_near_count = wp.zeros(n, dtype=wp.int32, device=d)
        self.node_x_built = wp.zeros(n, dtype=wp.vec3, device=d)
        self.node_energy = wp.zeros(n, dtype=float, device=d)
        self.node_moved_at = wp.zeros(n, dtype=wp.int32, device=d)
        self.set_movers(self.movers)
        self.iteration = wp.zeros(1, dtype=wp.int32, device=d)
        # padded like the relaxer's buckets: slots past the counts must be ignored
        pad = 8
        ctx = np.concatenate([self.context, np.zeros(pad, np.int32)])
        self.context_dev = wp.array(ctx, dtype=wp.int32, device=d)
        points = wp.zeros(len(ctx), dtype=wp.vec3, device=d)
        wp.launch(gather_context_kernel, dim=len(ctx), inputs=[self.node_x, self.context_dev, self.counts,
                                                             int(SLOT_CONTEXT)], outputs=[points], device=d)
        np.testing.assert_array_equal(points.numpy()[:len(self.context)], self.x[self.context])
        self.grid = wp.HashGrid(8, 8, 8, device=d)
        self.grid.build(points, 2.0 * self.list_radius)
        self.overflow = wp.zeros(1, dtype=wp.int32, device=d)
        wp.launch(neighbour_list_kernel, dim=len(self.movers) + pad, device=d,
                  inputs=[self.grid.id, self.node_x, self.node_link, self.node_state, self.context_dev,
                          self.movers_dev, self.counts, int(SLOT_CONTEXT), int(SLOT_ALL), self.list_radius],
                  outputs=[self.node_near, self.node_near_count, self.node_x_built, self.overflow])
        near, count = self.node_near.numpy(), self.node_near_count.numpy()
        self.near = {int(i): [int(j) for j in near[i, :count[i]]] for i in self.movers}
        self.nodes = Interactions()
        self.nodes.link, self.nodes.rest, self.nodes.state = self.node_link, self.node_rest, self.node_state
        self.nodes.near, self.nodes.near_count = self.node_near, self.node_near_count

    def set_movers(self, movers):
        self.movers = np.asarray(movers, dtype=np.int32)
        pad = np.zeros(8, np.int32)
        self.movers_dev = wp.array(np.concatenate([self.movers, pad]), dtype=wp.int32, device=self.device)
        counts = np.zeros(COUNT_SLOTS + 1, dtype=np.int32)  # one colour class: all movers
        counts[COUNT_SLOTS] = counts[int(SLOT_ALL)] = len(self.movers)
        counts[int(SLOT_CONTEXT)] = len(self.context)
        counts[int(SLOT_ROUND)] = 3
        self.counts = wp.array(counts, dtype=wp.int32, device=self.device)

    def step(self, *, eta=0.5, limit=0.5, tries=4, seed=7, patience=2, objective=SQUARED, weights=None):
        step = MoveParameters()
        step.eta, step.attraction, step.motion_limit, step.overlap_radius = eta, 1.0, limit, self.r_o
        step.max_dist, step.tries, step.patience, step.seed = 30.0, tries, patience, seed
        return objective.parameters(step, self.device, weights)

    def move(self, mesh, **kw):
        n = len(self.movers) + 8
        d = self.device
        candidate = wp.zeros(n, dtype=wp.vec3, device=d)
        energy = wp.zeros(n, dtype=float, device=d)
        accepted = wp.full(n, -7, dtype=wp.int32, device=d)
        active = wp.zeros(1, dtype=wp.int32, device=d)
        step = self.step(**kw)
        wp.launch(coulomb_move_kernel, dim=n, device=d,
                  inputs=[mesh.id, self.node_x, self.node_anchor, self.nodes, self.node_moved_at, self.movers_dev,
                          self.counts, COUNT_SLOTS, self.iteration, step],
                  outputs=[candidate, energy, accepted, active])
        return candidate.numpy(), energy.numpy(), accepted.numpy(), int(active.numpy()[0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbour_lists_hold_the_unlinked_placed_context_nodes_within_the_radius(seed, device):
    s = System(seed, device, r_o=1.5)
    for i in s.movers:
        got = s.near[int(i)]
        assert len(got) == len(set(got))
        assert set(got) == near_reference(i, s.x, s.link, s.state, s.context, s.list_radius)
    np.testing.assert_array_equal(s.node_x_built.numpy()[s.movers], s.x[s.movers])
    assert s.overflow.numpy()[0] == 0


def test_neighbour_lists_count_what_does_not_fit(device):
    s = System(5, device, r_o=6.0)  # a radius over the whole system: every unlinked node is near
    counts = s.node_near_count.numpy()[s.movers]
    assert counts.max() == NEAR
    assert s.overflow.numpy()[0] > 0


TOLERANCE = Objective(tolerance=True, band=0.05, scale=0.02, spread=0.3)


def random_weights(seed, n):
    """Per-node link weights in [0, 1], some exactly 0 and some 1."""
    rng = np.random.default_rng(100 + seed)
    w = rng.uniform(0.0, 1.0, n)
    w[rng.random(n) < 0.2], w[rng.random(n) < 0.2] = 0.0, 1.0
    return w.astype(np.float32)


CASES = {"squared": (SQUARED, False), "tolerance": (TOLERANCE, False), "weighted squared": (SQUARED, True),
         "weighted tolerance": (TOLERANCE, True)}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_energy_kernel_matches_numpy(seed, case, device):
    objective, weighted = CASES[case]
    s = System(seed, device, r_o=1.2)
    weights = random_weights(seed, len(s.x)) if weighted else None
    total = wp.zeros(1, dtype=wp.int64, device=device)
    wp.launch(energy_kernel, dim=len(s.movers) + 8, device=device,
              inputs=[s.node_x, s.nodes, s.movers_dev, s.counts, int(SLOT_ALL),
                      s.step(objective=objective, weights=weights), 0.25],
              outputs=[s.node_energy, total])
    expected = [energy_reference(i, s.x[i], s.x, s.link, s.rest, s.state, s.near[int(i)], s.r_o, objective, weights)
                for i in s.movers]
    got = s.node_energy.numpy()[s.movers]
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)
    assert total.numpy()[0] == fixed_total(got, 0.25)  # the movers' energies, each once
    assert any(s.near[int(i)] for i in s.movers)  # the overlap terms were exercised


@wp.kernel
def _link_cost_kernel(x: wp.array(dtype=float), rest: wp.array(dtype=float), step: MoveParameters,
                      out: wp.array2d(dtype=float)):
    t = wp.tid()
    cost, pull, weight = link_cost(x[t], rest[t], step)
    out[t, 0] = cost
    out[t, 1] = pull
    out[t, 2] = weight


def link_costs(objective, x, rest, device):
    """(len(x), 3) the kernel's (cost, pull, weight) of links off their rests by x."""
    out = wp.zeros((len(x), 3), dtype=float, device=device)
    wp.launch(_link_cost_kernel, dim=len(x), device=device,
              inputs=[wp.array(x, dtype=float, device=device), wp.array(rest, dtype=float, device=device),
                      objective.parameters(MoveParameters(), device)],
              outputs=[out])
    return out.numpy()


def test_the_tolerance_cost_is_free_in_its_band_and_levels_off_far_beyond(device):
    """Without squares: nothing within the band, then a cost that levels off (a rod 20 cm off
    costs less than four times one 2 cm off, L1 would say 13) with a pull that fades; the squares' share is spread /
    rest^2, the same relative price at every rod length."""
    objective = Objective(tolerance=True, band=0.005, scale=0.006, spread=0.0)
    x = np.array([-0.2, -0.01, -0.005, -0.001, 0.0, 0.003, 0.0051, 0.02, 0.2], dtype=np.float32)
    rest = np.full(len(x), 2.0, dtype=np.float32)
    got = link_costs(objective, x, rest, device)
    np.testing.assert_allclose(got, [objective.cost(float(v), 2.0) for v in x], rtol=1e-4, atol=1e-9)
    inside = np.abs(x) <= 0.005
    assert (got[inside, 0] == 0).all() and (got[inside, 1] == 0).all()
    assert got[-1, 0] < 4 * got[-2, 0] and abs(got[-1, 1]) < 0.1 * abs(got[-2, 1])
    squares = Objective(tolerance=True, band=0.005, scale=0.006, spread=0.04)
    rests = np.array([1.0, 2.0, 4.0], dtype=np.float32)
    x = (0.001 * rests).astype(np.float32)  # the same relative error, within the band
    got = link_costs(squares, x, rests, device)
    np.testing.assert_allclose(got[:, 0], 0.04 * 0.001**2, rtol=1e-4)  # share x^2 = spread (x / rest)^2
    np.testing.assert_allclose(got[:, 2], 0.04 / rests**2, rtol=1e-4)


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("seed", [0, 1])
def test_coulomb_move_follows_the_threshold_direction_and_lowers_energy(seed, case, device):
    objective, weighted = CASES[case]
    s = System(seed, device)
    weights = random_weights(seed, len(s.x)) if weighted else None
    candidate, energy, accepted, active = move_all(s, device, objective=objective, weights=weights)
    assert active == len(s.movers)
    assert (accepted[len(s.movers):] == -7).all()  # padding threads leave their slots alone
    moved = 0
    for t, i in enumerate(s.movers):
        p = s.x[i].astype(np.float64)
        near = s.near[int(i)]
        e0 = energy_reference(i, p, s.x, s.link, s.rest, s.state, near, s.r_o, objective, weights)
        if accepted[t] == 2:  # no step lowered E_s: the node stays, its energy reported
            np.testing.assert_allclose(energy[t], e0, rtol=1e-4, atol=1e-5)
            continue
        assert accepted[t] == 1
        moved += 1
        step = candidate[t] - p
        e1 = energy_reference(i, candidate[t], s.x, s.link, s.rest, s.state, near, s.r_o, objective, weights)
        np.testing.assert_allclose(energy[t], e1, rtol=1e-4, atol=1e-5)
        assert e1 < e0
        d = direction_reference(i, p, s.x, s.link, s.rest, s.state, near, s.r_o, objective, weights)
        limit = 0.5 * s.rest[i][s.link[i] >= 0].mean()
        # On a plane the pull-back is exact; the step is lambda d (lambda <= eta) unless clamped.
        assert abs(candidate[t][2]) < 1e-6
        if np.linalg.norm(step) < limit - 1e-5:
            cos = step @ d / (np.linalg.norm(step) * np.linalg.norm(d))
            assert cos > 1 - 1e-4
            assert np.linalg.norm(step) <= 0.5 * np.linalg.norm(d) * (1 + 1e-5)
        assert np.linalg.norm(step) <= limit + 1e-5
    assert moved >= len(s.movers) // 2


def move_all(s, device, **kw):
    return s.move(plane_mesh(device), **kw)


def test_coulomb_move_is_deterministic_and_seeded_by_node(device):
    s = System(4, device)
    a, _, acc_a, _ = move_all(s, device, seed=11)
    b, _, _, _ = move_all(s, device, seed=11)
    np.testing.assert_array_equal(a[acc_a == 1], b[acc_a == 1])
    # Reversing the movers' order (thread ids) leaves each node's move unchanged.
    order = s.movers.copy()
    s.set_movers(order[::-1])
    c, _, acc_c, _ = move_all(s, device, seed=11)
    n = len(order)
    np.testing.assert_array_equal(acc_a[:n], acc_c[:n][::-1])
    np.testing.assert_array_equal(a[:n][acc_a[:n] == 1], c[:n][::-1][acc_a[:n] == 1])


def test_a_node_at_rest_among_resting_neighbours_does_not_try(device):
    s = System(6, device)
    moved_at = np.full(len(s.x), int(NEVER_MOVED), dtype=np.int32)
    lively = int(s.movers[0])  # only this mover moved lately (iteration 9 of 10)
    moved_at[lively] = 9
    s.node_moved_at = wp.array(moved_at, dtype=wp.int32, device=device)
    s.iteration = wp.array([10], dtype=wp.int32, device=device)
    _, _, accepted, active = move_all(s, device, patience=2)
    neighbours = {int(i) for i in s.movers if lively in s.link[i] or lively in s.near[int(i)] or i == lively}
    expected = np.array([int(i) in neighbours for i in s.movers])
    np.testing.assert_array_equal(accepted[:len(s.movers)] > 0, expected)
    assert active == expected.sum()


def test_commit_writes_accepted_moves_marks_movement_and_asks_for_new_lists(device):
    x = np.arange(30, dtype=np.float32).reshape(10, 3)
    node_x = wp.array(x, dtype=wp.vec3, device=device)
    movers = np.array([7, 2, 5, 1], dtype=np.int32)
    cand = x[movers] + np.array([[0.5, 0, 0], [1e-7, 0, 0], [9.0, 9.0, 9.0], [0, 0, 0.01]], dtype=np.float32)
    accepted = np.array([1, 1, 0, 2], dtype=np.int32)
    energy = np.array([0.1, 0.2, 0.3, 0.4], dtype=np.float32)
    counts = np.zeros(COUNT_SLOTS + 2, dtype=np.int32)
    counts[COUNT_SLOTS + 1] = 4  # colour class 1
    before = np.full(10, 0.05, dtype=np.float32)
    node_energy = wp.array(before, dtype=float, device=device)
    moved_at = wp.full(10, -1, dtype=wp.int32, device=device)
    rebuild = wp.zeros(1, dtype=wp.int32, device=device)
    total = wp.array([fixed_total(before[movers], 0.5)], dtype=wp.int64, device=device)
    wp.launch(commit_kernel, dim=4, device=device,
              inputs=[wp.array(movers, dtype=wp.int32, device=device), wp.array(counts, dtype=wp.int32, device=device),
                      COUNT_SLOTS + 1, wp.array(cand, dtype=wp.vec3, device=device),
                      wp.array(energy, dtype=float, device=device),
                      wp.array(accepted, dtype=wp.int32, device=device), wp.array([4], dtype=wp.int32, device=device),
                      wp.array(x, dtype=wp.vec3, device=device), 1e-3, 0.25, 0.5],
              outputs=[node_x, node_energy, moved_at, rebuild, total])
    expected = x.copy()
    expected[[7, 2]] = cand[:2]
    np.testing.assert_array_equal(node_x.numpy(), expected)
    np.testing.assert_allclose(node_energy.numpy()[[7, 2, 5, 1]], [0.1, 0.2, 0.05, 0.4])  # 5 inactive: kept
    assert total.numpy()[0] == fixed_total(node_energy.numpy()[movers], 0.5)  # the total follows the energies
    np.testing.assert_array_equal(moved_at.numpy()[[7, 2, 5, 1]], [4, -1, -1, -1])  # only the long move
    assert rebuild.numpy()[0] == 1  # 0.5 m > half the skin

    rebuild.zero_()
    wp.launch(commit_kernel, dim=4, device=device,
              inputs=[wp.array(movers, dtype=wp.int32, device=device), wp.array(counts, dtype=wp.int32, device=device),
                      COUNT_SLOTS + 1, wp.array(x[movers], dtype=wp.vec3, device=device),
                      wp.array(energy, dtype=float, device=device),
                      wp.array(np.array([1, 0, 0, 0], np.int32), dtype=wp.int32, device=device),
                      wp.array([5], dtype=wp.int32, device=device), wp.array(x, dtype=wp.vec3, device=device),
                      1e-3, 0.25, 0.5],
              outputs=[node_x, node_energy, moved_at, rebuild, total])
    assert rebuild.numpy()[0] == 0  # back where its lists were built


def fnv_reference(*values):
    h = 0x811C9DC5
    for v in values:
        h = ((h ^ (int(v) & 0xFFFFFFFF)) * 0x01000193) & 0xFFFFFFFF
    return h >> 1


@wp.kernel
def _mix_seed_kernel(values: wp.array2d(dtype=wp.int32), out: wp.array(dtype=wp.int32)):
    t = wp.tid()
    out[t] = mix_seed(values[t, 0], values[t, 1], values[t, 2], values[t, 3])


def test_seed_mix_matches_fnv1a(device):
    values = np.array([[0, 1, 0, 0], [7, 10**6, 399, 2], [123, 5, 17, 1], [2**31 - 1, 0, 2**20, 2]], np.int32)
    out = wp.zeros(len(values), dtype=wp.int32, device=device)
    wp.launch(_mix_seed_kernel, dim=len(values), inputs=[wp.array(values, dtype=wp.int32, device=device)],
              outputs=[out], device=device)
    np.testing.assert_array_equal(out.numpy(), [fnv_reference(*v) for v in values])


def test_overlap_kernel_flags_close_unlinked_neighbours(device):
    s = System(2, device, r_o=1.5)
    flags = wp.zeros(len(s.movers), dtype=wp.int32, device=device)
    wp.launch(overlap_kernel, dim=len(s.movers), device=device,
              inputs=[s.node_x, s.nodes, wp.array(s.movers, dtype=wp.int32, device=device), 0.7],
              outputs=[flags])
    expected = [bool(near_reference(i, s.x, s.link, s.state, s.context, 0.7)) for i in s.movers]
    np.testing.assert_array_equal(flags.numpy() > 0, expected)
    assert any(expected) and not all(expected)


@pytest.mark.parametrize("seed", [2, 3])
def test_ring_flags_are_the_edge_near_and_overlap_tests_at_once(device, seed):
    """The edge bit is the closest point's on the square [-3, 3]^2 (points on or outside it); the
    near and overlap bits are the overlap test at two radii, against the plain lists."""
    s = System(seed, device, r_o=1.5)
    mesh = plane_mesh(device, size=3.0)
    flags = wp.zeros(len(s.movers), dtype=wp.int32, device=device)
    wp.launch(ring_flags_kernel, dim=len(s.movers), device=device,
              inputs=[mesh.id, face_sides(device, mesh.indices.numpy()), s.node_x, s.nodes,
                      wp.array(s.movers, dtype=wp.int32, device=device), 0.5, 10.0, 0.9, 0.5], outputs=[flags])
    bits = flags.numpy()
    edge = np.any(np.abs(s.x[s.movers, :2]) >= 3.0, axis=1)
    np.testing.assert_array_equal((bits & int(FLAG_EDGE)) > 0, edge)
    for flag, radius in [(FLAG_NEAR, 0.9), (FLAG_OVERLAP, 0.5)]:
        expected = [bool(near_reference(i, s.x, s.link, s.state, s.context, radius)) for i in s.movers]
        np.testing.assert_array_equal((bits & int(flag)) > 0, expected)
    assert edge.any() and not edge.all() and (bits & int(FLAG_NEAR)).any()


def reflect_reference(a, b, c):
    bc = c - b
    foot = b + (a - b) @ bc / (bc @ bc) * bc
    return 2 * foot - a


def test_mirror_prediction_matches_numpy(device):
    rng = np.random.default_rng(5)
    x = rng.normal(size=(20, 3)).astype(np.float32)
    stencils = np.full((12, 6, 3), -1, dtype=np.int32)
    expected = np.zeros((12, 3))
    for t in range(12):
        k = rng.integers(1, 4)
        preds = []
        for s in range(k):
            a, b, c = rng.choice(20, 3, replace=False)
            if rng.random() < 0.3:
                stencils[t, s] = (a, b, -1)
                preds.append(2 * x[b] - x[a])
            else:
                stencils[t, s] = (a, b, c)
                preds.append(reflect_reference(x[a].astype(float), x[b].astype(float), x[c].astype(float)))
        expected[t] = np.mean(preds, axis=0)
    stencils[[4, 9], :, 0] = -1  # no stencil: zero, written over whatever the buffer held
    expected[[4, 9]] = 0.0
    out = wp.full(12, wp.vec3(7.0, 7.0, 7.0), dtype=wp.vec3, device=device)
    wp.launch(mirror_predict_kernel, dim=12, inputs=[wp.array(x, dtype=wp.vec3, device=device),
                                                      wp.array(stencils, dtype=wp.int32, device=device)],
              outputs=[out], device=device)
    np.testing.assert_allclose(out.numpy(), expected, rtol=1e-5, atol=1e-5)


def test_mirror_of_an_equilateral_triangle_completes_the_rhombus():
    a, b, c = np.array([0, 0, 0.0]), np.array([1, 0, 0.0]), np.array([0.5, np.sqrt(3) / 2, 0])
    d = reflect_reference(a, b, c)
    np.testing.assert_allclose(d, [1.5, np.sqrt(3) / 2, 0], atol=1e-12)


def face_sides(device, faces):
    return wp.array(boundary_sides(np.asarray(faces).reshape(-1, 3)), dtype=wp.int32, device=device)


def test_project_pulls_onto_plane_and_flags_points_beyond_the_edge(device):
    mesh = plane_mesh(device, size=5.0)
    pts = np.array([[1, 2, 0.7], [-3, 4, -0.4], [6.0, 0, 0.3], [4.9, 4.9, 0.0], [0, 0, 50.0]], dtype=np.float32)
    landed = wp.zeros(5, dtype=wp.vec4, device=device)
    wp.launch(project_kernel, dim=5, device=device,
              inputs=[mesh.id, face_sides(device, mesh.indices.numpy()), wp.array(pts, dtype=wp.vec3, device=device),
                      0.5, 10.0, 1e-4], outputs=[landed])
    expected = pts.copy()
    expected[:, 2] = 0
    expected[2, 0] = 5.0  # clamped onto the edge
    expected[4] = pts[4]  # no surface within max_dist: the point itself
    np.testing.assert_allclose(landed.numpy()[:, :3], expected, atol=1e-5)
    # inside: on; beyond the edge x = 5: off; no surface within max_dist: off
    np.testing.assert_array_equal(landed.numpy()[:, 3], [1, 1, 0, 1, 0])


def test_a_point_over_an_interior_crease_is_on_the_surface(device):
    """A roof ridge (two faces meeting at 90 degrees): a point above the ridge projects onto the
    ridge edge at 45 degrees to both face normals, yet it is over the surface, not beyond it; a
    point beyond an outer edge is off."""
    v = np.array([[-1, -5, 0], [0, -5, 1], [0, 5, 1], [-1, 5, 0], [1, -5, 0], [1, 5, 0]], dtype=np.float32)
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]], dtype=np.int32)
    mesh = wp.Mesh(points=wp.array(v, dtype=wp.vec3, device=device),
                   indices=wp.array(f.ravel(), dtype=wp.int32, device=device))
    pts = np.array([[0.0, 0.0, 1.5], [-2.0, 0.0, -0.5], [0.0, 6.0, 1.0]], dtype=np.float32)
    landed = wp.zeros(3, dtype=wp.vec4, device=device)
    wp.launch(project_kernel, dim=3, device=device,
              inputs=[mesh.id, face_sides(device, f), wp.array(pts, dtype=wp.vec3, device=device), 0.5, 10.0,
                      1e-4], outputs=[landed])
    np.testing.assert_allclose(landed.numpy()[0, :3], [0, 0, 1], atol=1e-6)
    np.testing.assert_array_equal(landed.numpy()[:, 3], [1, 0, 0])
