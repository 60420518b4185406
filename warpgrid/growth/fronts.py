"""Checks on a growing front: which predicted nodes landed on the surface, whether a relaxed front
met another part of the grid (a ring wrapping round a hole meets itself: a seam closes the gap,
``growth.seams``), and whether it folded over itself or overlapped the grid (where PBPM breaks
down, paper 4.2.2)."""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..arrays import ascending
from ..kernels.closest import on_edge_kernel, project_kernel
from ..kernels.folds import face_normals_kernel, flipped_cells_kernel
from ..kernels.neighbours import FLAG_EDGE, FLAG_NEAR, FLAG_OVERLAP, ring_flags_kernel
from .nodes import NODE_UNBORN

__all__ = ["FrontChecks", "check_front", "face_normals", "find_folds", "meet_radius", "meeting", "near_others",
           "normal_cone", "pinned_at_boundary", "project_front", "surface_normals"]

# Closer than this (times R) and not linked: two nodes overlap.
OVERLAP_FRACTION = 0.5

MEET_FRACTION = 0.7
"""Times R: a new node this close to an unlinked node far away in the lattice has met another part
of the front (at most the overlap radius plus half the skin, which the neighbour lists hold)."""

MEET_STEPS = 3
"""Lattice steps: nodes at least this far apart in the lattice but close on the surface belong to
different parts of the front (nearer ones, crowding in a shrinking ring, are a fold)."""

PROJECT_REACH = 0.25
"""Times R: a prediction's surface query is cut off this near first (``kernels.closest.query_near``):
a mirrored point lies a small fraction of a rod off the surface."""

EDGE_REACH = 0.1
"""Times R: a relaxed node's surface query (is it held on the edge?) is cut off this near first: it
lies on the surface. The cut-off must pass ``query_near``'s rounding margin (8e-5 of the
coordinates: 8 mm on the benchmark cap, where 0.1 R is 19 mm at 1e6 nodes) or every query is made twice."""

CONE_MARGIN = 1e-4
"""Radians a triangle's normal must stay inside 90 degrees of every face normal of the surface
(:func:`normal_cone`) for the fold check to skip its query: the float32 test errs by under 2e-7."""


def project_front(mesh: wp.Mesh, face_sides: wp.array, points, R: float,
                  device) -> tuple[np.ndarray, np.ndarray, wp.array]:
    """Pull predicted points (local frame: (M, 3) on the host, or (M,) vec3 on the device, as
    ``Growth.predict`` leaves them) onto the surface.

    Returns the projected points (M, 3), an (M,) bool mask of those that landed on it, and both as
    they lie on the device ((M,) vec4: xyz the point, w > 0 landed) for ``Growth.place``: a point
    whose closest surface point lies on a boundary side of the mesh, off the face normal (or none
    within 3 R), is off. ``face_sides``: the mesh's boundary sides (``surface.mesh.boundary_sides``).
    """
    if not isinstance(points, wp.array):
        points = wp.array(np.asarray(points, dtype=np.float32).reshape(-1, 3), dtype=wp.vec3, device=device)
    if not len(points):
        return np.zeros((0, 3)), np.zeros(0, dtype=bool), wp.empty(0, dtype=wp.vec4, device=device)
    landed = wp.empty(len(points), dtype=wp.vec4, device=device)
    wp.launch(project_kernel, dim=len(points), device=device,
              inputs=[mesh.id, face_sides, points, PROJECT_REACH * R, 3.0 * R, 1e-4 * R], outputs=[landed])
    host = landed.numpy()
    return host[:, :3].astype(np.float64), host[:, 3] > 0, landed


def find_folds(run, ids: np.ndarray, near: np.ndarray | None = None,
               checks: FrontChecks | None = None) -> dict | None:
    """Faces of the new nodes `ids` turned against the surface normal, and new nodes closer than
    half a rod to an unlinked node they met in their last relaxation (the run's neighbour lists).
    `near`: :func:`near_others` of `ids` after the run's last relaxation, where known; with a meeting
    radius not below half a rod, the overlapping nodes are among them (none to ask where it is
    empty, the usual case). `checks`: :func:`check_front` of these `ids` in this state, where
    known (nothing left to ask). Returns None when there is neither."""
    ids = np.asarray(ids, dtype=np.int64)
    if not len(ids):
        return None
    if checks is not None:
        flipped, overlaps = checks.flipped, checks.ids[checks.overlap]
    else:
        flipped = _flipped_faces(run, ids)
        radius = OVERLAP_FRACTION * run.R
        among = ids if near is None or radius > meet_radius(run.relaxer.settings, run.R) else near
        overlaps = among[run.relaxer.overlapping(among, radius)] if len(among) else among
    if not flipped and not len(overlaps):
        return None
    return {"flipped": int(flipped), "overlaps": int(len(overlaps)), "nodes": overlaps.tolist()[:20]}


@dataclass(frozen=True)
class FrontChecks:
    """:func:`check_front` of a relaxed front's nodes `ids` (ascending): valid until a node
    changes state or the run relaxes again."""

    ids: np.ndarray  # (M,) int64
    on_edge: np.ndarray  # (M,) bool: held on the growth surface's edge (pinned_at_boundary's test)
    near: np.ndarray  # (M,) bool: an unlinked neighbour within meet_radius (near_others)
    overlap: np.ndarray  # (M,) bool: one within the overlap radius (find_folds)
    flipped: int  # faces of their cells turned against the surface (find_folds)


def check_front(run, ids: np.ndarray, on_device: wp.array | None = None) -> FrontChecks:
    """Every check of a front's nodes `ids` (ascending) after the run's relaxation at once: two
    launches and one read-back (``kernels.neighbours.ring_flags_kernel`` and the flipped faces),
    where asking :func:`pinned_at_boundary`, :func:`near_others` and :func:`find_folds` one by one
    costs three of each and three uploads. `on_device`: `ids` on the device (int32, ascending)
    where the caller has them there (``Relaxer.movers``), else they are uploaded."""
    given = np.asarray(ids, dtype=np.int64)
    ids = ascending(given)  # as the flipped faces' kernel asks
    if on_device is not None and (on_device.shape[0] != len(given) or len(ids) != len(given)
                                  or not np.array_equal(ids, given)):
        raise ValueError("check_front: ids on the device must be the given ids, ascending and distinct")
    if not len(ids):
        none = np.zeros(0, dtype=bool)
        return FrontChecks(ids, none, none, none, 0)
    relaxer, n = run.relaxer, len(ids)
    if on_device is None:
        on_device = wp.array(ids.astype(np.int32), dtype=wp.int32, device=run.device)
    out = wp.zeros(n + 1, dtype=wp.int32, device=run.device)  # the flags, then the flipped count
    wp.launch(ring_flags_kernel, dim=n, device=run.device,
              inputs=[run.mesh.id, run.face_sides, run.growth.node_x, relaxer.nodes, on_device, EDGE_REACH * run.R,
                      run.R, meet_radius(relaxer.settings, run.R), OVERLAP_FRACTION * run.R], outputs=[out])
    _launch_flipped(run, on_device, out[n:])
    flags = out.numpy()
    bits = flags[:n]
    return FrontChecks(ids, (bits & int(FLAG_EDGE)) > 0, (bits & int(FLAG_NEAR)) > 0,
                       (bits & int(FLAG_OVERLAP)) > 0, int(flags[n]))


def meet_radius(settings, R: float) -> float:
    """[m] How near an unlinked node must come to meet a new one: ``MEET_FRACTION R``, at most the
    overlap radius plus half the skin (what the neighbour lists hold)."""
    return min(MEET_FRACTION, settings.overlap + 0.5 * settings.skin) * R


def near_others(ids: np.ndarray, R: float, relaxer) -> np.ndarray:
    """The new nodes of `ids` (movers of `relaxer`'s last round) with a placed, unlinked neighbour
    within :func:`meet_radius`: the only ones that can have met another part of the grid."""
    ids = np.asarray(ids, dtype=np.int64)
    return ids[relaxer.overlapping(ids, meet_radius(relaxer.settings, R))] if len(ids) else ids


def meeting(growth, ids: np.ndarray, context: np.ndarray, R: float, relaxer,
            near: np.ndarray | None = None) -> np.ndarray:
    """The new nodes of `ids` (movers of `relaxer`'s last round) where the front met another part
    of the grid: each has, among the placed `context` nodes, one closer than :func:`meet_radius`
    that is ``MEET_STEPS`` or more lattice steps away; of two new nodes that meet, both. `near`:
    :func:`near_others` of `ids`, if the caller has it.

    These nodes are stopped before they fold; the gap they leave is closed by a seam. Returns
    their ids (sorted)."""
    ids = np.asarray(ids, dtype=np.int64)
    radius = meet_radius(relaxer.settings, R)
    flagged = near_others(ids, R, relaxer) if near is None else near
    if not len(flagged):
        return np.zeros(0, dtype=np.int64)
    context = np.asarray(context, dtype=np.int64)
    context = context[growth.state[context] != NODE_UNBORN]
    x, y = growth.positions(flagged), growth.positions(context)
    i, j = close_pairs(x, y, radius)
    gap = np.linalg.norm(x[i] - y[j], axis=1)
    far = growth.lattice.steps(growth.coords[flagged[i]], growth.coords[context[j]]) >= MEET_STEPS
    met = (gap < radius) & far
    return np.union1d(flagged[i[met]], np.intersect1d(context[j[met]], ids))


def close_pairs(x: np.ndarray, y: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) index pairs of points x (F, 3) and y (C, 3) in neighbouring cells of side 2 radius:
    every pair closer than `radius` (and some farther), each once; a front's meeting costs its
    flagged nodes' neighbourhoods, not every flagged node against every context node."""
    if not len(x) or not len(y):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    lo = np.minimum(x.min(axis=0), y.min(axis=0))
    cx, cy = (np.floor((p - lo) / (2.0 * radius)).astype(np.int64) + 1 for p in (x, y))  # cells from 1
    span = np.maximum(cx.max(axis=0), cy.max(axis=0)) + 2

    def key(c):
        return (c[..., 0] * span[1] + c[..., 1]) * span[2] + c[..., 2]

    order = np.argsort(key(cy), kind="stable")
    keys = key(cy)[order]
    steps = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    wanted = key(cx[:, None] + steps[None]).ravel()  # (F * 27,) the cells around each x
    start = np.searchsorted(keys, wanted, side="left")
    count = np.searchsorted(keys, wanted, side="right") - start
    first = np.repeat(np.cumsum(count) - count, count)  # where each cell's run of pairs begins
    i = np.repeat(np.arange(len(x)).repeat(len(steps)), count)
    return i, order[np.repeat(start, count) + np.arange(len(first)) - first]


def surface_normals(surface, points: np.ndarray) -> np.ndarray:
    """(M, 3) unit normals of the surface faces closest to `points` (world, (M, 3)); face 0's
    where none is within the surface's diagonal (``Surface.closest_face``)."""
    return face_normals(surface)[np.maximum(surface.closest_face(points), 0)]


def face_normals(surface) -> np.ndarray:
    """(F, 3) ``surface.mesh.face_normals``, read once per surface (``Surface.derived``): trimesh
    verifies its cache on every read, which on an extended surface hashes the whole mesh (0.2 ms
    a CBPM front on the benchmark cap's)."""
    return surface.derived("face normals", lambda: surface.mesh.face_normals)


def pinned_at_boundary(run, ids: np.ndarray, *, error: float, on_edge: np.ndarray | None = None) -> np.ndarray:
    """Nodes of `ids` held on the growth surface's boundary (their closest surface point lies on a
    boundary side of the mesh) with a rod more than `error` [m] off its rest length: their place
    lies beyond the boundary (they would drag the grid towards it), so their branch ends there.
    `on_edge`: (M,) bool, which of `ids` are so held, where known (``FrontChecks.on_edge``)."""
    ids = np.asarray(ids, dtype=np.int64)
    if not len(ids):
        return ids
    growth = run.growth
    if on_edge is None:
        flags = wp.zeros(len(ids), dtype=wp.int32, device=run.device)
        wp.launch(on_edge_kernel, dim=len(ids), device=run.device,
                  inputs=[run.mesh.id, run.face_sides, growth.node_x,
                          wp.array(ids.astype(np.int32), device=run.device), EDGE_REACH * run.R, run.R],
                  outputs=[flags])
        on_edge = flags.numpy() > 0
    if not on_edge.any():
        return np.zeros(0, dtype=np.int64)
    ids = ids[on_edge]
    link = growth.link[ids]
    p = growth.positions(np.concatenate([ids[:, None], np.where(link >= 0, link, ids[:, None])], axis=1))
    off = np.abs(np.linalg.norm(p[:, 1:] - p[:, :1], axis=2) - growth.rest[ids]) * (link >= 0)
    return ids[off.max(axis=1) > error]


def _flipped_faces(run, ids) -> int:
    """How many faces of the lattice cells with a corner at nodes `ids` turn against the surface
    normal (counted on the device, ``kernels.folds``)."""
    ids = ascending(ids)
    count = wp.zeros(1, dtype=wp.int32, device=run.device)
    _launch_flipped(run, wp.array(ids.astype(np.int32), dtype=wp.int32, device=run.device), count)
    return int(count.numpy()[0])


def _launch_flipped(run, ids: wp.array, count: wp.array):
    """Add to count[0] the flipped faces of the cells with a corner at nodes `ids` (ascending, on
    the device)."""
    growth = run.growth
    to_anchor, to_corner, faces = growth.cell_steps()
    axis, lean = normal_cone(run.mesh)
    wp.launch(flipped_cells_kernel, dim=(len(ids), len(to_anchor)), device=run.device,
              inputs=[run.mesh.id, growth.node_x, growth.node_link, growth.node_state, ids, to_anchor, to_corner,
                      faces, run.R, axis, lean], outputs=[count])


_NORMAL_CONES: dict[int, tuple[wp.vec3d, float]] = {}  # id of a wp.Mesh -> normal_cone(mesh)


def normal_cone(mesh: wp.Mesh) -> tuple[wp.vec3d, float]:
    """(axis, lean) of the face normals of `mesh` as its queries see them: a unit vector whose dot
    with `axis` exceeds `lean` is within 90 degrees less ``CONE_MARGIN`` of every one of them, so
    no triangle so turned can face against the surface (``kernels.folds.turns_against``). Made
    once per mesh; lean 2 (no vector) where the normals span 90 degrees or more off their mean, or
    a face has none."""
    key = id(mesh)
    if key not in _NORMAL_CONES:
        normals = wp.empty(mesh.indices.shape[0] // 3, dtype=wp.vec3, device=mesh.device)
        wp.launch(face_normals_kernel, dim=len(normals), inputs=[mesh.id], outputs=[normals], device=mesh.device)
        normals = normals.numpy().astype(np.float64)
        length = np.linalg.norm(normals, axis=1)
        mean = normals.sum(axis=0)
        axis, lean = np.zeros(3), 2.0  # no vector passes
        if len(normals) and np.isfinite(normals).all() and (length > 0).all() and np.linalg.norm(mean) > 0:
            mean /= np.linalg.norm(mean)
            spread = float(np.arccos(np.clip(normals @ mean / length, -1.0, 1.0)).max())
            if spread + CONE_MARGIN < np.pi / 2:
                axis, lean = mean, float(np.sin(spread + CONE_MARGIN))
        _NORMAL_CONES[key] = (wp.vec3d(*axis), lean)
        weakref.finalize(mesh, _NORMAL_CONES.pop, key, None)
    return _NORMAL_CONES[key]
