"""Threshold Coulomb moves with Monte Carlo acceptance (paper 2.1-2.3, eqs. 7 and 10).

Every free node of one colour class moves in one launch. A node reads the current positions of
all nodes and writes its candidate to a front-sized buffer; `commit_kernel` copies the accepted
candidates back, so a launch never reads what another thread of it writes (same result on CPU
and CUDA, whatever the thread order).

Interaction set of node i: its lattice links (rest length R_ij each) plus every unlinked node the
hash grid finds closer than the overlap radius r_o (they only repel).
"""

import warp as wp

from .buffers import NODE_UNBORN
from .closest import limit_motion, pull_back

wp.set_module_options({"enable_backward": False})


@wp.func
def is_linked(i: int, j: int, node_link: wp.array2d(dtype=wp.int32)) -> bool:
    for k in range(node_link.shape[1]):
        if node_link[i, k] == j:
            return True
    return False


@wp.func
def neighbour_terms(
    i: int,
    p: wp.vec3,
    node_x: wp.array(dtype=wp.vec3),
    node_link: wp.array2d(dtype=wp.int32),
    node_rest: wp.array2d(dtype=float),
    node_state: wp.array(dtype=wp.int32),
    grid: wp.uint64,
    context_node: wp.array(dtype=wp.int32),
    overlap_radius: float,
    query_radius: float,
    with_direction: bool,
):
    """The one neighbour walk of node i placed at p: E_s of eq. 7 (sum of (L_ij - R_ij)^2 over its
    links, plus (L - r_o)^2 for each unlinked node inside the overlap radius) and, if
    `with_direction`, the search direction d_i = sum_j (R_ij / L_ij)^2 (L_ij - R_ij) u_ij: a pair
    closer than its threshold repels, a farther one attracts, with a Coulomb weight."""
    e = float(0.0)
    d = wp.vec3(0.0)
    for k in range(node_link.shape[1]):
        j = node_link[i, k]
        if j >= 0:
            if node_state[j] != NODE_UNBORN:
                delta = node_x[j] - p
                l = wp.length(delta)
                rest = node_rest[i, k]
                e += (l - rest) * (l - rest)
                if with_direction and l > 0.0:
                    w = (rest / l) * (rest / l)
                    d += w * (l - rest) * (delta / l)
    query = wp.hash_grid_query(grid, p, query_radius)
    c = int(0)
    while wp.hash_grid_query_next(query, c):
        j = context_node[c]
        if j != i:
            delta = node_x[j] - p
            l = wp.length(delta)
            if l < overlap_radius:
                if not is_linked(i, j, node_link):
                    e += (l - overlap_radius) * (l - overlap_radius)
                    if with_direction and l > 0.0:
                        w = (overlap_radius / l) * (overlap_radius / l)
                        d += w * (l - overlap_radius) * (delta / l)
    return e, d


@wp.func
def mean_rest(i: int, node_link: wp.array2d(dtype=wp.int32), node_rest: wp.array2d(dtype=float)) -> float:
    total = float(0.0)
    count = float(0.0)
    for k in range(node_link.shape[1]):
        if node_link[i, k] >= 0:
            total += node_rest[i, k]
            count += 1.0
    if count == 0.0:
        return 0.0
    return total / count


@wp.kernel
def coulomb_move_kernel(
    mesh: wp.uint64,
    grid: wp.uint64,
    node_x: wp.array(dtype=wp.vec3),
    node_anchor: wp.array(dtype=wp.vec3),
    node_link: wp.array2d(dtype=wp.int32),
    node_rest: wp.array2d(dtype=float),
    node_state: wp.array(dtype=wp.int32),
    context_node: wp.array(dtype=wp.int32),
    movers: wp.array(dtype=wp.int32),
    overlap_radius: float,
    query_radius: float,
    eta: float,
    attraction: float,
    motion_limit: float,
    max_dist: float,
    tries: int,
    seed: int,
    # outputs
    candidate: wp.array(dtype=wp.vec3),
    energy: wp.array(dtype=float),
):
    """One Monte Carlo step of each mover (eq. 10): x' = x + lambda d with lambda in (0, eta],
    pulled back onto the surface (k_s), clamped to k_l R round its anchor (eq. 15), accepted only
    if E_s drops; otherwise retried with half the step."""
    t = wp.tid()
    i = movers[t]
    p = node_x[i]
    e0, d = neighbour_terms(i, p, node_x, node_link, node_rest, node_state, grid, context_node,
                            overlap_radius, query_radius, True)
    # Seeded by node id, not thread id: the same node draws the same numbers on any device.
    rng = wp.rand_init(seed, i)
    lam = eta * (1.0 - wp.randf(rng))
    limit = motion_limit * mean_rest(i, node_link, node_rest)
    best = p
    best_e = e0
    for _attempt in range(tries):
        c = pull_back(mesh, p + lam * d, attraction, max_dist)
        clamped = limit_motion(c, node_anchor[i], limit)
        if wp.length_sq(clamped - c) > 0.0:  # the clamp moved it off the surface again
            c = pull_back(mesh, clamped, attraction, max_dist)
        e, _d = neighbour_terms(i, c, node_x, node_link, node_rest, node_state, grid, context_node,
                                overlap_radius, query_radius, False)
        if e < best_e:
            best = c
            best_e = e
            break
        lam = 0.5 * lam
    candidate[t] = best
    energy[t] = best_e


@wp.kernel
def commit_kernel(
    movers: wp.array(dtype=wp.int32),
    candidate: wp.array(dtype=wp.vec3),
    # outputs
    node_x: wp.array(dtype=wp.vec3),
):
    """Write each mover's accepted candidate back to the node positions."""
    t = wp.tid()
    node_x[movers[t]] = candidate[t]


@wp.kernel
def energy_kernel(
    grid: wp.uint64,
    node_x: wp.array(dtype=wp.vec3),
    node_link: wp.array2d(dtype=wp.int32),
    node_rest: wp.array2d(dtype=float),
    node_state: wp.array(dtype=wp.int32),
    context_node: wp.array(dtype=wp.int32),
    movers: wp.array(dtype=wp.int32),
    overlap_radius: float,
    query_radius: float,
    # outputs
    energy: wp.array(dtype=float),
):
    """E_s of each mover at its current position."""
    t = wp.tid()
    i = movers[t]
    e, _d = neighbour_terms(i, node_x[i], node_x, node_link, node_rest, node_state, grid, context_node,
                            overlap_radius, query_radius, False)
    energy[t] = e
