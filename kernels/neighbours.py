"""Neighbour lists of the unlinked nodes near each mover (Verlet lists), built from a hash grid.

The overlap repulsion (paper 2.3: unlinked nodes closer than r_o repel) needs, for every mover,
the unlinked nodes within r_o. They are listed once within r_o + skin; the lists stay exact until
some node has moved more than half the skin since they were built (``commit_kernel`` flags that),
so the hash grid is rebuilt and queried only then, not in every iteration.
"""

import warp as wp

from .buffers import NODE_UNBORN, Interactions
from .closest import lies_on_edge

wp.set_module_options({"enable_backward": False})


@wp.func
def is_linked(i: int, j: int, node_link: wp.array2d(dtype=wp.int32)) -> bool:
    for k in range(node_link.shape[1]):
        if node_link[i, k] == j:
            return True
    return False


@wp.kernel
def gather_context_kernel(
    node_x: wp.array(dtype=wp.vec3),
    context: wp.array(dtype=wp.int32),
    counts: wp.array(dtype=wp.int32),
    slot: int,
    # outputs
    points: wp.array(dtype=wp.vec3),
):
    """Positions of the context nodes for the hash grid. Slots past the count (the launch size is
    a bucket) repeat the first node: the lists skip them by index. They are not sent far away,
    since a hash grid wraps coordinates and they would crowd some real cell instead."""
    t = wp.tid()
    if t < counts[slot]:
        points[t] = node_x[context[t]]
    else:
        points[t] = node_x[context[0]]


@wp.kernel
def neighbour_list_kernel(
    grid: wp.uint64,
    node_x: wp.array(dtype=wp.vec3),
    node_link: wp.array2d(dtype=wp.int32),
    node_state: wp.array(dtype=wp.int32),
    context: wp.array(dtype=wp.int32),
    movers: wp.array(dtype=wp.int32),
    counts: wp.array(dtype=wp.int32),
    context_slot: int,
    mover_slot: int,
    radius: float,
    # outputs
    node_near: wp.array2d(dtype=wp.int32),
    node_near_count: wp.array(dtype=wp.int32),
    node_x_built: wp.array(dtype=wp.vec3),
    overflow: wp.array(dtype=wp.int32),
):
    """List, for each mover, the unlinked placed context nodes within `radius`, in hash-grid order
    (at most node_near.shape[1]; more is counted in ``overflow``), and remember where it stood."""
    t = wp.tid()
    if t >= counts[mover_slot]:
        return
    i = movers[t]
    p = node_x[i]
    query = wp.hash_grid_query(grid, p, radius)
    c = int(0)
    n = int(0)
    while wp.hash_grid_query_next(query, c):
        if c < counts[context_slot]:
            j = context[c]
            if j != i and node_state[j] != NODE_UNBORN:
                if wp.length(node_x[j] - p) < radius:
                    if not is_linked(i, j, node_link):
                        if n < node_near.shape[1]:
                            node_near[i, n] = j
                            n += 1
                        else:
                            wp.atomic_add(overflow, 0, 1)
    node_near_count[i] = n
    node_x_built[i] = p


@wp.func
def nearest_listed(node_x: wp.array(dtype=wp.vec3), nodes: Interactions, i: int) -> float:
    """Distance [m] from node i to its nearest placed, unlinked listed neighbour (a large number
    where none is; 0 for a full neighbour list: a crowd that only a fold makes)."""
    nearest = float(1.0e30)
    if nodes.near_count[i] >= nodes.near.shape[1]:
        nearest = 0.0
    for k in range(nodes.near_count[i]):
        j = nodes.near[i, k]
        if nodes.state[j] != NODE_UNBORN:
            nearest = wp.min(nearest, wp.length(node_x[j] - node_x[i]))
    return nearest


@wp.func
def crowded(node_x: wp.array(dtype=wp.vec3), nodes: Interactions, i: int, radius: float) -> int:
    """1 where node i has a placed, unlinked listed neighbour closer than `radius` [m] (or a full
    neighbour list), else 0 (:func:`nearest_listed`)."""
    if nearest_listed(node_x, nodes, i) < radius:
        return 1
    return 0


@wp.kernel
def overlap_kernel(
    node_x: wp.array(dtype=wp.vec3),
    nodes: Interactions,
    ids: wp.array(dtype=wp.int32),
    radius: float,
    # outputs
    overlapping: wp.array(dtype=wp.int32),
):
    """1 for each node of `ids` :func:`crowded` within `radius` [m], else 0."""
    t = wp.tid()
    overlapping[t] = crowded(node_x, nodes, ids[t], radius)


# Bits of ring_flags_kernel's flags.
FLAG_EDGE = wp.constant(1)
FLAG_NEAR = wp.constant(2)
FLAG_OVERLAP = wp.constant(4)


@wp.kernel
def ring_flags_kernel(
    mesh: wp.uint64,
    face_sides: wp.array(dtype=wp.int32),
    node_x: wp.array(dtype=wp.vec3),
    nodes: Interactions,
    ids: wp.array(dtype=wp.int32),
    edge_reach: float,
    edge_dist: float,
    near_radius: float,
    overlap_radius: float,
    # outputs
    flags: wp.array(dtype=wp.int32),
):
    """The checks of a relaxed front's nodes `ids` at once, as bits (one array: one read-back):
    FLAG_EDGE where the closest surface point (within `edge_dist`, cut off at `edge_reach` first)
    lies on the mesh's boundary (``on_edge_kernel``), FLAG_NEAR and FLAG_OVERLAP where
    :func:`crowded` within `near_radius` and `overlap_radius` (one walk of the list)."""
    t = wp.tid()
    i = ids[t]
    nearest = nearest_listed(node_x, nodes, i)  # one walk of the list for both radii
    flags[t] = FLAG_EDGE * lies_on_edge(mesh, face_sides, node_x[i], edge_reach, edge_dist)
    if nearest < near_radius:
        flags[t] += FLAG_NEAR
    if nearest < overlap_radius:
        flags[t] += FLAG_OVERLAP
