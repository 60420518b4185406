"""PBPM, the point-based progressive method (paper section 3): hexagonal rings from a centre point.

Ring 1 is placed at angle alpha in the surface's tangent frame at the centre; every later ring is
predicted by mirroring (Fig. 4b), pulled onto the surface, and relaxed as one parallel front with
the older rings fixed. Growth ends when a ring has no node left on the surface.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np
import warp as wp

from .boundary import inside
from .boundary import trim as trim_grid
from .checks import positive
from .errors import FoldError, GrowthWarning
from .growth import NODE_FIXED, NODE_FREE, NODE_UNBORN, Growth, growth_surface
from .lattice import HexLattice
from .recording import GrowthRecording
from .relax import Relaxer, RelaxSettings
from .sizing import as_schedule
from .surface import Surface
from .watch import find_folds, pinned_at_boundary, project_front

__all__ = ["pbpm"]

MODES = ("default", "paper")


def pbpm(
    surface: Surface,
    R: float,
    *,
    alpha: float = 0.0,
    center=None,
    seed: int = 0,
    device=None,
    recorder=None,
    mode: str = "default",
    sizing=None,
    keep_moving: int | None = None,
    final_relax: bool | None = None,
    settings: RelaxSettings | None = None,
    max_rings: int | None = None,
    on_fold: str = "stop",
    trim: bool = True,
    merge: float = 0.3,
    extension: float = 3.0,
    progress: Callable[[dict], None] | None = None,
):
    """Grow a triangular grid on `surface` by PBPM.

    Parameters
    ----------
    surface : Surface
    R : float
        Specified rod length [m].
    alpha : float
        Grid direction [degrees]: ring 1 starts at this angle from the global x axis, measured in
        the tangent plane at the centre (paper 3.2).
    center : (3,) array, optional
        Centre point [m]; default the surface point nearest the centroid. It must lie within R of
        the surface.
    seed : int
        Seed of the Monte Carlo steps; the same inputs and seed give the same grid.
    device : warp device, optional
        Where the kernels run (default Warp's default device).
    recorder : UsdRecorder, optional
        Receives every relaxation iteration as a time code.
    mode : "default" or "paper"
        "paper" fixes each ring once it is in equilibrium (the paper's method). "default" lets the
        previous ring keep moving with the new one and ends with a relaxation of all nodes.
    sizing : Schedule, callable or dict, optional
        Size control of eq. 16, R_k = k_k R for ring k (see ``warpgrid.sizing``).
    keep_moving, final_relax : optional
        Override the mode: how many older rings move with a new one, and whether all nodes are
        relaxed together at the end.
    settings : RelaxSettings, optional
        Relaxation parameters (eta, k_s, k_l, ...).
    max_rings : int, optional
        Stop after this many rings.
    on_fold : "stop", "raise" or "warn"
        What to do when a ring folds over itself or overlaps older rings (surfaces whose section
        shrinks strongly, paper 4.2.2): stop growing and keep the rings before it, raise FoldError,
        or only warn and go on. The fold is always reported in ``grid.meta["folds"]``.
    trim : bool
        Grow on the surface extended ``extension * R`` beyond its boundary, then cut the grid at the
        true boundary (``warpgrid.boundary.trim``): boundary nodes and rods, no notches, no slivers.
    merge : float
        With trim: boundary nodes closer than ``merge * R`` to another node are merged.
    extension : float
        With trim: width of the growth band beyond the boundary, in rod lengths (paper: 2-3).
    progress : callable, optional
        Called after every ring with a dict (ring, nodes, iterations, energy, estimate).

    Returns
    -------
    Grid
        Triangles, with ``grid.meta`` describing the run.
    """
    if not isinstance(surface, Surface):
        raise TypeError(f"pbpm: surface must be a warpgrid.Surface, got {type(surface).__name__}")
    R = positive(R, "R", "pbpm")
    if mode not in MODES:
        raise ValueError(f"pbpm: mode must be one of {MODES}, got {mode!r}")
    if on_fold not in ("stop", "raise", "warn"):
        raise ValueError(f"pbpm: on_fold must be 'stop', 'raise' or 'warn', got {on_fold!r}")
    if not math.isfinite(float(alpha)):
        raise ValueError(f"pbpm: alpha must be a finite angle in degrees, got {alpha}")
    keep_moving = (1 if mode == "default" else 0) if keep_moving is None else int(keep_moving)
    final_relax = (mode == "default") if final_relax is None else bool(final_relax)
    settings = settings or RelaxSettings()
    schedule = as_schedule(sizing)
    device = wp.get_device(device)

    center_world = _centre(surface, center, R)
    truth, surface = surface, growth_surface(surface, extension * R if trim else 0.0)
    origin, normal, x_axis, y_axis = surface.frame_at(center_world)
    a = math.radians(float(alpha))
    x_dir = math.cos(a) * x_axis + math.sin(a) * y_axis
    y_dir = np.cross(normal, x_dir)

    mesh = surface.wp_mesh(device)
    growth = Growth(HexLattice, device=device)
    relaxer = Relaxer(growth, mesh, R, surface.to_local(surface.bounds), settings, seed=seed)
    track = GrowthRecording(growth, truth, recorder)
    ring_ids: list[np.ndarray] = []
    ring_info: list[dict] = []
    folds: list[dict] = []
    stop_reason = "max_rings"
    estimate = _ring_estimate(surface, origin, R)

    centre_id = growth.add(np.zeros((1, 2)), 0, R)
    growth.place(centre_id, surface.to_local(origin[None]), NODE_FIXED)
    ring_ids.append(centre_id)

    k = 0
    while max_rings is None or k < max_rings:
        k += 1
        previous = surface.to_world(growth.positions(ring_ids[-1]))
        rest = R * schedule.factor(k, points=previous, surface=surface)
        coords = HexLattice.ring_coords(k)
        if k == 1:
            planar = HexLattice.planar(coords) * rest
            guess = surface.to_local(origin + planar[:, :1] * x_dir + planar[:, 1:] * y_dir)
        else:
            stencils = growth.stencils(coords)
            has = stencils[:, 0, 0] >= 0
            coords, guess = coords[has], growth.predict(stencils[has])
        placed, on = project_front(mesh, guess, R, device)
        if not on.any():
            stop_reason = "off_surface"
            break
        ids = growth.add(coords[on], k, rest)
        growth.place(ids, placed[on], NODE_FREE)

        older = np.concatenate(ring_ids[-keep_moving:]) if keep_moving and k > 1 else np.zeros(0, np.int64)
        older = older[older != centre_id[0]]
        movers = np.concatenate([older, ids])
        growth.set_state(older, NODE_FREE)
        context = np.concatenate(ring_ids[-(keep_moving + 2):] + [ids])
        track.begin(f"ring {k}")
        result = relaxer.relax(movers, context, round_index=k, on_iteration=track.iteration)
        growth.set_state(movers, NODE_FIXED)
        # A node stuck on the edge of the growth surface cannot reach its place; it would pull the
        # grid towards the edge. On an extended surface that edge is never the true boundary.
        pinned = pinned_at_boundary(growth, surface, ids, R, error=0.0 if surface is not truth else 0.01 * R)
        growth.set_state(pinned, NODE_UNBORN)
        ids = np.setdiff1d(ids, pinned)
        ring_ids.append(ids)

        fold = find_folds(growth, surface, ids, R, np.concatenate(ring_ids[-(keep_moving + 3):]))
        info = {"ring": k, "nodes": int(len(ids)), "dropped": int((~on).sum() + len(pinned)), "rest": rest,
                "iterations": result.iterations, "energy": result.energy_end, "converged": result.converged,
                "estimate": estimate}
        ring_info.append(info)
        if progress is not None:
            progress(dict(info, total_nodes=int(len(growth.alive()))))
        if fold:
            fold["ring"] = k
            folds.append(fold)
            message = (f"pbpm: ring {k} folds or overlaps the grid ({fold['flipped']} flipped triangles, "
                       f"{fold['overlaps']} overlapping nodes); the surface's shape defeats PBPM here "
                       "(try cbpm)")
            if on_fold == "raise":
                raise FoldError(message, ring=k)
            warnings.warn(message, GrowthWarning, stacklevel=2)
            if on_fold == "stop":
                growth.set_state(ids, NODE_UNBORN)
                ring_ids.pop()
                stop_reason = "fold"
                break

    final = None
    if final_relax:
        everyone = np.concatenate(ring_ids[1:]) if len(ring_ids) > 1 else np.zeros(0, np.int64)
        if surface is not truth:
            # Nodes deep in the growth band only pad the grid for trimming; relaxed with the rest
            # they would bend it over a larger, more curved patch. Keep one band of them.
            x = surface.to_world(growth.positions(everyone))
            far = ~inside(x, truth, R) & (truth.distance_to_boundary(x) > 1.05 * R)
            growth.set_state(everyone[far], NODE_UNBORN)
            everyone = everyone[~far]
        growth.set_state(everyone, NODE_FREE)
        growth.anchor_here(everyone)
        track.begin("final relaxation")
        final_settings = RelaxSettings(**{**settings.__dict__,
                                          "max_iterations": max(settings.max_iterations, 2000),
                                          "tolerance": settings.tolerance * 0.1})
        final_relaxer = Relaxer(growth, mesh, R, surface.to_local(surface.bounds), final_settings, seed=seed + 1)
        final = final_relaxer.relax(everyone, np.concatenate([centre_id, everyone]), round_index=10**6,
                                    on_iteration=track.iteration)
        relaxer.seconds += final_relaxer.seconds
        relaxer.launches += final_relaxer.launches
        growth.set_state(everyone, NODE_FIXED)

    meta = {
        "method": "pbpm",
        "mode": mode,
        "R": R,
        "alpha": float(alpha),
        "seed": int(seed),
        "center": [float(v) for v in origin],
        "keep_moving": keep_moving,
        "final_relax": final_relax,
        "sizing": schedule.kind,
        "rings": ring_info,
        "folds": folds,
        "stop": stop_reason,
        "iterations": int(sum(r["iterations"] for r in ring_info) + (final.iterations if final else 0)),
        "final_iterations": final.iterations if final else 0,
        "device": str(device),
        "trimmed": bool(trim),
        "extension": float(extension) if trim else 0.0,
        "relax_seconds": relaxer.seconds,
        "launches": relaxer.launches,
    }
    grid = growth.to_grid(surface, R, method="pbpm", meta=meta)
    if trim:
        grid = trim_grid(grid, truth, merge=merge)
    track.finish(grid)
    return grid


def _centre(surface: Surface, center, R: float) -> np.ndarray:
    if center is None:
        return surface.centroid_point()
    center = np.asarray(center, dtype=np.float64)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise ValueError(f"pbpm: center must be a finite (3,) point, got {center!r}")
    _, dist, _ = surface.closest_point(center[None])
    if not dist[0] <= R:
        raise ValueError(f"pbpm: center {center.tolist()} is {dist[0]:.3f} m from the surface, more than R = {R} m")
    return center


def _ring_estimate(surface: Surface, origin: np.ndarray, R: float) -> int:
    """Rings needed to reach the farthest surface point: a length for progress bars."""
    reach = float(np.max(np.linalg.norm(surface.mesh.vertices - origin, axis=1)))
    return max(1, math.ceil(reach / (R * math.sqrt(3) / 2)))
