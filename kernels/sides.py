"""Long sides: the nodes of rods and faces with a side longer than a bound.

Trimming's band (warpgrid.boundary.band) must hold every node of a rod or face whose side could
reach the boundary from beyond it; the sides of a whole grid are millions, so they are measured
here, one row (a rod or a face) per thread, in float64. Rows marking the same node all write 1.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def long_sides_kernel(
    x: wp.array(dtype=wp.vec3d),
    rows: wp.array2d(dtype=wp.int64),
    closed: int,
    bound2: wp.float64,
    # output
    marked: wp.array(dtype=wp.uint8),
):
    """Mark the nodes of each row of ``rows`` (node ids) with a side longer than sqrt(``bound2``):
    sides from column k to k + 1, and from the last back to the first where ``closed`` (a face;
    a rod's one side is its two columns), in that order; the first side before the loop (a rod's
    only one: no loop) and the closing one after it (no modulo), for speed."""
    i = wp.tid()
    width = rows.shape[1]
    d = x[rows[i, 1]] - x[rows[i, 0]]
    longest = wp.max(wp.float64(0.0), wp.dot(d, d))
    for k in range(2, width):
        d = x[rows[i, k]] - x[rows[i, k - 1]]
        longest = wp.max(longest, wp.dot(d, d))
    if closed != 0:
        d = x[rows[i, 0]] - x[rows[i, width - 1]]
        longest = wp.max(longest, wp.dot(d, d))
    if longest > bound2:
        for k in range(width):
            marked[rows[i, k]] = wp.uint8(1)
