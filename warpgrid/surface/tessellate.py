"""Tessellation of analytic surfaces to a chord tolerance, and the record of how it was done.

:meth:`Surface.height_field <warpgrid.surface.Surface.height_field>` and
:meth:`Surface.parametric <warpgrid.surface.Surface.parametric>` refine a regular parameter grid
(:func:`grid`, or a footprint-clipped one from :mod:`.footprint`) with :func:`refine` and keep a
:class:`SurfaceGenerator`, which the extension uses to grow the parameter domain.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import GridError
from .mesh import unique_edges

__all__ = ["MAX_TRIANGLES", "SurfaceGenerator", "grid", "refine"]

MAX_TRIANGLES = 2_000_000
"""Default cap on the triangles of a tessellated surface."""


@dataclass(frozen=True, eq=False)
class SurfaceGenerator:
    """How :meth:`Surface.height_field` or :meth:`Surface.parametric` made a surface.

    :meth:`Surface.extended` grows the generator's domain instead of
    extrapolating the mesh.
    """

    kind: str
    """``"height_field"`` or ``"parametric"``."""
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray]
    """``fn(u, v) -> (N, 3)`` xyz [m] for 1-d arrays; for a height field ``(x, y, f(x, y))``."""
    u_range: tuple[float, float]
    """Parameter (or x) range of the tessellated rectangle."""
    v_range: tuple[float, float]
    """Parameter (or y) range of the tessellated rectangle."""
    resolution: tuple[int, int]
    """Grid cells (nu, nv) of the final tessellation of the rectangle."""
    chord_tol: float
    """Chord tolerance the surface was tessellated to [m]."""
    max_triangles: int
    """Resolution cap it was tessellated with."""
    height: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    """The height function ``f(x, y)`` of a height field; None for a parametric patch."""
    footprint: np.ndarray | None = None
    """Counter-clockwise footprint polygon (K, 2) of a clipped height field, else None."""

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid lines (nu + 1,), (nv + 1,) of the tessellation (rectangle, no footprint)."""
        return (
            np.linspace(*self.u_range, self.resolution[0] + 1),
            np.linspace(*self.v_range, self.resolution[1] + 1),
        )

    def evaluate(self, u, v) -> np.ndarray:
        """``fn`` at broadcast parameter arrays of any shape: (..., 3) float64."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        xyz = np.asarray(self.fn(u.ravel(), v.ravel()), dtype=np.float64)
        if xyz.shape != (u.size, 3):
            raise GridError(f"SurfaceGenerator: fn returned shape {xyz.shape} for {u.size} samples")
        return xyz.reshape(*u.shape, 3)



def _evaluate(fn, uv: np.ndarray, who: str) -> np.ndarray:
    xyz = np.asarray(fn(uv[:, 0], uv[:, 1]), dtype=np.float64)
    if xyz.shape != (len(uv), 3):
        raise GridError(
            f"{who}: the surface function must return shape (N, 3) for N samples, got {xyz.shape}"
        )
    if not np.all(np.isfinite(xyz)):
        raise GridError(f"{who}: the surface function returned non-finite values")
    return xyz


def refine(fn, build, nu: int, nv: int, chord_tol: float, max_triangles: int, who: str):
    """Double the grid resolution per axis until the chord error is under tolerance.

    Returns the points, the triangles and the final grid resolution (nu, nv).
    """
    while True:
        if 2 * nu * nv > max_triangles:
            raise GridError(
                f"{who}: chord_tol={chord_tol:g} m needs more than max_triangles={max_triangles:,} "
                "triangles; raise chord_tol or max_triangles"
            )
        uv, faces, h = build(nu, nv)
        xyz = _evaluate(fn, uv, who)
        refine_u, refine_v = _refine_axes(fn, uv, xyz, faces, h, chord_tol, who)
        if not (refine_u or refine_v):
            return xyz, faces, (nu, nv)
        nu, nv = nu * (2 if refine_u else 1), nv * (2 if refine_v else 1)


def _refine_axes(fn, uv, xyz, faces, h, chord_tol, who) -> tuple[bool, bool]:
    """Which parameter axes to refine, from edge-midpoint and centroid chord errors.

    Edges running mostly along one axis (in cells) measure that axis' error;
    an axis is refined when its edges fail. When only the mixed samples
    (diagonals, centroids) fail, the axis or axes with the larger edge error
    are refined, or both when the error is mostly twist.
    """
    edges, _ = unique_edges(faces)
    i, j = edges[:, 0], edges[:, 1]
    edge_err = np.linalg.norm(_evaluate(fn, 0.5 * (uv[i] + uv[j]), who) - 0.5 * (xyz[i] + xyz[j]), axis=1)
    centre_err = np.linalg.norm(_evaluate(fn, uv[faces].mean(axis=1), who) - xyz[faces].mean(axis=1), axis=1)
    if max(edge_err.max(), centre_err.max()) <= chord_tol:
        return False, False
    extent = np.abs(uv[j] - uv[i]) / np.asarray(h)
    err_u = edge_err[extent[:, 0] >= 2.0 * extent[:, 1]].max(initial=0.0)
    err_v = edge_err[extent[:, 1] >= 2.0 * extent[:, 0]].max(initial=0.0)
    if err_u > chord_tol or err_v > chord_tol:
        return err_u > chord_tol, err_v > chord_tol
    top = max(err_u, err_v)
    if top < 0.25 * max(edge_err.max(), centre_err.max()):
        return True, True
    return err_u >= 0.5 * top, err_v >= 0.5 * top


def grid(u_range, v_range, nu: int, nv: int):
    """Regular grid: parameters (P, 2), triangles (F, 3), cell size (2,)."""
    u = np.linspace(*u_range, nu + 1)
    v = np.linspace(*v_range, nv + 1)
    uv = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1).reshape(-1, 2)
    vid = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    v00, v10, v11, v01 = vid[:-1, :-1], vid[1:, :-1], vid[1:, 1:], vid[:-1, 1:]
    faces = np.concatenate(
        [np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)]
    )
    return uv, faces, ((u_range[1] - u_range[0]) / nu, (v_range[1] - v_range[0]) / nv)
