"""Ray casts onto a :class:`warp.Mesh`: the projection of the mapping method (paper 3.3, 4.2.2).

Used by :func:`warpgrid.methods.mapping.mapping`: each planar lattice node is cast along one direction
onto the surface, and the first hit is the node. Coordinates are the surface's local (recentred)
frame, in metres, float32.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel
def ray_cast_kernel(
    mesh: wp.uint64,
    starts: wp.array(dtype=wp.vec3),
    direction: wp.vec3,
    max_t: float,
    # outputs
    hit_point: wp.array(dtype=wp.vec3),
    hit_t: wp.array(dtype=float),
    hit_face: wp.array(dtype=wp.int32),
):
    """First hit of the ray ``starts[i] + t direction``, 0 <= t < ``max_t``, on the mesh.

    ``direction`` is a unit vector, so ``t`` is a distance [m]. A miss writes ``face = -1``,
    ``t = max_t`` and leaves the start point in ``hit_point``.
    """
    tid = wp.tid()
    start = starts[tid]
    q = wp.mesh_query_ray(mesh, start, direction, max_t)
    if q.result:
        hit_point[tid] = start + q.t * direction
        hit_t[tid] = q.t
        hit_face[tid] = q.face
    else:
        hit_point[tid] = start
        hit_t[tid] = max_t
        hit_face[tid] = -1
