"""Extension through the generator: the parameter domain grown, or a footprint offset.

A surface from :meth:`Surface.height_field <warpgrid.surface.Surface.height_field>` or
:meth:`Surface.parametric <warpgrid.surface.Surface.parametric>` is continued as the same
analytic surface: :func:`domain_extension` grows the parameter rectangle on its boundary sides,
:func:`footprint_band` offsets a clipped height field's footprint in xy (the band of
:mod:`.band`, placed on the height field). Both return extension points and faces indexing
[core vertices; points], or raise :class:`~.band.NoExtension`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..arrays import distinct
from ..geometry.distance import loop_segments, segment_distance
from .band import MAX_ROWS, NoExtension, build_band, finite
from .tessellate import SurfaceGenerator

if TYPE_CHECKING:
    from .surface import Surface

__all__ = ["domain_extension", "footprint_band"]


def footprint_band(core: Surface, gen: SurfaceGenerator, widths):
    """A clipped height field's footprint offset outward in xy, heights from f."""
    normals = np.tile([0.0, 0.0, 1.0], (len(core.vertices), 1))

    def place(ids, direction, dist):
        xy = core.vertices[ids, None, :2] + dist[..., None] * direction[:, None, :2]
        return gen.evaluate(xy[..., 0], xy[..., 1])

    return build_band(core, widths, normals, place, planar=True, chord_tol=gen.chord_tol)


def domain_extension(core: Surface, gen: SurfaceGenerator, widths):
    """The generator's rectangle grown on its boundary sides: (points, faces into [core; points]).

    Each boundary side (its grid points all on the mesh boundary: no seam,
    no pole) grows by K rows; a height field by its loop's width in x or y,
    a parametric patch per grid line by the width over the parametric
    speed, corrected until the far row reaches the width from the boundary.
    The u sides grow first; a v side is then fitted along the u lines of the
    grown rectangle, corner blocks included. Rows are doubled (up to 64)
    until the chord error along them meets the generator's tolerance.
    Raises :class:`NoExtension` when no side is a boundary or the
    generator gives non-finite points.
    """
    us, vs = gen.coordinates()
    nu, nv = len(us) - 1, len(vs) - 1
    tol = 1e-7 * core.diagonal
    per_loop = [loop_segments(core.vertices[lp]) for lp in core.boundary_vertex_loops]

    def at(axis, value, other):
        return finite(gen.evaluate(value, other) if axis == 0 else gen.evaluate(other, value))

    def is_boundary(axis, c):
        other = vs if axis == 0 else us
        edge = at(axis, np.full(len(other), c), other)
        probe = edge[[0, len(edge) // 2, -1]]  # a side off the boundary shows it at once (a round footprint)
        on = core.distance_to_boundary(probe).max() <= tol and core.distance_to_boundary(edge).max() <= tol
        return bool(on), edge

    def grow(axis, end, other, edge):
        """Extension lengths along the lines ``other`` of the other axis, and the row count."""
        coords = us if axis == 0 else vs
        c, inner, sign = (coords[-1], coords[-2], 1.0) if end else (coords[0], coords[1], -1.0)
        loop = int(np.argmin([segment_distance(edge[len(edge) // 2][None], sg)[0] for sg in per_loop]))
        width = float(widths[loop])
        base = at(axis, np.full(len(other), c), other)
        if gen.kind == "height_field":
            delta = np.full(len(other), width)
        else:
            h = 1e-4 * (coords[-1] - coords[0])
            speed = np.linalg.norm(base - at(axis, np.full(len(other), c - sign * h), other), axis=1) / h
            if speed.max() <= 0:
                raise NoExtension("a boundary side of its parameter rectangle collapses to a point")
            delta = width / np.maximum(speed, 0.25 * np.median(speed))
            for _ in range(8):
                far = at(axis, c + sign * delta, other)
                ratio = np.clip(1.02 * width / np.maximum(core.distance_to_boundary(far), 1e-12), 0.5, 2.0)
                delta = delta * ratio
                if np.abs(ratio - 1.0).max() < 0.01:
                    break
        spacing = float(
            np.median(np.linalg.norm(edge - at(axis, np.full(len(edge), inner), edge_other(axis)), axis=1))
        )
        rows = int(np.clip(math.ceil(width / max(spacing, 1e-12)), 4, 32))
        while True:
            t = np.arange(rows + 1) / rows
            pts = at(axis, c + sign * t[:, None] * delta[None, :], other[None, :])
            mid = at(axis, c + sign * (t[:-1, None] + 0.5 / rows) * delta[None, :], other[None, :])
            err = np.linalg.norm(mid - 0.5 * (pts[1:] + pts[:-1]), axis=-1).max()
            if rows >= MAX_ROWS or err <= gen.chord_tol:
                return delta, rows
            rows *= 2

    def edge_other(axis):
        return vs if axis == 0 else us

    sides = {}
    for end in (0, 1):  # u sides, along the v grid lines
        c = us[-1] if end else us[0]
        ok, edge = is_boundary(0, c)
        if ok:
            sides[0, end] = grow(0, end, vs, edge)
    k_u0, k_u1 = sides.get((0, 0), (None, 0))[1], sides.get((0, 1), (None, 0))[1]
    for end in (0, 1):  # v sides, along the u lines of the grown rectangle at that side's corners
        c = vs[-1] if end else vs[0]
        ok, edge = is_boundary(1, c)
        if ok:
            corner = nv if end else 0
            lines = [us]
            if (0, 0) in sides:
                lines.insert(0, us[0] - np.arange(k_u0, 0, -1) / k_u0 * sides[0, 0][0][corner])
            if (0, 1) in sides:
                lines.append(us[-1] + np.arange(1, k_u1 + 1) / k_u1 * sides[0, 1][0][corner])
            sides[1, end] = grow(1, end, np.concatenate(lines), edge)
    if not sides:
        raise NoExtension("no side of its parameter rectangle is a boundary of the mesh")
    k_v0, k_v1 = sides.get((1, 0), (None, 0))[1], sides.get((1, 1), (None, 0))[1]
    ii, jj = np.meshgrid(np.arange(-k_u0, nu + k_u1 + 1), np.arange(-k_v0, nv + k_v1 + 1), indexing="ij")
    ic, jc = np.clip(ii, 0, nu), np.clip(jj, 0, nv)
    u, v = us[ic], vs[jc]
    for end in (0, 1):
        if (0, end) in sides:  # delta per v grid line, corner blocks on the corner line's
            delta, rows = sides[0, end]
            out = ii > nu if end else ii < 0
            step = (ii[out] - nu) if end else ii[out]
            u[out] += step / rows * delta[jc[out]]
    for end in (0, 1):
        if (1, end) in sides:  # delta per u line of the grown rectangle
            delta, rows = sides[1, end]
            out = jj > nv if end else jj < 0
            step = (jj[out] - nv) if end else jj[out]
            v[out] += step / rows * delta[ii[out] + k_u0]
    ids = np.arange(ii.size).reshape(ii.shape)
    ci, cj = ii[:-1, :-1], jj[:-1, :-1]
    band = ~((ci >= 0) & (ci < nu) & (cj >= 0) & (cj < nv))
    v00, v10, v11, v01 = ids[:-1, :-1][band], ids[1:, :-1][band], ids[1:, 1:][band], ids[:-1, 1:][band]
    faces = np.concatenate([np.stack([v00, v10, v11], -1), np.stack([v00, v11, v01], -1)])
    used = distinct(faces)
    points = finite(gen.evaluate(u.ravel()[used], v.ravel()[used]))
    return points, np.searchsorted(used, faces) + len(core.vertices)
