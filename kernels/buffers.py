"""Node states, and scatter/gather between capacity-sized node buffers and the rows a round touches."""

import warp as wp

wp.set_module_options({"enable_backward": False})

# On the device a node's state says only placed (not NODE_UNBORN) or not: Growth.set_state writes it
# only where a node is dropped or placed, so a kernel must not tell NODE_FIXED from NODE_FREE.
NODE_UNBORN = wp.constant(0)  # never placed, or dropped off the surface
NODE_FIXED = wp.constant(1)
NODE_FREE = wp.constant(2)

# Slots of a relaxation round's `counts` array (int32); the movers per colour class follow them.
SLOT_ALL = wp.constant(0)  # all movers
SLOT_CONTEXT = wp.constant(1)  # the nodes the movers can meet
SLOT_ROUND = wp.constant(2)  # the round's index, for the random seeds
COUNT_SLOTS = 4


@wp.struct
class Interactions:
    """What a node interacts with, per node id: its lattice links (direction order, -1 none) and
    their rest lengths R_ij [m], the node states, and its list of unlinked neighbours
    (``kernels.neighbours``) with their count."""

    link: wp.array2d(dtype=wp.int32)
    rest: wp.array2d(dtype=float)
    state: wp.array(dtype=wp.int32)
    near: wp.array2d(dtype=wp.int32)
    near_count: wp.array(dtype=wp.int32)


@wp.func
def put_node(
    i: int,
    p: wp.vec4,
    state: wp.int32,
    node_x: wp.array(dtype=wp.vec3),
    node_anchor: wp.array(dtype=wp.vec3),
    node_state: wp.array(dtype=wp.int32),
):
    """Place node i at the xyz of p (also its motion-limit anchor) with the given state."""
    node_x[i] = wp.vec3(p[0], p[1], p[2])
    node_anchor[i] = wp.vec3(p[0], p[1], p[2])
    node_state[i] = state


@wp.kernel
def scatter_rows_kernel(
    ids: wp.array(dtype=wp.int32),
    links: wp.array2d(dtype=wp.int32),
    rests: wp.array2d(dtype=float),
    first: int,
    rows: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec4),
    state: wp.int32,
    # outputs
    node_link: wp.array2d(dtype=wp.int32),
    node_rest: wp.array2d(dtype=float),
    node_x: wp.array(dtype=wp.vec3),
    node_anchor: wp.array(dtype=wp.vec3),
    node_state: wp.array(dtype=wp.int32),
):
    """Overwrite the link rows of nodes `ids`, and place ids[first:] at x[rows] (``put_node``): a
    round's new nodes in one launch (Growth.add)."""
    t, k = wp.tid()
    i = ids[t]
    node_link[i, k] = links[t, k]
    node_rest[i, k] = rests[t, k]
    if k == 0 and t >= first:
        put_node(i, x[rows[t - first]], state, node_x, node_anchor, node_state)


@wp.kernel
def scatter_nodes_kernel(
    ids: wp.array(dtype=wp.int32),
    rows: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec4),
    state: wp.int32,
    # outputs
    node_x: wp.array(dtype=wp.vec3),
    node_anchor: wp.array(dtype=wp.vec3),
    node_state: wp.array(dtype=wp.int32),
):
    """Place nodes `ids` at x[rows] (``put_node``): x is the host's points or the pull-back's
    (``kernels.closest.project_kernel``) as they lie."""
    t = wp.tid()
    put_node(ids[t], x[rows[t]], state, node_x, node_anchor, node_state)


@wp.kernel
def set_state_kernel(
    ids: wp.array(dtype=wp.int32),
    value: wp.int32,
    # outputs
    node_state: wp.array(dtype=wp.int32),
):
    t = wp.tid()
    node_state[ids[t]] = value


@wp.kernel
def anchor_here_kernel(
    ids: wp.array(dtype=wp.int32),
    node_x: wp.array(dtype=wp.vec3),
    # outputs
    node_anchor: wp.array(dtype=wp.vec3),
):
    """Re-anchor the motion limit of nodes `ids` at their current position."""
    t = wp.tid()
    node_anchor[ids[t]] = node_x[ids[t]]


@wp.kernel
def gather_points_kernel(
    node_x: wp.array(dtype=wp.vec3),
    ids: wp.array(dtype=wp.int32),
    # outputs
    points: wp.array(dtype=wp.vec3),
):
    """Copy the positions of a node subset into a contiguous buffer (for the hash grid)."""
    t = wp.tid()
    points[t] = node_x[ids[t]]


@wp.kernel
def fill_ids_kernel(
    ids: wp.array(dtype=wp.int32),
    counts: wp.array(dtype=wp.int32),
    slot: int,
    value: int,
    # outputs
    values: wp.array(dtype=wp.int32),
):
    """values[ids[t]] = value for the first counts[slot] ids."""
    t = wp.tid()
    if t < counts[slot]:
        values[ids[t]] = value
