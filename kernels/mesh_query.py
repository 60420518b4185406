"""Closest-point queries on a :class:`warp.Mesh`.

Used by :meth:`warpgrid.surface.Surface.closest_point`; coordinates are the
surface's local (recentred) frame, in metres, float32.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def closest_point_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    closest: wp.array(dtype=wp.vec3),
    face: wp.array(dtype=wp.int32),
):
    """Closest mesh point to each query point within ``max_dist``.

    A miss (no face within ``max_dist``) writes ``face = -1`` and leaves the
    query point itself in ``closest``.
    """
    tid = wp.tid()
    p = points[tid]
    q = wp.mesh_query_point_no_sign(mesh, p, max_dist)
    if q.result:
        closest[tid] = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        face[tid] = q.face
    else:
        closest[tid] = p
        face[tid] = -1
