"""The band extension: rows of points out from every boundary loop, and the mesh's own curvature.

:func:`build_band` lays triangle strips outward from each boundary loop along rays in the
tangent plane (fans at convex corners, mitred rays at concave ones), cut where a ray comes
closer to another part of the boundary than to its own vertex; a ``place`` function puts the
rows in space. :func:`mesh_band` places them by second-order continuation of the mesh (local
quadric fits at the boundary, :func:`boundary_quadrics`); the footprint extension of a height
field (:mod:`.domain`) places them on the analytic surface.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import distinct
from ..geometry.distance import near_segment_distance
from ..geometry.vectors import tangent_frame, unit
from .mesh import unique_edges

if TYPE_CHECKING:
    from .surface import Surface

__all__ = ["MAX_ROWS", "NoExtension", "build_band", "finite", "mesh_band"]

_FAN_MIN = math.radians(35.0)  # convex turns above this get a fan of rays (round join)
_FAN_STEP = math.radians(22.5)  # largest angle between two rays of a fan
_MITER_CAP = 2.0  # longest mitred ray, in widths
# a band ray stops where it gets closer to another part of the boundary than this x its row distance
_VORONOI = 1.0 - 1e-3
MAX_ROWS = 64
"""Most rows of a band or of a grown parameter side."""
_SMOOTH_TURN = math.radians(2.0)  # vertices turning less than this are smooth, not corners


class NoExtension(Exception):
    """A generator cannot extend its surface; the message says why."""


def finite(points: np.ndarray) -> np.ndarray:
    """``points`` unchanged if all finite, else :class:`NoExtension`."""
    if not np.all(np.isfinite(points)):
        raise NoExtension("its generator returns non-finite points beyond the domain")
    return points


def _turns(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Signed turn [rad] of the closed loop x (K, 3) at each vertex, about the normals n (K, 3)."""
    e_prev, e_next = x - np.roll(x, 1, axis=0), np.roll(x, -1, axis=0) - x
    o_prev, o_next = np.cross(e_prev, n), np.cross(e_next, n)
    return np.arctan2(
        np.einsum("ij,ij->i", np.cross(o_prev, o_next), n), np.einsum("ij,ij->i", o_prev, o_next)
    )


def _band_columns(x: np.ndarray, n: np.ndarray):
    """Rays of a band along the closed loop x (K, 3) with unit normals n (K, 3).

    Returns, per ray, the loop index of its vertex, its unit direction in the
    tangent plane (outward: the loop runs with the surface on its left) and
    its length factor: convex turns over ``_FAN_MIN`` get a fan of rays from
    one edge normal to the other, other vertices one ray along the bisector,
    mitred (factor 1 / cos(turn / 2), at most ``_MITER_CAP``); at smooth
    vertices (turning under ``_SMOOTH_TURN``) the ray is normal to the
    tangent of the parabola through the vertex and its two neighbours.
    """

    def tangential(a):
        return unit(a - np.einsum("ij,ij->i", a, n)[:, None] * n)

    e_prev, e_next = x - np.roll(x, 1, axis=0), np.roll(x, -1, axis=0) - x
    o_prev, o_next = tangential(np.cross(e_prev, n)), tangential(np.cross(e_next, n))
    turn = np.arctan2(
        np.einsum("ij,ij->i", np.cross(o_prev, o_next), n), np.einsum("ij,ij->i", o_prev, o_next)
    )
    count = np.where(turn > _FAN_MIN, np.ceil(turn / _FAN_STEP).astype(np.int64) + 1, 1)
    vert = np.repeat(np.arange(len(x)), count)
    j = np.arange(len(vert)) - np.repeat(np.cumsum(count) - count, count)
    fan = count[vert] > 1
    alpha = np.where(fan, turn[vert] * j / np.maximum(count[vert] - 1, 1), 0.0)[:, None]
    op, nv = o_prev[vert], n[vert]
    rotated = np.cos(alpha) * op + np.sin(alpha) * np.cross(nv, op)
    mid = o_prev + o_next
    mid = unit(np.where(np.linalg.norm(mid, axis=1, keepdims=True) > 1e-6, mid, o_next))
    miter = np.minimum(1.0 / np.maximum(np.cos(0.5 * turn), 1e-9), _MITER_CAP)
    # where the loop is smooth, the ray is normal to the tangent of the quadratic through the
    # vertex and its neighbours: with uneven spacing the plain bisector of two chords of very
    # different length is off by a fraction of their angle, and close rays would cross
    h_prev = np.linalg.norm(e_prev, axis=1, keepdims=True)
    h_next = np.linalg.norm(e_next, axis=1, keepdims=True)
    tangent = (h_next * unit(e_prev) + h_prev * unit(e_next)) / np.maximum(h_prev + h_next, 1e-300)
    smooth = np.abs(turn) <= _SMOOTH_TURN
    mid = np.where(smooth[:, None], tangential(np.cross(tangent, n)), mid)
    miter = np.where(smooth, 1.0, miter)
    direction = np.where(fan[:, None], rotated, mid[vert])
    factor = np.where(fan, 1.0, miter[vert])
    return vert, unit(direction), factor


def _band_rows(x: np.ndarray, width: float) -> int:
    """Rows of a band: spacing about the boundary edge length, between width/32 and width/4."""
    h = float(np.median(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)))
    return int(np.clip(math.ceil(width / max(h, 1e-12)), 4, 32))


def build_band(core: Surface, widths, normals, place, *, planar: bool, chord_tol: float | None = None):
    """Triangle strips from every boundary loop outward: (points (P, 3), faces into [core; points]).

    ``place(vertex ids (C,), directions (C, 3), distances (C, R)) -> (C, R, 3)``
    positions the rows; ``planar`` measures rays and distances in xy. With
    ``chord_tol`` the rows are doubled until the midpoints along each ray
    are within it. Raises :class:`NoExtension` when ``place`` gives
    non-finite points.
    """
    base = len(core.vertices)
    flatten = np.array([1.0, 1.0, 0.0]) if planar else np.ones(3)
    segments = core.boundary_segments * flatten
    points, faces, offset = [], [], 0  # offset: the loop's first segment in core.boundary_segments
    for loop, width in zip(core.boundary_vertex_loops, widths, strict=True):
        if len(loop) < 3 or width <= 0:
            offset += len(loop)
            continue
        x = core.vertices[loop]
        vert, direction, factor = _band_columns(x * flatten, normals[loop])
        ids = loop[vert]
        rows = _band_rows(x * flatten, width)
        while True:
            t = width * np.arange(1, rows + 1) / rows
            dist = factor[:, None] * t[None, :]
            pos = finite(place(ids, direction, dist))
            if chord_tol is None or rows >= MAX_ROWS:
                break
            mid = finite(place(ids, direction, dist - 0.5 * factor[:, None] * (width / rows)))
            inner = np.concatenate([x[vert][:, None], pos[:, :-1]], axis=1)
            if np.linalg.norm(mid - 0.5 * (inner + pos), axis=-1).max() <= chord_tol:
                break
            rows *= 2
        # stop each ray where it comes closer to another part of the boundary (the segments at
        # its own vertex left out) than its row distance: it crosses a Voronoi edge there
        own = offset + vert
        skip = np.stack([own, offset + (vert - 1) % len(loop)], axis=1)
        reach = near_segment_distance(
            (pos * flatten).reshape(-1, 3), segments, np.repeat(skip, rows, axis=0), width
        ).reshape(pos.shape[:2])
        bad = reach < _VORONOI * t[None, :]
        if bad.any():
            cut = np.flatnonzero(bad.any(axis=1))
            k = np.argmax(bad[cut], axis=1)  # first bad row, 0-based
            lo, hi = k / rows, (k + 1) / rows  # in widths: ok at lo, bad at hi
            for _ in range(40):  # bisect the crossing
                mid = 0.5 * (lo + hi)
                p = finite(place(ids[cut], direction[cut], (factor[cut] * width * mid)[:, None]))
                near = near_segment_distance(p[:, 0] * flatten, segments, skip[cut], width)
                ok = near >= _VORONOI * width * mid
                lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
            stop = np.full(len(ids), np.inf)  # in widths from the boundary
            stop[cut] = (
                0.99 * lo
            )  # a hair short of the crossing: the bands facing it leave a gap, never overlap
            pos = finite(place(ids, direction, np.minimum(dist, (factor * width * stop)[:, None])))
            # a ray on the Voronoi edge itself (a concave corner's bisector) ends where its
            # nearer neighbour meets it, on that neighbour's last point
            left, right = np.roll(stop, 1), np.roll(stop, -1)
            ridge = np.flatnonzero((left < stop) & (right < stop))
            if ridge.size:
                near = np.where(left[ridge] <= right[ridge], (ridge - 1) % len(ids), (ridge + 1) % len(ids))
                beyond = t[None, :] > width * stop[near][:, None]
                pos[ridge] = np.where(beyond[..., None], pos[near, -1][:, None], pos[ridge])
        first = base + sum(len(p) for p in points)
        grid = np.empty((len(ids), rows + 1), dtype=np.int64)
        grid[:, 0] = ids
        grid[:, 1:] = first + np.arange(len(ids) * rows).reshape(len(ids), rows)
        a, b = grid, np.roll(grid, -1, axis=0)
        strip = np.concatenate(
            [
                np.stack([b[:, :-1], a[:, :-1], a[:, 1:]], axis=-1),
                np.stack([b[:, :-1], a[:, 1:], b[:, 1:]], axis=-1),
            ],
            axis=1,
        )  # (C, 2 rows, 3)
        # drop the slivers that come out inverted where clipped rays meet
        coords = np.concatenate([core.vertices, np.zeros((first - base, 3)), pos.reshape(-1, 3)])
        tri = coords[np.where(strip >= base, strip - base + len(core.vertices), strip)]
        facing = np.einsum(
            "cfk,ck->cf",
            np.cross(tri[..., 1, :] - tri[..., 0, :], tri[..., 2, :] - tri[..., 0, :]),
            normals[ids],
        )
        faces.append(strip[facing > 0])
        points.append(pos.reshape(-1, 3))
        offset += len(loop)
    if not points:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(points), np.concatenate(faces)


def _smooth_along(values: np.ndarray, x: np.ndarray, half: float) -> np.ndarray:
    """Values (K, ...) on the closed loop x (K, 3) averaged twice over +-half of arc length."""
    step = np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)
    total = float(step.sum())
    half = min(half, 0.25 * total)
    if half <= 0 or len(x) < 3:
        return values
    own = 0.5 * (step + np.roll(step, 1))  # arc length each vertex stands for
    at = np.concatenate([[0.0], np.cumsum(step)[:-1]])
    at3 = np.concatenate([at - total, at, at + total])
    own3 = np.tile(own, 3)
    mass = np.concatenate([[0.0], np.cumsum(own3)])
    lo, hi = np.searchsorted(at3, at - half), np.searchsorted(at3, at + half, side="right")
    out = values.reshape(len(x), -1)
    for _ in range(2):
        acc = np.concatenate(
            [np.zeros((1, out.shape[1])), np.cumsum(np.tile(out, (3, 1)) * own3[:, None], axis=0)]
        )
        out = (acc[hi] - acc[lo]) / np.maximum(mass[hi] - mass[lo], np.finfo(float).tiny)[:, None]
    return out.reshape(values.shape)


def mesh_band(core: Surface, widths):
    """A band extrapolated from the mesh along each boundary's outward tangent.

    Normals and curvatures come from :func:`_boundary_quadrics`; the
    curvature tensors are then averaged along each loop over +-3 boundary
    edge lengths, so neighbouring rays bend alike.
    """
    normals, e1, e2, quad = _boundary_quadrics(core)
    tensor = _quadric_tensor(quad, e1, e2)  # world axes, so that they can be averaged along a loop
    verts = core.vertices
    cap = np.full(len(verts), np.inf)  # slope 2 q s at most 1 at the band's width: it turns <= 45 deg
    for loop, width in zip(core.boundary_vertex_loops, widths, strict=True):
        x = verts[loop]
        tensor[loop] = _smooth_along(
            tensor[loop], x, 3.0 * float(np.median(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)))
        )
        cap[loop] = 0.5 / max(width, 1e-12)

    def place(ids, direction, dist):
        q = np.clip(np.einsum("ij,ijk,ik->i", direction, tensor[ids], direction), -cap[ids], cap[ids])
        return (
            verts[ids, None]
            + dist[..., None] * direction[:, None]
            + (q[:, None] * dist**2)[..., None] * normals[ids, None]
        )

    return build_band(core, widths, normals, place, planar=False)


def _boundary_quadrics(core: Surface):
    """Normals and height quadrics at the boundary vertices, from a local least-squares fit.

    At each boundary vertex the vertices within a ball of radius rho are
    fitted with h = a x^2 + b x y + c y^2 + d x + e y in the tangent frame of
    the vertex normal, least-squares weights (1 - r^2 / rho^2)^2; the normal is tilted
    by the fitted gradient and the fit repeated in the new frame. rho is one
    per loop (2.5 boundary edge lengths, grown by half until every vertex
    has at least 6 vertices off the boundary within 0.7 rho). The fit is
    made at anchors about rho / 2 apart along the loop and interpolated
    linearly in arc length in between, so normals and curvatures change no
    faster than the surface from one boundary vertex to the next, however
    close two of them are.
    Returns normals (V, 3) (vertex normals away from the boundary), frames
    e1, e2 (V, 3) and (a, b, c) (V, 3); where the fit is ill-posed (too few
    or collinear neighbours) the vertex normal is kept and the quadric is
    zero (first-order continuation).
    """
    v, nv = core.vertices, len(core.vertices)
    normals = core.vertex_normals.copy()
    e1, e2, quad = np.zeros((nv, 3)), np.zeros((nv, 3)), np.zeros((nv, 3))
    edges, _ = unique_edges(core.faces.astype(np.int64))
    both = np.concatenate([edges, edges[:, ::-1]])
    both = both[np.argsort(both[:, 0], kind="stable")]
    start = np.searchsorted(both[:, 0], np.arange(nv + 1))
    nbr = both[:, 1]
    is_rim = np.zeros(nv, dtype=bool)
    is_rim[np.concatenate(core.boundary_vertex_loops)] = True

    for loop in core.boundary_vertex_loops:
        x = v[loop]
        rho = 2.5 * float(np.median(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)))
        for _ in range(8):
            probe = loop[:: max(1, len(loop) // 64)]
            if all(
                np.count_nonzero(~is_rim[b] & (np.linalg.norm(v[b] - v[i], axis=1) < 0.7 * rho)) >= 6
                for i, b in zip(probe.tolist(), _balls(v, start, nbr, probe, rho), strict=True)
            ):
                break
            rho *= 1.5
        # fit at anchors about rho / 2 apart along the loop (corners always) and interpolate in
        # between: normals then turn no faster than the surface does, however close two
        # boundary vertices are
        kink = np.abs(_turns(x, normals[loop])) > _SMOOTH_TURN
        first = int(np.argmax(kink))  # start at a corner if there is one
        order = np.roll(np.arange(len(loop)), -first)
        step = np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1)[order]
        arc = np.concatenate([[0.0], np.cumsum(step)])  # from the first anchor, once round
        anchors, last = [0], 0.0
        for j in range(1, len(loop)):
            if kink[order[j]] or (arc[j] - last >= 0.5 * rho and arc[-1] - arc[j] >= 0.25 * rho):
                anchors.append(j)
                last = arc[j]
        anchors = order[np.array(anchors)]  # loop positions
        for i, b in zip(loop[anchors].tolist(), _balls(v, start, nbr, loop[anchors], rho), strict=True):
            d = v[b] - v[i]
            weight = 1.0 - np.einsum("ij,ij->i", d, d) / rho**2
            n, fit = normals[i], None
            for it in range(2):
                f1, f2 = tangent_frame(n)
                px, py, pz = d @ f1 / rho, d @ f2 / rho, d @ n
                if len(d) < 6:
                    break
                a = np.stack([px * px, px * py, py * py, px, py], axis=1) * weight[:, None]
                sol, _, rank, sv = np.linalg.lstsq(a, pz * weight, rcond=None)
                if rank < 5 or sv[-1] < 1e-3 * sv[0]:
                    break
                sol = sol / np.array([rho**2, rho**2, rho**2, rho, rho])
                if it == 0:
                    n = unit(n - sol[3] * f1 - sol[4] * f2)
                else:
                    fit = (n, f1, f2, sol[:3])
            if fit is None:
                e1[i], e2[i] = tangent_frame(normals[i])
            else:
                normals[i], e1[i], e2[i], quad[i] = fit
        if len(anchors) < len(loop):
            a_ids = loop[anchors]
            tensor = _quadric_tensor(quad[a_ids], e1[a_ids], e2[a_ids])
            seat = np.empty(len(loop), dtype=np.int64)  # place of each loop vertex in `order`
            seat[order] = np.arange(len(loop))
            pos = np.concatenate([arc[seat[anchors]], [arc[-1]]])  # the first anchor again at the end
            here = arc[seat]  # arc position of every loop vertex
            k = np.clip(np.searchsorted(pos, here, side="right") - 1, 0, len(anchors) - 1)
            w = ((here - pos[k]) / (pos[k + 1] - pos[k]))[:, None]
            nxt = (k + 1) % len(anchors)
            normals[loop] = unit((1 - w) * normals[a_ids[k]] + w * normals[a_ids[nxt]])
            blend = (1 - w[:, :, None]) * tensor[k] + w[:, :, None] * tensor[nxt]
            for j, i in enumerate(loop.tolist()):  # back to a frame of the blended normal
                e1[i], e2[i] = tangent_frame(normals[i])
                quad[i] = (e1[i] @ blend[j] @ e1[i], 2.0 * e1[i] @ blend[j] @ e2[i], e2[i] @ blend[j] @ e2[i])
    return normals, e1, e2, quad


def _balls(v: np.ndarray, start: np.ndarray, nbr: np.ndarray, ids: np.ndarray, rho: float) -> list[np.ndarray]:
    """Vertices within ``rho`` of each vertex of ``ids`` (without it), found ring by ring.

    From each vertex the mesh graph (neighbours of vertex k: ``nbr[start[k]:start[k + 1]]``) is
    walked breadth first, all vertices at once, until a ring lies wholly beyond ``rho`` (or no
    ring is left, or 64 rings); of the vertices reached, those closer than ``rho`` are returned,
    each ball sorted by vertex index.
    """
    nv, m = len(v), len(ids)
    ids = np.asarray(ids, dtype=np.int64)
    seen = np.arange(m) * nv + ids  # reached (anchor, vertex) pairs as sorted keys anchor * nv + vertex
    front_a, front_v = np.arange(m), ids
    for _ in range(64):
        count = start[front_v + 1] - start[front_v]
        first = np.repeat(start[front_v] - (np.cumsum(count) - count), count) + np.arange(count.sum())
        keys = distinct(np.repeat(front_a, count) * nv + nbr[first])
        keys = keys[~np.isin(keys, seen, assume_unique=True)]  # the next ring of each anchor
        if not keys.size:
            break
        seen = np.union1d(seen, keys)
        front_a, front_v = np.divmod(keys, nv)
        near = np.full(m, np.inf)
        np.minimum.at(near, front_a, np.linalg.norm(v[front_v] - v[ids[front_a]], axis=1))
        go = near <= rho  # a ring wholly beyond rho ends that walk
        front_a, front_v = front_a[go[front_a]], front_v[go[front_a]]
        if not front_a.size:
            break
    anchor, vertex = np.divmod(seen, nv)
    keep = (vertex != ids[anchor]) & (np.linalg.norm(v[vertex] - v[ids[anchor]], axis=1) < rho)
    return np.split(vertex[keep], np.searchsorted(anchor[keep], np.arange(1, m)))


def _quadric_tensor(quad: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """Height quadrics a x^2 + b x y + c y^2 in frames (e1, e2) as symmetric world tensors (N, 3, 3)."""
    return (
        quad[:, 0, None, None] * e1[:, :, None] * e1[:, None, :]
        + 0.5 * quad[:, 1, None, None] * (e1[:, :, None] * e2[:, None, :] + e2[:, :, None] * e1[:, None, :])
        + quad[:, 2, None, None] * e2[:, :, None] * e2[:, None, :]
    )
