"""The run both progressive methods share: the surface a grid grows on, its node buffers, the
relaxation of each front, the recording, and the finish (the grid, trimmed at the true boundary).

A method (PBPM, CBPM) owns the topology and the order in which fronts grow; everything else about
a run lives here, once.
"""

from __future__ import annotations

import time

import numpy as np

from ..boundary import trim as trim_grid
from ..grid import Grid
from ..growth import Growth, GrowthRecording, Relaxer, RelaxResult, RelaxSettings, project_front
from ..surface import Surface
from .entry import check_surface_and_R

__all__ = ["GrowthRun", "check_surface_and_R", "growth_surface"]


def growth_surface(surface: Surface, margin: float) -> Surface:
    """The surface a grid grows on: `surface` extended `margin` metres beyond its boundary (the
    grid is trimmed at the true boundary afterwards), or `surface` itself for margin 0 or a closed
    surface. Both share one local frame."""
    if margin <= 0.0 or not surface.boundary_loops:
        return surface
    return surface.extended(margin)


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
        self.growth = Growth(lattice, device=self.device)
        self.relaxer = self.new_relaxer(settings, seed)
        self.track = GrowthRecording(self.growth, truth, recorder)

    def new_relaxer(self, settings: RelaxSettings, seed: int) -> Relaxer:
        """A relaxer of this run's nodes with other settings (PBPM's final relaxation has its own)."""
        return Relaxer(self.growth, self.mesh, self.R, self.surface.to_local(self.surface.bounds), settings,
                       seed=seed)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted points (local frame) pulled onto the growth surface, and which landed on it."""
        return project_front(self.mesh, points, self.R, self.device)

    def relax(self, movers, context, *, round_index: int, label: str, relaxer: Relaxer | None = None) -> RelaxResult:
        """Relax `movers` among `context` as one recorded round named `label`."""
        self.track.begin(label)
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

    def finish(self, grid: Grid, *, trim: bool, merge: float) -> Grid:
        """Trim `grid` at the true boundary (if asked) and record it as the last time code."""
        if trim:
            start = time.perf_counter()
            grid = trim_grid(grid, self.truth, merge=merge)
            grid.meta["trim_seconds"] = time.perf_counter() - start
        self.track.finish(grid)
        return grid
