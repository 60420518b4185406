"""Surface attraction (paper eq. 8) and the motion limit (eq. 15) on a wp.Mesh.

Positions are in the surface's local (recentred) frame, float32.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

# A projection whose offset leans more than this off the face normal left the surface over its edge.
OFF_SURFACE_COS = wp.constant(0.97)  # cos(14 deg)
# A closest point within this barycentric weight of a face side lies on it (float32 round-off).
ON_SIDE = wp.constant(1e-6)


# Bound on a distance's float error, relative to the coordinates (query_near).
ROUNDING = wp.constant(1.0e-5)


@wp.func
def query_near(mesh: wp.uint64, p: wp.vec3, reach: float, max_dist: float):
    """``wp.mesh_query_point_no_sign(mesh, p, max_dist)``, the same face and weights, its query
    first cut off at `reach` [m]: a BVH query opens only the boxes within its bound, and the
    points asked (a move's candidate, a prediction, a relaxed node) mostly lie that near.

    Why the same (read in Warp 1.20.1's ``mesh_query_point_no_sign``;
    tests/kernels/test_pull_back_near.py guards it on every device and Warp upgrade): the query
    walks the BVH nearer child first, an order its bound does not change, so a shorter bound only
    cuts off subtrees beyond `reach`. Their faces lie beyond `reach` less a
    rounding of the computed distances (about 1e-6 m on the roof), and change the walk only through
    boxes within roundings of the cut-off. A closest point nearer than `reach` less ``8 ROUNDING
    (|p| + reach)``, hundreds of roundings, is thus the one the query to `max_dist` finds, a tie
    going to the same face; with none found, or one nearer the cut-off, the query to `max_dist` is
    made."""
    r = wp.min(reach, max_dist)
    if r < max_dist:
        q = wp.mesh_query_point_no_sign(mesh, p, r)
        if q.result:
            cp = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
            margin = 8.0 * ROUNDING * (wp.max(wp.max(wp.abs(p[0]), wp.abs(p[1])), wp.abs(p[2])) + r)
            if wp.length(cp - p) < r - margin:
                return q
    return wp.mesh_query_point_no_sign(mesh, p, max_dist)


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
def on_boundary_side(sides: int, u: float, v: float) -> bool:
    """Whether the face point of barycentric weights u (vertex 0) and v (vertex 1) lies on the
    boundary: on a boundary side (bit k of `sides`: the side from vertex k to vertex k + 1) or at a
    boundary vertex (bit 3 + k: vertex k)."""
    w = 1.0 - u - v
    if ((sides & 1) != 0 and w <= ON_SIDE) or ((sides & 2) != 0 and u <= ON_SIDE):
        return True
    if (sides & 4) != 0 and v <= ON_SIDE:
        return True
    if ((sides & 8) != 0 and u >= 1.0 - ON_SIDE) or ((sides & 16) != 0 and v >= 1.0 - ON_SIDE):
        return True
    return (sides & 32) != 0 and w >= 1.0 - ON_SIDE


@wp.func
def is_off_surface(mesh: wp.uint64, p: wp.vec3, cp: wp.vec3, face: int, u: float, v: float, sides: int,
                   min_offset: float) -> bool:
    """A point is off the surface when its closest point sits on a boundary side of the mesh and
    the offset to it is not along the face normal: it lies beyond the boundary, not just above or
    below the surface. (Where the closest point is inside the mesh, an offset that leans off the
    face normal only means the point is over an edge between facets.)"""
    offset = p - cp
    dist = wp.length(offset)
    if dist <= min_offset:
        return False
    if not on_boundary_side(sides, u, v):
        return False
    n = wp.mesh_eval_face_normal(mesh, face)
    return wp.abs(wp.dot(offset, n)) < OFF_SURFACE_COS * dist


@wp.kernel
def project_kernel(
    mesh: wp.uint64,
    face_sides: wp.array(dtype=wp.int32),
    points: wp.array(dtype=wp.vec3),
    reach: float,
    max_dist: float,
    min_offset: float,
    # outputs
    landed: wp.array(dtype=wp.vec4),
):
    """Pull each point fully onto the surface: xyz of `landed` the projected point (the point
    itself where no surface is within max_dist), w 1 where it landed on the surface, 0 where it fell
    off its edge or found none (one array: one read-back). The query is cut off at `reach` first
    (:func:`query_near`). ``face_sides``: the boundary sides of each face (bit mask, see
    :func:`on_boundary_side`)."""
    t = wp.tid()
    p = points[t]
    q = query_near(mesh, p, reach, max_dist)
    on = float(0.0)
    cp = p
    if q.result:
        cp = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        if not is_off_surface(mesh, p, cp, q.face, q.u, q.v, face_sides[q.face], min_offset):
            on = 1.0
    landed[t] = wp.vec4(cp[0], cp[1], cp[2], on)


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


@wp.func
def lies_on_edge(mesh: wp.uint64, face_sides: wp.array(dtype=wp.int32), p: wp.vec3, reach: float,
                 max_dist: float) -> int:
    """1 where the closest surface point to p (within max_dist) lies on the mesh's boundary, else 0;
    the query cut off at `reach` first (:func:`query_near`)."""
    q = query_near(mesh, p, reach, max_dist)
    if q.result:
        if on_boundary_side(face_sides[q.face], q.u, q.v):
            return 1
    return 0


@wp.kernel
def on_edge_kernel(
    mesh: wp.uint64,
    face_sides: wp.array(dtype=wp.int32),
    node_x: wp.array(dtype=wp.vec3),
    ids: wp.array(dtype=wp.int32),
    reach: float,
    max_dist: float,
    # outputs
    on_edge: wp.array(dtype=wp.int32),
):
    """1 for each node of `ids` whose closest surface point lies on the mesh's boundary (a node the
    pull-back holds on the edge), else 0."""
    t = wp.tid()
    on_edge[t] = lies_on_edge(mesh, face_sides, node_x[ids[t]], reach, max_dist)
