"""A boundary track: the stretch of boundary polyline each boundary node of a finished grid may
slide along (``coulomb_move_kernel`` puts such a node on it instead of on the surface).

Each node's stretch is its own run of segments (copied out of the boundary loop around where the
node stands), so a node never wanders past its stretch, nor round a loop's seam.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.struct
class BoundaryTrack:
    """Per node: its first segment (-1 for a node not on the track) and how many; per segment: its
    start and end [m] (local frame)."""

    first: wp.array(dtype=wp.int32)
    count: wp.array(dtype=wp.int32)
    start: wp.array(dtype=wp.vec3)
    end: wp.array(dtype=wp.vec3)


@wp.func
def closest_on_segment(p: wp.vec3, a: wp.vec3, b: wp.vec3) -> wp.vec3:
    ab = b - a
    length_sq = wp.dot(ab, ab)
    if length_sq <= 0.0:
        return a
    t = wp.clamp(wp.dot(p - a, ab) / length_sq, 0.0, 1.0)
    return a + t * ab


@wp.func
def closest_on_track(track: BoundaryTrack, i: int, p: wp.vec3) -> wp.vec3:
    """The point of node i's stretch of the track nearest p (the first of equals, in track order)."""
    first = track.first[i]
    best = closest_on_segment(p, track.start[first], track.end[first])
    best_sq = wp.length_sq(best - p)
    for k in range(first + 1, first + track.count[i]):
        c = closest_on_segment(p, track.start[k], track.end[k])
        c_sq = wp.length_sq(c - p)
        if c_sq < best_sq:
            best = c
            best_sq = c_sq
    return best


@wp.kernel
def closest_on_track_kernel(
    track: BoundaryTrack,
    ids: wp.array(dtype=wp.int32),
    points: wp.array(dtype=wp.vec3),
    # outputs
    closest: wp.array(dtype=wp.vec3),
):
    """The point of node ``ids[t]``'s stretch nearest ``points[t]``."""
    t = wp.tid()
    closest[t] = closest_on_track(track, ids[t], points[t])
