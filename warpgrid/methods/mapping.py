"""The mapping method, the paper's baseline (sections 3.3 and 4.2.2): a planar grid projected.

A planar lattice of side R (equilateral triangles or squares), turned by alpha about the
projection direction, is laid over the surface's footprint and every node is cast along that
direction onto the surface. Where the surface is steep the projected rods stretch by
1 / cos(slope): the mapping distortion PBPM and CBPM avoid. ``mapping`` is the grid the paper's
tables compare against (models 1, 14, 16 and the mapping grids of Table 7).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from ..boundary import trim as trim_grid
from ..grid import Grid
from ..growth import HexLattice, QuadLattice
from ..growth.lattice import LatticeIndex
from ..kernels import raycast as _kernels
from ..surface import Surface
from .run import check_surface_and_R, growth_surface

__all__ = ["mapping"]

LATTICES = {"tri": HexLattice, "quad": QuadLattice}

# One rod per lattice neighbour pair: half of each lattice's directions.
_ROD_DIRECTIONS = {
    "tri": np.array([(1, 0), (0, 1), (-1, 1)], dtype=np.int64),
    "quad": np.array([(1, 0), (0, 1)], dtype=np.int64),
}

FOOTPRINT_MARGIN = 3.0
"""The lattice covers the footprint plus this many R on every side, and the surface is extended
by as much before the projection (the paper extends by 2-3 R)."""

MAX_NODES = 20_000_000
"""More lattice nodes than this is a mistake (R far too small for the surface), not a grid."""


def mapping(
    surface: Surface,
    R: float,
    *,
    lattice: str = "tri",
    alpha: float = 0.0,
    direction=(0.0, 0.0, -1.0),
    trim: bool = True,
    device=None,
) -> Grid:
    """Project a planar lattice onto ``surface``: the mapping method the paper compares against.

    Parameters
    ----------
    surface : Surface
        The true surface, world coordinates [m].
    R : float
        Side of the planar lattice [m]: the rod length before projection.
    lattice : {"tri", "quad"}, keyword-only
        Equilateral triangles (axial lattice coordinates (q, r), as PBPM) or squares ((i, j), as
        CBPM).
    alpha : float, keyword-only
        Grid direction [degrees]: the lattice's first direction turns by alpha about the
        projection direction, counter-clockwise seen from where the rays come from, starting from
        the global x axis projected on the lattice plane (the global y axis where x is nearly
        along ``direction``). With the default direction it is the angle from the global x axis
        in the xy plane.
    direction : (3,) array_like, keyword-only
        Projection direction (need not be unit); default straight down, (0, 0, -1).
    trim : bool, keyword-only
        Project onto ``surface.extended(3 R)`` so the grid covers the surface up to its boundary,
        then cut it back with :func:`warpgrid.boundary.trim` (boundary nodes, boundary rods and
        boundary faces). False projects onto the surface itself and keeps the nodes whose ray
        hits it, as does True where the extension or the trimming is unavailable.
    device : warp device-like, optional
        Where the ray casts and surface queries run; default the surface's device.

    Returns
    -------
    Grid
        ``method`` "mapping"; nodes on the surface, rods and faces of the lattice between nodes
        that hit (a face is kept only if all its nodes hit; nodes that miss, and hits left without
        a rod, are dropped); faces counter-clockwise seen from the surface normal; ``lattice``
        the integer lattice coordinates; ``rounds`` zeros (-1 for nodes the trimming adds);
        ``rod_rest`` R. ``meta`` holds ``method``, ``lattice``, ``alpha``, ``direction`` (unit),
        ``R``, ``cast`` and ``hit`` (lattice nodes cast and hitting), ``extension`` (the margin
        projected onto [m], 0 for none), ``trimmed`` and, after trimming, ``trim``.

    Raises
    ------
    TypeError
        ``surface`` is not a :class:`warpgrid.Surface`.
    ValueError
        R <= 0, alpha not finite, ``lattice`` not "tri" or "quad", ``direction`` zero or not a
        finite (3,) vector, a lattice of more than ``MAX_NODES`` nodes, or no node hitting the
        surface.

    Notes
    -----
    The lattice node (0, 0) lies over the centre of the surface's bounding box. The footprint is
    the extent of the surface's vertices in the lattice plane, along the two lattice axes
    (turned by alpha), plus 3 R on every side. Rays start beyond the highest point of the
    projection target (seen against ``direction``) and the first hit is kept, so on a surface
    that folds over itself the upper sheet wins, and parts hidden under an overhang (the walls
    of a bulging vault seen from above) get no nodes: the grid ends at the silhouette.
    Positions are the ray starts in float64 plus the float32 hit distance along the unit
    direction: the lattice position across the direction is exact and only the height carries
    the float32 round-off of the local frame.

    Examples
    --------
    >>> from warpgrid.scenes import builders                         # doctest: +SKIP
    >>> shell = builders.parabolic()                                 # doctest: +SKIP
    >>> grid = mapping(shell, 2.5, lattice="quad", alpha=0.0)        # doctest: +SKIP
    >>> print(evaluate(grid, shell).table())                         # doctest: +SKIP
    """
    where = "mapping"
    surface, R = check_surface_and_R(surface, R, where, device)
    if lattice not in LATTICES:
        raise ValueError(f"{where}: lattice must be 'tri' or 'quad', got {lattice!r}")
    alpha = _angle(alpha, where)
    down = _unit_direction(direction, where)
    # what the rays hit: the extension, when it can be trimmed back afterwards
    margin = FOOTPRINT_MARGIN * R
    target = growth_surface(surface, margin if trim else 0.0)
    coords, nodes, hit, face = _project_lattice(surface, target, lattice, R, alpha, down, margin, where)
    rods, faces = _topology(lattice, coords, hit, target.mesh.face_normals[face[hit]] @ (-down))
    # keep the nodes that hit and carry a rod
    keep = np.zeros(len(coords), dtype=bool)
    keep[rods.ravel()] = True
    if not keep.any():
        raise ValueError(f"{where}: only {int(hit.sum())} isolated lattice node(s) hit {surface.name!r}; "
                         f"R = {R:g} m is too large for the surface")
    renumber = np.full(len(coords), -1, dtype=np.int64)
    renumber[keep] = np.arange(int(keep.sum()))
    meta = {"method": "mapping", "lattice": lattice, "alpha": alpha, "direction": [float(v) for v in down], "R": R,
            "cast": int(len(coords)), "hit": int(hit.sum()), "extension": margin if target is not surface else 0.0,
            "trimmed": bool(trim), "device": str(surface.device)}
    grid = Grid(nodes=nodes[keep], rods=renumber[rods],
                faces=renumber[faces] if len(faces) else np.zeros((0, 3 if lattice == "tri" else 4)),
                R=R, lattice=coords[keep], rounds=np.zeros(int(keep.sum()), dtype=np.int64), method="mapping",
                meta=meta)
    return trim_grid(grid, surface) if trim else grid


# ---- helpers -----------------------------------------------------------------------------------


def _angle(alpha, where: str) -> float:
    try:
        alpha = float(alpha)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: alpha must be an angle in degrees, got {alpha!r}") from None
    if not math.isfinite(alpha):
        raise ValueError(f"{where}: alpha must be a finite angle in degrees, got {alpha}")
    return alpha


def _project_lattice(surface, target, lattice: str, R: float, alpha: float, down, margin: float, where: str):
    """The planar lattice over the footprint (plus `margin` all round), cast along `down` onto
    `target` from beyond its highest point: (lattice coordinates (P, 2), nodes (P, 3) [m], hit
    (P,) bool, hit face (P,))."""
    axis_1, axis_2 = _lattice_axes(down, alpha)
    centre = 0.5 * (surface.bounds[0] + surface.bounds[1])
    offset = surface.vertices - centre
    s, t = offset @ axis_1, offset @ axis_2
    box = (s.min() - margin, s.max() + margin, t.min() - margin, t.max() + margin)
    coords = _lattice_coords(lattice, box, R, where)
    planar = LATTICES[lattice].planar(coords) * R
    height = (target.vertices - centre) @ down  # along the rays: small is high
    lift = float(height.min()) - R
    max_t = float(height.max() - height.min()) + 2.0 * R
    starts = centre + planar[:, :1] * axis_1 + planar[:, 1:] * axis_2 + lift * down
    t_hit, face = _cast(target, target.to_local(starts), down, max_t, surface.device)
    hit = face >= 0
    if not hit.any():
        raise ValueError(
            f"{where}: no lattice node hits {surface.name!r} along direction {down.round(6).tolist()} "
            f"({len(coords)} rays cast over the footprint; does the direction point at the surface?)"
        )
    return coords, starts + t_hit[:, None] * down, hit, face


def _topology(lattice: str, coords: np.ndarray, hit: np.ndarray, facing: np.ndarray):
    """The lattice's rods and faces between the nodes that hit (indices into ``coords``); faces
    counter-clockwise seen from the surface normal (``facing``: the hit faces' normals along the
    rays' reverse, one per hit)."""
    index = LatticeIndex.of(coords[hit], np.flatnonzero(hit))
    rods = []
    for step in _ROD_DIRECTIONS[lattice]:
        a = np.flatnonzero(hit)
        b = index.get(coords[a] + step)
        rods.append(np.stack([a[b >= 0], b[b >= 0]], axis=1))
    rods = np.concatenate(rods)
    corners = LATTICES[lattice].cell_faces(coords[hit])
    face_ids = index.get(corners)
    faces = face_ids[(face_ids >= 0).all(axis=1)]
    # faces are counter-clockwise seen against `down` (axis_1 x axis_2 = -down); follow the
    # surface normal instead where the surface faces the other way
    if facing.sum() < 0.0:
        faces = faces[:, ::-1]
    return rods, faces


def _unit_direction(direction, where: str) -> np.ndarray:
    try:
        d = np.asarray(direction, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: direction must be a (3,) vector, got {direction!r}") from None
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise ValueError(f"{where}: direction must be a finite (3,) vector, got {direction!r}")
    norm = float(np.linalg.norm(d))
    if norm < 1e-12:
        raise ValueError(f"{where}: direction must not be zero, got {direction!r}")
    return d / norm


def _lattice_axes(down: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """The lattice's two in-plane unit axes: the first is global x projected on the plane normal to
    ``down`` (global y where x is nearly along it), turned by alpha counter-clockwise seen from
    -down; the second is 90 degrees further, so axis_1 x axis_2 = -down."""
    up = -down
    x = np.array([1.0, 0.0, 0.0])
    e1 = x - (x @ down) * down
    if np.linalg.norm(e1) < 1e-3:
        y = np.array([0.0, 1.0, 0.0])
        e1 = y - (y @ down) * down
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    a = math.radians(alpha)
    axis_1 = math.cos(a) * e1 + math.sin(a) * e2
    return axis_1, np.cross(up, axis_1)


def _lattice_coords(lattice: str, box, R: float, where: str) -> np.ndarray:
    """(N, 2) int64 lattice coordinates whose planar positions (times R) lie in the box
    (s0, s1, t0, t1) [m]."""
    s0, s1, t0, t1 = (b / R for b in box)
    if lattice == "tri":
        h = math.sqrt(3.0) / 2.0
        r = np.arange(math.floor(t0 / h), math.ceil(t1 / h) + 1)
        q = np.arange(math.floor(s0 - 0.5 * r.max()), math.ceil(s1 - 0.5 * r.min()) + 1)
    else:
        q = np.arange(math.floor(s0), math.ceil(s1) + 1)
        r = np.arange(math.floor(t0), math.ceil(t1) + 1)
    if len(q) * len(r) > MAX_NODES:
        raise ValueError(f"{where}: R = {R:g} m gives a lattice of about {len(q) * len(r):,} nodes over the "
                         f"footprint (more than {MAX_NODES:,}); use a larger R")
    qq, rr = np.meshgrid(q, r, indexing="ij")
    coords = np.stack([qq.ravel(), rr.ravel()], axis=1).astype(np.int64)
    planar = LATTICES[lattice].planar(coords)
    slack = 1e-9
    inside = ((planar[:, 0] >= s0 - slack) & (planar[:, 0] <= s1 + slack)
              & (planar[:, 1] >= t0 - slack) & (planar[:, 1] <= t1 + slack))
    return coords[inside]


def _cast(target: Surface, starts_local: np.ndarray, down: np.ndarray, max_t: float, device):
    """Hit distances (N,) float64 [m] and faces (N,) int64 (-1: miss) of rays from
    ``starts_local`` along ``down``, in the target's local frame."""
    count = len(starts_local)
    starts = wp.array(starts_local.astype(np.float32), dtype=wp.vec3, device=device)
    hit_point = wp.empty(count, dtype=wp.vec3, device=device)
    hit_t = wp.empty(count, dtype=float, device=device)
    hit_face = wp.empty(count, dtype=wp.int32, device=device)
    wp.launch(
        _kernels.ray_cast_kernel,
        dim=count,
        inputs=[target.wp_mesh().id, starts, wp.vec3(*down.astype(np.float32)), float(max_t)],
        outputs=[hit_point, hit_t, hit_face],
        device=device,
    )
    return hit_t.numpy().astype(np.float64), hit_face.numpy().astype(np.int64)
