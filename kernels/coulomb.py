"""Threshold Coulomb moves with Monte Carlo acceptance (paper 2.1-2.3, eqs. 7 and 10).

Every free node of one colour class moves in one launch. A node reads the current positions of
all nodes and writes its candidate to a front-sized buffer; `commit_kernel` copies the accepted
candidates back, so a launch never reads what another thread of it writes (same result on CPU
and CUDA, whatever the thread order).

Interaction set of node i: its lattice links (rest length R_ij each) plus the unlinked nodes of
its neighbour list (``kernels.neighbours``) closer than the overlap radius r_o (they only repel).

Two objectives price a link whose length is off its rest by x: the paper's squares (eq. 7, x^2,
which spreads the error over every rod) and the tolerance objective of a fabricator, who would
rather have most rods exact and a few off: nothing within a band of the rest, a cost beyond it
that levels off (c^2 log(1 + (e / c)^2), a rod far off costs little more than one just off, so the
error gathers in a few rods), plus a share of the squares that spreads those few evenly and keeps
alpha' low (:func:`link_cost`). A link may weigh less than 1 (``MoveParameters.weight``: PBPM's
final relaxation hardly minds the rods that trimming will cut).

A node moves only while its neighbourhood does: it is *active* when it, or a node it interacts
with, moved more than the standstill distance within the last `patience` iterations. A node at
equilibrium among still neighbours costs one check, not four surface queries per iteration.

Launch sizes are buckets (powers of two) so that one captured graph serves many rounds: threads
at or beyond ``count[colour]`` return at once.
"""

import warp as wp

from .buffers import NODE_UNBORN, SLOT_ROUND, Interactions
from .closest import limit_motion, pull_back, query_near
from .convergence import fixed_energy

wp.set_module_options({"enable_backward": False})

NEVER_MOVED = wp.constant(-(1 << 30))  # moved_at of a node that has not moved in this round
FNV_OFFSET = wp.constant(wp.uint32(0x811C9DC5))
FNV_PRIME = wp.constant(wp.uint32(0x01000193))
LOSS_SQUARED = wp.constant(0)  # eq. 7: the sum of (L_ij - R_ij)^2
LOSS_TOLERANCE = wp.constant(1)  # free within a band of the rest, levelling off beyond (link_cost)
PRECONDITION_MAX = wp.constant(8.0)  # the tolerance step's preconditioner is capped here
NEAR_REACH = wp.constant(0.01)  # a move's first surface query reaches its step plus this times max_dist


@wp.func
def mix_seed(seed: int, round_index: int, iteration: int, colour: int) -> int:
    """A deterministic 31-bit seed from four integers (FNV-1a), the same on every device."""
    h = FNV_OFFSET
    h = (h ^ wp.uint32(seed)) * FNV_PRIME
    h = (h ^ wp.uint32(round_index)) * FNV_PRIME
    h = (h ^ wp.uint32(iteration)) * FNV_PRIME
    h = (h ^ wp.uint32(colour)) * FNV_PRIME
    return int(h >> wp.uint32(1))


@wp.struct
class MoveParameters:
    """The Monte Carlo step (paper 2.3, eq. 15): eta, surface attraction k_s, motion limit k_l,
    overlap radius r_o [m], surface query distance [m], step halvings, patience (iterations at rest
    before a node stops trying) and the run's seed; the objective (``LOSS_SQUARED`` or
    ``LOSS_TOLERANCE`` with its band and scale [m] and spread [m^2], :func:`link_cost`); the link
    weights per node (empty: every link weighs 1; else a link weighs the smaller of its nodes')."""

    eta: float
    attraction: float
    motion_limit: float
    overlap_radius: float
    max_dist: float
    tries: int
    patience: int
    seed: int
    loss: int
    band: float
    scale: float
    spread: float
    weight: wp.array(dtype=float)


@wp.func
def link_cost(x: float, rest: float, step: MoveParameters):
    """(cost, pull, weight) of a link of rest length `rest` [m] whose length is off it by x [m].

    Squares: x^2, pull x (half the derivative: the paper's threshold force). Tolerance: with the
    excess e = max(|x| - band, 0), the scale c and the squares' share s = spread / rest^2 (so that
    the squares price the relative error x / rest, as alpha' does),
    c^2 log(1 + (e / c)^2) + s x^2: nothing but s x^2 within the band, e^2-like just beyond, then
    levelling off (a rod far off costs hardly more than one just off). The weight is pull / x (the
    link's stiffness in a reweighted least-squares step), 1 for squares."""
    if step.loss == LOSS_SQUARED:
        return x * x, x, 1.0
    share = wp.min(step.spread / (rest * rest), 1.0)
    excess = wp.max(wp.abs(x) - step.band, 0.0)
    u2 = (excess / step.scale) * (excess / step.scale)
    cost = step.scale * step.scale * wp.log(1.0 + u2) + share * x * x
    pull = wp.sign(x) * excess / (1.0 + u2) + share * x
    weight = share
    if wp.abs(x) > 0.0:
        weight = pull / x
    return cost, pull, weight


@wp.func
def link_weight(i: int, j: int, step: MoveParameters) -> float:
    """How much the link i-j counts: the smaller of its nodes' weights (1 without weights)."""
    if step.weight.shape[0] == 0:
        return 1.0
    return wp.min(step.weight[i], step.weight[j])


@wp.func
def neighbour_terms(
    i: int,
    p: wp.vec3,
    node_x: wp.array(dtype=wp.vec3),
    nodes: Interactions,
    step: MoveParameters,
    with_direction: bool,
):
    """The one neighbour walk of node i placed at p: E_s (eq. 7 or the tolerance objective over
    its links, :func:`link_cost`, each times its :func:`link_weight` w_ij, plus (L - r_o)^2 for
    each unlinked neighbour inside the overlap radius) and, if `with_direction`, the search
    direction d_i = sum_j w_ij (R_ij / L_ij)^2 pull(L_ij - R_ij) u_ij: a pair closer than its
    threshold repels, a farther one attracts, with a Coulomb weight. Under the tolerance objective
    d_i is divided by the links' mean stiffness (multiplied by at most ``PRECONDITION_MAX``): about
    the step a reweighted least-squares solve would take, since links within or far beyond the band
    pull weakly."""
    e = float(0.0)
    d = wp.vec3(0.0)
    weights = float(0.0)
    stiffness = float(0.0)
    for k in range(nodes.link.shape[1]):
        j = nodes.link[i, k]
        if j >= 0:
            if nodes.state[j] != NODE_UNBORN:
                delta = node_x[j] - p
                l = wp.length(delta)
                rest = nodes.rest[i, k]
                cost, pull, weight = link_cost(l - rest, rest, step)
                counts = link_weight(i, j, step)
                e += counts * cost
                if with_direction and l > 0.0:
                    w = counts * (rest / l) * (rest / l)
                    d += w * pull * (delta / l)
                    weights += w
                    stiffness += w * wp.max(weight, 0.0)
    for k in range(nodes.near_count[i]):
        j = nodes.near[i, k]
        delta = node_x[j] - p
        l = wp.length(delta)
        if l < step.overlap_radius:
            e += (l - step.overlap_radius) * (l - step.overlap_radius)
            if with_direction and l > 0.0:
                w = (step.overlap_radius / l) * (step.overlap_radius / l)
                d += w * (l - step.overlap_radius) * (delta / l)
                weights += w
                stiffness += w
    if step.loss != LOSS_SQUARED and with_direction:
        d = d * wp.min(weights / wp.max(stiffness, weights / PRECONDITION_MAX), PRECONDITION_MAX)
    return e, d


@wp.func
def last_move_around(i: int, nodes: Interactions, node_moved_at: wp.array(dtype=wp.int32)) -> int:
    """The latest iteration at which node i or a node it interacts with moved."""
    last = node_moved_at[i]
    for k in range(nodes.link.shape[1]):
        j = nodes.link[i, k]
        if j >= 0:
            last = wp.max(last, node_moved_at[j])
    for k in range(nodes.near_count[i]):
        last = wp.max(last, node_moved_at[nodes.near[i, k]])
    return last


@wp.func
def mean_rest(i: int, nodes: Interactions) -> float:
    total = float(0.0)
    count = float(0.0)
    for k in range(nodes.link.shape[1]):
        if nodes.link[i, k] >= 0:
            total += nodes.rest[i, k]
            count += 1.0
    if count == 0.0:
        return 0.0
    return total / count


@wp.func
def pull_back_near(mesh: wp.uint64, p: wp.vec3, reach: float, attraction: float, max_dist: float) -> wp.vec3:
    """``closest.pull_back(mesh, p, attraction, max_dist)``, the same point, its query first cut off
    at `reach` [m] (``closest.query_near``): a move's candidate is a short step off the surface, its
    closest point that near (PBPM on the roof 4 % faster, 8 % under the tolerance objective)."""
    q = query_near(mesh, p, reach, max_dist)
    if q.result:
        return p + attraction * (wp.mesh_eval_position(mesh, q.face, q.u, q.v) - p)
    return p


@wp.kernel
def coulomb_move_kernel(
    mesh: wp.uint64,
    node_x: wp.array(dtype=wp.vec3),
    node_anchor: wp.array(dtype=wp.vec3),
    nodes: Interactions,
    node_moved_at: wp.array(dtype=wp.int32),
    movers: wp.array(dtype=wp.int32),
    counts: wp.array(dtype=wp.int32),
    slot: int,
    iteration: wp.array(dtype=wp.int32),
    step: MoveParameters,
    # outputs
    candidate: wp.array(dtype=wp.vec3),
    energy: wp.array(dtype=float),
    accepted: wp.array(dtype=wp.int32),
    active: wp.array(dtype=wp.int32),
):
    """One Monte Carlo step of each active mover (eq. 10): x' = x + lambda d with lambda in
    (0, eta], pulled back onto the surface (k_s), clamped to k_l R round its anchor (eq. 15),
    accepted only if E_s drops; otherwise retried with half the step. ``accepted[t]`` is 1 for a
    move to commit, 2 for no move (``energy[t]`` then holds E_s where the node stands), 0 for an
    inactive mover; ``active[0]`` counts the movers that tried. The movers are one colour class,
    counted in ``counts[slot]``; the slot also seeds their random steps."""
    t = wp.tid()
    if t >= counts[slot]:
        return
    i = movers[t]
    it = iteration[0]
    accepted[t] = 0
    if last_move_around(i, nodes, node_moved_at) < it - step.patience:
        return  # at rest among resting neighbours
    wp.atomic_add(active, 0, 1)
    p = node_x[i]
    e0, d = neighbour_terms(i, p, node_x, nodes, step, True)
    # Seeded by node id, not thread id: the same node draws the same numbers on any device.
    rng = wp.rand_init(mix_seed(step.seed, counts[SLOT_ROUND], it, slot), i)
    lam = step.eta * (1.0 - wp.randf(rng))
    limit = step.motion_limit * mean_rest(i, nodes)
    for _attempt in range(step.tries):
        reach = lam * wp.length(d) + NEAR_REACH * step.max_dist
        c = pull_back_near(mesh, p + lam * d, reach, step.attraction, step.max_dist)
        clamped = limit_motion(c, node_anchor[i], limit)
        if wp.length_sq(clamped - c) > 0.0:  # the clamp moved it off the surface again
            c = pull_back(mesh, clamped, step.attraction, step.max_dist)
        e, _d = neighbour_terms(i, c, node_x, nodes, step, False)
        if e < e0:
            candidate[t] = c
            energy[t] = e
            accepted[t] = 1
            return
        lam = 0.5 * lam
    energy[t] = e0
    accepted[t] = 2


@wp.kernel
def commit_kernel(
    movers: wp.array(dtype=wp.int32),
    counts: wp.array(dtype=wp.int32),
    slot: int,
    candidate: wp.array(dtype=wp.vec3),
    energy: wp.array(dtype=float),
    accepted: wp.array(dtype=wp.int32),
    iteration: wp.array(dtype=wp.int32),
    node_x_built: wp.array(dtype=wp.vec3),
    still: float,
    half_skin: float,
    inv_r2: float,
    # outputs
    node_x: wp.array(dtype=wp.vec3),
    node_energy: wp.array(dtype=float),
    node_moved_at: wp.array(dtype=wp.int32),
    rebuild: wp.array(dtype=wp.int32),
    total: wp.array(dtype=wp.int64),
):
    """Write each accepted candidate back, and the energy of every active mover (its change into
    the movers' fixed-point `total`, ``convergence.fixed_energy`` of 1 / R^2 = `inv_r2`); a move
    longer than `still` [m] marks the node as moved in this iteration, one farther than half the
    skin from where the neighbour lists were built asks for new lists."""
    t = wp.tid()
    if t >= counts[slot]:
        return
    if accepted[t] == 0:
        return
    i = movers[t]
    wp.atomic_add(total, 0, fixed_energy(energy[t], inv_r2) - fixed_energy(node_energy[i], inv_r2))
    node_energy[i] = energy[t]
    if accepted[t] != 1:
        return
    c = candidate[t]
    if wp.length(c - node_x[i]) > still:
        node_moved_at[i] = iteration[0]
    if wp.length(c - node_x_built[i]) > half_skin:
        rebuild[0] = 1
    node_x[i] = c


@wp.kernel
def energy_kernel(
    node_x: wp.array(dtype=wp.vec3),
    nodes: Interactions,
    movers: wp.array(dtype=wp.int32),
    counts: wp.array(dtype=wp.int32),
    slot: int,
    step: MoveParameters,
    inv_r2: float,
    # outputs
    node_energy: wp.array(dtype=float),
    total: wp.array(dtype=wp.int64),
):
    """E_s of each mover at its current position, also added to the movers' fixed-point `total`
    (``convergence.fixed_energy`` of 1 / R^2 = `inv_r2`)."""
    t = wp.tid()
    if t >= counts[slot]:
        return
    i = movers[t]
    e, _d = neighbour_terms(i, node_x[i], node_x, nodes, step, False)
    node_energy[i] = e
    wp.atomic_add(total, 0, fixed_energy(e, inv_r2))
