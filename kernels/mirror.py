"""Mirror prediction of new nodes (paper Fig. 4b and Fig. 11d).

A new node D opposite fixed node A across the fixed edge BC is predicted by reflecting A across
the line BC in the plane ABC: D = 2 M - A, M the foot of A on BC. A node with no such rhombus
(a hexagon corner) continues its lattice line instead: D = 2 B - A. With several rhombi the
predictions are averaged.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def reflect_across_line(a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wp.vec3:
    """Reflection of a across the line through b and c (it stays in the plane abc)."""
    bc = c - b
    denom = wp.dot(bc, bc)
    t = float(0.5)
    if denom > 0.0:
        t = wp.dot(a - b, bc) / denom
    foot = b + t * bc
    return 2.0 * foot - a


@wp.kernel
def mirror_predict_kernel(
    node_x: wp.array(dtype=wp.vec3),
    stencils: wp.array3d(dtype=wp.int32),
    # outputs
    predicted: wp.array(dtype=wp.vec3),
):
    """Predict new node t from its stencils (A, B, C) (K per node, A = -1 marks an unused slot;
    C = -1 means line continuation D = 2 B - A); every entry is written."""
    t = wp.tid()
    total = wp.vec3(0.0)
    count = float(0.0)
    for k in range(stencils.shape[1]):
        a = stencils[t, k, 0]
        b = stencils[t, k, 1]
        c = stencils[t, k, 2]
        if a >= 0:
            if c >= 0:
                total += reflect_across_line(node_x[a], node_x[b], node_x[c])
            else:
                total += 2.0 * node_x[b] - node_x[a]
            count += 1.0
    if count > 0.0:
        total = total / count
    predicted[t] = total  # zero without a stencil
