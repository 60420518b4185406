"""CBPM, the curve-based progressive method (paper section 4): a quad grid grown from two base curves.

The base curves cross at O and split the surface into four quadrants. Each half curve is divided
from O at equal chords (k_i R along B1, k_j R along B2). Node P(i, j) is predicted by mirroring
P(i-1, j-1) across the line P(i, j-1)-P(i-1, j), pulled onto the surface and relaxed. P(i, j) needs
only its three lower neighbours, so every node with |i| + |j| = k, in all four quadrants, is one
front relaxed in parallel (the paper adds them one by one).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from ..arrays import difference, distinct
from ..checks import boolean, choice, integer, optional_integer, positive
from ..curve import Curve, crossing
from ..errors import GridError, GrowthWarning
from ..geometry.distance import near_any
from ..grid import Grid
from ..growth import (
    NODE_FIXED,
    NODE_FREE,
    NODE_UNBORN,
    QuadLattice,
    RelaxSettings,
    close_seams,
    meeting,
    pinned_at_boundary,
    surface_normals,
)
from ..growth.fronts import face_normals
from ..kernels.folds import quad_suspects_kernel
from ..surface import Surface
from .defaults import default_curves
from .entry import (
    MAX_NODES,
    check_base_angle,
    check_budget,
    check_margin,
    check_options,
    check_schedule,
    front_estimate,
    report_quadrants,
    round_cap,
)
from .patches import MAX_PATCHES, PATCH_MEET, gap_sites, next_crossing, patch_frontier
from .run import MERGE, GrowthRun, check_surface_and_R, growth_surface

__all__ = ["cbpm", "DIAGONALS", "SETTINGS"]

DIAGONALS = ("consistent", "shorter")

FOLD_MARGIN = 1e-9
"""How far (relative) inside the fold angle and the turn test a quad must be for the device to
clear it without the host's float64 test: orders of magnitude above float64 rounding."""

SETTINGS = RelaxSettings(tolerance=1e-5, still=1e-6)
"""CBPM's relaxation defaults: a front's nodes each meet only their two lower neighbours, so they
settle to (near) exact rest lengths; a tighter plateau and stillness than PBPM's keep them there."""


def cbpm(
    surface: Surface,
    R: float,
    curves=None,
    *,
    triangulate: bool = False,
    diagonal: str = "consistent",
    seed: int = 0,
    device=None,
    recorder=None,
    sizing_i=None,
    sizing_j=None,
    settings: RelaxSettings | None = None,
    rod_tolerance: float | None = 0.01,
    rod_types: bool = True,
    fold_angle: float = 15.0,
    crossing_tolerance: float | None = None,
    max_fronts: int | None = None,
    max_nodes: int = MAX_NODES,
    trim: bool = True,
    merge: float = MERGE,
    extension: float = 3.0,
    holes: str = "auto",
    patches: int = MAX_PATCHES,
    progress: Callable[[dict], None] | None = None,
):
    """Grow a quad (or triangulated) grid on `surface` from two crossing base curves.

    Parameters
    ----------
    surface : Surface
    R : float
        Specified rod length [m].
    curves : (Curve, Curve) or ((K, 3), (K, 3)), optional
        Base curves B1 (lattice direction i) and B2 (direction j); pulled onto the surface. Default:
        two perpendicular normal plane sections through the point farthest from the boundary, along
        its principal directions of curvature (``warpgrid.methods.defaults.default_curves``).
    triangulate : bool
        Split every quad into two triangles.
    diagonal : "consistent" or "shorter"
        Which diagonal splits a quad: the same lattice diagonal everywhere (straight diagonal lines,
        as in the paper's figures) or the shorter one of each quad.
    seed, device, recorder, settings, progress
        As for ``pbpm``; each front is one round of the recording ("front k").
    rod_tolerance, rod_types
        As for ``pbpm``: with ``trim``, the boundary nodes are slid along the boundary to bring
        the boundary and cut rods within `rod_tolerance` [m] (None: not), then for fewer rod
        types. The fronts relax by ``settings.objective`` (default the squares of eq. 7: each node
        meets its two lower neighbours at their rest lengths, so no tolerance is needed there).
    sizing_i, sizing_j : Schedule, callable or dict, optional
        Size control of eq. 17: rods along B1 in column i get k_i R, rods along B2 in row j get
        k_j R, so cell (i, j) has the size k_i k_j R^2 and stays a parallelogram.
    fold_angle : float
        A node whose quad gets an angle under this [degrees], or turns over, stops its branch. Base
        curves crossing at under 15 degrees (``entry.MIN_BASE_ANGLE``) are refused.
    crossing_tolerance : float, optional
        How close the curves must come to count as crossing [m] (default 0.05 R).
    max_fronts : int, optional
        Stop after this many fronts.
    max_nodes : int
        Node budget, as for ``pbpm``.
    trim, merge, extension, holes
        As for ``pbpm``: grow on the surface extended beyond its boundary (by ``extension * R``
        divided by the sine of the base curves' angle, so the quadrants' parallelograms reach the
        far corners), with the base curves continued onto it, then cut at the true boundary.
    patches : int
        The most patches grown (1: the paper's single crossing). Where the first patch leaves a
        place of the true surface uncovered with room for a patch of its own (behind an oculus),
        another grows from a crossing there, from the default base curves through it
        (``warpgrid.methods.patches``); ``meta["patches"]`` lists their crossings.

    Notes
    -----
    Where the growth meets another part of the grid (quadrants growing round a hole from both
    sides, a shrinking section, a second patch meeting the first), the meeting nodes stop and a
    seam closes the gap (``meta["seams"]``, ``seam_faces``; stops with reason "seam"); a gap too
    wide for a seam is listed in ``meta["seam_gaps"]``.

    Returns
    -------
    Grid
        Quads (or triangles), lattice coordinates (i, j), ``meta["stops"]`` listing where and why
        branches stopped.
    """
    where = "cbpm"
    surface, R = check_surface_and_R(surface, R, where, device)
    diagonal = choice(diagonal, "diagonal", where, DIAGONALS)
    triangulate = boolean(triangulate, "triangulate", where)
    fold_angle = positive(fold_angle, "fold_angle", where)
    opts = check_options(where, seed=seed, settings=settings, default=SETTINGS,
                         trim=trim, merge=merge, extension=extension, progress=progress, recorder=recorder)
    seed, settings, trim, merge, extension = opts.seed, opts.settings, opts.trim, opts.merge, opts.extension
    patches = integer(patches, "patches", where, minimum=1)
    max_fronts = optional_integer(max_fronts, "max_fronts", where, minimum=1)
    schedule_i, schedule_j = check_schedule(sizing_i, "sizing_i", where), check_schedule(sizing_j, "sizing_j", where)
    b1, b2 = _base_curves(default_curves(surface) if curves is None else curves, surface)
    tolerance = 0.05 * R if crossing_tolerance is None else positive(crossing_tolerance, "crossing_tolerance", where)
    origin, s1, s2 = crossing(b1, b2, tolerance=tolerance)
    margin, estimate = _entry_budget(surface, (b1, b2, s1, s2, origin), R, extension * R if trim else 0.0, max_nodes)
    grow_on = surface
    if trim:
        grow_on = growth_surface(surface, margin, holes)
    run = GrowthRun(surface, grow_on, R, QuadLattice, settings=settings, seed=seed, recorder=recorder)
    fronts = _Fronts(run, schedule_i, schedule_j, fold_angle, progress, estimate=estimate)
    crossings = _grow_patches(fronts, b1, b2, origin, patches=patches, max_fronts=max_fronts,
                              extend=2 * margin if trim else None, tolerance=tolerance)
    meta = {"method": "cbpm", "R": R, "seed": int(seed), "origin": [float(v) for v in crossings[0]],
            "triangulate": bool(triangulate), "diagonal": diagonal, "sizing_i": schedule_i.kind,
            "sizing_j": schedule_j.kind, **fronts.meta(crossings)}
    meta.update(run.run_meta(trim))
    grid = _assemble(fronts, meta, triangulate=triangulate, diagonal=diagonal)
    return run.finish(grid, trim=trim, merge=merge, rod_tolerance=rod_tolerance, rod_types=rod_types)


def _assemble(fronts, meta: dict, *, triangulate: bool, diagonal: str) -> Grid:
    """The grown patches as one untrimmed Grid: warned of folds, quadrants reported (of the first
    patch), quads turned counter-clockwise, seams closed, triangulated if asked."""
    if fronts.sites:
        fronts.drop_faceless()  # base curve nodes past where their quadrants met: the seams cover there
    if meta["folds"]:
        first = meta["folds"][0]
        warnings.warn(f"cbpm: {len(meta['folds'])} nodes would fold their quad (first {first['node']} in front "
                      f"{first['front']}, angle {first['angle']:.1f} deg); their branches stop there "
                      "(grid.meta['stops'])", GrowthWarning, stacklevel=3)
    grid = fronts.run.grid("cbpm", meta)
    first = fronts.in_first_patch(grid.lattice)
    grid.meta["quadrants"] = report_quadrants(grid.lattice[first], [s for s in meta["stops"] if "patch" not in s],
                                              meta["base_points"], "cbpm")
    if fronts.sign0 < 0:  # lattice (i, j) turns clockwise about the surface normal: flip the quads
        grid.faces = grid.faces[:, ::-1].copy()
    if fronts.sites:
        grid = close_seams(grid, fronts.run.surface, fronts.run.truth, np.concatenate(fronts.sites))
    if triangulate:
        grid = _triangulate(grid, diagonal, fronts.run.R)
    return grid


def _grow_patches(fronts, b1, b2, origin, *, patches: int, max_fronts, extend, tolerance) -> list[np.ndarray]:
    """Grow the patch of base curves b1, b2 (on the true surface, crossing near ``origin``), then,
    while a place of the true surface is left uncovered with room for a patch (``next_crossing``),
    one from the default base curves there, up to ``patches`` in all; each runs ``max_fronts``
    fronts at most, its curves continued by ``extend`` metres (None: as they are) onto the growth
    surface. Where patches end short of each other, the places between them become seam sites
    (``gap_sites``). Returns the crossings, world (3,) [m]."""
    run = fronts.run
    truth, R = run.truth, run.R
    crossings = []
    while True:
        if extend is not None:
            b1, b2 = _base_curves((b1.extended(extend), b2.extended(extend)), run.surface)
        origin, s1, s2 = crossing(b1, b2, tolerance=tolerance, near=origin)
        fronts.start_patch(b1, b2, s1, s2, origin)
        crossings.append(origin)
        fronts.grow_all(max_fronts)
        if len(crossings) == patches:
            break
        nodes, faces = fronts.quads()
        origin = next_crossing(truth, nodes, faces, R, crossings)
        if origin is None:
            break
        b1, b2 = _base_curves(default_curves(truth, origin), truth)
    if len(crossings) > 1:
        fronts.sites.append(gap_sites(truth, fronts.patch_quads(), R))
    return crossings


@dataclass
class _Patch:
    """One crossing's quad net: its lattice coordinates are (i, j) + ``offset``, apart from every
    other patch's, so no rod or face joins two patches; ``others`` are the earlier patches' nodes
    its fronts can meet (``patches.patch_frontier``), at ``others_x`` (local frame). ``axes``: the
    ids of its base curve nodes (i+, i-, j+, j-, from n = 1 on) and ``fronts`` of its last two
    fronts (as made, dropped ones too), so a front's context is gathered without a lattice look-up."""

    index: int
    offset: np.ndarray
    factor_i: _Factors
    factor_j: _Factors
    others: np.ndarray
    others_x: np.ndarray
    centre: int = -1
    axes: list = field(default_factory=lambda: [np.zeros(0, dtype=np.int64)] * 4)
    fronts: dict = field(default_factory=dict)

    def band(self, k: int, ids: np.ndarray) -> np.ndarray:
        """The nodes made with k - 2 <= |i| + |j| <= k (all front k, of ids `ids`, can touch), in
        the order a lattice look-up of those coordinates gives: by |i| + |j|, each front's nodes
        (as made: quadrant by quadrant, i rising) then its axis nodes (i+, i-, j+, j-; O at 0).
        Keeps `ids` as front k's for the next two fronts."""
        self.fronts = {m: f for m, f in self.fronts.items() if m >= k - 2}
        self.fronts[k] = ids
        out = []
        for m in range(max(0, k - 2), k + 1):
            axis = [a[m - 1] for a in self.axes if m <= len(a)] if m > 0 else [self.centre]
            out += [self.fronts.get(m, np.zeros(0, dtype=np.int64)), np.array(axis, dtype=np.int64)]
        return np.concatenate(out)


@dataclass
class _Fronts:
    """The anti-diagonal fronts |i| + |j| = k of one CBPM run, over all four quadrants of each
    patch in turn."""

    run: GrowthRun
    schedule_i: object
    schedule_j: object
    fold_angle: float
    progress: Callable[[dict], None] | None
    patch: _Patch | None = None
    k: int = 1
    sign0: float = 1.0
    estimate: int = 1  # fronts expected (entry.front_estimate), for progress
    stops: list = field(default_factory=list)
    info: list = field(default_factory=list)
    base_points: dict = field(default_factory=dict)
    sites: list = field(default_factory=list)  # (M, 3) world positions of nodes stopped where fronts met
    patch_starts: list = field(default_factory=list)  # the first node id of each patch
    patch_offsets: list = field(default_factory=list)  # the lattice offset of each patch
    normals: wp.array | None = None  # the growth surface's face normals on the device (vec3d), for _folded
    _quads_at: tuple | None = None  # (the growth's topology, (alive, nodes, quads)): see _quads

    def rod_rest(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Rest lengths of the rods between lattice nodes a and b of the patch, both (P, 2) (eq. 17):
        a rod along B1 (i changes) takes k_i of its column max(|i|), a rod along B2 k_j of its row."""
        a, b = a - self.patch.offset, b - self.patch.offset
        along_i = a[:, 0] != b[:, 0]
        column = np.maximum(np.abs(a[:, 0]), np.abs(b[:, 0]))
        row = np.maximum(np.abs(a[:, 1]), np.abs(b[:, 1]))
        k_i = self.patch.factor_i.table(int(column.max(initial=0)))
        k_j = self.patch.factor_j.table(int(row.max(initial=0)))
        return self.run.R * np.where(along_i, k_i[column], k_j[row])

    def start_patch(self, b1, b2, s1, s2, origin):
        """Begin a patch at the crossing O of b1 and b2 (on the growth surface): fix O and the nodes
        along both base curves, divided at chords k_n R. A later patch is turned like the first
        (B2 reversed if need be, so one face orientation holds for all) and its base curves end
        where they meet the grid grown before."""
        run, growth = self.run, self.run.growth
        sign = _orientation(b1, b2, s1, s2, run.surface, origin)
        if self.patch is not None:
            self.drop_faceless()
        alive = growth.alive()
        if self.patch is None:
            self.sign0, offset = sign, np.zeros(2, dtype=np.int64)
        else:
            if sign != self.sign0:
                b2, s2 = Curve(b2.points[::-1]), b2.length - s2
            offset = np.array([int(growth.coords[alive, 0].max()) + _reach(b1, s1, run.R) + 2, 0])
        others = patch_frontier(growth, alive) if len(alive) else alive
        index = 0 if self.patch is None else self.patch.index + 1
        self.patch = _Patch(index, offset, _Factors(self.schedule_i, run.surface, run.R),
                            _Factors(self.schedule_j, run.surface, run.R), others, growth.positions(others))
        self.k = 1
        self.patch_starts.append(growth.count)
        self.patch_offsets.append(offset)
        centre = growth.add(offset[None], 0, self.rod_rest, run.surface.to_local(origin[None]), NODE_FIXED)
        self.patch.centre = int(centre[0])
        for axis, curve, s, factor in ((0, b1, s1, self.patch.factor_i), (1, b2, s2, self.patch.factor_j)):
            halves = curve.split_at(s)  # each starts at O: (towards the curve's start, towards its end)
            factor.halves = [h for h in halves if h is not None]
            for sign_n, half in zip((-1, 1), halves):
                name = f"{'p' + str(index + 1) + ' ' if index else ''}{'ij'[axis]}{'-' if sign_n < 0 else '+'}"
                ids = self._place_base(half, axis, sign_n, factor)
                self.patch.axes[2 * axis + (sign_n < 0)] = ids
                self.base_points[name] = len(ids)
        run.track.show("base curves" if not index else f"patch {index + 1}: base curves")

    def grow_all(self, max_fronts: int | None):
        """Grow the patch's fronts until none can be placed, or ``max_fronts``; without it, at a cap
        well past the estimate (:func:`~warpgrid.methods.entry.round_cap`), which is reported if met."""
        cap = round_cap(self.estimate) if max_fronts is None else max_fronts
        while self.k < cap + 1:
            if not self.grow():
                return
        if max_fronts is None:
            warnings.warn(f"cbpm: stopped at the cap of {cap} fronts (about {self.estimate} expected) with nodes still "
                          "on the surface; pass max_fronts to grow further", GrowthWarning, stacklevel=4)

    def _place_base(self, half, axis, sign, factor) -> np.ndarray:
        """Divide a half base curve from O at chords k_n R and fix its nodes, up to where it leaves
        the surface or meets an earlier patch (a seam's site). Returns their ids, from O out."""
        run, patch = self.run, self.patch
        if half is None:
            return np.zeros(0, dtype=np.int64)
        points = half.divide(lambda n: run.R * factor(n))[1:]
        if not len(points):
            return np.zeros(0, dtype=np.int64)
        placed, on, landed = run.project(run.surface.to_local(points))
        on = np.cumsum(~on) == 0  # up to where it leaves the surface
        if len(patch.others):
            met = near_any(placed, patch.others_x, PATCH_MEET * run.R) & on
            if met.any():
                self.sites.append(run.surface.to_world(placed[np.argmax(met)][None]))
            on &= np.cumsum(met) == 0
        count = int(np.argmin(on)) if not on.all() else len(on)
        if count < len(on):
            self.stops.append({"node": _axis_coord(axis, sign, count + 1), "front": count + 1, "reason": "off_surface",
                               **self._patch_key()})
        coords = np.array([_axis_coord(axis, sign, n) for n in range(1, count + 1)], dtype=np.int64).reshape(-1, 2)
        return run.growth.add(coords + patch.offset, np.abs(coords).sum(axis=1), self.rod_rest, landed, NODE_FIXED,
                              rows=np.arange(count))

    def meta(self, crossings: list) -> dict:
        """The run's facts this growth knows: base points, fronts, patches, stops and folds."""
        return {"base_points": self.base_points, "fronts": self.info,
                "patches": [{"origin": [float(v) for v in c]} for c in crossings], "stops": self.stops,
                "folds": [s for s in self.stops if s["reason"] == "fold"],
                "iterations": int(sum(r["iterations"] for r in self.info))}

    def drop_faceless(self):
        """Drop the nodes in no quad (base curve nodes past the last quadrant node): a line of rods
        the next patch would meet and a seam would cross."""
        alive, faces = self._quads()[::2]
        lone = np.ones(len(alive), dtype=bool)
        lone[faces.ravel()] = False
        self.run.growth.set_state(alive[lone], NODE_UNBORN)

    def quads(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid grown so far: its placed nodes (world, (N, 3)) and quads ((F, 4) into them)."""
        return self._quads()[1:]

    def _quads(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(alive ids, their world positions, quads), reused while the growth keeps its topology
        (``Growth.topology``, made again once a node is added, placed or dropped): only a front or a
        patch's start moves nodes, and it adds nodes first (after a patch, :meth:`quads`,
        ``start_patch``'s :meth:`drop_faceless`, :meth:`patch_quads` and ``_assemble``'s ask for the same)."""
        growth = self.run.growth
        topology = growth.topology()
        if self._quads_at is None or self._quads_at[0] is not topology:
            alive, faces = topology[0], topology[3]
            self._quads_at = (topology, (alive, self.run.surface.to_world(growth.positions()[alive]), faces))
        return self._quads_at[1]

    def patch_quads(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per patch, as :meth:`quads` (a patch's nodes are the ids made from its start on)."""
        alive, nodes, faces = self._quads()
        patch = np.searchsorted(np.asarray(self.patch_starts), alive, side="right") - 1
        return [(nodes, faces[(patch[faces] == p).all(axis=1)]) for p in range(len(self.patch_starts))]

    def in_first_patch(self, lattice: np.ndarray) -> np.ndarray:
        """(N,) bool: which lattice coordinates (N, 2) belong to the first patch (the later ones lie
        beyond its largest i)."""
        if len(self.patch_offsets) < 2:
            return np.ones(len(lattice), dtype=bool)
        return lattice[:, 0] < self.patch_offsets[1][0]

    def _patch_key(self) -> dict:
        return {"patch": self.patch.index + 1} if self.patch.index else {}

    def _stop(self, ids: np.ndarray, k: int, reason: str, **extra):
        for c in self.run.growth.coords[ids] - self.patch.offset:
            self.stops.append({"node": [int(c[0]), int(c[1])], "front": k, "reason": reason, **extra,
                               **self._patch_key()})

    def grow(self) -> bool:
        """Predict, relax and check front k + 1 of the patch; False when no node of it can be placed."""
        run, growth, offset = self.run, self.run.growth, self.patch.offset
        self.k += 1
        k = self.k
        coords = _front_coords(k) + offset
        stencils = growth.stencils(coords)
        complete = (stencils[:, 0, 0] >= 0) & (stencils[:, 0, 2] >= 0)
        coords, stencils = coords[complete], stencils[complete]
        if not len(coords):
            return False
        placed, on, landed = run.project(growth.predict(stencils))
        for c in coords[~on] - offset:
            self.stops.append({"node": [int(c[0]), int(c[1])], "front": k, "reason": "off_surface",
                               **self._patch_key()})
        if not on.any():
            return False
        ids = growth.add(coords[on], k, self.rod_rest, landed, NODE_FREE, rows=np.flatnonzero(on))
        context = np.concatenate([self.patch.band(k, ids), self._others_near(placed[on])])
        label = f"front {k}" if not self.patch.index else f"patch {self.patch.index + 1}: front {k}"
        result = run.relax(ids, context, round_index=k, label=label)
        growth.set_state(ids, NODE_FIXED)
        quads = _front_quads(stencils[on], self.sign0)
        first, ids = ids[0], self._stop_meeting(ids, context, k)
        dropped = self._stop_branches(ids, k, quads[ids - first])
        growth.set_state(dropped, NODE_UNBORN)
        info = {"ring": k, "nodes": int(len(ids) - len(dropped)), "dropped": int((~on).sum() + len(dropped)),
                "iterations": result.iterations, "node_iterations": result.node_iterations, "energy": result.energy_end,
                "converged": result.converged,
                "estimate": max(k, self.estimate), **self._patch_key()}
        self.info.append(info)
        if self.progress is not None:
            self.progress(dict(info, total_nodes=growth.alive_count))
        return True

    def _others_near(self, x: np.ndarray) -> np.ndarray:
        """The earlier patches' nodes within 2 R of positions x (local, (M, 3)): the new front's
        context, so that it meets them."""
        patch = self.patch
        if not len(patch.others):
            return patch.others
        return patch.others[near_any(patch.others_x, x, 2.0 * self.run.R)]

    def _stop_meeting(self, ids: np.ndarray, context: np.ndarray, k: int) -> np.ndarray:
        """Stop the nodes of front k that met another part of the grid (listed in ``stops`` with
        reason "seam", their places the seam's sites); the rest of the front's ids."""
        run, growth, patch = self.run, self.run.growth, self.patch
        met = meeting(growth, ids, context, run.R, run.relaxer)
        if len(patch.others):
            near = near_any(growth.positions(ids), patch.others_x, PATCH_MEET * run.R)
            met = distinct(np.concatenate([met, ids[near]]))
        if not len(met):
            return ids
        self.sites.append(run.surface.to_world(growth.positions(met)))
        self._stop(met, k, "seam")
        growth.set_state(met, NODE_UNBORN)
        return difference(ids, met)

    def _stop_branches(self, ids: np.ndarray, k: int, quads: np.ndarray) -> np.ndarray:
        """Nodes of front k whose quad (their other corners, ``_front_quads``) folds, or that are
        held on the growth surface's edge: their branches stop there (listed in ``stops``)."""
        run = self.run
        if self.normals is None:
            self.normals = wp.array(face_normals(run.surface), dtype=wp.vec3d, device=run.device)
        folded, angles = _folded(run, ids, quads, self.fold_angle, self.normals)
        for i, angle in zip(folded.tolist(), angles.tolist()):
            self._stop(np.array([i]), k, "fold", angle=angle)
        pinned = pinned_at_boundary(run, ids, error=1e-3 * run.R)
        self._stop(pinned, k, "off_surface")
        return np.concatenate([folded, pinned[~np.isin(pinned, folded)]]) if len(folded) else pinned


class _Factors:
    """Memoised size factors k_n of a base curve by 1-based index n; the curvature schedule looks
    at the curve points near index n on both halves."""

    def __init__(self, schedule, surface, R: float):
        self.schedule, self.surface, self.R = schedule, surface, R
        self.halves, self.values, self.arc = [], [1.0], 0.0  # values[n] = k_n; arc: R sum of k_1..k_last
        self._array = np.ones(1)  # values as an array, remade only when values grow

    def __call__(self, n: int) -> float:
        return float(self.table(n)[n])

    def table(self, n: int) -> np.ndarray:
        """(n + 1,) factors k_0 .. k_n (k_0 = 1), computed in order: index m sits at arc length
        R (k_1 + ... + k_{m-1}) along the halves. A read-only view: every front asks for them."""
        while len(self.values) <= n:
            m = len(self.values)
            points = None
            if self.halves and self.schedule.needs_points:
                points = np.array([h.point_at(min(self.arc, h.length)) for h in self.halves])
            self.values.append(self.schedule.factor(m, points=points, surface=self.surface))
            self.arc += self.R * self.values[-1]
        if len(self._array) != len(self.values):
            self._array = np.asarray(self.values, dtype=np.float64)
            self._array.flags.writeable = False
        return self._array[: n + 1]


def _entry_budget(surface, crossing_at, R: float, band: float, max_nodes) -> tuple[float, int]:
    """The entry checks that need the crossing ``(b1, b2, s1, s2, origin)``: the curves' angle,
    the covering margin (0 without a band, i.e. without trimming) and the node budget. Returns the
    margin [m] and the fronts expected."""
    b1, b2, s1, s2, origin = crossing_at
    angle = check_base_angle(b1, b2, s1, s2, origin, "cbpm")
    margin = 0.0
    if band:
        margin = check_margin(_covering_margin(surface, b1, b2, s1, s2, origin, band), surface, angle, "cbpm")
    check_budget(surface, R, "cbpm", max_nodes=max_nodes, margin=margin, angle=angle)
    return margin, front_estimate(surface, b1, b2, s1, s2, origin, R, band)


def _base_curves(curves, surface):
    """Both curves pulled onto the surface (cut where they leave it)."""
    try:
        c1, c2 = curves
    except (TypeError, ValueError):
        raise GridError("cbpm: curves must be a pair (B1, B2) of Curves or (K, 3) polylines") from None
    out = []
    for name, c in (("B1", c1), ("B2", c2)):
        try:
            c = c if isinstance(c, Curve) else Curve(np.asarray(c, dtype=np.float64))
        except (TypeError, ValueError) as err:
            raise GridError(f"cbpm: base curve {name} must be a Curve or (K, 3) points ({err})") from None
        try:
            out.append(c.on_surface(surface))
        except ValueError as err:
            raise GridError(f"cbpm: base curve {name} does not lie on the surface ({err})") from None
    return out


def _covering_margin(surface, b1, b2, s1, s2, origin, band: float) -> float:
    """How far the surface and the base curves must run past the boundary so that the four
    quadrants' parallelograms reach every boundary point (far corners under a 60-degree pair),
    estimated in the tangent plane at O; at least `band`."""
    loops = [loop for loop in surface.boundary_loops if len(loop)]
    if not loops:
        return band
    axes = np.stack([b1.tangent_at(s1), b2.tangent_at(s2)], axis=1)  # (3, 2)
    ab = np.linalg.lstsq(axes, (np.concatenate(loops) - origin).T, rcond=None)[0].T
    reach = [ab[:, 0].max() - (b1.length - s1), -ab[:, 0].min() - s1,
             ab[:, 1].max() - (b2.length - s2), -ab[:, 1].min() - s2]
    return float(max(band, max(reach) + band / 3.0))


def _reach(curve, s: float, R: float) -> int:
    """An upper bound of the nodes a half of ``curve`` split at ``s`` holds (chords of at least R / 4)."""
    return int(4.0 * max(s, curve.length - s) / R) + 1


def _axis_coord(axis: int, sign: int, n: int) -> list[int]:
    return [sign * n, 0] if axis == 0 else [0, sign * n]


_QUADRANTS = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=np.int64)


def _front_coords(k: int) -> np.ndarray:
    """(M, 2) the nodes with |i| + |j| = k off the axes, in all four quadrants (quadrant by
    quadrant, i rising from 1 in each)."""
    a = np.arange(1, max(k, 1), dtype=np.int64)
    return (_QUADRANTS[:, None, :] * np.stack([a, k - a], axis=1)).reshape(-1, 2)


def _orientation(b1, b2, s1, s2, surface, origin) -> float:
    """+1 if (B1, B2) turn counter-clockwise about the surface normal at O, else -1."""
    _, normal, _, _ = surface.frame_at(origin)
    turn = np.cross(b1.tangent_at(s1), b2.tangent_at(s2)) @ normal
    return 1.0 if turn >= 0 else -1.0


def _front_quads(stencils: np.ndarray, sign0: float) -> np.ndarray:
    """(M, 3) int32 the other corners of the quads of front nodes D, from their stencils
    (``Growth.stencils``: a front node's one rhombus, its quad, comes first: A, then D's two
    lower neighbours in the quad lattice's counter-clockwise direction order), listed so that
    ``(q0, q1, D, q2)`` runs counter-clockwise about the surface normal when unfolded (``sign0``:
    +1 where the lattice turns counter-clockwise about it, -1 where clockwise)."""
    return stencils[:, 0][:, [0, 2, 1] if sign0 > 0 else [0, 1, 2]]


def _folded(run, ids, corners, fold_angle, normals: wp.array) -> tuple[np.ndarray, np.ndarray]:
    """New nodes D whose quad (`corners`: (M, 3), ``_front_quads``) has an angle under fold_angle
    or turns over, and their quads' smallest angles [degrees]. The device clears the quads sure
    not to fold (``kernels.folds.quad_suspects_kernel``; `normals`: the growth surface's face
    normals there, float64); the rest are decided here in float64."""
    growth, surface = run.growth, run.surface
    quads = np.empty((len(ids), 4), dtype=np.int32)
    quads[:, [0, 1, 3]], quads[:, 2] = corners, ids
    suspect = wp.empty(len(ids), dtype=wp.int32, device=run.device)  # the kernel writes every entry
    wp.launch(quad_suspects_kernel, dim=len(ids), device=run.device,
              inputs=[run.mesh.id, growth.node_x, wp.array(quads, dtype=wp.int32, device=run.device),
                      wp.vec3d(*surface.origin), float(surface.diagonal), normals,
                      float(np.cos(np.radians(fold_angle))), FOLD_MARGIN], outputs=[suspect])
    ask = suspect.numpy() > 0
    ids, quads = np.asarray(ids, dtype=np.int64)[ask], quads[ask]
    if not len(ids):
        return ids, np.zeros(0)
    p = growth.positions(quads)  # round the quad, D third
    angles = np.empty((len(ids), 4))
    for corner in range(4):
        u = p[:, (corner - 1) % 4] - p[:, corner]
        v = p[:, (corner + 1) % 4] - p[:, corner]
        cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        angles[:, corner] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    normal = surface_normals(surface, surface.to_world(p[:, 2]))
    turn = np.einsum("ij,ij->i", np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), normal)
    smallest = angles.min(axis=1)
    bad = (smallest < fold_angle) | (turn <= 0)
    return ids[bad], smallest[bad]


def _triangulate(grid, diagonal: str, R: float):
    """Split each quad (a, b, c, d) into two triangles and add the diagonal rods."""
    quads = grid.faces
    p = grid.nodes[quads]
    ac = np.linalg.norm(p[:, 2] - p[:, 0], axis=1)
    bd = np.linalg.norm(p[:, 3] - p[:, 1], axis=1)
    if diagonal == "consistent":
        # Every quad starts at the same lattice corner, so a-c is the same lattice diagonal in all
        # of them: one choice for the whole grid gives straight diagonal lines. Take the direction
        # that is shorter over the grid (the short diagonal of a 60-degree rhombus: triangles).
        use_ac = np.full(len(quads), np.median(ac) <= np.median(bd))
    else:
        use_ac = ac <= bd
    a, b, c, d = quads.T
    tris = np.where(use_ac[:, None, None],
                    np.stack([np.stack([a, b, c], 1), np.stack([a, c, d], 1)], 1),
                    np.stack([np.stack([a, b, d], 1), np.stack([b, c, d], 1)], 1)).reshape(-1, 3)
    diagonals = np.where(use_ac[:, None], np.stack([a, c], 1), np.stack([b, d], 1))
    diagonals = np.sort(diagonals, axis=1)
    rods = np.concatenate([grid.rods, diagonals])
    rest = np.concatenate([grid.rod_rest, np.full(len(diagonals), R)])
    meta = dict(grid.meta, diagonal_rods=int(len(diagonals)))
    return Grid(nodes=grid.nodes, rods=rods, faces=tris, R=grid.R, rod_rest=rest, lattice=grid.lattice,
                rounds=grid.rounds, boundary_rods=np.zeros(len(rods), bool), method="cbpm", meta=meta,
                node_ids=grid.node_ids)
