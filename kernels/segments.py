"""Nearest-segment candidates: per point, the few segments that can be nearest to it.

The host decides the nearest exactly among them (warpgrid.geometry.distance.SegmentIndex); the
kernel only prunes, in float64, so a slack ``margin`` far above its rounding keeps every segment
whose exact distance can be the least. Segments come in groups of consecutive ones (a boundary
loop's run), each in a ball (centre, radius): a group is measured only where its ball comes
within the best distance so far, so a point near the boundary measures a few groups.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def segment_distance(p: wp.vec3d, a: wp.vec3d, ab: wp.vec3d, inv_ab2: wp.float64) -> wp.float64:
    """Distance from p to segment a, a + ab (inv_ab2 = 1 / |ab|^2): the clipped projection."""
    ap = p - a
    t = wp.clamp(wp.dot(ap, ab) * inv_ab2, wp.float64(0.0), wp.float64(1.0))
    return wp.length(ap - t * ab)


@wp.kernel
def segment_candidates_kernel(
    points: wp.array(dtype=wp.vec3d),
    seg_a: wp.array(dtype=wp.vec3d),
    seg_ab: wp.array(dtype=wp.vec3d),
    seg_inv_ab2: wp.array(dtype=wp.float64),
    group_centre: wp.array(dtype=wp.vec3d),
    group_radius: wp.array(dtype=wp.float64),
    group_size: int,
    margin: wp.float64,
    # outputs
    candidate_count: wp.array(dtype=wp.int32),
    candidates: wp.array2d(dtype=wp.int32),
):
    """Per point, the segments (in index order) within ``margin`` of its least distance, the
    first ``candidates.shape[1]`` of them, and how many there are (0 where none is finite)."""
    i = wp.tid()
    p = points[i]
    count = seg_a.shape[0]
    groups = group_centre.shape[0]
    # the group whose ball comes nearest first: its segments make a tight bound for the others
    first = int(0)
    reach = wp.float64(1e300)
    for g in range(groups):
        gap = wp.length(p - group_centre[g]) - group_radius[g]
        if gap < reach:
            first, reach = g, gap
    best = wp.float64(1e300)
    second = wp.float64(1e300)  # the least distance of the other segments measured
    nearest = int(-1)
    for j in range(groups):
        g = (first + j) % groups  # the first group, then the others
        if j == 0 or wp.length(p - group_centre[g]) - group_radius[g] <= best + margin:
            for k in range(g * group_size, wp.min((g + 1) * group_size, count)):
                d = segment_distance(p, seg_a[k], seg_ab[k], seg_inv_ab2[k])
                if d < best:
                    second, best, nearest = best, d, k
                elif d < second:
                    second = d
    if second > best + margin:  # no other segment comes near: the usual case
        candidates[i, 0] = wp.int32(nearest)
        candidate_count[i] = wp.int32(1)
        return
    limit = best + margin
    found = int(0)
    room = candidates.shape[1]
    for g in range(groups):
        if wp.length(p - group_centre[g]) - group_radius[g] <= limit + margin:
            for k in range(g * group_size, wp.min((g + 1) * group_size, count)):
                if segment_distance(p, seg_a[k], seg_ab[k], seg_inv_ab2[k]) <= limit:
                    if found < room:
                        candidates[i, found] = k
                    found += 1
    candidate_count[i] = wp.int32(found)
