"""Spacing the boundary nodes of a trimmed grid along the boundary, so that as many of their rods as
the geometry allows come out within a fabrication tolerance of their target length.

Trimming puts a boundary node wherever a rod crosses the boundary, so the boundary rods between
them and the cut rods to them come out of arbitrary length. A boundary node can slide along the
boundary without leaving the surface or uncovering it; with the inside nodes held, the rods of a
run of boundary nodes between two corners form a chain (each boundary rod joins two consecutive
nodes of the run, each cut rod one node and a held one), and :func:`space_boundary` places the
whole run at once, exactly, by dynamic programming over candidate positions along the boundary:
the fewest rods off the tolerance, then the smallest errors. Corners never move, nodes keep their
order along the boundary, and a placement that would fold a face is undone (:func:`undo_folds`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..arrays import any_of, distinct
from ..geometry.polygons import newell_vectors
from ..geometry.vectors import norms
from ..grid import rod_lengths
from .classify import CORNER_ANGLE, CORNER_WINDOW, BoundaryLoops, boundary_loops

__all__ = ["BoundarySpacing", "OffTypes", "face_groups", "space_boundary", "undo_folds"]

REACH = 0.3
"""Times R: how far along the boundary a boundary node may slide from where trimming put it."""

COARSE = 20
"""The first placement tries positions ``reach / COARSE`` apart; the second refines it."""

SAMPLES_PER_TOLERANCE = 2
"""Candidate positions per tolerance along the boundary in the refinement (a step of half the
tolerance)."""

MIN_GAP = 0.3
"""Times R: no rod at a boundary node gets shorter than this (nor than it is), and consecutive
boundary nodes stay this far apart along the boundary: the trim's merge distance
(``meta["trim"]["merge"]``, this when unknown), below which nodes would have been merged."""

WIDER = (3.0, 5.0, 8.0)
"""Wider tolerances (times the tolerance): the paper's Table 2 counts rods within 1, 3, 5 and 8 cm,
so a rod that cannot come within the tolerance should come within as small a multiple as it can."""

WIDER_WEIGHT = 0.25
"""What being outside each wider tolerance costs, against 1 for being outside the tolerance: one
over a whole number (``rod_cost`` counts the 1 as that many of them)."""
assert (1.0 / WIDER_WEIGHT).is_integer() and 1.0 / WIDER_WEIGHT <= 255, "rod_cost counts 1 in WIDER_WEIGHTs"

ERROR_WEIGHT = 1e-3
"""The cost of a rod is 1 when it is off the tolerance, plus this times its error / R (capped at
1): the fewest rods off first, then the smallest errors."""

MOVE_WEIGHT = 1e-4
"""Plus this times a node's slide / R: of equal placements, the one nearest the trim's."""

BLOCK = 1 << 15
"""Entries of the pair costs computed at a time: the dozens of passes over a block stay in the
cache (1.3x over one pass per array on the roof and the 30k cap)."""

UNDO_ROUNDS = 8
"""Rounds of undoing the moves of nodes whose faces a placement folded."""


def nearest_gap(length: np.ndarray, nominal: np.ndarray) -> np.ndarray:
    """|length - the nearest of the sorted `nominal` lengths| [m], elementwise (inf for none)."""
    if not len(nominal):
        return np.full(np.shape(length), np.inf)
    k = np.clip(np.searchsorted(nominal, length), 1, max(len(nominal) - 1, 1))
    below = nominal[np.minimum(k - 1, len(nominal) - 1)]
    above = nominal[np.minimum(k, len(nominal) - 1)]
    return np.minimum(np.abs(length - below), np.abs(length - above))


BINS_PER_TOLERANCE = 16
""":class:`OffTypes` sorts lengths into bins this many per tolerance wide."""

MAX_BINS = 1 << 16
"""Bins an :class:`OffTypes` table holds at most; lengths spread wider are measured one by one."""


class OffTypes:
    """``nearest_gap(length, nominal) > tolerance`` for one sorted `nominal` and `tolerance`, the
    same booleans at a fraction of the cost: lengths fall into bins a ``1 / BINS_PER_TOLERANCE``
    tolerance wide (bin b from ``b`` widths on), a bin that no switch point (a nominal +- the
    tolerance, with rounding room) reaches takes the answer of its middle, and only the lengths in
    the few other bins are measured. The table of bins is kept between calls and widened when a
    call's lengths reach beyond it (a placement asks about the same types block after block)."""

    def __init__(self, nominal: np.ndarray, tolerance: float):
        self.nominal, self.tolerance = nominal, tolerance
        self.inverse = BINS_PER_TOLERANCE / tolerance if tolerance > 0 else np.inf
        self.first, self.code = 0, np.zeros(0, dtype=np.uint8)

    def __call__(self, length) -> np.ndarray:
        length = np.asarray(length, dtype=np.float64)
        if not len(self.nominal) or not length.size:
            return nearest_gap(length, self.nominal) > self.tolerance
        which = np.multiply(length, self.inverse)  # the bins: every length >= 0, so truncation is floor
        low, high = float(which.min()), float(which.max())
        if not (np.isfinite(low) and np.isfinite(high) and low >= 0.0
                and self._cover(int(low), int(high), length.size)):
            return nearest_gap(length, self.nominal) > self.tolerance
        index = which.astype(np.intp)
        index -= self.first
        code = np.take(self.code, index)
        out = code == 1
        unsure = np.flatnonzero(code >= 2)
        out.reshape(-1)[unsure] = nearest_gap(length.reshape(-1)[unsure], self.nominal) > self.tolerance
        return out

    def _cover(self, low: int, high: int, lengths: int) -> bool:
        """Make the table hold bins `low` to `high`, widening it (by a quarter of the bins asked
        for on either side, so that the next blocks seldom widen it again) for a call of `lengths`
        lengths; False where it would grow too big, or bigger than the call (a table of more bins
        than lengths does not pay)."""
        if len(self.code) and self.first <= low and high < self.first + len(self.code):
            return True
        pad = (high - low) // 4
        first = max(0, min(low - pad, self.first) if len(self.code) else low - pad)
        last = max(high + pad, self.first + len(self.code) - 1)
        if last - first + 1 > min(MAX_BINS, lengths):
            return False
        self.first, self.code = first, self._table(first, last - first + 1)
        return True

    def _table(self, first: int, bins: int) -> np.ndarray:
        """(bins,) uint8 codes of bins `first` on: bit 1 where a switch point (a nominal +- the
        tolerance) lies within rounding room of the bin (unsure: such lengths are measured), bit 0
        the answer elsewhere (off every type), counted from the switch points, not measured."""
        width = self.tolerance / BINS_PER_TOLERANCE
        edges = width * np.arange(first, first + bins + 1)
        room = 1e-9 * (1.0 + abs(float(edges[-1]))) + 1e-6 * width  # far above the rounding of bins and edges
        starts, ends = self.nominal - self.tolerance, self.nominal + self.tolerance
        switches = np.concatenate([starts, ends])
        # bin b is unsure where a switch lies in [edge b - room, edge b+1 + room]
        lowest = np.searchsorted(edges[1:] + room, switches)
        highest = np.searchsorted(edges[:-1] - room, switches, side="right") - 1
        unsure = _counted(lowest, highest + 1, bins) > 0
        # a sure bin lies wholly above or below each switch: inside a type's range where more ranges
        # started below it than ended
        inside = _counted(np.searchsorted(edges, starts, side="right"), np.searchsorted(edges, ends, side="right"),
                          bins) > 0
        return (~inside).astype(np.uint8) | unsure.astype(np.uint8) << 1


def _counted(begin: np.ndarray, end: np.ndarray, size: int) -> np.ndarray:
    """(size,) int64: at each index, how many of the ranges [begin, end) hold it."""
    delta = np.bincount(np.minimum(np.maximum(begin, 0), size), minlength=size + 1)
    delta -= np.bincount(np.minimum(np.maximum(end, 0), size), minlength=size + 1)
    return np.cumsum(delta[:-1])


def rod_cost(length: np.ndarray, rest, tolerance: float, R: float, types=None) -> np.ndarray:
    """The cost of rods of `length` [m] with target `rest`: 1 for each outside `tolerance` of it,
    ``WIDER_WEIGHT`` for each outside each of the ``WIDER`` tolerances, plus
    ``ERROR_WEIGHT * min(|error| / R, 1)``; with `types` (sorted nominal lengths [m]), plus 1 for
    each outside `tolerance` of every type's nominal (a rod of a type is one more rod of a kind
    already made; off the target and every type it is a type of its own).

    The 1 and the wider tolerances' quarters are added at once, counted: the same sum as one by one
    (a rod outside a wider tolerance is outside the tolerance, so the steps are 0 or 1 plus
    quarters; the error part lies in [0, 1e-3], and 1 plus it in [1, 2), where quarters add
    exactly, so adding 1 and then the quarters rounds once, as adding their sum does)."""
    error = np.asarray(np.subtract(length, rest), dtype=np.float64)
    np.abs(error, out=error)
    cost = np.divide(error, R)
    np.minimum(cost, 1.0, out=cost)
    np.multiply(cost, ERROR_WEIGHT, out=cost)
    quarters = np.asarray(error > tolerance).view(np.uint8) * np.uint8(round(1.0 / WIDER_WEIGHT))
    for times in WIDER:
        quarters += error > times * tolerance
    cost += WIDER_WEIGHT * quarters
    if types is not None:
        cost += nearest_gap(length, types) > tolerance
    return cost


class _Loop:
    """One boundary loop as an arc-length-parametrised polyline."""

    def __init__(self, loops: BoundaryLoops, loop: int):
        s0, n = int(loops.start[loop]), int(loops.count[loop])
        self.P = loops.P[s0:s0 + n]
        self.D = loops.D[s0:s0 + n]
        seg_length = np.sqrt(loops.len2[s0:s0 + n])
        self.arc = np.concatenate([[0.0], np.cumsum(seg_length)])
        self.length = float(self.arc[-1])
        self.corners = self.arc[loops.corners_of[loop]]

    def point(self, s: np.ndarray) -> np.ndarray:
        """(..., 3) the points at arc positions `s` [m] (taken modulo the loop's length; np.mod
        leaves a position strictly inside the loop as it is, so only others ask it)."""
        s = np.asarray(s, dtype=np.float64)
        if not ((s > 0.0) & (s < self.length)).all():
            s = np.mod(s, self.length)
        k = np.searchsorted(self.arc, s, side="right")
        k -= 1
        np.maximum(k, 0, out=k)
        np.minimum(k, len(self.P) - 1, out=k)
        start = np.take(self.arc, k)
        t = (s - start) / np.maximum(np.take(self.arc, k + 1) - start, 1e-300)
        return np.take(self.P, k, axis=0) + t[..., None] * np.take(self.D, k, axis=0)


def _chain_cost(unary, pair) -> tuple[float, list]:
    """Min-sum over a chain: ``unary[k]`` (S_k,) costs of node k's candidates, ``pair[k]``
    (S_k+1, S_k) costs between nodes k + 1 and k (a row per candidate of the later node, so that
    each link's minimum runs along contiguous rows). Returns the total and the chosen candidates."""
    if len(unary) == 1:
        return float(np.min(unary[0])), [int(np.argmin(unary[0]))]
    reach, back = _forward(unary[:-1], pair)
    total = reach + unary[-1]
    return float(total.min()), _backtrack(int(np.argmin(total)), back)


def _forward(head, pair) -> tuple[np.ndarray, list]:
    """The chain program's sweep over the links from the nodes `head` (their costs) to the next:
    the cheapest sum reaching each candidate of the last node (its own cost not added) and each
    link's best predecessors. One buffer for the sums of each link while the counts stay the same."""
    total, back, through = np.array(head[0], dtype=np.float64), [], np.empty(0)
    for k in range(len(head)):
        if k:
            total += head[k]
        if through.shape != pair[k].shape:
            through = np.empty(pair[k].shape)
            flat, row_starts = through.reshape(-1), np.arange(0, through.size, through.shape[1])
        np.add(pair[k], total, out=through)
        back.append(through.argmin(axis=1))
        total = flat.take(row_starts + back[-1])
    return total, back


def _backtrack(last: int, back: list) -> list:
    """The chosen candidates of every node, from the last node's and each link's best predecessors."""
    pick = [last]
    for b in reversed(back):
        pick.append(int(b[pick[-1]]))
    return pick[::-1]


@dataclasses.dataclass
class _Run:
    """Boundary nodes of one loop between two fixed ones (or round a loop without fixed nodes)."""

    loop: _Loop
    nodes: np.ndarray  # (K,) node ids in loop order
    arc: np.ndarray  # (K,) their arc positions [m], increasing (unwrapped)
    lo: float  # the run lies within (lo, hi) [m] of arc position (the fixed nodes around it)
    hi: float
    closed: bool  # round a whole loop without fixed nodes


def _runs(loops: BoundaryLoops, x, ids: np.ndarray, fixed: np.ndarray) -> list[_Run]:
    """The runs of movable boundary nodes `ids` (world positions `x` (N, 3)) between fixed ones,
    per loop, in loop order."""
    _, seg, u, _ = loops.nearest(x[ids])
    runs = []
    for loop in distinct(loops.loop[seg]).tolist():
        poly = _Loop(loops, loop)
        here = loops.loop[seg] == loop
        local = seg[here] - int(loops.start[loop])
        arc = poly.arc[local] + u[here] * (poly.arc[local + 1] - poly.arc[local])
        order = np.argsort(arc, kind="stable")
        nodes, arc, still = ids[here][order], arc[order], fixed[ids[here][order]]
        if not still.any():
            runs.append(_Run(poly, nodes, arc, arc[0] - poly.length, arc[-1] + poly.length, True))
            continue
        start = int(np.flatnonzero(still)[0])  # walk the loop from a fixed node, once round
        nodes, arc = np.roll(nodes, -start), np.roll(arc, -start)
        arc = arc + poly.length * (np.arange(len(arc)) > 0) * (arc < arc[0])
        still = fixed[nodes]
        edges = np.concatenate([np.flatnonzero(still), [len(nodes)]])
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            if b - a > 1:
                hi = arc[b] if b < len(nodes) else arc[0] + poly.length
                runs.append(_Run(poly, nodes[a + 1:b], arc[a + 1:b], float(arc[a]), float(hi), False))
    return runs


def _candidates(run: _Run, centre: np.ndarray, reach: float, step: float, limit: float, gap: float) -> np.ndarray:
    """(K, S) arc positions each node of the run may take, a row per node, in increasing order and
    padded with NaN to the longest row: within `reach` of `centre` (K,) on a grid of `step`, within
    `limit` of where trimming put it (``run.arc``), and at least `gap` inside the fixed nodes around
    the run (a node left none keeps its centre)."""
    offsets = np.arange(-np.floor(reach / step), np.floor(reach / step) + 1) * step
    cands = centre[:, None] + offsets
    ok = np.abs(cands - run.arc[:, None]) <= limit + 1e-12
    if not run.closed:
        ok &= (cands > run.lo + gap) & (cands < run.hi - gap)
    if ok.all():  # every node keeps its whole grid (the usual case): nothing to reorder or pad
        return cands
    none = ~ok.any(axis=1)
    cands[none, 0], ok[none, 0] = centre[none], True
    order = np.argsort(~ok, axis=1, kind="stable")  # each row's candidates first, in their order
    cands = np.where(np.take_along_axis(ok, order, axis=1), np.take_along_axis(cands, order, axis=1), np.nan)
    return cands[:, :int(ok.sum(axis=1).max())]


@dataclasses.dataclass
class _Pricing:
    """What the rods of the boundary nodes cost: the grid's nodes (world (N, 3)), the rods touching
    the boundary with their targets and kinds (0 rod, 1 boundary rod), R, the shortest rod [m],
    and the nominal lengths aimed at per kind (or None)."""

    x: np.ndarray
    rods: np.ndarray
    rests: np.ndarray
    kinds: np.ndarray
    R: float
    gap: float
    types: list | None

    def __post_init__(self):
        # the shortest length each rod may take [m]: the gap, or its own length if shorter
        self.floor = np.minimum(self.gap, rod_lengths(self.x, self.rods))
        # one target, one floor for every rod (the usual case): one number, not a broadcast row each
        self.one = {name: float(v[0]) if len(v) and v.min() == v.max() else None
                    for name, v in (("rests", self.rests), ("floor", self.floor))}
        self._off = {}  # (kind, tolerance) -> its OffTypes, kept for every block and pass

    def off_types(self, kind: int, tolerance: float) -> OffTypes:
        """The test of lengths off every type of rods of `kind` at `tolerance`, made once."""
        key = (kind, tolerance)
        if key not in self._off:
            self._off[key] = OffTypes(self.types[kind], tolerance)
        return self._off[key]

    def _per_row(self, name: str, e: np.ndarray, ndim: int):
        """The rods' `e` ``rests`` or ``floor``, one a row of an ndim array (or the one number)."""
        if self.one[name] is not None:
            return self.one[name]
        return getattr(self, name)[e][(slice(None),) + (None,) * (ndim - 1)]

    def cost(self, length: np.ndarray, e: np.ndarray, tolerance: float) -> np.ndarray:
        """The costs of rods `e` (M,) at `length` [m] (M, ...), each row one rod's lengths:
        :func:`rod_cost`, infinite below the rod's floor (the gap, or its own length if shorter)."""
        cost = rod_cost(length, self._per_row("rests", e, length.ndim), tolerance, self.R)
        if self.types is not None:
            kind = self.kinds[e]
            for k in range(len(self.types)):
                rows = kind == k
                if rows.all():  # one kind (the rods along a run): no copies of the rows
                    cost += self.off_types(k, tolerance)(length)
                elif rows.any():
                    cost[rows] += self.off_types(k, tolerance)(length[rows])
        np.copyto(cost, np.inf, where=length < self._per_row("floor", e, length.ndim))
        return cost

    def add_held(self, unary: np.ndarray, points: np.ndarray, rods: _RunRods, tolerance: float) -> None:
        """Add to `unary` (K, S) the costs of the run's rods to held nodes (``rods.held``), over all
        candidate points `points` (K, S, 3) of their run nodes at once: each node's in their order,
        as ``np.add.at`` sums them, a round of distinct nodes at a time."""
        if not len(rods.held):
            return
        cost = self.cost(norms(np.take(points, rods.at, axis=0) - self.x[rods.other][:, None]), rods.held, tolerance)
        for rows in rods.rounds:
            unary[rods.at[rows]] += cost[rows]


@dataclasses.dataclass
class _RunRods:
    """The rods at a run's nodes (indices into the pricing's rods), by what they join, found once
    for both placements of the run."""

    held: np.ndarray  # (H,) rods to a held node, then rods across the run (rare: priced with their far end held)
    at: np.ndarray  # (H,) the run node of each, its position in the run
    other: np.ndarray  # (H,) the held node of each, a grid node id
    rounds: list  # lists of rows of `held` (each run node at most once a list), in order: the sums of np.add.at
    along: np.ndarray  # (L,) rods between consecutive run nodes, by their first node
    lo: np.ndarray  # (L,) the first node of each, its position in the run
    closing: np.ndarray  # rods from the last node to the first (a run round a whole loop)

    @classmethod
    def of(cls, run: _Run, rods: np.ndarray) -> _RunRods:
        """The rods `rods` (M, 2) of node ids at `run`'s nodes, sorted by what they join."""
        K = len(run.nodes)
        a, b = _place_in(run.nodes, rods[:, 0]), _place_in(run.nodes, rods[:, 1])
        e = np.arange(len(a))
        held = (a < 0) != (b < 0)  # a rod to a held node
        chain = (a >= 0) & (b >= 0) & (np.abs(a - b) == 1)
        closing = (a >= 0) & (b >= 0) & (np.abs(a - b) == K - 1) & run.closed & (K > 2) & ~chain
        across = (a >= 0) & (b >= 0) & ~chain & ~closing  # rods across the run (rare): other end held
        at = np.concatenate([np.where(a[held] >= 0, a[held], b[held]), a[across]])
        other = np.concatenate([np.where(a[held] >= 0, rods[held, 1], rods[held, 0]), rods[across, 1]])
        order = np.argsort(at, kind="stable")  # each node's rods in their order: its k-th in round k
        first = np.searchsorted(at[order], at[order])
        rank = np.empty(len(at), dtype=np.int64)
        rank[order] = np.arange(len(at)) - first
        lo = np.minimum(a, b)[chain]
        by_lo = np.argsort(lo, kind="stable")
        return cls(np.concatenate([e[held], e[across]]), at, other,
                   [np.flatnonzero(rank == r) for r in range(int(rank.max()) + 1 if len(rank) else 0)],
                   e[chain][by_lo], lo[by_lo], e[closing])


def _place_run(run: _Run, rods: _RunRods, arcs: np.ndarray, pricing: _Pricing, tolerance: float) -> np.ndarray:
    """(K,) the best arc positions among the candidates `arcs` (K, S) of the run's nodes (NaN for
    none), the others held; every rod of the run (`rods`) priced over all its candidate pairs at
    once (the padding infinitely dear)."""
    R, gap = pricing.R, pricing.gap
    K, valid = len(arcs), ~np.isnan(arcs)
    points = run.loop.point(np.where(valid, arcs, run.arc[:, None]))
    unary = np.where(valid, MOVE_WEIGHT * np.abs(arcs - run.arc[:, None]) / R, np.inf)
    pricing.add_held(unary, points, rods, tolerance)
    lo, n = rods.lo, len(rods.closing)  # rods from the last node to the first, priced with the others (rows apart)
    costs = _pair_costs(np.concatenate([points[lo], np.repeat(points[-1:], n, axis=0)]),
                        np.concatenate([points[lo + 1], np.repeat(points[:1], n, axis=0)]),
                        np.concatenate([rods.along, rods.closing]), pricing, tolerance)
    pair, closing = costs[:len(lo)], costs[len(lo):].sum(axis=0)
    if not np.array_equal(lo, np.arange(K - 1)):  # a link without a rod, or with two: sum them (0 + cost = cost)
        pair, links = np.zeros((K - 1, arcs.shape[1], arcs.shape[1])), pair
        np.add.at(pair, lo, links)
    np.copyto(pair, np.inf, where=arcs[1:, :, None] - arcs[:-1, None, :] < gap)  # in order, the gap apart
    if not run.closed or K < 3:
        pick = _chain_cost(unary, pair)[1]
    else:
        pick = _pick_closed(run, arcs, unary, pair, closing, gap)
    return arcs[np.arange(K), pick]


def _place_in(nodes: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """(M,) the position of each of `ids` among the run's `nodes` (K,), -1 for one not in it: by a
    search over the K nodes, not a table over the whole grid (each run of each pass would fill one
    of N entries)."""
    order = np.argsort(nodes, kind="stable")
    sorted_nodes = nodes[order]
    at = np.minimum(np.searchsorted(sorted_nodes, ids), len(nodes) - 1)
    return np.where(sorted_nodes[at] == ids, order[at], -1)


def _pair_costs(p: np.ndarray, q: np.ndarray, e: np.ndarray, pricing: _Pricing, tolerance: float) -> np.ndarray:
    """(M, B, A) the costs of rods `e` (M,) between every candidate of their ends p (M, A, 3) and
    q (M, B, 3), a row per candidate of q (the chain program's layout), about ``BLOCK`` entries at
    a time (rods are independent)."""
    rows = max(1, BLOCK // (p.shape[1] * q.shape[1]))
    out = np.empty((len(e), q.shape[1], p.shape[1]))
    for s in range(0, len(e), rows):
        cost = pricing.cost(_distances(p[s:s + rows], q[s:s + rows]), e[s:s + rows], tolerance)
        out[s:s + rows] = cost.transpose(0, 2, 1)
    return out


def _distances(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, A, B) distances [m] between the points p (M, A, 3) and q (M, B, 3) of each row, as one
    batched matrix product (relative to each row's first p, so that float64 keeps them to well
    under a micrometre); a tenth of the time of the differences' norms. In place after the product."""
    p, q = p - p[:, :1], q - p[:, :1]
    cross = 2.0 * p @ q.transpose(0, 2, 1)
    square = np.einsum("mij,mij->mi", p, p)[:, :, None] + np.einsum("mij,mij->mi", q, q)[:, None]
    np.subtract(square, cross, out=square)
    np.maximum(square, 0.0, out=square)
    return np.sqrt(square, out=square)


def _pick_closed(run: _Run, arcs: np.ndarray, unary, pair, closing, gap: float) -> list:
    """A run round a whole loop: the chain solved open (without the closing rod, the last node
    to the first), then again with the first node held where the open chain put it and the
    closing rod a cost on the last node.

    The second solve is spared where the open one already answers it. Its sums are never below the
    open one's (float sums are monotone) and equal along every open path from the held candidate,
    where it chooses as the open one did. So where every open path to the last node starts there,
    or the open chain's last candidate is already the first cheapest with the closing rod added,
    it would make the open solve's choices: the last candidate the closing rod makes cheapest,
    and back from it."""
    reach, back = _forward(unary[:-1], pair)
    open_pick = _backtrack(int(np.argmin(reach + unary[-1])), back)
    c0 = open_pick[0]
    last = unary[-1] + closing[c0]
    last = np.where(arcs[0, c0] + run.loop.length - arcs[-1] < gap, np.inf, last)
    closed = reach + last
    pick = int(np.argmin(closed))
    if (pick == open_pick[-1] and np.isfinite(closed[pick])) or np.all(_path_starts(back, len(unary[0])) == c0):
        return _backtrack(pick, back)
    first = np.full(len(unary[0]), np.inf)
    first[c0] = unary[0][c0]
    return _chain_cost([first, *unary[1:-1], last], pair)[1]


def _path_starts(back: list, first: int) -> np.ndarray:
    """The candidate of the first node (of `first`) each best path to the last node's starts from."""
    start = np.arange(first)
    for b in back:
        start = start[b]
    return start


def _space_run(run: _Run, rods: _RunRods, pricing: _Pricing, tolerance: float, reach: float) -> np.ndarray:
    """(K, 3) the run's nodes (its rods `rods`) placed coarse to fine: candidates ``reach / COARSE`` apart, a rod
    counting as on target within `tolerance` plus that step; then candidates half a tolerance
    apart within a coarse step of that placement, for the tolerance itself."""
    coarse = reach / COARSE
    arc = run.arc
    for span, step, within in ((reach, coarse, tolerance + 0.5 * coarse),
                               (coarse, tolerance / SAMPLES_PER_TOLERANCE, tolerance)):
        arc = _place_run(run, rods, _candidates(run, arc, span, step, reach, pricing.gap), pricing, within)
    return run.loop.point(arc)


def space_boundary(grid, surface, *, tolerance: float, reach: float = REACH, types=None,
                   corner_angle: float = CORNER_ANGLE):
    """Slide the boundary nodes of a trimmed grid along the boundary to bring their rods within
    `tolerance` of their targets.

    Parameters
    ----------
    grid : Grid
        A trimmed grid (``boundary_rods`` marks the rods along the boundary; their ends are the
        boundary nodes).
    surface : Surface
        The true surface (or an extension of it: its ``core``).
    tolerance : float, keyword-only
        mu [m]: a rod within it of its ``rod_rest`` is on target.
    reach : float, keyword-only
        How far (times R) a node may slide along the boundary.
    types : (nominal lengths of rods, of boundary rods), keyword-only, optional
        Rod types to aim at besides the targets: a rod off its target but within `tolerance` of a
        type's nominal (of its kind: boundary rods have types of their own) is one more rod of that
        type (:func:`warpgrid.quality.schedule.fit_rod_types`).
    corner_angle : float, keyword-only
        Degrees: the boundary corners (fixed nodes) as trimming found them.

    Returns
    -------
    Grid
        A copy of `grid` with the boundary nodes moved (topology, targets and flags unchanged).
    dict
        ``slid``: boundary nodes moved, ``undone``: moves undone because a face folded,
        ``on_target``: boundary-node rods within tolerance before and after.
    """
    spacing = BoundarySpacing(grid, surface, reach=reach, corner_angle=corner_angle)
    x = np.asarray(grid.nodes, dtype=np.float64)
    placed, undone = spacing.place(x, tolerance=tolerance, types=types)
    if placed is None:
        return grid, {"slid": 0, "undone": 0, "on_target": [0, 0]}
    on_target = [int(np.count_nonzero(np.abs(rod_lengths(p, spacing.rods) - spacing.rests) <= tolerance))
                 for p in (x, placed)]
    slid = int(np.count_nonzero(np.any(placed[spacing.ids] != x[spacing.ids], axis=1)))  # only they move
    return dataclasses.replace(grid, nodes=placed, meta=dict(grid.meta)), {"slid": slid, "undone": undone,
                                                                            "on_target": on_target}


class BoundarySpacing:
    """A trimmed grid's boundary nodes and what placing them needs besides their positions (the
    rods at them, the boundary loops, the faces that may fold), made once for the rounds that place
    them again and again (:func:`warpgrid.quality.schedule.fit_rod_types`).

    Parameters as for :func:`space_boundary` (`reach`, `corner_angle` keyword-only).
    """

    def __init__(self, grid, surface, *, reach: float = REACH, corner_angle: float = CORNER_ANGLE):
        self.surface = getattr(surface, "core", surface)
        self.R, self.reach = float(grid.R), float(reach)
        rods = np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
        flags = np.asarray(grid.boundary_rods, dtype=bool)
        on_boundary = np.zeros(len(grid.nodes), dtype=bool)
        on_boundary[rods[np.flatnonzero(flags)].ravel()] = True  # by index: a mask scans every rod row
        self.ids = np.flatnonzero(on_boundary)
        self.loops = (boundary_loops(self.surface, corner_angle, CORNER_WINDOW * self.R)
                      if self.surface.boundary_loops and len(self.ids) else None)
        self.touching = any_of(on_boundary, rods)  # (E,) the rods a placement may change
        touching = np.flatnonzero(self.touching)
        self.rods, self.rests = rods[touching], np.asarray(grid.rod_rest, dtype=np.float64)[touching]
        self.kinds = flags[touching].astype(np.int64)
        self.gap = float(grid.meta.get("trim", {}).get("merge", MIN_GAP)) * self.R
        self.faces = face_groups(grid)
        # the faces of boundary nodes: the only ones a placement can fold
        self.moving_faces = [f[any_of(on_boundary, f)] for f in self.faces]
        self._run_rods = {}  # a run's nodes -> its _RunRods (the runs of later rounds are mostly the same)

    def place(self, x: np.ndarray, *, tolerance: float, types=None) -> tuple[np.ndarray | None, int]:
        """:func:`space_boundary`'s positions (N, 3) from the nodes at `x` (N, 3) (None where there
        is nothing to space) and how many moves were undone because a face folded."""
        if self.loops is None:
            return None, 0
        fixed = np.zeros(len(x), dtype=bool)
        fixed[self.ids] = _at_corner(self.loops, x[self.ids], self.R)
        if types is not None:
            types = [np.sort(np.asarray(t, dtype=np.float64).reshape(-1)) for t in types]
        pricing = _Pricing(x, self.rods, self.rests, self.kinds, self.R, self.gap, types)
        placed = x.copy()
        for run in _runs(self.loops, x, self.ids, fixed):
            key = (run.closed, run.nodes.tobytes())
            if key not in self._run_rods:
                self._run_rods[key] = _RunRods.of(run, self.rods)
            placed[run.nodes] = _space_run(run, self._run_rods[key], pricing, tolerance, self.reach * self.R)
        return undo_folds(placed, x, self.moving_faces, self.surface)


def _at_corner(loops: BoundaryLoops, points, R: float) -> np.ndarray:
    """(K,) bool: boundary nodes on a corner vertex (trimming's corner nodes)."""
    corners = loops.P[loops.corner]
    if not len(corners):
        return np.zeros(len(points), dtype=bool)
    d = norms(points[:, None] - corners[None]).min(axis=1)
    return d <= 1e-6 * R


def _folded(x, faces, reference) -> np.ndarray:
    """(F,) bool: faces of nodes ``x`` whose Newell normal is not along `reference` (F, 3)."""
    return np.einsum("ij,ij->i", newell_vectors(x[faces]), reference) <= 0.0


def face_groups(grid) -> list[np.ndarray]:
    """The grid's faces (``faces``, ``seam_faces``, and the ``boundary_faces`` panels grouped by
    corner count), each group an (F, k) int64 array."""
    faces = [np.asarray(f, dtype=np.int64) for f in (grid.faces, getattr(grid, "seam_faces", None))
             if f is not None and len(f)]
    panels = [np.asarray(p, dtype=np.int64) for p in grid.boundary_faces]
    for size in sorted({len(p) for p in panels}):
        faces.append(np.stack([p for p in panels if len(p) == size]))
    return faces


def undo_folds(moved: np.ndarray, before: np.ndarray, faces: list, surface) -> tuple[np.ndarray, int]:
    """`moved` (N, 3) with the moves undone of the nodes of every face (of the groups `faces`, see
    ``face_groups``) it turned against the surface normal, or flattened, where `before` did not;
    round after round, since undoing a node can fold a neighbour's face. Returns the positions
    and how many nodes went back."""
    from ..growth.fronts import surface_normals

    moved = np.array(moved, dtype=np.float64)
    # only a face with a moved node can fold (or be undone): found among the faces given, not the grid
    faces = [g for g in (f[np.any(moved[f] != before[f], axis=(1, 2))] for f in faces) if len(g)]
    if not faces:
        return moved, 0
    centroids = [before[f].mean(axis=1) for f in faces]  # one query for all groups (each point's answer its own)
    reference = np.split(surface_normals(surface, np.concatenate(centroids)), np.cumsum([len(f) for f in faces])[:-1])
    was = [_folded(before, f, r) for f, r in zip(faces, reference, strict=True)]
    undone = np.zeros(len(moved), dtype=bool)
    for _ in range(UNDO_ROUNDS):
        bad = [f[_folded(moved, f, r) & ~w] for f, r, w in zip(faces, reference, was, strict=True)]
        ids = distinct(np.concatenate([b.ravel() for b in bad]))
        ids = ids[np.any(moved[ids] != before[ids], axis=1)]
        if not len(ids):
            break
        moved[ids] = before[ids]
        undone[ids] = True
    return moved, int(undone.sum())
