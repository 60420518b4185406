"""The surface continued beyond its boundary: choosing how, stitching it on, checking it.

:func:`extend` is :meth:`Surface.extended <warpgrid.surface.Surface.extended>`'s work: through
the generator where there is one and the result is sound (:mod:`.domain`), else the band
extrapolated from the mesh (:mod:`.band`). The extension is attached to the core along its
boundary (:func:`attach`), checked for open edges, bad winding, short reach, creases and folds,
and the holes it could not fill are capped for growth or left open (:func:`caps_hole`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..arrays import distinct
from ..checks import positive
from ..errors import GridError
from ..geometry.distance import SegmentIndex, loop_segments, segment_distance
from ..geometry.merging import merge_close
from .band import NoExtension, mesh_band
from .domain import domain_extension, footprint_band
from .mesh import (
    AREA_REL,
    MERGE_REL,
    boundary_loops,
    dihedrals,
    edge_table,
    face_areas,
    orient,
    row_keys,
    runs,
    vertex_normals,
)

if TYPE_CHECKING:
    from .surface import Surface

__all__ = ["HOLES", "METHODS", "STEEP_WALL", "Extension", "caps_hole", "extend", "is_hole"]

METHODS = ("auto", "domain", "band")
"""The ``method`` values of :meth:`Surface.extended`."""

HOLES = ("auto", "open", "cap")
"""The ``holes`` values of :meth:`Surface.extended`: cap a hole for growth only where its wall is
gentle, always, or never."""

STEEP_WALL = 30.0
"""Degrees: a hole whose wall leaves the rim steeper than this (the mean angle between the surface
normal along the rim and the hole's own axis) is an oculus, left open by ``holes="auto"``; a cap
across it would meet the wall at a crease the grid cannot follow."""


class Extension(NamedTuple):
    """What makes a surface an extension: the surface it extends and how."""

    core: Surface
    """The true surface."""
    margin: float
    """How far [m] the extension reaches beyond the core's boundary."""
    method: str
    """``"domain"``, ``"footprint"``, ``"band"`` or ``"none"`` (see :meth:`Surface.extended`)."""


def extend(core: Surface, margin: float, method: str = "auto", holes: str = "auto") -> Surface:
    """``core`` continued ``margin`` metres beyond each boundary loop (see :meth:`Surface.extended`)."""
    who = "Surface.extended"
    margin = positive(margin, "margin", who)
    if method not in METHODS:
        raise GridError(f"{who}: method must be 'auto', 'domain' or 'band', got {method!r}")
    name = f"{core.name}+{margin:g}m"
    if not core.boundary_loops:
        return _finish(core, core.vertices, core.faces, name, margin, "none", [], holes)
    widths = loop_widths(core, margin)
    problem = "it has no generator"
    gen = core.generator
    if method != "band" and gen is not None:
        kind = "footprint" if gen.kind == "height_field" and gen.footprint is not None else "domain"
        part = None
        with np.errstate(all="ignore"):
            try:
                part = (footprint_band if kind == "footprint" else domain_extension)(core, gen, widths)
            except NoExtension as err:
                problem = str(err)
            except (ArithmeticError, ValueError) as err:  # the generator fails beyond its domain
                problem = f"its generator fails beyond the domain ({err})"
        if part is not None:
            vertices, faces = attach(core, *part)
            loops = boundary_loops(faces, len(vertices))
            problem = _problem(core, vertices, faces, loops, widths, check_reach=kind == "domain")
            if problem is None:
                return _finish(core, vertices, faces, name, margin, kind, loops, holes)
    if method == "domain":
        raise GridError(f"{who}: cannot extend {core.name!r} through its generator: {problem}")
    vertices, faces = attach(core, *mesh_band(core, widths))
    return _finish(core, vertices, faces, name, margin, "band", boundary_loops(faces, len(vertices)), holes)


def is_hole(x: np.ndarray, normals: np.ndarray, *, min_normal: float = 0.0) -> tuple[bool, np.ndarray, float]:
    """Whether the boundary loop ``x`` (K, 3) is a hole, with its centroid and vector-area size.

    Boundary loops run with the surface on their left, so a loop is a hole when its vector area
    points against the mean of the surface ``normals`` (K, 3) along it (cosine below -0.25).
    ``min_normal`` also asks the mean normal to be longer than that (the normals to agree).
    Returns (hole, centroid (3,), |vector area| [m^2]).
    """
    c = x.mean(axis=0)
    area_vec = 0.5 * np.cross(x - c, np.roll(x, -1, axis=0) - c).sum(axis=0)
    mean_normal = normals.mean(axis=0)
    area, nn = float(np.linalg.norm(area_vec)), float(np.linalg.norm(mean_normal))
    hole = len(x) >= 3 and nn > min_normal and area_vec @ mean_normal < -0.25 * area * nn
    return bool(hole), c, area


def caps_hole(x: np.ndarray, normals: np.ndarray, holes: str = "auto") -> bool:
    """Whether the hole with rim ``x`` (K, 3) and surface ``normals`` (K, 3) along it is capped for
    growth: always (``"cap"``), never (``"open"``), or (``"auto"``) where its wall is gentle, the
    mean angle between the rim's normals and the hole's axis (its vector area's direction) under
    :data:`STEEP_WALL` degrees."""
    if holes != "auto":
        return holes == "cap"
    c = x.mean(axis=0)
    axis = -0.5 * np.cross(x - c, np.roll(x, -1, axis=0) - c).sum(axis=0)  # along the surface normal
    axis /= max(float(np.linalg.norm(axis)), 1e-300)
    unit = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    wall = np.degrees(np.arccos(np.clip(unit @ axis, -1.0, 1.0)))
    return bool(wall.mean() < STEEP_WALL)


def loop_widths(core: Surface, margin: float) -> np.ndarray:
    """Band width per boundary loop: ``margin``, or at most half a hole's inradius estimate.

    The inradius estimate of a hole (:func:`is_hole`) is the smaller of 2 area / perimeter and
    the distance from the loop's centroid to the loop.
    """
    widths = []
    for loop in core.boundary_vertex_loops:
        x = core.vertices[loop]
        hole, c, area = is_hole(x, core.vertex_normals[loop], min_normal=0.3)
        width = margin
        if hole:
            perimeter = float(np.linalg.norm(np.roll(x, -1, axis=0) - x, axis=1).sum())
            inradius = min(2.0 * area / perimeter, float(segment_distance(c[None], loop_segments(x))[0]))
            width = min(margin, 0.5 * inradius)
        widths.append(width)
    return np.array(widths)


def attach(core: Surface, points: np.ndarray, faces: np.ndarray):
    """The core with extension points and faces (indices into [core; points]) attached.

    Extension points on the core's boundary vertices are snapped to them
    and coincident points merged; degenerate and duplicate faces are
    dropped, unused points removed. The core's vertices and faces come
    first and unchanged; the extension is wound consistently with them.

    Only the core faces at extension vertices (the ring) take part in the winding: on an
    orientable mesh the extension's winding is what orienting the whole mesh gives, at the cost
    of the band, not the core.
    """
    base = len(core.vertices)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(core.boundary_vertex_loops):
        rim = distinct(np.concatenate(core.boundary_vertex_loops))
    else:
        rim = np.zeros(0, dtype=np.int64)
    rep = merge_close(np.concatenate([core.vertices[rim], points]) - core.origin, MERGE_REL * core.diagonal)
    target = np.where(rep < len(rim), rim[np.minimum(rep, max(len(rim) - 1, 0))], base + rep - len(rim))
    remap = np.concatenate([np.arange(base), target[len(rim) :]])
    f = remap[faces]
    every = np.concatenate([core.vertices, points])
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    keep &= face_areas(every, f) > AREA_REL * core.diagonal**2
    f = f[keep]
    # the core faces at the extension's vertices: the only ones it can repeat or be wound against
    touched = np.zeros(len(every), dtype=bool)
    touched[f] = True
    ring = core.faces[touched[core.faces].any(axis=1)].astype(np.int64)
    keys = row_keys(np.concatenate([ring, f]), len(every))
    _, first = np.unique(keys, return_index=True)
    fresh = np.zeros(len(keys), dtype=bool)
    fresh[first] = True
    f = f[fresh[len(ring) :]]
    used = distinct(f[f >= base])
    lookup = np.full(len(every), -1, dtype=np.int64)
    lookup[:base] = np.arange(base)
    lookup[used] = base + np.arange(len(used))
    vertices = np.concatenate([core.vertices, every[used]])
    oriented, comp = orient(vertices, np.concatenate([ring, lookup[f]]), components=True)
    flipped = np.any(oriented[: len(ring)] != ring, axis=1)
    flip_comp = np.zeros(comp.max() + 1, dtype=bool)
    flip_comp[comp[: len(ring)][flipped]] = True
    oriented = np.where(flip_comp[comp][:, None], oriented[:, ::-1], oriented)
    return vertices, np.concatenate([core.faces.astype(np.int64), oriented[len(ring) :]])


def _problem(core: Surface, vertices, faces, loops, widths, *, check_reach: bool) -> str | None:
    """Why an extension is unusable, or None: open core edges, bad winding, short reach, creases, folds.

    ``loops`` are the boundary vertex loops of the extended mesh (vertices, faces)."""
    n_core, nv = len(core.faces), len(vertices)
    edge, side_a, side_b, angle = dihedrals(vertices, faces)
    if np.any(edge[1:] == edge[:-1]):  # a key twice: three sides on one edge
        return "the extension makes non-manifold edges"
    if np.any(faces.ravel()[side_a] == faces.ravel()[side_b]):  # both sides run from the same vertex
        return "the extension is not wound consistently with the surface"
    core_keys = np.sort(edge_table(core.faces.astype(np.int64), nv)[0])
    start, length = runs(core_keys)
    rim = core_keys[start[length == 1]]
    across = np.isin(edge, rim)
    if np.count_nonzero(across) != len(rim):  # a rim edge that is not between two faces
        return "part of the boundary is not extended"
    if check_reach:
        outer = vertices[distinct(np.concatenate(loops))] if loops else np.zeros((0, 3))
        dist = np.stack(
            [SegmentIndex(loop_segments(core.vertices[lp]), device=core.device).distance(outer)
             for lp in core.boundary_vertex_loops]
        )
        need = 0.9 * np.asarray(widths)[np.argmin(dist, axis=0)]
        if np.any(dist.min(axis=0) < need - 1e-9 * core.diagonal):
            return (
                f"the extension reaches only {float((dist.min(axis=0) / need * 0.9).min()):.2f} of its width"
            )
    fa, fb = side_a // 3, side_b // 3
    inside = (fa < n_core) & (fb < n_core)
    crease = max(math.radians(10.0), 2.0 * float(angle[inside].max(initial=0.0)))
    if angle[across].max(initial=0.0) > crease:
        return f"the extension creases at the boundary ({math.degrees(angle[across].max()):.1f} deg)"
    outside = (fa >= n_core) & (fb >= n_core)
    if angle[outside].max(initial=0.0) > max(math.radians(30.0), crease):
        return f"the extension folds ({math.degrees(angle[outside].max()):.1f} deg between faces)"
    return None


def _finish(core: Surface, vertices, faces, name: str, margin: float, method: str, loops, holes: str) -> Surface:
    """The extension as a surface of the core's class, frame and device, holes capped as ``holes``
    says (:func:`caps_hole`); ``loops`` are the boundary vertex loops of (vertices, faces)."""
    vertices, faces = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    normals = _vertex_normals(core, vertices, faces)
    capped = _cap_holes(vertices, faces, normals, loops, holes)
    if capped is not None:  # the mesh changed: the surface measures it afresh
        vertices, faces = capped
        normals = loops = None
    return type(core).from_clean(
        vertices,
        faces,
        name=name,
        origin=core.origin,
        device=core.device,
        extension=Extension(core, float(margin), method),
        vertex_normals=normals,
        boundary_vertex_loops=loops,
    )


def _vertex_normals(core: Surface, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``vertex_normals(vertices, faces)`` of the core (first, unchanged) with its extension,
    measured only at the vertices the extension's faces touch: at the others the sums run over the
    same core faces in the same order, so they are the core's own normals, bit for bit."""
    touched = np.zeros(len(vertices), dtype=bool)
    touched[faces[len(core.faces) :]] = True
    normals = np.zeros((len(vertices), 3))
    normals[: len(core.vertices)] = core.vertex_normals
    normals[touched] = vertex_normals(vertices, faces[touched[faces].any(axis=1)])[touched]
    return normals


def _cap_holes(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, loops, holes: str) -> tuple | None:
    """The mesh with the holes the band could not fill closed by a fan from each hole's centroid
    where :func:`caps_hole` says so, or None where it caps none; ``normals`` and ``loops`` are its
    vertex normals and boundary vertex loops.

    A capped hole carries the grid across to the far side, the lattice running on as if the hole
    were not there; the cap is trimmed away with the rest of the extension. Fans suit convex-ish
    holes, which is what a band leaves of a hole it shrank. An open hole (an oculus) makes the
    grid grow round it, and the growth closes with a seam where it meets itself.
    """
    new_vertices, new_faces = [vertices], [faces]
    count = len(vertices)
    for loop in loops:
        hole, c, _ = is_hole(vertices[loop], normals[loop])
        if not hole or not caps_hole(vertices[loop], normals[loop], holes):
            continue
        new_vertices.append(c[None])
        # the loop runs with the surface on its left, so the cap (on its right) runs backwards
        new_faces.append(np.stack([np.roll(loop, -1), loop, np.full(len(loop), count)], axis=1))
        count += 1
    if len(new_vertices) == 1:
        return None
    return np.concatenate(new_vertices), np.concatenate(new_faces).astype(faces.dtype)
