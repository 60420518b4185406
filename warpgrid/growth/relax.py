"""One front's equilibration on the device: the threshold Coulomb kernels until E_s plateaus.

A round (a ring or front) is a prologue (neighbour lists, starting energy) and a captured graph:
a device-side loop (``wp.capture_while``) of iterations, each a move and a commit per colour
class (the commits keep the movers' energy total) and the plateau test. The loop pauses when a
node has moved more than half the skin since the neighbour lists were built; the host rebuilds
them (a hash-grid build is no graph operation on CUDA) and launches the loop again, a few times
per round, mostly early. The host uploads the round's movers and context and reads back six
numbers per launch. Graphs are cached by the movers' launch size (a power of two), so rounds of
similar size share one. With a per-iteration callback (recording) the same kernels run eagerly,
one iteration at a time, and give the same result."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..errors import GridError
from ..kernels import buffers
from ..kernels.buffers import COUNT_SLOTS, SLOT_ALL, SLOT_CONTEXT, SLOT_ROUND, Interactions
from ..kernels.convergence import HISTORY, plateau_kernel, start_kernel
from ..kernels.coulomb import (
    LOSS_SQUARED,
    LOSS_TOLERANCE,
    NEVER_MOVED,
    MoveParameters,
    commit_kernel,
    coulomb_move_kernel,
    energy_kernel,
)
from ..kernels.neighbours import gather_context_kernel, neighbour_list_kernel, overlap_kernel

__all__ = ["OBJECTIVES", "RelaxSettings", "RelaxResult", "Relaxer"]

OBJECTIVES = ("squared", "tolerance")

NEAR_SLOTS = 16
"""Unlinked neighbours listed per node. A regular grid has none within the overlap radius plus
skin (its nearest unlinked nodes are sqrt(3) R or sqrt(2) R away); only a fold crowds more in."""

MIN_BUCKET = 256
"""Smallest launch size: rounds of up to this many movers share one graph. A thread past a round's
count returns at once (about 0.1 ns on the CPU) while a capture costs about 1.3 ms there: the roof's
rings at R = 2 m (up to 162 movers) share one graph, not three."""


@dataclass(frozen=True)
class RelaxSettings:
    """Parameters of the particle relaxation (paper 2.2-2.3, eq. 15).

    eta : Monte Carlo moving coefficient, lambda drawn in (0, eta], eta in (0, 0.5] (paper).
    attraction : surface attraction k_s in (0, 1]; 1 pulls a candidate fully back onto the surface.
    motion_limit : k_l, a node stays within k_l R of its predicted position (eq. 15).
    overlap : overlap radius as a multiple of R; unlinked nodes closer than that repel.
    tries : step halvings tried before a node stays put in one iteration.
    max_iterations : iteration cap per front.
    check_every : the plateau test compares the front's total E_s with its value this many
        iterations earlier (every iteration, on the device).
    tolerance : relative drop of the front's total E_s over `check_every` iterations below which
        it has reached equilibrium.
    still : a move shorter than this (times R) leaves a node at rest.
    patience : a node whose neighbourhood has been at rest for this many iterations stops trying.
    skin : neighbour lists reach this far (times R) beyond the overlap radius; they are rebuilt
        when a node has moved half of it.
    one_at_a_time : move the movers of a front one after the other, one launch each (the paper
        treats its points one by one): the serial reference the parallel fronts are measured
        against; the same relaxation, with as many launches per iteration as movers.
    objective : what a rod's length error costs. "squared": (L - R)^2, eq. 7, the paper's (it
        spreads the error over every rod: low alpha', few exact rods). "tolerance": free within
        ``band * rod_tolerance`` of the rest, then a cost of scale ``scale * rod_tolerance`` that
        levels off (most rods end within the tolerance, a few off), plus a share of the squares
        that spreads the few evenly and keeps alpha' low; see ``kernels.coulomb.link_cost``.
    rod_tolerance : the fabrication tolerance mu [m] the tolerance objective aims at.
    band, scale : of the tolerance objective, as fractions of ``rod_tolerance``.
    spread : of the tolerance objective, >= 0: what the relative error (x / R_ij)^2 of a rod costs,
        in units of rod_tolerance^2, against the tolerance cost; the squares' share of a link of
        rest R_ij is ``spread * (rod_tolerance / R_ij)^2`` (0.035 at R = 2 m, mu = 1 cm), so the
        same balance of alpha' and rods within mu holds at every R.
    cut_weight : in [0, 1]: how much a link to a node beyond the true boundary counts in PBPM's
        final relaxation (the rods trimming cuts; their lengths are the trim's, not the
        relaxation's). Below 1 the grid inside relaxes as if the strain of the band beyond the edge
        were not there.
    """

    eta: float = 0.5
    attraction: float = 1.0
    motion_limit: float = 0.5
    overlap: float = 0.6
    tries: int = 4
    max_iterations: int = 400
    check_every: int = 10
    tolerance: float = 1e-3
    still: float = 3e-4
    patience: int = 2
    skin: float = 0.2
    one_at_a_time: bool = False
    objective: str = "squared"
    rod_tolerance: float = 0.01
    band: float = 0.5
    scale: float = 0.6
    spread: float = 1400.0
    cut_weight: float = 0.03

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise GridError(f"RelaxSettings: objective must be one of {OBJECTIVES}, got {self.objective!r}")
        checks = {
            "eta": 0.0 < self.eta <= 0.5,
            "attraction": 0.0 < self.attraction <= 1.0,
            "motion_limit": self.motion_limit > 0.0,
            "overlap": 0.0 < self.overlap < 1.0,
            "tries": self.tries >= 1,
            "max_iterations": self.max_iterations >= 1,
            "check_every": 1 <= self.check_every < int(HISTORY),
            "tolerance": self.tolerance >= 0.0,
            "still": self.still >= 0.0,
            "patience": self.patience >= 1,
            "skin": self.skin > 0.0,
            "rod_tolerance": self.rod_tolerance > 0.0,
            "band": self.band >= 0.0,
            "scale": self.scale > 0.0,
            "spread": self.spread >= 0.0,
            "cut_weight": 0.0 <= self.cut_weight <= 1.0,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            raise GridError(f"RelaxSettings: out of range: {', '.join(f'{b}={getattr(self, b)}' for b in bad)} "
                            f"(eta in (0, 0.5], attraction in (0, 1], overlap in (0, 1), check_every in "
                            f"[1, {int(HISTORY) - 1}], cut_weight in [0, 1], others positive)")

    def final(self) -> RelaxSettings:
        """The settings of a final relaxation of all nodes together, which settles what every rod
        ends at: longer (at least 2000 iterations). Under the squares the plateau test is ten times
        finer. Under the tolerance objective the standstill is ten times finer instead (a rod within
        the band feels only the weak squares share, and its nodes settle in steps below the
        growth's standstill: on the roof interior alpha' 0.0080-0.0086 without) and the plateau
        test three times coarser (the total is mostly the flat cost of the few rods off: finer, it
        doubles the iterations, and a recording's size, for the same grid)."""
        if self.objective == "tolerance":
            return dataclasses.replace(self, max_iterations=max(self.max_iterations, 2000), still=0.1 * self.still,
                                       tolerance=3.0 * self.tolerance)
        return dataclasses.replace(self, max_iterations=max(self.max_iterations, 2000), tolerance=0.1 * self.tolerance)


@dataclass(frozen=True)
class RelaxResult:
    """How one front's relaxation went: iterations run, E_s before and after [m^2]."""

    iterations: int
    energy_start: float
    energy_end: float
    converged: bool
    node_iterations: int = 0  # movers that tried, summed over the iterations


def _move_parameters(settings: RelaxSettings, overlap_radius: float, max_dist: float, seed: int,
                     device) -> MoveParameters:
    """The Monte Carlo step's parameters as the kernel takes them (no link weights)."""
    step = MoveParameters()
    step.eta, step.attraction, step.motion_limit = settings.eta, settings.attraction, settings.motion_limit
    step.overlap_radius, step.max_dist = overlap_radius, max_dist
    step.tries, step.patience, step.seed = settings.tries, settings.patience, seed
    step.loss = int(LOSS_TOLERANCE) if settings.objective == "tolerance" else int(LOSS_SQUARED)
    step.band = settings.band * settings.rod_tolerance
    step.scale = settings.scale * settings.rod_tolerance
    step.spread = settings.spread * settings.rod_tolerance ** 2
    step.weight = wp.zeros(0, dtype=float, device=device)
    return step


def _bucket(n: int) -> int:
    """Launch size for n items: the next power of two, at least MIN_BUCKET."""
    return max(MIN_BUCKET, 1 << max(0, int(n) - 1).bit_length())


class _RoundBuffers:
    """Device buffers of one launch size (a power of two, at least MIN_BUCKET movers): each colour
    class's ids and all movers' ids, packed in one array, and the candidates. A captured graph
    holds their addresses, so they live as long as the graph. A class is as wide as all movers
    (one at a time: one mover), so one graph serves every round of up to that many movers, however
    they split into classes."""

    def __init__(self, width: int, class_width: int, classes: int, device):
        self.width, self.class_width = width, class_width
        self.offsets = [k * class_width for k in range(classes + 1)]
        self.ids = wp.zeros(classes * class_width + width, dtype=wp.int32, device=device)
        self.slices = [self.ids[k * class_width:(k + 1) * class_width] for k in range(classes)]
        self.slices.append(self.ids[classes * class_width:])
        self.candidate = wp.zeros(class_width, dtype=wp.vec3, device=device)
        self.energy = wp.zeros(class_width, dtype=float, device=device)
        self.accepted = wp.zeros(class_width, dtype=wp.int32, device=device)
        self.graph = None
        self.commands = None  # (key, launches) of the prologue, see Relaxer._commands

    @property
    def colours(self) -> list:
        return self.slices[:-1]

    @property
    def movers(self):
        return self.slices[-1]


class _Context:
    """The round's context ids and their positions for the hash grid, in buffers that only grow
    (no graph reads them). ``points`` spans the context's launch size: slots past the count repeat
    a node, as ``gather_context_kernel`` fills them."""

    def __init__(self, device):
        self.device = device
        self.buffer = wp.zeros(0, dtype=wp.int32, device=device)
        self.points_buffer = wp.zeros(0, dtype=wp.vec3, device=device)
        self.size = 0

    def upload(self, host: wp.array, offset: int, count: int):
        """The round's `count` context ids, at `offset` in the host array `host`, into the buffers
        (grown to its launch size if they are smaller)."""
        self.size = _bucket(count)
        if self.size > self.buffer.shape[0]:
            self.buffer = wp.zeros(self.size, dtype=wp.int32, device=self.device)
            self.points_buffer = wp.zeros(self.size, dtype=wp.vec3, device=self.device)
        wp.copy(self.buffer, host, src_offset=offset, count=count)

    @property
    def ids(self):
        return self.buffer[:self.size]

    @property
    def points(self):
        return self.points_buffer[:self.size]


class Relaxer:
    """Relaxes fronts of a Growth on a surface; owns the neighbour lists, the hash grid and the
    captured round graphs.

    Parameters
    ----------
    growth : Growth
        The node buffers (``node_x``, ``node_anchor``, ``node_link``, ``node_rest``,
        ``node_state``, ``capacity``, ``device``) and ``colour_classes(movers)``, the movers split
        into classes of which no two are linked.
    mesh : wp.Mesh
        The surface in its local frame.
    R : float
        The specified rod length [m] (sets the overlap radius, skin and query distances).
    bounds : (2, 3) array
        Local-frame bounding box of the surface, to size the hash grid.
    settings : RelaxSettings
    seed : int
        Seed of the Monte Carlo steps.
    """

    def __init__(self, growth, mesh: wp.Mesh, R: float, bounds: np.ndarray, settings: RelaxSettings, *, seed: int):
        self.growth, self.mesh, self.settings = growth, mesh, settings
        self.seed = int(seed)
        self.device = growth.device
        self.R = float(R)
        self.overlap_radius = settings.overlap * R
        self.list_radius = self.overlap_radius + settings.skin * R
        # A move starts on the surface and steps a fraction of a rod: its closest surface point is
        # well within R, and a short query radius keeps the BVH traversal short.
        self.max_dist = R
        self.cell = 2.0 * self.list_radius
        extent = np.asarray(bounds[1]) - np.asarray(bounds[0]) + 2.0 * self.max_dist
        dims = np.clip(np.ceil(extent / self.cell).astype(int), 1, 128)
        self.hash_grid = wp.HashGrid(int(dims[0]), int(dims[1]), int(dims[2]), device=self.device)
        self.graph_launches = 0
        self.node_iterations = 0
        self.step = _move_parameters(settings, self.overlap_radius, self.max_dist, self.seed, self.device)
        self._weights: np.ndarray | None = None  # per-node link weights (host copy), None: all 1
        self.seconds = 0.0  # wall time spent in relax(), for the run's report
        self._capacity = 0
        self._rounds: dict[tuple[int, int], _RoundBuffers] = {}  # by launch size and classes
        self._context = _Context(self.device)
        self._movers = wp.zeros(0, dtype=wp.int32, device=self.device)  # the last round's, see movers()
        d = self.device
        self.counts = wp.zeros(COUNT_SLOTS, dtype=wp.int32, device=d)
        self.floor = wp.zeros(1, dtype=wp.float64, device=d)
        self.iteration = wp.zeros(1, dtype=wp.int32, device=d)
        self.total = wp.zeros(1, dtype=wp.int64, device=d)
        self.active = wp.zeros(1, dtype=wp.int32, device=d)
        self.rebuild = wp.zeros(1, dtype=wp.int32, device=d)
        self.overflow = wp.zeros(1, dtype=wp.int32, device=d)
        self.keep_going = wp.zeros(1, dtype=wp.int32, device=d)
        self.history = wp.zeros(int(HISTORY), dtype=wp.float64, device=d)
        self.status = wp.zeros(6, dtype=wp.float64, device=d)

    @property
    def launches(self) -> int:
        """Graph launches so far (one per round on the graph path)."""
        return self.graph_launches

    # ---- per node buffers, as long as the growth's ----------------------------------------------

    def _fit_capacity(self):
        """Node-indexed buffers as large as the growth's; reallocating them (and the growth's own
        arrays) invalidates every captured graph."""
        capacity = self.growth.capacity
        if capacity == self._capacity:
            return
        d = self.device
        self._capacity = capacity
        self.node_near = wp.zeros((capacity, NEAR_SLOTS), dtype=wp.int32, device=d)
        self.node_near_count = wp.zeros(capacity, dtype=wp.int32, device=d)
        self.node_x_built = wp.zeros(capacity, dtype=wp.vec3, device=d)
        self.node_energy = wp.zeros(capacity, dtype=float, device=d)
        self.node_moved_at = wp.full(capacity, int(NEVER_MOVED), dtype=wp.int32, device=d)
        self.hash_grid.reserve(_bucket(capacity))  # any round's context fits: no reallocation in a graph
        g = self.growth
        self.nodes = Interactions()
        self.nodes.link, self.nodes.rest, self.nodes.state = g.node_link, g.node_rest, g.node_state
        self.nodes.near, self.nodes.near_count = self.node_near, self.node_near_count
        if self._weights is not None:  # the growth grew: its new nodes weigh 1
            self._weights = np.concatenate([self._weights, np.ones(capacity - len(self._weights), np.float32)])
            self.step.weight = wp.array(self._weights, dtype=float, device=d)
        self._rounds.clear()

    def weigh(self, ids: np.ndarray, weight: float):
        """Let the links of nodes `ids` count `weight` times in E_s and the direction (a link
        weighs the smaller of its two nodes' weights; every other node weighs 1). PBPM's final
        relaxation weighs the nodes beyond the true boundary so: trimming cuts their rods."""
        self._fit_capacity()
        ids = np.asarray(ids, dtype=np.int64)
        weights = np.ones(self._capacity, dtype=np.float32)
        weights[ids] = weight
        self._weights = weights
        self.step.weight = wp.array(weights, dtype=float, device=self.device)
        self._rounds.clear()  # captured graphs and recorded launches hold the old parameters

    def overlapping(self, ids: np.ndarray, radius: float) -> np.ndarray:
        """(M,) bool: which nodes of `ids` (movers of this relaxer's last round) have a placed,
        unlinked neighbour closer than `radius` [m] (from the round's neighbour lists, which hold
        every such node within the overlap radius plus half the skin)."""
        ids = np.asarray(ids, dtype=np.int32)
        if not len(ids) or not self._capacity:
            return np.zeros(len(ids), dtype=bool)
        out = wp.zeros(len(ids), dtype=wp.int32, device=self.device)
        g = self.growth
        wp.launch(overlap_kernel, dim=len(ids), device=self.device,
                  inputs=[g.node_x, self.nodes, wp.array(ids, dtype=wp.int32, device=self.device), float(radius)],
                  outputs=[out])
        return out.numpy() > 0

    def movers(self, start: int = 0) -> wp.array:
        """The last round's movers from `start` on, as its upload left them on the device (a view,
        valid until the next round): what checks of them launch on without uploading them again."""
        return self._movers[start:]

    # ---- one round -----------------------------------------------------------------------------

    def relax(self, movers: np.ndarray, context: np.ndarray, *, round_index: int,
              on_iteration: Callable[[int], None] | None = None) -> RelaxResult:
        """Move `movers` (node ids, free) among `context` (the ids they can meet: movers plus the
        fixed nodes near them) until the movers' total E_s stops dropping.

        `on_iteration(iteration)` is called after every iteration (for recording); without it the
        whole round runs on the device as one graph.
        """
        movers = np.asarray(movers, dtype=np.int32)
        if not len(movers):
            self._movers = self._movers[:0]
            return RelaxResult(0, 0.0, 0.0, True)
        start = time.perf_counter()
        self._fit_capacity()
        bufs = self._upload(movers, np.asarray(context, dtype=np.int32), round_index)
        self._movers = bufs.movers[:len(movers)]
        graph = on_iteration is None and not self.settings.one_at_a_time
        self._prologue(bufs)
        iteration = 0
        while True:  # iterations until the round ends, new neighbour lists between them when due
            if graph:
                if bufs.graph is None:
                    with wp.ScopedCapture(device=self.device) as capture:
                        wp.capture_while(self.keep_going, self._iteration, bufs=bufs)
                    bufs.graph = capture.graph
                wp.capture_launch(bufs.graph)
                self.graph_launches += 1
            else:
                while self.keep_going.numpy()[0]:
                    self._iteration(bufs)
                    iteration += 1
                    if on_iteration is not None:
                        called = time.perf_counter()
                        on_iteration(iteration)
                        start += time.perf_counter() - called  # the callback's time is not relaxation
            status = self.status.numpy().tolist()  # the one read-back of a launch
            if status[5]:  # finished (not paused for new lists)
                break
            self._neighbour_lists(bufs)
            self.keep_going.fill_(1)
        iterations, e_start, e_end, converged, node_iterations, _ = status
        self.seconds += time.perf_counter() - start
        self.node_iterations += int(node_iterations)
        return RelaxResult(int(iterations), e_start, e_end, bool(converged), int(node_iterations))

    def _upload(self, movers: np.ndarray, context: np.ndarray, round_index: int) -> _RoundBuffers:
        """The round's ids into the buffers of its launch-size key, its counts and its context, all
        from one host array. Movers move by colour class; one at a time, each is a class of its own."""
        if self.settings.one_at_a_time:
            classes = [movers[t:t + 1] for t in range(len(movers))]
        else:
            classes = self.growth.colour_classes(movers)
        if self.counts.shape[0] < COUNT_SLOTS + len(classes):
            self.counts = wp.zeros(COUNT_SLOTS + len(classes), dtype=wp.int32, device=self.device)
            self._rounds.clear()  # their graphs and recorded launches hold the old counts
        width = _bucket(len(movers))
        key = (width, len(classes))
        bufs = self._rounds.get(key)
        if bufs is None:
            class_width = 1 if self.settings.one_at_a_time else width  # the serial reference: one thread a launch
            bufs = self._rounds[key] = _RoundBuffers(width, class_width, len(classes), self.device)
        ids, counts = bufs.ids.shape[0], COUNT_SLOTS + len(classes)
        host = np.zeros(ids + counts + len(context), dtype=np.int32)  # [packed ids | counts | context]
        for part, offset in zip(classes + [movers], bufs.offsets, strict=True):
            host[offset:offset + len(part)] = part
        host[ids + COUNT_SLOTS:ids + counts] = [len(c) for c in classes]
        host[ids + int(SLOT_ALL)], host[ids + int(SLOT_CONTEXT)] = len(movers), len(context)
        host[ids + int(SLOT_ROUND)] = round_index
        host[ids + counts:] = context
        host = wp.array(host, dtype=wp.int32, device="cpu", copy=False)
        wp.copy(bufs.ids, host, count=ids)
        wp.copy(self.counts, host, src_offset=ids, count=counts)
        self._context.upload(host, ids + counts, len(context))
        self.floor.fill_(len(movers) * (1e-5 * self.overlap_radius) ** 2)  # float32 round-off
        return bufs

    def _prologue(self, bufs: _RoundBuffers):
        """Mark the movers as just moved (the context as never), list their neighbours and take
        the starting energy."""
        run = self._commands(bufs)
        run["never"].launch()
        run["moved"].launch()
        self._neighbour_lists(bufs)
        self.total.zero_()
        run["energy"].launch()
        run["start"].launch()

    def _commands(self, bufs: _RoundBuffers) -> dict:
        """The launches of the prologue and the neighbour lists of rounds of this launch size and
        context launch size, recorded once (``record_cmd``): a recorded launch costs about a fifth
        of a ``wp.launch`` (~5 against ~25 us on the CPU), and a round makes six of them outside
        its graph. Recorded again when the context's launch size or buffers change."""
        context = self._context
        key = (context.size, context.buffer.ptr)
        if bufs.commands is not None and bufs.commands[0] == key:
            return bufs.commands[1]
        g, d, movers, n = self.growth, self.device, bufs.movers, bufs.width

        def record(kernel, dim, inputs, outputs):
            return wp.launch(kernel, dim=dim, device=d, inputs=inputs, outputs=outputs, record_cmd=True)

        run = {
            "never": record(buffers.fill_ids_kernel, context.size,
                            [context.ids, self.counts, int(SLOT_CONTEXT), int(NEVER_MOVED)], [self.node_moved_at]),
            "moved": record(buffers.fill_ids_kernel, n, [movers, self.counts, int(SLOT_ALL), 0], [self.node_moved_at]),
            "gather": record(gather_context_kernel, context.size, [g.node_x, context.ids, self.counts,
                                                                   int(SLOT_CONTEXT)], [context.points]),
            "lists": record(neighbour_list_kernel, n,
                            [self.hash_grid.id, g.node_x, g.node_link, g.node_state, context.ids, movers, self.counts,
                             int(SLOT_CONTEXT), int(SLOT_ALL), self.list_radius],
                            [self.node_near, self.node_near_count, self.node_x_built, self.overflow]),
            "energy": record(energy_kernel, n, [g.node_x, self.nodes, movers, self.counts, int(SLOT_ALL), self.step,
                                                1.0 / (self.R * self.R)], [self.node_energy, self.total]),
            "start": record(start_kernel, 1, [self.total, self.floor, self.R * self.R],
                            [self.iteration, self.history, self.status, self.keep_going, self.active]),
        }
        bufs.commands = (key, run)
        return run

    def _iteration(self, bufs: _RoundBuffers):
        """One sweep: a Monte Carlo move and its commit per colour class (the commits keep the
        energy total) and the plateau test, which also pauses the loop when the neighbour lists are
        due (they are built between graph launches: a hash-grid build is no graph operation on CUDA)."""
        s, g, d = self.settings, self.growth, self.device
        for c, ids in enumerate(bufs.colours):
            wp.launch(coulomb_move_kernel, dim=bufs.class_width, device=d,
                      inputs=[self.mesh.id, g.node_x, g.node_anchor, self.nodes, self.node_moved_at, ids,
                              self.counts, COUNT_SLOTS + c, self.iteration, self.step],
                      outputs=[bufs.candidate, bufs.energy, bufs.accepted, self.active])
            wp.launch(commit_kernel, dim=bufs.class_width, device=d,
                      inputs=[ids, self.counts, COUNT_SLOTS + c, bufs.candidate, bufs.energy, bufs.accepted,
                              self.iteration, self.node_x_built, s.still * self.R, 0.5 * s.skin * self.R,
                              1.0 / (self.R * self.R)],
                      outputs=[g.node_x, self.node_energy, self.node_moved_at, self.rebuild, self.total])
        wp.launch(plateau_kernel, dim=1, device=d,
                  inputs=[self.total, self.active, self.rebuild, self.floor, self.R * self.R, s.check_every,
                          s.tolerance, s.max_iterations],
                  outputs=[self.iteration, self.history, self.status, self.keep_going])

    def _neighbour_lists(self, bufs: _RoundBuffers):
        """Hash grid over the context, then each mover's unlinked neighbours within r_o + skin."""
        run = self._commands(bufs)
        run["gather"].launch()
        self.hash_grid.build(self._context.points, self.cell)
        run["lists"].launch()
        self.rebuild.zero_()
