"""Point-to-grid distances for the surface coverage figure (``warpgrid.metrics.coverage``).

The grid's faces (triangles; quads split in two) are a :class:`warp.Mesh` in a recentred local
frame, float32, metres. For each sample point of the surface the kernel finds the closest point
of the grid mesh and splits the offset (sample - closest) into its part along that triangle's
normal and the rest, in the triangle's plane: a sample over a face has no in-plane part, a
sample beyond the grid's edge has one. A second kernel tells which points have a grid node
within a radius (a hash grid over the nodes), so that the patch search queries the mesh only for
the places no node is near.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def grid_offset_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    # outputs
    normal_offset: wp.array(dtype=float),
    plane_offset: wp.array(dtype=float),
    face: wp.array(dtype=wp.int32),
):
    """Offset of each point from its closest grid point: |along the face normal|, |in its plane|.

    A miss (no grid face within ``max_dist``) writes ``face = -1`` and ``max_dist`` twice.
    """
    tid = wp.tid()
    p = points[tid]
    q = wp.mesh_query_point_no_sign(mesh, p, max_dist)
    if q.result:
        c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        n = wp.mesh_eval_face_normal(mesh, q.face)
        d = p - c
        a = wp.dot(d, n)
        normal_offset[tid] = wp.abs(a)
        plane_offset[tid] = wp.length(d - a * n)
        face[tid] = q.face
    else:
        normal_offset[tid] = max_dist
        plane_offset[tid] = max_dist
        face[tid] = -1


@wp.kernel
def near_node_kernel(
    grid: wp.uint64,
    nodes: wp.array(dtype=wp.vec3),
    points: wp.array(dtype=wp.vec3),
    radius: float,
    # outputs
    near: wp.array(dtype=wp.int32),
):
    """1 where a node (of the hash grid built over ``nodes``) lies within ``radius`` of the point,
    else 0; the search stops at the first such node."""
    tid = wp.tid()
    p = points[tid]
    found = int(0)
    j = int(0)
    query = wp.hash_grid_query(grid, p, radius)
    while wp.hash_grid_query_next(query, j):
        if wp.length(nodes[j] - p) <= radius:
            found = 1
            break
    near[tid] = found
