"""The relaxation kernels against plain numpy references, on small random inputs, on the CPU."""

import numpy as np
import pytest
import warp as wp
from warpgrid.kernels.buffers import NODE_FREE, NODE_UNBORN, gather_points_kernel
from warpgrid.kernels.closest import project_kernel
from warpgrid.kernels.coulomb import commit_kernel, coulomb_move_kernel, energy_kernel
from warpgrid.kernels.mirror import mirror_predict_kernel

DEVICE = "cpu"


def plane_mesh(size=10.0):
    """A square z=0 of side 2*size, as a wp.Mesh."""
    v = np.array([[-size, -size, 0], [size, -size, 0], [size, size, 0], [-size, size, 0]], dtype=np.float32)
    f = np.array([0, 1, 2, 0, 2, 3], dtype=np.int32)
    points = wp.array(v, dtype=wp.vec3, device=DEVICE)
    return wp.Mesh(points=points, indices=wp.array(f, dtype=wp.int32, device=DEVICE))


def random_system(rng, n=40, links=6, extent=4.0):
    """Random planar nodes with random symmetric-ish links and rest lengths, some unborn."""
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


def energy_reference(i, p, x, link, rest, state, context, r_o):
    e = 0.0
    for k in range(link.shape[1]):
        j = link[i, k]
        if j >= 0 and state[j] != NODE_UNBORN:
            e += (np.linalg.norm(p - x[j]) - rest[i, k]) ** 2
    for j in context:
        if j == i or j in link[i]:
            continue
        l = np.linalg.norm(p - x[j])
        if l < r_o:
            e += (l - r_o) ** 2
    return e


def direction_reference(i, p, x, link, rest, state, context, r_o):
    d = np.zeros(3)
    for k in range(link.shape[1]):
        j = link[i, k]
        if j >= 0 and state[j] != NODE_UNBORN:
            delta = x[j] - p
            l = np.linalg.norm(delta)
            d += (rest[i, k] / l) ** 2 * (l - rest[i, k]) * delta / l
    for j in context:
        if j == i or j in link[i]:
            continue
        delta = x[j] - p
        l = np.linalg.norm(delta)
        if 0 < l < r_o:
            d += (r_o / l) ** 2 * (l - r_o) * delta / l
    return d


class System:
    """Device arrays of a random system plus a hash grid over its context nodes."""

    def __init__(self, seed, r_o=0.9):
        rng = np.random.default_rng(seed)
        self.x, self.link, self.rest, self.state = random_system(rng)
        n = len(self.x)
        self.context = np.flatnonzero(self.state != NODE_UNBORN).astype(np.int32)
        self.movers = self.context[rng.permutation(len(self.context))[:15]].astype(np.int32)
        self.r_o, self.query = r_o, 1.25 * r_o
        d = DEVICE
        self.node_x = wp.array(self.x, dtype=wp.vec3, device=d)
        self.node_anchor = wp.array(self.x, dtype=wp.vec3, device=d)
        self.node_link = wp.array(self.link, dtype=wp.int32, device=d)
        self.node_rest = wp.array(self.rest, dtype=float, device=d)
        self.node_state = wp.array(self.state, dtype=wp.int32, device=d)
        self.context_dev = wp.array(self.context, dtype=wp.int32, device=d)
        self.movers_dev = wp.array(self.movers, dtype=wp.int32, device=d)
        points = wp.zeros(len(self.context), dtype=wp.vec3, device=d)
        wp.launch(gather_points_kernel, dim=len(self.context), inputs=[self.node_x, self.context_dev],
                  outputs=[points], device=d)
        np.testing.assert_array_equal(points.numpy(), self.x[self.context])
        self.points = points
        self.grid = wp.HashGrid(8, 8, 8, device=d)
        self.grid.build(points, 2.0 * self.query)
        assert n == len(self.state)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_energy_kernel_matches_numpy(seed):
    s = System(seed)
    energy = wp.zeros(len(s.movers), dtype=float, device=DEVICE)
    wp.launch(energy_kernel, dim=len(s.movers), device=DEVICE,
              inputs=[s.grid.id, s.node_x, s.node_link, s.node_rest, s.node_state, s.context_dev, s.movers_dev,
                      s.r_o, s.query], outputs=[energy])
    expected = [energy_reference(i, s.x[i], s.x, s.link, s.rest, s.state, s.context, s.r_o) for i in s.movers]
    np.testing.assert_allclose(energy.numpy(), expected, rtol=1e-5, atol=1e-6)


def test_energy_counts_overlap_only_for_unlinked_nodes_inside_radius():
    s = System(3, r_o=2.5)  # a large radius: many unlinked pairs overlap
    energy = wp.zeros(len(s.movers), dtype=float, device=DEVICE)
    wp.launch(energy_kernel, dim=len(s.movers), device=DEVICE,
              inputs=[s.grid.id, s.node_x, s.node_link, s.node_rest, s.node_state, s.context_dev, s.movers_dev,
                      s.r_o, s.query], outputs=[energy])
    no_overlap = [energy_reference(i, s.x[i], s.x, s.link, s.rest, s.state, [], s.r_o) for i in s.movers]
    with_overlap = [energy_reference(i, s.x[i], s.x, s.link, s.rest, s.state, s.context, s.r_o) for i in s.movers]
    assert np.any(np.array(with_overlap) > np.array(no_overlap) + 1e-3)
    np.testing.assert_allclose(energy.numpy(), with_overlap, rtol=1e-5, atol=1e-6)


def move(s, mesh, *, eta=0.5, limit=0.5, tries=4, seed=7):
    candidate = wp.zeros(len(s.movers), dtype=wp.vec3, device=DEVICE)
    energy = wp.zeros(len(s.movers), dtype=float, device=DEVICE)
    wp.launch(coulomb_move_kernel, dim=len(s.movers), device=DEVICE,
              inputs=[mesh.id, s.grid.id, s.node_x, s.node_anchor, s.node_link, s.node_rest, s.node_state,
                      s.context_dev, s.movers_dev, s.r_o, s.query, eta, 1.0, limit, 30.0, tries, seed],
              outputs=[candidate, energy])
    return candidate.numpy(), energy.numpy()


@pytest.mark.parametrize("seed", [0, 1])
def test_coulomb_move_follows_the_threshold_direction_and_lowers_energy(seed):
    s = System(seed)
    mesh = plane_mesh()
    candidate, energy = move(s, mesh)
    moved = 0
    for t, i in enumerate(s.movers):
        p = s.x[i].astype(np.float64)
        e0 = energy_reference(i, p, s.x, s.link, s.rest, s.state, s.context, s.r_o)
        step = candidate[t] - p
        e1 = energy_reference(i, candidate[t], s.x, s.link, s.rest, s.state, s.context, s.r_o)
        np.testing.assert_allclose(energy[t], e1, rtol=1e-4, atol=1e-5)
        if np.linalg.norm(step) < 1e-7:
            continue  # no step lowered E_s: the node stays
        moved += 1
        assert e1 < e0
        d = direction_reference(i, p, s.x, s.link, s.rest, s.state, s.context, s.r_o)
        limit = 0.5 * s.rest[i][s.link[i] >= 0].mean()
        # On a plane the pull-back is exact; the step is lambda d (lambda <= eta) unless clamped.
        assert abs(candidate[t][2]) < 1e-6
        if np.linalg.norm(step) < limit - 1e-5:
            cos = step @ d / (np.linalg.norm(step) * np.linalg.norm(d))
            assert cos > 1 - 1e-4
            assert np.linalg.norm(step) <= 0.5 * np.linalg.norm(d) * (1 + 1e-5)
        assert np.linalg.norm(step) <= limit + 1e-5
    assert moved >= len(s.movers) // 2


def test_coulomb_move_is_deterministic_and_seeded_by_node():
    s = System(4)
    mesh = plane_mesh()
    a, _ = move(s, mesh, seed=11)
    b, _ = move(s, mesh, seed=11)
    np.testing.assert_array_equal(a, b)
    # Reversing the movers' order (thread ids) leaves each node's move unchanged.
    s.movers = s.movers[::-1].copy()
    s.movers_dev = wp.array(s.movers, dtype=wp.int32, device=DEVICE)
    c, _ = move(s, mesh, seed=11)
    np.testing.assert_array_equal(a, c[::-1])


def test_commit_writes_only_movers():
    x = np.arange(30, dtype=np.float32).reshape(10, 3)
    node_x = wp.array(x, dtype=wp.vec3, device=DEVICE)
    movers = np.array([7, 2, 5], dtype=np.int32)
    cand = np.full((3, 3), -1.0, dtype=np.float32) * np.arange(1, 4)[:, None]
    wp.launch(commit_kernel, dim=3, inputs=[wp.array(movers, dtype=wp.int32, device=DEVICE),
                                             wp.array(cand, dtype=wp.vec3, device=DEVICE)],
              outputs=[node_x], device=DEVICE)
    expected = x.copy()
    expected[movers] = cand
    np.testing.assert_array_equal(node_x.numpy(), expected)


def reflect_reference(a, b, c):
    bc = c - b
    foot = b + (a - b) @ bc / (bc @ bc) * bc
    return 2 * foot - a


def test_mirror_prediction_matches_numpy():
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
    out = wp.zeros(12, dtype=wp.vec3, device=DEVICE)
    wp.launch(mirror_predict_kernel, dim=12, inputs=[wp.array(x, dtype=wp.vec3, device=DEVICE),
                                                      wp.array(stencils, dtype=wp.int32, device=DEVICE)],
              outputs=[out], device=DEVICE)
    np.testing.assert_allclose(out.numpy(), expected, rtol=1e-5, atol=1e-5)


def test_mirror_of_an_equilateral_triangle_completes_the_rhombus():
    a, b, c = np.array([0, 0, 0.0]), np.array([1, 0, 0.0]), np.array([0.5, np.sqrt(3) / 2, 0])
    d = reflect_reference(a, b, c)
    np.testing.assert_allclose(d, [1.5, np.sqrt(3) / 2, 0], atol=1e-12)


def test_project_pulls_onto_plane_and_flags_points_beyond_the_edge():
    mesh = plane_mesh(size=5.0)
    pts = np.array([[1, 2, 0.7], [-3, 4, -0.4], [6.0, 0, 0.3], [4.9, 4.9, 0.0], [0, 0, 50.0]], dtype=np.float32)
    out = wp.zeros(5, dtype=wp.vec3, device=DEVICE)
    off = wp.zeros(5, dtype=wp.int32, device=DEVICE)
    wp.launch(project_kernel, dim=5, device=DEVICE,
              inputs=[mesh.id, wp.array(pts, dtype=wp.vec3, device=DEVICE), 10.0, 1e-4], outputs=[out, off])
    expected = pts.copy()
    expected[:, 2] = 0
    expected[2, 0] = 5.0  # clamped onto the edge
    np.testing.assert_allclose(out.numpy()[:4], expected[:4], atol=1e-5)
    # inside: on; beyond the edge x = 5: off; no surface within max_dist: off
    np.testing.assert_array_equal(off.numpy(), [0, 0, 1, 0, 1])

