"""The run both progressive methods share: the surface a grid grows on, its node buffers, the
relaxation of each front, the recording, and the finish (the grid, trimmed at the true boundary).

A method (PBPM, CBPM) owns the topology and the order in which fronts grow; everything else about
a run lives here, once.
"""

from __future__ import annotations

import time
import weakref

import numpy as np
import warp as wp

from ..boundary import trim as trim_grid
from ..boundary.spacing import space_boundary
from ..grid import Grid
from ..growth import Growth, GrowthRecording, Relaxer, RelaxResult, RelaxSettings, project_front, seam_report
from ..surface import Surface
from ..surface.mesh import boundary_sides
from .entry import check_surface_and_R

__all__ = ["MERGE", "GrowthRun", "check_surface_and_R", "growth_surface"]

MERGE = 0.45
"""The methods' default merge distance (times R) for trimming: a node this near a boundary node is
merged with it. Near the trim's limit of 0.5: the fewer short cut rods, the more rods the boundary
fit (``warpgrid.boundary.spacing``) brings within tolerance (on the roof at R = 2 m, 72 % of all
rods within 1 cm at 0.45 against 70 % at 0.3)."""


def expected_nodes(surface: Surface, R: float, lattice) -> int:
    """Node slots for a lattice of rod length R over `surface`, a quarter to spare (between 1024
    and 2^22): the growth's buffers start this large, so they are seldom reallocated, which
    copies them and invalidates every captured round graph (a 100k-node grid grown from 1024 slots
    reallocates 7 times)."""
    a, b = lattice.planar(lattice.directions[:2])
    cell = abs(a[0] * b[1] - a[1] * b[0]) * R * R
    return int(np.clip(1.25 * surface.area / cell, 1024, 1 << 22))


def growth_surface(surface: Surface, margin: float, holes: str = "auto") -> Surface:
    """The surface a grid grows on: `surface` extended `margin` metres beyond its boundary (the
    grid is trimmed at the true boundary afterwards; `holes` capped for growth or left open, see
    ``Surface.extended``), or `surface` itself for margin 0 or a closed surface. Both share one
    local frame."""
    if margin <= 0.0 or not surface.boundary_loops:
        return surface
    return surface.extended(margin, holes=holes)


_FACE_SIDES: dict[tuple[int, str], wp.array] = {}  # (id of a faces array, device) -> its boundary sides


def _face_sides(surface: Surface) -> wp.array:
    """The surface's boundary face sides (``surface.mesh.boundary_sides``) on its device, made once
    per mesh and device (the extended surfaces a run grows on are kept, and so are these); an
    entry goes with its faces array."""
    key = (id(surface.faces), surface.device.alias)
    if key not in _FACE_SIDES:
        _FACE_SIDES[key] = wp.array(boundary_sides(surface.faces), dtype=wp.int32, device=surface.device)
        weakref.finalize(surface.faces, _FACE_SIDES.pop, key, None)
    return _FACE_SIDES[key]


class GrowthRun:
    """One growth: the true surface, the (extended) surface the grid grows on and its wp.Mesh, the
    node buffers on the run's device, the relaxer and the recording.

    Parameters
    ----------
    truth : Surface
        The true surface; the grid is trimmed at its boundary.
    surface : Surface
        The surface the grid grows on (``truth`` or an extension of it, same local frame).
    R : float
        Specified rod length [m].
    lattice : HexLattice or QuadLattice
    settings : RelaxSettings
    seed : int
    recorder : UsdRecorder or None

    The run's device is the surface's: every kernel and every surface query of the run uses it.
    """

    def __init__(self, truth: Surface, surface: Surface, R: float, lattice, *, settings: RelaxSettings,
                 seed: int, recorder):
        self.truth, self.surface, self.R = truth, surface, R
        self.device = surface.device
        self.mesh = surface.wp_mesh()
        self.face_sides = _face_sides(surface)
        self.growth = Growth(lattice, device=self.device, capacity=expected_nodes(surface, R, lattice))
        self.relaxer = self.new_relaxer(settings, seed)
        self.track = GrowthRecording(self.growth, truth, recorder, R=R, grown_on=surface)

    def new_relaxer(self, settings: RelaxSettings, seed: int) -> Relaxer:
        """A relaxer of this run's nodes with other settings (PBPM's final relaxation has its own)."""
        return Relaxer(self.growth, self.mesh, self.R, self.surface.to_local(self.surface.bounds), settings,
                       seed=seed)

    def project(self, points) -> tuple[np.ndarray, np.ndarray, wp.array]:
        """Predicted points (local frame) pulled onto the growth surface, which landed on it, and
        both on the device for ``Growth.place`` (``fronts.project_front``)."""
        return project_front(self.mesh, self.face_sides, points, self.R, self.device)

    def relax(self, movers, context, *, round_index: int, label: str, relaxer: Relaxer | None = None) -> RelaxResult:
        """Relax `movers` among `context` as one recorded round named `label`."""
        self.track.begin(label, movers)
        relaxer = relaxer or self.relaxer
        on_iteration = self.track.iteration if self.track.recording else None
        result = relaxer.relax(movers, context, round_index=round_index, on_iteration=on_iteration)
        if relaxer is not self.relaxer:
            self.relaxer.seconds += relaxer.seconds
            self.relaxer.graph_launches += relaxer.graph_launches
            self.relaxer.node_iterations += relaxer.node_iterations
        return result

    def run_meta(self, trim: bool) -> dict:
        """The facts every method reports in ``grid.meta``."""
        return {"device": str(self.device), "trimmed": bool(trim), "relax_seconds": self.relaxer.seconds,
                "launches": self.relaxer.launches, "node_iterations": self.relaxer.node_iterations,
                "record_seconds": self.track.seconds}

    def grid(self, method: str, meta: dict) -> Grid:
        """The placed nodes as a Grid in world coordinates, before trimming."""
        return self.growth.to_grid(self.surface, self.R, method=method, meta=meta)

    def finish(self, grid: Grid, *, trim: bool, merge: float, rod_tolerance: float | None = None,
               rod_types: bool = False) -> Grid:
        """Trim `grid` at the true boundary (if asked), then with a `rod_tolerance` [m] space its
        boundary nodes for rods within it (and with `rod_types` for fewer rod types), and record it
        as the last time code, with its seams described in ``meta["seams"]``
        (``growth.seam_report``; ``meta["seam_gaps"]`` the gaps left open, empty where none)."""
        trim = bool(trim and self.truth.boundary_loops)
        if trim:
            start = time.perf_counter()
            grid = trim_grid(grid, self.truth, merge=merge)
            grid.meta["trim_seconds"] = time.perf_counter() - start
            if rod_tolerance is not None:
                grid = self._fit_boundary(grid, rod_tolerance, rod_types)
        grid.meta["seams"] = seam_report(grid)
        grid.meta.setdefault("seam_gaps", [])
        self.track.finish(grid, trimmed=trim)
        return grid

    def _fit_boundary(self, grid: Grid, rod_tolerance: float, rod_types: bool) -> Grid:
        """The trimmed grid's boundary nodes spaced for rods within `rod_tolerance`, then (with
        `rod_types`) moved for fewer rod types; what happened in ``meta["boundary_fit"]``."""
        from ..quality.schedule import fit_rod_types

        start = time.perf_counter()
        grid, spacing = space_boundary(grid, self.truth, tolerance=rod_tolerance)
        rounds = []
        if rod_types:
            grid, rounds = fit_rod_types(grid, self.truth, rod_tolerance)
        grid.meta["boundary_fit"] = {"tolerance": rod_tolerance, **spacing, "type_rounds": rounds,
                                     "seconds": time.perf_counter() - start}
        return grid
