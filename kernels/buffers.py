"""Scatter updates into capacity-sized node buffers (rows that a new round touched)."""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def scatter_links_kernel(
    ids: wp.array(dtype=wp.int32),
    links: wp.array2d(dtype=wp.int32),
    rests: wp.array2d(dtype=float),
    # outputs
    node_link: wp.array2d(dtype=wp.int32),
    node_rest: wp.array2d(dtype=float),
):
    """Overwrite the link rows of nodes `ids`."""
    t, k = wp.tid()
    i = ids[t]
    node_link[i, k] = links[t, k]
    node_rest[i, k] = rests[t, k]


@wp.kernel
def scatter_nodes_kernel(
    ids: wp.array(dtype=wp.int32),
    x: wp.array(dtype=wp.vec3),
    state: wp.array(dtype=wp.int32),
    # outputs
    node_x: wp.array(dtype=wp.vec3),
    node_anchor: wp.array(dtype=wp.vec3),
    node_state: wp.array(dtype=wp.int32),
):
    """Place nodes `ids` at x (also their motion-limit anchor) with the given state."""
    t = wp.tid()
    i = ids[t]
    node_x[i] = x[t]
    node_anchor[i] = x[t]
    node_state[i] = state[t]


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
