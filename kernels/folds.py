"""Fold check of a growing front on the device (paper 4.2.2): the lattice cells at the front's
nodes whose faces turn against the surface, counted where the links and positions live, so only
the count comes back to the host."""

import warp as wp

from .buffers import NODE_UNBORN

wp.set_module_options({"enable_backward": False})


@wp.func
def step(node_link: wp.array2d(dtype=wp.int32), i: int, direction: int) -> int:
    """The node one link from node i in `direction` (-1 where none is); i itself for direction -1."""
    if direction < 0:
        return i
    return node_link[i, direction]


@wp.func
def holds(sorted_ids: wp.array(dtype=wp.int32), value: int) -> bool:
    """Whether `value` is one of `sorted_ids` (ascending), by bisection."""
    lo = int(0)
    hi = sorted_ids.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if sorted_ids[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    if lo < sorted_ids.shape[0]:
        return sorted_ids[lo] == value
    return False


@wp.func
def turns_against(mesh: wp.uint64, a: wp.vec3, b: wp.vec3, c: wp.vec3, max_dist: float, axis: wp.vec3d,
                  lean: wp.float64) -> int:
    """1 if triangle a, b, c (counter-clockwise) turns against the normal of the surface face
    nearest its centroid, else 0. A triangle whose normal leans less than the surface's normals
    allow off their cone's `axis` (``dot(n, axis) > lean |n|``, :func:`face_normals_kernel`) meets
    every face normal at under 90 degrees, the float32 test included: 0 without the query."""
    n = wp.cross(b - a, c - a)
    wide = wp.vec3d(n)
    if wp.dot(wide, axis) > lean * wp.length(wide):
        return 0
    q = wp.mesh_query_point_no_sign(mesh, (a + b + c) / 3.0, max_dist)
    if q.result:
        if wp.dot(n, wp.mesh_eval_face_normal(mesh, q.face)) <= 0.0:
            return 1
    return 0


@wp.kernel
def face_normals_kernel(mesh: wp.uint64, normals: wp.array(dtype=wp.vec3)):
    """The normal of every mesh face, as the queries see them (for their cone: ``lean``)."""
    f = wp.tid()
    normals[f] = wp.mesh_eval_face_normal(mesh, f)


@wp.kernel
def flipped_cells_kernel(
    mesh: wp.uint64,
    node_x: wp.array(dtype=wp.vec3),
    node_link: wp.array2d(dtype=wp.int32),
    node_state: wp.array(dtype=wp.int32),
    ids: wp.array(dtype=wp.int32),
    to_anchor: wp.array(dtype=wp.int32),
    to_corner: wp.array(dtype=wp.int32),
    face_corners: wp.array2d(dtype=wp.int32),
    max_dist: float,
    axis: wp.vec3d,
    lean: wp.float64,
    # outputs
    count: wp.array(dtype=wp.int32),
):
    """Add to count[0] the faces turned against the surface of every cell with a corner at a node
    of `ids` (ascending, distinct), each cell once: thread (t, k) takes the cell whose corner k
    is node ids[t] unless an earlier corner of it is a node of `ids`. A face counts where its
    corners are all placed. The tables are ``lattice.cell_steps``; `axis` and `lean` skip the
    query where no face can turn (:func:`turns_against`)."""
    t, k = wp.tid()
    anchor = step(node_link, ids[t], to_anchor[k])
    if anchor < 0:
        return
    if node_state[anchor] == NODE_UNBORN:
        return
    for e in range(k):
        corner = step(node_link, anchor, to_corner[e])
        if corner >= 0:
            if holds(ids, corner):
                return
    flipped = int(0)
    for f in range(face_corners.shape[0]):
        a = step(node_link, anchor, face_corners[f, 0])
        b = step(node_link, anchor, face_corners[f, 1])
        c = step(node_link, anchor, face_corners[f, 2])
        if a >= 0 and b >= 0 and c >= 0:
            if node_state[a] != NODE_UNBORN and node_state[b] != NODE_UNBORN and node_state[c] != NODE_UNBORN:
                flipped += turns_against(mesh, node_x[a], node_x[b], node_x[c], max_dist, axis, lean)
    if flipped > 0:
        wp.atomic_add(count, 0, flipped)


@wp.kernel
def quad_suspects_kernel(
    mesh: wp.uint64,
    node_x: wp.array(dtype=wp.vec3),
    quads: wp.array2d(dtype=wp.int32),
    origin: wp.vec3d,
    max_dist: float,
    face_normals: wp.array(dtype=wp.vec3d),
    cos_fold: wp.float64,
    margin: wp.float64,
    # outputs
    suspect: wp.array(dtype=wp.int32),
):
    """0 for each quad (its node ids, D third, listed counter-clockwise about the surface's normal
    as it should be) that is sure not to fold, else 1: all its angles over the fold angle (cos
    under ``cos_fold - margin``) and its normal along the normal of the surface face nearest D by
    more than ``margin`` (relative).
    In float64 from the float32 positions; the face is found from D as the host would ask for it
    (world and back, in float64, then float32), its normal is the host's (``face_normals``). The
    margin covers the rounding, so the host's exact test can only fold the suspects."""
    t = wp.tid()
    p0 = wp.vec3d(node_x[quads[t, 0]])
    p1 = wp.vec3d(node_x[quads[t, 1]])
    p2 = wp.vec3d(node_x[quads[t, 2]])
    p3 = wp.vec3d(node_x[quads[t, 3]])
    sure = True
    for corner in range(4):
        here = p0
        before = p3
        after = p1
        if corner == 1:
            here = p1
            before = p0
            after = p2
        elif corner == 2:
            here = p2
            before = p1
            after = p3
        elif corner == 3:
            here = p3
            before = p2
            after = p0
        u = before - here
        v = after - here
        if not (wp.dot(u, v) < (cos_fold - margin) * wp.length(u) * wp.length(v)):
            sure = False
    q = wp.mesh_query_point_no_sign(mesh, wp.vec3((p2 + origin) - origin), max_dist)
    face = int(0)
    if q.result:
        face = q.face
    diagonal_a = p2 - p0
    diagonal_b = p3 - p1
    turn = wp.dot(wp.cross(diagonal_a, diagonal_b), face_normals[face])
    if not (turn > margin * wp.length(diagonal_a) * wp.length(diagonal_b)):
        sure = False
    flag = int(1)
    if sure:
        flag = 0
    suspect[t] = flag
