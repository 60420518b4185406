"""How many boundary-touching rods can the boundary fit bring within 1 cm of R, and into how few
rod types, with the inside nodes held (issue 12)? The bound measured, and what might move it.

    python benchmarks/boundary_bound.py           # prints the tables and appends them to RESULTS.md
    python benchmarks/boundary_bound.py --quick   # the Admirant quad and the roof at R = 2 m only

With the inside nodes held, each boundary node slides along the boundary (one degree of freedom)
and only the rods touching the boundary change. Spacing's own dynamic programme
(``warpgrid.boundary.spacing``: candidates along the boundary, rods priced per candidate pair) is
run here widened: one stage of candidates ``STEP`` apart over ``REACH`` R either side of where
trimming put each node (the library: 0.3 R, coarse then fine), priced by the count of rods off the
tolerance alone (no wider tolerances, no rod types), so its optimum is the most rods within 1 cm on
that candidate grid (the error and move terms sum to under one rod). That placement, its folds
undone, is achievable: the *optimum*. The same programme with every tolerance, gap and floor
loosened by one candidate step and every rod it cannot price as a chain (a loop's closing rod, rods
across a run or between runs) counted as within is a relaxation of the continuous problem (any
placement rounds onto the grid with each node moving at most half a step along the boundary, so
each rod by at most a step): its count is an *upper bound* for every placement within the reach.

Rod types (``rod_schedule`` at 1 cm over the whole grid) likewise: ``fit_rod_types`` with more
rounds, a wider reach and finer candidates, under several caps; and the held-inside programme
priced by the rod types alone (the target R free), round after round.

The levers (third table): the trim's merge distance, freeing the inside nodes near the boundary
(two degrees of freedom each: a 2-D search per node, neighbours held, alternating with the
boundary programme), boundary rods priced alone (boundary nodes spaced for boundary rods at R along
the loop), and which cut rods exist (dropping off-tolerance cut rods where the boundary node keeps
another, then placing the boundary again without them; counted, not built).

This script reads spacing's private pieces (``_Pricing``, ``_runs``, ``_candidates``,
``_place_run``, ``_RunRods``, ``_at_corner``, ``BoundarySpacing``): it measures that programme,
not a copy of it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import time

import numpy as np
from common import append, arguments
from table2 import CBPM_PAPER, ROOF_PAPER
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.boundary import spacing as sp
from warpgrid.grid import rod_lengths
from warpgrid.growth.fronts import surface_normals
from warpgrid.methods import run as method_run
from warpgrid.quality import schedule as sc

TOL = 0.01
REACH = 0.5
"""Times R: how far along the boundary the widened programme lets a node slide (the library: 0.3)."""
STEP = 0.0025
"""The widened programme's candidate step [m] along the boundary (the library: half a tolerance)."""
MERGES = (0.05, 0.15, 0.3, 0.45, 0.49)
FREE = ((1, 0.05), (2, 0.05), (3, 0.1))
"""Freed inside layers (rods from the boundary) and how far each may move (times R)."""


# ---- the grids ---------------------------------------------------------------------------------


@contextlib.contextmanager
def trim_only():
    """Runs make their trimmed grid without the boundary fit (the trim's own boundary nodes)."""
    old = method_run.space_boundary
    method_run.space_boundary = lambda grid, surface, **_: (grid, {"slid": 0, "undone": 0, "on_target": [0, 0]})
    try:
        yield
    finally:
        method_run.space_boundary = old


def cases(quick: bool):
    """(label, paper share within 1 cm [%] or None, make(merge) -> grid, surface) per case."""
    roof = builders.roof()
    for R in (2.0,) if quick else (1.5, 2.0, 3.0):
        for alpha in (0,) if quick else (0, 90):
            for objective in ("squared", "tolerance"):
                name = f"roof R = {R:g}, alpha = {alpha}" + (", tolerance" if objective == "tolerance" else "")
                yield name, ROOF_PAPER[(R, alpha)][1][0], functools.partial(
                    wg.pbpm, roof, R, alpha=alpha, objective=objective), roof
    for scene, R in (("random_surface", 2.5), ("admirant", 2.1)):
        if quick and scene != "admirant":
            continue
        surface = builders.build(scene)
        curves = wg.Curve.plane_sections(surface, surface.centroid_point(), angle=90.0)
        for kind in ("quad",) if quick else ("quad", "tri"):
            paper = CBPM_PAPER[(scene, kind, 90)][1][0]
            yield f"{scene} CBPM {kind} 90", (60.0 if isinstance(paper, str) else paper), functools.partial(
                wg.cbpm, surface, R, curves=curves, triangulate=kind == "tri"), surface


def built(make, merge=method_run.MERGE):
    """(the trimmed grid before any boundary fit, the default grid) of one run; same topology."""
    with trim_only():
        trimmed = make(merge=merge, rod_types=False)
    today = make(merge=merge)
    assert np.array_equal(trimmed.rods, today.rods), "the fit moves nodes only"
    return trimmed, today


@dataclasses.dataclass
class Frame:
    """What the programme needs of a trimmed grid: rods, targets, the boundary nodes and runs."""

    grid: object
    surface: object
    x: np.ndarray  # the trim's positions (the reach is measured from them)

    def __post_init__(self):
        spacing = sp.BoundarySpacing(self.grid, self.surface)  # the boundary as the fit sees it
        self.surface, self.R, self.loops, self.ids = spacing.surface, spacing.R, spacing.loops, spacing.ids
        self.gap, self.faces = spacing.gap, spacing.faces
        self.rods = np.asarray(self.grid.rods, dtype=np.int64).reshape(-1, 2)
        self.rests = np.asarray(self.grid.rod_rest, dtype=np.float64)
        self.along = np.asarray(self.grid.boundary_rods, dtype=bool)
        self.on = np.zeros(len(self.x), dtype=bool)
        self.on[self.ids] = True
        self.touching = self.on[self.rods].any(axis=1)
        self.fixed = np.zeros(len(self.x), dtype=bool)
        self.fixed[self.ids] = sp._at_corner(self.loops, self.x[self.ids], self.R)

    def within(self, nodes, mask=None, tol=TOL) -> int:
        ok = np.abs(rod_lengths(nodes, self.rods) - self.rests) <= tol + 1e-12
        return int(ok.sum() if mask is None else ok[mask].sum())

    def pricing(self, nodes, rods_mask, slack=0.0, types=None):
        """Spacing's pricing of the rods `rods_mask`, every gap and floor lowered by `slack`."""
        p = sp._Pricing(nodes, self.rods[rods_mask], self.rests[rods_mask], self.along[rods_mask].astype(np.int64),
                        self.R, self.gap - slack, types)
        if slack:
            p.floor = p.floor - slack
            p.one["floor"] = float(p.floor[0]) if len(p.floor) and p.floor.min() == p.floor.max() else None
        return p

    def runs(self, nodes):
        return sp._runs(self.loops, nodes, self.ids, self.fixed)

    def arcs(self, run, pricing, reach=REACH, step=STEP):
        """One stage of candidates `step` apart within `reach` R of the trim's arc position."""
        span = reach * self.R
        return sp._candidates(run, run.arc, span * (1 + 1e-9), step, span, pricing.gap)


@contextlib.contextmanager
def priced(count_only=True):
    """Spacing's rod cost as the count of rods off the tolerance (its wider tolerances weigh
    nothing; its error term kept); with ``count_only=False`` the target weighs nothing either (rod
    types alone)."""
    old_cost = sp.rod_cost

    def counted(length, rest, tolerance, R, types=None):
        error = np.abs(np.subtract(length, rest, dtype=np.float64))
        return (error > tolerance) + sp.ERROR_WEIGHT * np.minimum(error / R, 1.0)

    sp.rod_cost = counted if count_only else (lambda length, rest, tolerance, R, types=None: np.zeros(np.shape(length)))
    try:
        yield
    finally:
        sp.rod_cost = old_cost


# ---- the held-inside bound ---------------------------------------------------------------------


def optimum(frame: Frame, nodes=None, rods_mask=None, types=None, count_only=True, step=STEP):
    """The widened programme's placement of the boundary nodes from `nodes` (default the trim's),
    run by run, the inside held; folds undone. Prices `rods_mask` (default every touching rod)."""
    x = frame.x if nodes is None else nodes
    pricing = frame.pricing(x, frame.touching if rods_mask is None else rods_mask, types=types)
    placed = x.copy()
    with priced(count_only):
        for run in frame.runs(frame.x):
            placed[run.nodes] = run.loop.point(sp._place_run(run, sp._RunRods.of(run, pricing.rods),
                                                       frame.arcs(run, pricing, step=step), pricing, TOL))
    return sp.undo_folds(placed, x, frame.faces, frame.surface)[0]


def upper_bound(frame: Frame, reach=REACH, step=STEP) -> int:
    """Rods touching the boundary within 1 cm in no placement within `reach` can exceed this: the
    programme with tolerance, gaps and floors loosened by a step, per run, rods it cannot price as
    a chain counted as within (see the module's docstring)."""
    x, bound = frame.x, 0
    moved = np.zeros(len(x), dtype=bool)
    with priced():
        for run in frame.runs(x):
            moved[run.nodes] = True
            where = np.full(len(x), -1)
            where[run.nodes] = np.arange(len(run.nodes))
            a, b = where[frame.rods[:, 0]], where[frame.rods[:, 1]]
            mine = (a >= 0) | (b >= 0)
            chain = (a >= 0) & (b >= 0) & (np.abs(a - b) == 1)
            held = (a >= 0) != (b >= 0)
            other = np.where(a >= 0, frame.rods[:, 1], frame.rods[:, 0])
            held &= ~frame.on[other] | frame.fixed[other]  # the other end held by every run
            loose = mine & ~chain & ~held  # closing, across and between-run rods: counted as within
            bound += int(loose.sum())
            pricing = frame.pricing(x, chain | held, slack=step)
            opened = dataclasses.replace(run, closed=False, lo=-np.inf, hi=np.inf) if run.closed else run
            placed = x.copy()
            placed[run.nodes] = run.loop.point(sp._place_run(opened, sp._RunRods.of(opened, pricing.rods),
                                                             frame.arcs(opened, pricing, reach, step),
                                                             pricing, TOL + step))
            bound += frame.within(placed, chain | held, TOL + step)
    untouched = frame.touching & ~moved[frame.rods].any(axis=1)  # rods of corners and inside nodes only
    return bound + frame.within(x, untouched)


# ---- rod types ---------------------------------------------------------------------------------


def types(grid, nodes) -> int:
    return sc.rod_schedule(dataclasses.replace(grid, nodes=nodes), TOL).types


@contextlib.contextmanager
def widened(reach=REACH):
    """fit_rod_types' placements through the widened programme: `reach`, candidates finer."""
    old = sp.BoundarySpacing, sp.COARSE, sp.SAMPLES_PER_TOLERANCE
    sp.BoundarySpacing = functools.partial(old[0], reach=reach)
    sp.COARSE, sp.SAMPLES_PER_TOLERANCE = 50, 4
    try:
        yield
    finally:
        sp.BoundarySpacing, sp.COARSE, sp.SAMPLES_PER_TOLERANCE = old


def fitted_types(spaced, surface) -> tuple[int, str]:
    """The fewest rod types fit_rod_types reaches from the spaced grid, widened, rounds 20, over
    caps; and which cap."""
    best = (types(spaced, spaced.nodes), "none")
    for min_count, max_types in ((2, None), (1, None), (3, None), (2, 15), (2, 10)):
        with widened():
            grid, _ = sc.fit_rod_types(spaced, surface, TOL, rounds=20, min_count=min_count, max_types=max_types)
        best = min(best, (types(grid, grid.nodes), f"min_count {min_count}, max_types {max_types}"))
    return best


def types_alone(frame: Frame, nodes, rounds=8) -> tuple[int, str]:
    """Rod types with the held-inside programme priced by the types alone: each round aims at the
    kept types of the last grouping (the target free). The fewest over rounds and caps."""
    best = (types(frame.grid, nodes), "none")
    flags = frame.along
    for min_count, max_types in ((2, None), (3, None), (2, 15), (2, 10)):
        x = nodes
        for _ in range(rounds):
            aimed = sc.type_nominals(rod_lengths(x, frame.rods), flags, TOL, max_types=max_types, min_count=min_count)
            x = optimum(frame, x, types=[np.sort(a) for a in aimed], count_only=False)
            best = min(best, (types(frame.grid, x), f"min_count {min_count}, max_types {max_types}"))
    return best


# ---- the levers --------------------------------------------------------------------------------


def layers(frame: Frame, depth: int) -> np.ndarray:
    """Inside nodes at most `depth` rods from a boundary node."""
    level = np.where(frame.on, 0, -1)
    for d in range(1, depth + 1):
        near = np.zeros(len(level), dtype=bool)
        for a, b in ((0, 1), (1, 0)):
            near[frame.rods[level[frame.rods[:, a]] == d - 1, b]] = True
        level[near & (level < 0)] = d
    return np.flatnonzero(level >= 1)


def free_inside(frame: Frame, nodes, depth: int, radius: float, rounds=4) -> np.ndarray:
    """The inside nodes within `depth` rods of the boundary freed: rounds of the boundary programme
    (inside held) and, per freed node (its neighbours held), the best of a 2-D grid of positions
    within `radius` R of the trim's on the surface, coarse then fine, for the fewest of its rods off
    the tolerance, then the smallest errors. A lower bound of what freeing them can do."""
    x = nodes.copy()
    free = layers(frame, depth)
    incident = [np.flatnonzero((frame.rods == v).any(axis=1)) for v in free]
    limit = radius * frame.R
    for _ in range(rounds):
        x = optimum(frame, x)
        for span, step in ((limit, limit / 8), (limit / 8, STEP)):
            normal = surface_normals(frame.surface, x[free])
            for k, v in enumerate(free):
                e = incident[k]
                far = np.where(frame.rods[e, 0] == v, frame.rods[e, 1], frame.rods[e, 0])
                t1 = np.cross(normal[k], [1.0, 0.0, 0.0] if abs(normal[k][0]) < 0.9 else [0.0, 1.0, 0.0])
                t1 /= np.linalg.norm(t1)
                t2 = np.cross(normal[k], t1)
                o = np.arange(-round(span / step), round(span / step) + 1) * step
                u, w = (g.ravel() for g in np.meshgrid(o, o))
                cand = frame.surface.closest_point(x[v] + u[:, None] * t1 + w[:, None] * t2)[0]
                cand = np.concatenate([x[v][None], cand[np.linalg.norm(cand - frame.x[v], axis=1) <= limit]])
                error = np.abs(np.linalg.norm(cand[:, None] - x[far][None], axis=2) - frame.rests[e])
                cost = (error > TOL).sum(axis=1) + 1e-3 * np.minimum(error / frame.R, 1.0).sum(axis=1)
                if cost.min() < cost[0] - 1e-12:
                    x[v] = cand[int(np.argmin(cost))]
    return sp.undo_folds(x, nodes, frame.faces, frame.surface)[0]


def droppable(frame: Frame, nodes) -> np.ndarray:
    """(E,) bool: off-tolerance cut rods that could go (their boundary node keeping another cut
    rod, their inside node three rods, the two faces either side merging into one panel), worst
    first."""
    grid = frame.grid
    faces = [list(f) for f in np.asarray(grid.faces)] + [list(p) for p in grid.boundary_faces]
    faces += [list(f) for f in (grid.seam_faces if grid.seam_faces is not None else [])]
    sides: dict = {}
    for k, face in enumerate(faces):
        for a, b in zip(face, face[1:] + face[:1]):
            sides.setdefault((min(a, b), max(a, b)), []).append(k)
    error = np.abs(rod_lengths(nodes, frame.rods) - frame.rests)
    cut = frame.touching & ~frame.along
    valence = np.bincount(frame.rods.ravel(), minlength=len(nodes))
    cuts = np.bincount(frame.rods[cut].ravel(), minlength=len(nodes))
    merged, dropped = set(), np.zeros(len(error), dtype=bool)
    for e in np.argsort(-error):
        if not cut[e] or error[e] <= TOL:
            continue
        a, b = frame.rods[e]
        edge, (on, inside) = (min(a, b), max(a, b)), ((a, b) if frame.on[a] else (b, a))
        two = sides.get(edge, [])
        if frame.on[inside] or cuts[on] < 2 or valence[inside] < 4 or len(two) != 2 or merged & set(two):
            continue
        merged |= set(two)  # each panel merges once (no chains of merged faces counted)
        cuts[on] -= 1
        valence[[on, inside]] -= 1
        dropped[e] = True
    return dropped


# ---- the tables --------------------------------------------------------------------------------


def needed(paper: float, E: int) -> int:
    """Rods within 1 cm needed for a share at or above `paper` % (above where the paper says > 60)."""
    return math.floor(paper / 100 * E) + 1 if paper == 60.0 else math.ceil(paper / 100 * E - 1e-9)


def bound_row(label, paper, make, surface) -> tuple[str, str]:
    trimmed, today = built(make)
    frame = Frame(trimmed, surface, np.asarray(trimmed.nodes, dtype=np.float64))
    E, T = len(frame.rods), int(frame.touching.sum())
    K = int(len(frame.ids) - frame.fixed[frame.ids].sum())
    inner = frame.within(frame.x, ~frame.touching)
    now = frame.within(np.asarray(today.nodes, dtype=np.float64), frame.touching)
    best = optimum(frame)
    got, top = frame.within(best, frame.touching), upper_bound(frame)
    need = needed(paper, E) - inner

    def share(n):
        return f"{100 * (inner + n) / E:.1f}"

    verdict = "reachable" if top >= need else f"out of reach by {need - top}"
    row = (f"| {label} | {E} | {T} | {K} | {frame.within(frame.x, frame.touching)} / {now} | {got} [{top}] "
           f"| {share(now)} / {share(got)} [{share(top)}] | {paper:g} | {need} ({verdict}) |")
    spaced = make(rod_types=False)
    fit, fit_how = fitted_types(spaced, surface)
    alone, alone_how = types_alone(frame, best)
    inside_types = len(sc.length_types(rod_lengths(frame.x, frame.rods[~frame.touching]), TOL)[1])
    trow = (f"| {label} | {types(today, today.nodes)} | {inside_types} | {fit} ({fit_how}) "
            f"| {alone} ({alone_how}) |")
    return row, trow


def lever_row(label, lever, grid, surface, nodes, paper, dropped=None, measure=True) -> str:
    """One lever's row: the share of all rods within 1 cm (of the rods left: without the `dropped`
    ones), and the interior and coverage figures of the grid at `nodes` (not measured for a
    counted change)."""
    frame = Frame(grid, surface, nodes)
    kept = np.ones(len(frame.rods), dtype=bool) if dropped is None else ~dropped
    share = f"{100 * frame.within(nodes, kept) / kept.sum():.1f}"
    cells = ["-"] * 3
    if measure:
        r = wg.evaluate(dataclasses.replace(grid, nodes=nodes), surface)
        cells = [f"{100 * r.interior.tolerance_shares[TOL]:.1f}", f"{r.interior.alpha_prime:.4f}", f"{r.coverage:.4f}"]
    row = f"| {label} | {lever} | {kept.sum()} | {share} | " + " | ".join(cells) + f" | {paper:g} |"
    print(row, flush=True)
    return row


def lever_rows(label, paper, make, surface) -> list[str]:
    """The levers on one grid: the merge distance, freed inside nodes, boundary rods alone, cut
    rods dropped."""
    rows = []
    for merge in MERGES:
        trimmed, today = built(make, merge)
        frame = Frame(trimmed, surface, np.asarray(trimmed.nodes, dtype=np.float64))
        rows.append(lever_row(label, f"merge {merge:g} R, default fit", trimmed, surface,
                              np.asarray(today.nodes, dtype=np.float64), paper))
        best = optimum(frame)
        rows.append(lever_row(label, f"merge {merge:g} R, held optimum", trimmed, surface, best, paper))
        if merge != method_run.MERGE:
            continue
        freed = best
        for depth, radius in FREE:
            freed = free_inside(frame, best, depth, radius)
            rows.append(lever_row(label, f"inside nodes within {depth} rod(s) freed ({radius:g} R)", trimmed,
                                  surface, freed, paper))
        alone = optimum(frame, rods_mask=frame.touching & frame.along)
        rows.append(lever_row(label, "boundary rods alone priced", trimmed, surface, alone, paper))
        gone = droppable(frame, best)
        again = optimum(frame, rods_mask=frame.touching & ~gone)
        for name, nodes in (("held optimum", best), ("the boundary placed again without them", again)):
            rows.append(lever_row(label, f"{gone.sum()} off cut rods dropped (counted), {name}", trimmed, surface,
                                  nodes, paper, dropped=gone, measure=False))
    return rows


def main():
    args = arguments(__doc__, **{"--quick": {"action": "store_true"}})
    start = time.perf_counter()
    rows, trows, lrows = [], [], []
    for label, paper, make, surface in cases(args.quick):
        row, trow = bound_row(label, paper, make, surface)
        rows.append(row)
        trows.append(trow)
        print(row, trow, sep="\n", flush=True)
        if label.startswith(("admirant", "roof R = 2, alpha = 0", "random_surface CBPM quad")):
            lrows += lever_rows(label, paper, make, surface)
    body = "\n".join([
        f"`python benchmarks/boundary_bound.py{' --quick' if args.quick else ''}` ({time.perf_counter() - start:.0f} s)."
        " Rods within 1 cm of R with the inside nodes held: the rods touching the boundary (boundary and"
        " cut rods), the movable boundary nodes (corners fixed), those rods within 1 cm as trimmed / today"
        f" (the default fit), the widened programme's optimum (reach {REACH:g} R, candidates {1000 * STEP:g} mm"
        " apart, folds undone) [its upper bound over every placement within the reach], the share of all"
        " rods within 1 cm today / at the optimum [at the bound], the paper's, and the touching rods"
        " within 1 cm the paper's share needs (the rods not touching the boundary held as they are).", "",
        "| grid | rods | touching | movable nodes | touching within: trim / today | optimum [bound] "
        "| all rods within (%): today / optimum [bound] | paper (%) | touching needed |",
        "| :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | :--- |", *rows, "",
        "Rod types at +-1 cm over the whole grid (`rod_schedule`): today (the default fit), the rods not"
        " touching the boundary alone (a floor for the non-boundary group), `fit_rod_types` widened (reach"
        f" {REACH:g} R, finer candidates, 20 rounds; the best cap), and the held-inside programme priced by"
        " the rod types alone (8 rounds; the best cap).", "",
        "| grid | types today | types of the rods not touching | fit_rod_types widened | types alone |",
        "| :--- | ---: | ---: | :--- | :--- |", *trows, "",
        "Levers: the share of all rods within 1 cm with the trim's merge distance changed (the default fit,"
        " and the held optimum); at the default merge, the inside nodes near the boundary freed (a 2-D"
        " search each, alternating with the boundary programme, from the held optimum), the boundary"
        " nodes spaced for the boundary rods alone, and the off-tolerance cut rods that could go (their"
        " boundary node keeping another cut rod, their inside node three rods; counted, not built: the"
        " share is of the rods left; at the held optimum, and with the boundary placed again without them). Interior figures (faces >= R from the boundary) and coverage.", "",
        "| grid | lever | rods | all rods within 1 cm (%) | interior within 1 cm (%) | interior alpha' | coverage "
        "| paper (%) |", "| :--- | :--- | ---: | ---: | ---: | ---: | ---: | ---: |", *lrows])
    print(body)
    if not args.no_append:
        append("Boundary-touching rods: the held-inside bound (benchmarks/boundary_bound.py)", body,
               device=args.device)


if __name__ == "__main__":
    main()
