"""One front's equilibration: launch the threshold Coulomb kernels until E_s plateaus."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..kernels.buffers import gather_points_kernel
from ..kernels.coulomb import commit_kernel, coulomb_move_kernel, energy_kernel

__all__ = ["RelaxSettings", "RelaxResult", "Relaxer"]


@dataclass(frozen=True)
class RelaxSettings:
    """Parameters of the particle relaxation (paper 2.2-2.3, eq. 15).

    eta : Monte Carlo moving coefficient, lambda drawn in (0, eta], eta in (0, 0.5] (paper).
    attraction : surface attraction k_s in (0, 1]; 1 pulls a candidate fully back onto the surface.
    motion_limit : k_l, a node stays within k_l R of its predicted position (eq. 15).
    overlap : overlap radius as a multiple of R; unlinked nodes closer than that repel.
    tries : step halvings tried before a node stays put in one iteration.
    max_iterations : iteration cap per front.
    check_every : iterations between two energy checks (one host read each).
    tolerance : relative drop of the front's total E_s below which it has reached equilibrium.
    """

    eta: float = 0.5
    attraction: float = 1.0
    motion_limit: float = 0.5
    overlap: float = 0.6
    tries: int = 4
    max_iterations: int = 400
    check_every: int = 10
    tolerance: float = 1e-3

    def __post_init__(self):
        checks = {
            "eta": 0.0 < self.eta <= 0.5,
            "attraction": 0.0 < self.attraction <= 1.0,
            "motion_limit": self.motion_limit > 0.0,
            "overlap": 0.0 < self.overlap < 1.0,
            "tries": self.tries >= 1,
            "max_iterations": self.max_iterations >= 1,
            "check_every": self.check_every >= 1,
            "tolerance": self.tolerance >= 0.0,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"RelaxSettings: out of range: {', '.join(f'{b}={getattr(self, b)}' for b in bad)} "
                             "(eta in (0, 0.5], attraction in (0, 1], overlap in (0, 1), others positive)")


@dataclass(frozen=True)
class RelaxResult:
    """How one front's relaxation went: iterations run, E_s before and after [m^2]."""

    iterations: int
    energy_start: float
    energy_end: float
    converged: bool


class Relaxer:
    """Relaxes fronts of a Growth on a surface; owns the hash grid and scratch buffers.

    Parameters
    ----------
    growth : Growth
    mesh : wp.Mesh
        The surface in its local frame.
    R : float
        The specified rod length [m] (sets the overlap radius and the query distance).
    bounds : (2, 3) array
        Local-frame bounding box of the surface, to size the hash grid.
    """

    def __init__(self, growth, mesh: wp.Mesh, R: float, bounds: np.ndarray, settings: RelaxSettings, *, seed: int):
        self.growth = growth
        self.mesh = mesh
        self.settings = settings
        self.seed = int(seed)
        self.device = growth.device
        self.overlap_radius = settings.overlap * R
        self.query_radius = 1.25 * self.overlap_radius  # slack for moves since the last build
        # A move starts on the surface and steps a fraction of a rod: its closest surface point is
        # well within R, and a short query radius keeps the BVH traversal short.
        self.max_dist = R
        self.cell = 2.0 * self.query_radius
        extent = np.asarray(bounds[1]) - np.asarray(bounds[0]) + 2.0 * self.max_dist
        dims = np.clip(np.ceil(extent / self.cell).astype(int), 1, 128)
        self.hash_grid = wp.HashGrid(int(dims[0]), int(dims[1]), int(dims[2]), device=self.device)
        self.launches = 0
        self.seconds = 0.0  # wall time spent in relax(), for the run's report
        self._scratch = {}

    def _buffer(self, name: str, n: int, dtype):
        """A scratch device array of at least n items, grown geometrically."""
        array = self._scratch.get(name)
        if array is None or array.shape[0] < n:
            array = wp.zeros(max(n, 2 * (array.shape[0] if array is not None else 64)), dtype=dtype,
                             device=self.device)
            self._scratch[name] = array
        return array

    def relax(self, movers: np.ndarray, context: np.ndarray, *, round_index: int,
              on_iteration: Callable[[int], None] | None = None) -> RelaxResult:
        """Move `movers` (node ids, free) among `context` (the ids they can meet: movers plus the
        fixed nodes near them) until the movers' total E_s stops dropping.

        `on_iteration(iteration)` is called after every iteration (for recording).
        """
        start = time.perf_counter()
        result = self._relax(movers, context, round_index, on_iteration)
        wp.synchronize_device(self.device)
        self.seconds += time.perf_counter() - start
        return result

    def _relax(self, movers, context, round_index, on_iteration) -> RelaxResult:
        s = self.settings
        g = self.growth
        movers = np.asarray(movers, dtype=np.int32)
        context = np.asarray(context, dtype=np.int32)
        if not len(movers):
            return RelaxResult(0, 0.0, 0.0, True)
        colour = g.lattice.colour(g.coords[movers])
        classes = [wp.array(movers[colour == c], dtype=wp.int32, device=self.device)
                   for c in range(g.lattice.colours) if np.any(colour == c)]
        movers_dev = wp.array(movers, dtype=wp.int32, device=self.device)
        context_dev = wp.array(context, dtype=wp.int32, device=self.device)
        points = self._buffer("points", len(context), wp.vec3)
        candidate = self._buffer("candidate", len(movers), wp.vec3)
        energy = self._buffer("energy", len(movers), float)

        # Launches are recorded once per front and replayed: only the seed changes between
        # iterations, and a replay skips the per-launch argument packing.
        gather = wp.launch(gather_points_kernel, dim=len(context), inputs=[g.node_x, context_dev],
                           outputs=[points], device=self.device, record_cmd=True)
        moves, commits = [], []
        for cls in classes:
            moves.append(wp.launch(coulomb_move_kernel, dim=cls.shape[0], device=self.device, record_cmd=True,
                                   inputs=[self.mesh.id, self.hash_grid.id, g.node_x, g.node_anchor, g.node_link,
                                           g.node_rest, g.node_state, context_dev, cls, self.overlap_radius,
                                           self.query_radius, s.eta, s.attraction, s.motion_limit, self.max_dist,
                                           s.tries, 0],
                                   outputs=[candidate, energy]))
            commits.append(wp.launch(commit_kernel, dim=cls.shape[0], inputs=[cls, candidate], outputs=[g.node_x],
                                     device=self.device, record_cmd=True))

        def rebuild():
            gather.launch()
            self.hash_grid.build(points[: len(context)], self.cell)
            self.launches += 2

        rebuild()
        e_start = self._energy(movers_dev, context_dev, energy)
        e_last, e = e_start, e_start
        floor = len(movers) * (1e-5 * self.overlap_radius) ** 2  # float32 round-off
        converged = e_start <= floor
        iteration = 0
        while not converged and iteration < s.max_iterations:
            if iteration:
                rebuild()
            for c, (move, commit) in enumerate(zip(moves, commits)):
                move.set_param_by_name("seed", _mix(self.seed, round_index, iteration, c))
                move.launch()
                commit.launch()
                self.launches += 2
            iteration += 1
            if on_iteration is not None:
                on_iteration(iteration)
            if iteration % s.check_every == 0:
                e = self._energy(movers_dev, context_dev, energy)
                converged = e <= floor or (e_last - e) <= s.tolerance * e_last
                e_last = e
        if iteration % s.check_every:
            e = self._energy(movers_dev, context_dev, energy)
        return RelaxResult(iteration, e_start, e, converged)

    def _energy(self, movers_dev, context_dev, energy) -> float:
        g = self.growth
        n = movers_dev.shape[0]
        wp.launch(energy_kernel, dim=n, device=self.device,
                  inputs=[self.hash_grid.id, g.node_x, g.node_link, g.node_rest, g.node_state, context_dev,
                          movers_dev, self.overlap_radius, self.query_radius],
                  outputs=[energy])
        self.launches += 1
        # A host sum in a fixed order: reproducible, unlike float atomics on a GPU.
        return float(np.sum(energy.numpy()[:n], dtype=np.float64))


def _mix(*values: int) -> int:
    """A deterministic 31-bit seed from integers (the same on every run and device)."""
    h = 0x811C9DC5
    for v in values:
        h = ((h ^ (int(v) & 0xFFFFFFFF)) * 0x01000193) & 0xFFFFFFFF
    return h & 0x7FFFFFFF
