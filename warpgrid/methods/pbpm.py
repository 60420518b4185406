"""PBPM, the point-based progressive method (paper section 3): hexagonal rings from a centre point.

Ring 1 is placed at angle alpha in the surface's tangent frame at the centre; every later ring is
predicted by mirroring (Fig. 4b), pulled onto the surface, and relaxed as one parallel front with
the older rings fixed. Growth ends when a ring has no node left on the surface.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from ..arrays import difference
from ..boundary import inside
from ..boundary.band import node_bounds
from ..boundary.classify import Tolerances
from ..checks import boolean, choice, integer, number, optional_integer
from ..errors import FoldError, GridError, GrowthWarning
from ..grid import Grid
from ..growth import (
    NODE_FIXED,
    NODE_FREE,
    NODE_UNBORN,
    HexLattice,
    RelaxSettings,
    close_seams,
    find_folds,
    meeting,
    pinned_at_boundary,
)
from ..growth.fronts import check_front, near_others
from ..surface import Surface
from .defaults import default_centre
from .entry import MAX_NODES, check_budget, check_options, check_schedule, name_fold_nodes, near_hole, round_cap
from .run import MERGE, GrowthRun, check_surface_and_R, growth_surface

__all__ = ["pbpm", "MODES", "SETTINGS"]

MODES = ("default", "paper")
ON_FOLD = ("stop", "raise", "warn")

SETTINGS = RelaxSettings()
"""PBPM's relaxation defaults (the fields' own: the paper's parameters)."""

MEET_PASSES = 3
"""Rounds of stopping met nodes and relaxing the rest again, per ring."""

FINAL_BAND = 1.05
"""The final relaxation keeps the growth-band nodes within this many R of the true boundary: one
band of them, so trimming has rods to cut, without bending the grid over the extension."""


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
    objective: str = "squared",
    rod_tolerance: float | None = 0.01,
    rod_types: bool = True,
    max_rings: int | None = None,
    on_fold: str = "stop",
    max_nodes: int = MAX_NODES,
    trim: bool = True,
    merge: float = MERGE,
    extension: float = 3.0,
    holes: str = "auto",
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
        Centre point [m]; default the surface point farthest from the boundary, where a ring grows
        farthest before it meets the boundary (``warpgrid.methods.defaults.default_centre``; the
        point nearest the centroid where that is as far). It must lie within R of the surface.
    seed : int
        Seed of the Monte Carlo steps; the same inputs and seed give the same grid.
    device : warp device, optional
        Where the kernels and every surface query run; default the surface's device
        (``Surface.device``).
    recorder : UsdRecorder, optional
        Receives every relaxation iteration as a time code.
    mode : "default" or "paper"
        "paper" fixes each ring once it is in equilibrium (the paper's method). "default" lets the
        previous ring keep moving with the new one and ends with a relaxation of all nodes.
    sizing : Schedule, callable or dict, optional
        Size control of eq. 16, R_k = k_k R for ring k (see ``warpgrid.sizing``).
    keep_moving, final_relax : optional
        Override the mode: how many older rings move with a new one; whether all nodes relax at the end.
    settings : RelaxSettings, optional
        Relaxation parameters (eta, k_s, k_l, ...); `objective` and `rod_tolerance` replace its own.
    objective : "squared" or "tolerance"
        What a rod's length error costs where the rods are settled (the final relaxation, else each
        ring): "squared" (default, eq. 7) every rod a little off, the lowest alpha'; "tolerance"
        most rods within `rod_tolerance` of R and a few off (the roof: over 80 % of the interior
        within 1 cm, alpha' under 0.008), settling in finer steps (1.3x the time, 5.6x at 10k nodes).
    rod_tolerance, rod_types : float or None, bool
        The fabrication tolerance mu [m]. With ``trim``, boundary nodes then slide along the
        boundary to bring boundary and cut rods within it (``warpgrid.boundary.spacing``) and, with
        `rod_types`, into fewer rod types (``warpgrid.fit_rod_types``). None: no such fit.
    max_rings : int, optional
        Stop after this many rings.
    on_fold : "stop", "raise" or "warn"
        What to do when a ring folds over itself or overlaps older rings (surfaces whose section
        shrinks strongly, paper 4.2.2): stop growing and keep the rings before it, raise FoldError,
        or only warn and go on. The fold is always reported in ``grid.meta["folds"]``.
    max_nodes : int
        Node budget: a run whose estimate (surface and growth band over the cell area) passes it
        is refused before it grows, with the estimate in the message.
    trim : bool
        Grow on the surface extended ``extension * R`` beyond its boundary, then cut the grid at the
        true boundary (``warpgrid.boundary.trim``): boundary nodes and rods, no notches, no slivers.
    merge, extension : float
        With trim: boundary nodes closer than ``merge * R`` to another node are merged; the growth
        band beyond the boundary is ``extension`` rod lengths wide (paper: 2-3).
    holes : "auto", "open" or "cap"
        With trim: whether the grid grows across a hole (a cap for growth only, trimmed away) or
        round it (an oculus is open sky); "auto" leaves open the holes with steep walls (see
        ``Surface.extended``).
    progress : callable, optional
        Called after every ring with a dict (ring, nodes, iterations, energy, estimate).

    Returns
    -------
    Grid
        Triangles, with ``grid.meta`` describing the run.
    """
    where = "pbpm"
    surface, R = check_surface_and_R(surface, R, where, device)
    mode = choice(mode, "mode", where, MODES)
    on_fold = choice(on_fold, "on_fold", where, ON_FOLD)
    alpha = number(alpha, "alpha", where)
    opts = check_options(where, seed=seed, settings=settings, default=SETTINGS, trim=trim, merge=merge,
                         extension=extension, progress=progress, recorder=recorder)
    seed, trim, merge, extension = opts.seed, opts.trim, opts.merge, opts.extension
    settings = _settings(opts.settings, objective, rod_tolerance)
    keep_moving, final_relax = _mode_settings(mode, keep_moving, final_relax)
    max_rings = optional_integer(max_rings, "max_rings", where, minimum=1)
    schedule = check_schedule(sizing, "sizing", where)
    band = extension * R if trim else 0.0
    check_budget(surface, R, where, max_nodes=max_nodes, margin=band)
    run = GrowthRun(surface, growth_surface(surface, band, holes), R, HexLattice,
                    settings=_ring_settings(settings, final_relax), seed=seed, recorder=recorder)
    rings = _Rings(run, schedule, keep_moving, on_fold, progress)
    rings.start(_centre(surface, center, R), alpha)
    rings.grow_all(max_rings)
    final = _final_relaxation(run, rings, settings, seed) if final_relax else None
    meta = {"method": "pbpm", "mode": mode, "R": R, "alpha": float(alpha), "seed": int(seed),
            "keep_moving": keep_moving, "final_relax": final_relax, "objective": settings.objective,
            "rod_tolerance": rod_tolerance, "sizing": schedule.kind, "extension": float(extension) if trim else 0.0,
            **rings.meta(final), **run.run_meta(trim)}
    grid = run.finish(rings.grid(meta), trim=trim, merge=merge, rod_tolerance=rod_tolerance, rod_types=rod_types)
    name_fold_nodes(grid, grid.meta["folds"])
    return grid


def _mode_settings(mode: str, keep_moving, final_relax) -> tuple[int, bool]:
    """``keep_moving`` and ``final_relax`` as given, else as ``mode`` sets them."""
    keep_moving = (1 if mode == "default" else 0) if keep_moving is None else integer(keep_moving, "keep_moving",
                                                                                        "pbpm", minimum=0)
    final_relax = (mode == "default") if final_relax is None else boolean(final_relax, "final_relax", "pbpm")
    return keep_moving, final_relax


def _settings(settings: RelaxSettings | None, objective: str, rod_tolerance: float | None) -> RelaxSettings:
    """The run's relaxation settings with its objective and tolerance."""
    if objective == "tolerance" and rod_tolerance is None:
        raise GridError("pbpm: objective='tolerance' needs a rod_tolerance [m] (or pass objective='squared')")
    settings = settings or SETTINGS
    return dataclasses.replace(settings, objective=objective,
                               rod_tolerance=settings.rod_tolerance if rod_tolerance is None else rod_tolerance)


def _ring_settings(settings: RelaxSettings, final_relax: bool) -> RelaxSettings:
    """The rings' settings: the objective's where it settles the rods, the squares where a final
    relaxation follows (it settles every rod; the squares place the rings in fewer iterations, a
    third fewer on the roof, with the same final grid quality)."""
    return dataclasses.replace(settings, objective="squared") if final_relax else settings


@dataclass
class _Rings:
    """The rings of one PBPM run, grown one at a time."""

    run: GrowthRun
    schedule: object
    keep_moving: int
    on_fold: str
    progress: Callable[[dict], None] | None
    k: int = 0
    ids: list = field(default_factory=list)  # node ids per ring, ring 0 the centre
    info: list = field(default_factory=list)
    folds: list = field(default_factory=list)
    sites: list = field(default_factory=list)  # (M, 3) world positions of nodes stopped where fronts met
    stop_reason: str = "max_rings"
    older: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # the older rings moving with ring k
    older_x: wp.array | None = None  # their places before (local frame, (M,) vec3 on the device) ...
    older_from: int = 0  # ... of the consecutive ids from this one on (older: some of them)

    def start(self, center_world: np.ndarray, alpha: float):
        """Place the fixed centre node and the tangent frame ring 1 is laid out in."""
        surface = self.run.surface
        self.origin, normal, x_axis, y_axis = surface.frame_at(center_world)
        a = math.radians(float(alpha))
        self.x_dir = math.cos(a) * x_axis + math.sin(a) * y_axis
        self.y_dir = np.cross(normal, self.x_dir)
        self.estimate = _ring_estimate(surface, self.origin, self.run.R)
        growth = self.run.growth
        centre_id = growth.add(np.zeros((1, 2)), 0, self.run.R, surface.to_local(self.origin[None]), NODE_FIXED)
        self.ids.append(centre_id)

    def grid(self, meta: dict) -> Grid:
        """The placed nodes as an untrimmed Grid, the seams closed where rings met."""
        grid = self.run.grid("pbpm", meta)
        if self.sites:
            grid = close_seams(grid, self.run.surface, self.run.truth, np.concatenate(self.sites))
        return grid

    def meta(self, final) -> dict:
        """The run's facts the rings know (``final``: the final relaxation's result, or None)."""
        final_iterations = final.iterations if final else 0
        return {"center": [float(v) for v in self.origin], "rings": self.info, "folds": self.folds,
                "stop": self.stop_reason, "final_iterations": final_iterations,
                "iterations": int(sum(r["iterations"] for r in self.info) + final_iterations)}

    def grow_all(self, max_rings: int | None):
        """Grow rings until growth ends, or ``max_rings``; without it, at a cap well past the
        estimate (:func:`~warpgrid.methods.entry.round_cap`), which is reported if met."""
        cap = round_cap(self.estimate) if max_rings is None else max_rings
        while self.k < cap and self.grow():
            pass
        if max_rings is None and self.stop_reason == "max_rings":
            self.stop_reason = "ring_cap"
            warnings.warn(f"pbpm: stopped at the cap of {cap} rings (about {self.estimate} expected) with nodes still "
                          "on the surface; pass max_rings to grow further", GrowthWarning, stacklevel=3)

    def grow(self) -> bool:
        """Add, relax and check ring k + 1; False when growth ends (off the surface, or a fold)."""
        run, growth, surface, R = self.run, self.run.growth, self.run.surface, self.run.R
        self.k += 1
        k, keep = self.k, self.keep_moving
        previous = surface.to_world(growth.positions(self.ids[-1])) if self.schedule.needs_points else None
        rest = R * self.schedule.factor(k, points=previous, surface=surface)
        coords, guess = self._predict(k, rest)
        _, on, landed = run.project(guess)
        if not on.any():
            self.stop_reason = "off_surface"
            return False
        ids = growth.add(coords[on], k, rest, landed, NODE_FREE, rows=np.flatnonzero(on))

        older = np.concatenate(self.ids[-keep:]) if keep and k > 1 else np.zeros(0, np.int64)
        older = older[older != self.ids[0][0]]
        movers = np.concatenate([older, ids])  # ascending (a ring's ids follow the older rings'): no sort below
        # where they were, should ring k fold: a copy on the device of the span of their ids (the
        # older rings' ids are consecutive, less the nodes stopped)
        self.older, self.older_from = older, int(older[0]) if len(older) else 0
        self.older_x = wp.clone(growth.node_x[self.older_from:int(older[-1]) + 1 if len(older) else 0])
        growth.set_state(older, NODE_FREE)
        context = np.concatenate(self.ids[-(keep + 2):] + [ids])
        result = run.relax(movers, context, round_index=k, label=f"ring {k}")
        growth.set_state(movers, NODE_FIXED)
        # A node stuck on the edge of the growth surface cannot reach its place; it would pull the
        # grid towards the edge. On an extended surface that edge is never the true boundary.
        checks = check_front(run, ids, run.relaxer.movers(len(older)))  # valid while no node of the ring is stopped
        pinned = pinned_at_boundary(run, checks.ids, error=0.0 if surface is not run.truth else 0.01 * R,
                                    on_edge=checks.on_edge)
        growth.set_state(pinned, NODE_UNBORN)
        ids = difference(ids, pinned)
        near = None if len(pinned) else checks.ids[checks.near]
        ids, result, near = self._stop_meeting(ids, difference(movers, pinned), context, result, near)
        self.ids.append(ids)

        fold = find_folds(run, ids, near, checks if len(ids) == len(checks.ids) else None)  # none stopped
        info = {"ring": k, "nodes": int(len(ids)), "dropped": int((~on).sum() + len(pinned)), "rest": rest,
                "iterations": result.iterations, "node_iterations": result.node_iterations, "energy": result.energy_end,
                "converged": result.converged,
                "estimate": self.estimate}
        self.info.append(info)
        if self.progress is not None:
            self.progress(dict(info, total_nodes=growth.alive_count))
        return not fold or self._on_fold(fold, ids)

    def _stop_meeting(self, ids: np.ndarray, movers: np.ndarray, context: np.ndarray, result,
                      near: np.ndarray | None = None):
        """Stop the new nodes that met another part of the grid (a ring wrapping round a hole meets
        itself) and relax the rest again without them; their places are the seam's sites. `near`:
        ``fronts.near_others`` of `ids` now, where known. Returns the ring's remaining ids, the last
        relaxation's result and the ids near others after it (None where the passes ran out before
        asking again)."""
        run, growth = self.run, self.run.growth
        for _ in range(MEET_PASSES):
            near = near_others(ids, run.R, run.relaxer) if near is None else near
            met = meeting(growth, ids, context, run.R, run.relaxer, near)
            if not len(met):
                return ids, result, near
            self.sites.append(run.surface.to_world(growth.positions(met)))
            growth.set_state(met, NODE_UNBORN)
            ids, movers = difference(ids, met), difference(movers, met)
            growth.set_state(movers, NODE_FREE)
            result = run.relax(movers, context, round_index=self.k, label=f"ring {self.k}, stopped where it met")
            growth.set_state(movers, NODE_FIXED)
            near = None
        return ids, result, None

    def _predict(self, k: int, rest: float) -> tuple[np.ndarray, np.ndarray | wp.array]:
        """Lattice coordinates of ring k and their predicted positions (local frame): ring 1 laid
        out in the tangent frame ((M, 3) on the host), later rings mirrored from the fixed ones
        (Fig. 4b; on the device, for the pull-back)."""
        growth, surface = self.run.growth, self.run.surface
        coords = HexLattice.ring_coords(k)
        if k == 1:
            planar = HexLattice.planar(coords) * rest
            return coords, surface.to_local(self.origin + planar[:, :1] * self.x_dir + planar[:, 1:] * self.y_dir)
        stencils = growth.stencils(coords)
        has = stencils[:, 0, 0] >= 0
        return coords[has], growth.predict(stencils[has])

    def _on_fold(self, fold: dict, ids: np.ndarray) -> bool:
        """Report a fold of ring k; True to go on growing. The report names the overlapping nodes by
        lattice coordinates and positions (their ids are the growth's, not the returned grid's)."""
        k, run = self.k, self.run
        overlapping = np.asarray(fold.pop("nodes"), dtype=np.int64)
        fold["ring"] = k
        fold["coords"] = run.growth.coords[overlapping].tolist()
        fold["points"] = run.surface.to_world(run.growth.positions(overlapping)).round(6).tolist()
        self.folds.append(fold)
        hole = near_hole(run.truth, run.surface.to_world(run.growth.positions(ids)), 2.0 * run.R)
        if hole is not None:
            at = ", ".join(f"{v:.3g}" for v in hole.centre)
            cause = (f"next to a hole of the surface ({hole.width:.3g} m across at ({at})): a ring cannot close "
                     "round it; put the centre (center=...) over the hole's middle or far from it, or use cbpm")
        else:
            cause = "the surface's shape defeats PBPM here (try cbpm)"
        message = (f"pbpm: ring {k} folds or overlaps the grid ({fold['flipped']} flipped triangles, "
                   f"{fold['overlaps']} overlapping nodes); {cause}")
        if self.on_fold == "raise":
            raise FoldError(message, ring=k)
        warnings.warn(message, GrowthWarning, stacklevel=4)
        if self.on_fold == "stop":
            # the older rings moved with ring k: put them back where they were, unfolded
            self.run.growth.place(self.older, self.older_x.numpy()[self.older - self.older_from], NODE_FIXED)
            self.run.growth.set_state(ids, NODE_UNBORN)
            self.ids.pop()
            self.stop_reason = "fold"
            return False
        return True


def _final_relaxation(run: GrowthRun, rings: _Rings, settings: RelaxSettings, seed: int):
    """Relax all nodes together (default mode), with longer and finer settings
    (``RelaxSettings.final``); the links of the nodes beyond the true boundary count
    ``settings.cut_weight`` times."""
    growth, surface, truth, R = run.growth, run.surface, run.truth, run.R
    everyone = np.concatenate(rings.ids[1:]) if len(rings.ids) > 1 else np.zeros(0, np.int64)
    beyond = np.zeros(0, np.int64)
    if surface is not truth:
        # Nodes deep in the growth band only pad the grid for trimming; relaxed with the rest
        # they would bend it over a larger, more curved patch. Keep one band of them.
        x = surface.to_world(growth.positions()[everyone])  # one read-back of every slot, no ids upload
        out = ~node_bounds(x, truth, R, Tolerances.of(truth, R)).proven  # proven inside: no need to ask
        out[out] = ~inside(x[out], truth, R)
        far = out.copy()
        far[out] = truth.distance_to_boundary(x[out]) > FINAL_BAND * R  # only the outside nodes asked
        growth.set_state(everyone[far], NODE_UNBORN)
        beyond = everyone[out & ~far]  # trimming cuts their rods: settings.cut_weight
        everyone = everyone[~far]
    growth.set_state(everyone, NODE_FREE)
    growth.anchor_here(everyone)
    relaxer = run.new_relaxer(settings.final(), seed + 1)
    relaxer.weigh(beyond, settings.cut_weight)
    result = run.relax(everyone, np.concatenate([rings.ids[0], everyone]), round_index=10**6,
                       label="final relaxation", relaxer=relaxer)
    growth.set_state(everyone, NODE_FIXED)
    return result


def _centre(surface: Surface, center, R: float) -> np.ndarray:
    if center is None:
        return default_centre(surface)
    given = center
    try:
        center = np.asarray(center, dtype=np.float64)
    except (TypeError, ValueError):
        center = np.zeros(0)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise GridError(f"pbpm: center must be a finite point (x, y, z) [m], got {given!r}")
    reach = float(np.linalg.norm(center - surface.origin)) + surface.diagonal  # finite: always finds a point
    _, dist, _ = surface.closest_point(center[None], max_dist=reach)
    if not dist[0] <= R:
        raise GridError(f"pbpm: center {center.tolist()} is {dist[0]:.3f} m from the surface, more than R = {R:g} m; "
                        "pass a point on the surface (or none: the point nearest the centroid)")
    return center


def _ring_estimate(surface: Surface, origin: np.ndarray, R: float) -> int:
    """Rings needed to reach the farthest surface point: a length for progress bars."""
    reach = float(np.max(np.linalg.norm(surface.mesh.vertices - origin, axis=1)))
    return max(1, math.ceil(reach / (R * math.sqrt(3) / 2)))
