"""Surface attraction (paper eq. 8) and the motion limit (eq. 15) on a wp.Mesh.

Positions are in the surface's local (recentred) frame, float32.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

# A projection whose offset leans more than this off the face normal left the surface over its edge.
OFF_SURFACE_COS = wp.constant(0.97)  # cos(14 deg)


@wp.func
def closest_on_mesh(mesh: wp.uint64, p: wp.vec3, max_dist: float):
    """Closest mesh point to p and whether one lies within max_dist."""
    q = wp.mesh_query_point_no_sign(mesh, p, max_dist)
    if q.result:
        return wp.mesh_eval_position(mesh, q.face, q.u, q.v), q.face, True
    return p, -1, False


@wp.func
def pull_back(mesh: wp.uint64, p: wp.vec3, attraction: float, max_dist: float) -> wp.vec3:
    """Move p the fraction `attraction` (k_s) of the way to the surface."""
    cp, face, hit = closest_on_mesh(mesh, p, max_dist)
    if hit:
        return p + attraction * (cp - p)
    return p


@wp.func
def limit_motion(p: wp.vec3, anchor: wp.vec3, limit: float) -> wp.vec3:
    """Clamp p into the ball of radius `limit` round `anchor` (eq. 15, l_DE <= k_l R)."""
    offset = p - anchor
    dist = wp.length(offset)
    if dist > limit:
        return anchor + offset * (limit / dist)
    return p


@wp.func
def is_off_surface(mesh: wp.uint64, p: wp.vec3, cp: wp.vec3, face: int, min_offset: float) -> bool:
    """A point is off the surface when its closest point is not along the face normal: it lies
    beyond the boundary, so the closest point sits on a boundary edge."""
    offset = p - cp
    dist = wp.length(offset)
    if dist <= min_offset:
        return False
    n = wp.mesh_eval_face_normal(mesh, face)
    return wp.abs(wp.dot(offset, n)) < OFF_SURFACE_COS * dist


@wp.kernel
def project_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    min_offset: float,
    # outputs
    projected: wp.array(dtype=wp.vec3),
    off_surface: wp.array(dtype=wp.int32),
):
    """Pull each point fully onto the surface and flag those that fell off its edge or found no
    surface within max_dist."""
    t = wp.tid()
    p = points[t]
    cp, face, hit = closest_on_mesh(mesh, p, max_dist)
    projected[t] = cp
    off = int(0)
    if not hit:
        off = 1
    elif is_off_surface(mesh, p, cp, face, min_offset):
        off = 1
    off_surface[t] = off


@wp.kernel
def closest_point_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    # outputs
    closest: wp.array(dtype=wp.vec3),
    face: wp.array(dtype=wp.int32),
):
    """Closest mesh point to each query point within ``max_dist``; a miss writes ``face = -1``
    and leaves the query point itself in ``closest``."""
    t = wp.tid()
    cp, f, hit = closest_on_mesh(mesh, points[t], max_dist)
    closest[t] = cp
    face[t] = f
