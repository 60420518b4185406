"""The rod schedule: a grid's rods grouped into as few length types as a fabrication tolerance
allows, and its nodes into connector types by valence and angles (issue 8).

A fabricator cuts each type at its nominal length; every rod of the type is then within the
tolerance of what it should be. :func:`rod_schedule` makes the groups, :class:`RodSchedule` holds
them and writes ``rods.csv`` and ``types.csv``. :func:`fit_rod_types` turns the types into a
target (issue 12): the boundary nodes are moved so that rods join the types the grid already has
(:func:`type_nominals`), the rods regrouped, and so on while the types get fewer.
"""

from __future__ import annotations

import bisect
import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import checks
from ..arrays import distinct
from ..grid import rod_lengths
from .figures import TOLERANCE_SLACK

__all__ = [
    "ANGLE_TOLERANCE",
    "RodSchedule",
    "angle_signatures",
    "fit_rod_types",
    "length_types",
    "rod_schedule",
    "rod_types",
    "type_nominals",
]

# Default tolerance of the node angle signature [degrees]: a connector's member-to-member angle
# within half a degree of its type's reads the same to a fabricator drilling or welding it.
ANGLE_TOLERANCE = 0.5


@dataclass(frozen=True)
class RodSchedule:
    """Rod length types and node types of a grid.

    Rod types are numbered interior first (by nominal length), then boundary types; node types
    likewise interior first. A rod belongs to exactly one type and lies within ``tolerance`` of its
    type's nominal length: ``|length - nominal| <= tolerance`` (up to the nanometre
    :data:`~warpgrid.quality.figures.TOLERANCE_SLACK` that :func:`warpgrid.evaluate` allows too).

    Attributes
    ----------
    tolerance : float
        The length tolerance mu [m].
    rods : (E, 2) int64
        Node indices of each rod (the grid's ``rods``).
    lengths : (E,) float64
        Rod lengths [m].
    rod_type : (E,) int64
        Type of each rod, an index into the per-type arrays.
    nominal, min_length, max_length : (T,) float64
        Nominal length of each type (midway between its shortest and longest rod) and the range of
        its rods [m].
    count : (T,) int64
        Rods of each type.
    boundary : (T,) bool
        Types of boundary rods (``grid.boundary_rods``); they never share a type with interior rods.
    angle_tolerance : float
        The node angle tolerance [degrees].
    node_type : (N,) int64
        Type of each node.
    node_valence : (K,) int64
        Valence (number of rods) of each node type.
    node_angles : tuple of K (valence (valence - 1) / 2,) float64
        Nominal angle signature of each node type [degrees] (see :func:`angle_signatures`).
    node_count : (K,) int64
        Nodes of each type.
    node_boundary : (K,) bool
        Types of boundary nodes (ends of boundary rods).
    """

    tolerance: float
    rods: np.ndarray
    lengths: np.ndarray
    rod_type: np.ndarray
    nominal: np.ndarray
    min_length: np.ndarray
    max_length: np.ndarray
    count: np.ndarray
    boundary: np.ndarray
    angle_tolerance: float
    node_type: np.ndarray
    node_valence: np.ndarray
    node_angles: tuple
    node_count: np.ndarray
    node_boundary: np.ndarray

    @property
    def types(self) -> int:
        """Number of rod types."""
        return len(self.nominal)

    @property
    def interior_types(self) -> int:
        """Number of rod types of interior rods."""
        return int(np.count_nonzero(~self.boundary))

    @property
    def boundary_types(self) -> int:
        """Number of rod types of boundary rods."""
        return int(np.count_nonzero(self.boundary))

    @property
    def node_types(self) -> int:
        """Number of node types."""
        return len(self.node_valence)

    def write_csv(self, folder) -> tuple[Path, Path]:
        """Write ``folder/rods.csv`` (id, node_i, node_j, length, type) and ``folder/types.csv``
        (type, nominal, count, min, max, boundary); lengths in metres, 9 decimals (nanometres).

        Returns
        -------
        (Path, Path)
            The two files.
        """
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        rods_csv, types_csv = folder / "rods.csv", folder / "types.csv"
        with rods_csv.open("w", newline="") as f:
            out = csv.writer(f)
            out.writerow(["id", "node_i", "node_j", "length", "type"])
            for e, ((i, j), length, kind) in enumerate(zip(self.rods.tolist(), self.lengths, self.rod_type)):
                out.writerow([e, i, j, f"{length:.9f}", int(kind)])
        with types_csv.open("w", newline="") as f:
            out = csv.writer(f)
            out.writerow(["type", "nominal", "count", "min", "max", "boundary"])
            for t in range(self.types):
                out.writerow([t, f"{self.nominal[t]:.9f}", int(self.count[t]), f"{self.min_length[t]:.9f}",
                              f"{self.max_length[t]:.9f}", int(self.boundary[t])])
        return rods_csv, types_csv


def length_types(lengths, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Group lengths into the fewest types whose nominal is within ``tolerance`` of each member.

    The exact 1-D method: sort the lengths; the shortest ungrouped length l starts a type that
    takes every length up to l + 2 tolerance, with the nominal midway between its shortest and
    longest member; repeat with what is left.

    Why it is optimal (fewest types): a type of nominal n holds lengths in [n - t, n + t], an
    interval of width 2 t. Take any valid grouping with the fewest types, k. The type holding the
    shortest length l_1 has n - t <= l_1, so all it holds lies in [l_1, l_1 + 2 t]: the greedy's
    first type holds at least those lengths. Moving every length of [l_1, l_1 + 2 t] into that type
    keeps the grouping valid and at k types, and leaves the lengths above l_1 + 2 t covered by the
    other k - 1 types. These are exactly the lengths the greedy still has to group, so by induction
    on the number of lengths the greedy groups them in at most k - 1 types: k in all.

    Parameters
    ----------
    lengths : (E,) float
        Lengths [m].
    tolerance : float
        mu [m], >= 0. The span of a type may reach 2 tolerance plus the nanometre
        ``TOLERANCE_SLACK``, so every member stays within ``tolerance + TOLERANCE_SLACK`` of the
        nominal even after rounding the midpoint (the rule of :func:`warpgrid.evaluate`).

    Returns
    -------
    labels : (E,) int64
        Type of each length, types numbered by increasing nominal.
    nominal : (T,) float64
        Nominal length of each type [m].

    Examples
    --------
    >>> length_types([2.0, 2.015, 2.03, 1.99], 0.01)[0].tolist()
    [0, 1, 1, 0]
    """
    lengths = np.asarray(lengths, dtype=np.float64).reshape(-1)
    order = np.argsort(lengths)  # any order of equal lengths: a type takes all or none of them
    nominal, bounds, _ = _greedy(lengths[order], np.zeros(0), tolerance)
    labels = np.empty(len(lengths), dtype=np.int64)
    labels[order] = np.repeat(np.arange(len(nominal), dtype=np.int64), np.diff(bounds))
    return labels, nominal


def _greedy(ordered: np.ndarray, others: np.ndarray, tolerance: float):
    """:func:`length_types`' greedy over the union of two sorted arrays, a type a step: a fit's
    rods that keep their lengths and the few it moves, each sorted apart (no merged sort).

    Returns
    -------
    nominal : (T,) float64
        The types' nominals [m], increasing.
    starts, other_starts : (T + 1,) int64
        Where each type starts in `ordered` and in `others`, then their lengths.
    """
    width = np.float64(2.0 * tolerance)  # length_types' sums in float64, whatever the tolerance's type
    rest = others.tolist()  # the few: searched in Python, a tenth of a call's cost
    nominal, starts, other_starts = [], [0], [0]
    i, j, n, m = 0, 0, len(ordered), len(rest)
    finite = m - int(np.count_nonzero(np.isnan(others)))  # NaN lengths last, as one sort of both puts them
    while i < n or j < m:
        low = ordered[i] if j == m or (i < n and (ordered[i] <= rest[j] or j >= finite)) else rest[j]
        limit = low + width + TOLERANCE_SLACK
        i_end = int(np.searchsorted(ordered, limit, side="right")) if i < n else n  # numpy sorts NaN last too
        j_end = bisect.bisect_right(rest, limit, j, finite) if limit == limit else m  # bisect would pass NaN
        high = max(ordered[i_end - 1] if i_end > i else -np.inf, rest[j_end - 1] if j_end > j else -np.inf)
        nominal.append(0.5 * (low + high))
        i, j = i_end, j_end
        starts.append(i)
        other_starts.append(j)
    return np.array(nominal, dtype=np.float64), np.array(starts, dtype=np.int64), np.array(other_starts, dtype=np.int64)


def rod_types(lengths, boundary_rods, tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The schedule's rod types: :func:`length_types` of the interior rods, then of the boundary rods.

    Parameters
    ----------
    lengths : (E,) float
        Rod lengths [m].
    boundary_rods : (E,) bool
        Boundary rods; they get types of their own.
    tolerance : float
        mu [m].

    Returns
    -------
    rod_type : (E,) int64
        Type of each rod: interior types first, each kind by increasing nominal.
    nominal : (T,) float64
        Nominal length of each type [m].
    boundary : (T,) bool
        Which types are boundary types.
    """
    rod_type = np.empty(len(lengths), dtype=np.int64)
    nominal, boundary = [], []
    for is_boundary in (False, True):
        members = np.flatnonzero(boundary_rods == is_boundary)
        labels, values = length_types(lengths[members], tolerance)
        rod_type[members] = labels + len(nominal)
        nominal += values.tolist()
        boundary += [is_boundary] * len(values)
    return rod_type, np.array(nominal, dtype=np.float64), np.array(boundary, dtype=bool)


def angle_signatures(nodes, rods) -> list[np.ndarray]:
    """The angle signature of every node: the angles between each pair of its rods, sorted.

    A node of valence k has k (k - 1) / 2 angles, each arccos(u_a . u_b) in degrees for the unit
    vectors u_a, u_b from the node along two of its rods. Sorted, the list does not depend on how
    the rods are numbered, and it is the same for two nodes whose rods differ by a rotation or a
    reflection: what a connector's fabrication needs (member-to-member angles), whatever the
    node's place in the grid.

    Parameters
    ----------
    nodes : (N, 3) float
        Node positions [m].
    rods : (E, 2) int
        The two nodes of each rod.

    Returns
    -------
    list of N (k (k - 1) / 2,) float64
        Sorted angles [degrees] of each node; empty for valence 0 or 1.
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    rods = np.asarray(rods, dtype=np.int64).reshape(-1, 2)
    ends = np.concatenate([rods, rods[:, ::-1]])  # (2E, 2): every rod seen from each of its nodes
    ends = ends[np.argsort(ends[:, 0], kind="stable")]
    direction = nodes[ends[:, 1]] - nodes[ends[:, 0]]
    norm = np.linalg.norm(direction, axis=1, keepdims=True)
    direction = direction / np.where(norm > 0.0, norm, 1.0)
    starts = np.searchsorted(ends[:, 0], np.arange(len(nodes) + 1))
    valence = np.diff(starts)
    signatures = [np.zeros(0)] * len(nodes)
    for k in np.unique(valence[valence >= 2]):  # all nodes of one valence at once
        ids = np.flatnonzero(valence == k)
        u = direction[starts[ids][:, None] + np.arange(k)]  # (n, k, 3)
        a, b = np.triu_indices(int(k), k=1)
        cosine = np.clip(np.einsum("nij,nij->ni", u[:, a], u[:, b]), -1.0, 1.0)
        for i, row in zip(ids, np.sort(np.degrees(np.arccos(cosine)), axis=1)):
            signatures[i] = row
    return signatures


def _node_types(signatures, valence, boundary_nodes, angle_tolerance):
    """Group nodes of one valence and kind into types whose box of signatures spans at most
    2 angle_tolerance in every angle: first fit in lexicographic order of the signatures.

    In one angle (valence 2) this is :func:`length_types`' greedy, and so optimal; with more angles
    the fewest boxes is an NP-hard cover problem, and first fit gives a valid grouping, not always
    the smallest one. Returns (node_type (N,), valence (K,), angles (K tuple), count (K,),
    boundary (K,)).
    """
    width = 2.0 * angle_tolerance + TOLERANCE_SLACK
    node_type = np.empty(len(signatures), dtype=np.int64)
    kinds, angles = [], []
    groups = {}
    for i, key in enumerate(zip(boundary_nodes.tolist(), valence.tolist())):
        groups.setdefault(key, []).append(i)
    for key, members in sorted(groups.items()):  # interior (False) first, then by valence
        members.sort(key=lambda i: tuple(signatures[i]))
        lo = np.empty((len(members), len(signatures[members[0]])))
        hi = np.empty_like(lo)
        used = 0
        for i in members:
            s = signatures[i]
            fits = np.flatnonzero(np.all(np.maximum(hi[:used], s) - np.minimum(lo[:used], s) <= width, axis=1))
            if len(fits):
                k = int(fits[0])
                lo[k], hi[k] = np.minimum(lo[k], s), np.maximum(hi[k], s)
            else:
                k, used = used, used + 1
                lo[k], hi[k] = s, s
            node_type[i] = len(kinds) + k
        kinds += [key] * used
        angles += list(0.5 * (lo[:used] + hi[:used]))
    count = np.bincount(node_type, minlength=len(kinds)) if len(signatures) else np.zeros(0, dtype=np.int64)
    boundary = np.array([b for b, _ in kinds], dtype=bool)
    return node_type, np.array([v for _, v in kinds], dtype=np.int64), tuple(angles), count, boundary


def rod_schedule(grid, tolerance: float = 0.01, *, angle_tolerance: float = ANGLE_TOLERANCE) -> RodSchedule:
    """The rod schedule of a grid: the fewest rod length types within ``tolerance``, boundary rods
    apart from interior ones, and node types by valence and angle signature.

    Parameters
    ----------
    grid : Grid-like
        ``nodes`` (N, 3) [m], ``rods`` (E, 2); optionally ``boundary_rods`` (E,) bool.
    tolerance : float
        mu [m], >= 0: every rod lies within it of its type's nominal length.
    angle_tolerance : float, keyword-only
        Degrees, >= 0: every angle of a node's signature lies within it of its type's nominal
        signature (:func:`angle_signatures`).

    Returns
    -------
    RodSchedule

    Notes
    -----
    Rod types are optimal, the fewest possible with boundary and interior rods kept apart (see
    :func:`length_types` for the proof). A node's valence 0 or 1 gives an empty signature: such
    nodes form one type per valence and kind. Node types are a valid first-fit grouping (see
    ``_node_types``): a node belongs to one type of its valence and kind, every angle within
    ``angle_tolerance`` of the type's, but fewer types may exist where nodes have 3 or more rods.

    Examples
    --------
    >>> schedule = rod_schedule(grid, 0.01)                      # doctest: +SKIP
    >>> schedule.types, schedule.node_types                      # doctest: +SKIP
    >>> schedule.write_csv("out")                                # doctest: +SKIP
    """
    where = "rod_schedule"
    (tolerance,) = checks.lengths([tolerance], "tolerance", where)
    (angle_tolerance,) = checks.lengths([angle_tolerance], "angle_tolerance", where)
    nodes = checks.point_array(grid.nodes, where)
    rods = checks.index_array(grid.rods, "rods", where, count=len(nodes), widths=(2,)).astype(np.int64)
    flagged = checks.shaped(getattr(grid, "boundary_rods", None), "boundary_rods", where, shape=(len(rods),),
                            dtype=bool, fill=False)
    lengths = rod_lengths(nodes, rods)
    rod_type, nominal, boundary = rod_types(lengths, flagged, tolerance)
    types = len(nominal)
    count = np.bincount(rod_type, minlength=types)
    min_length, max_length = np.full(types, np.inf), np.full(types, -np.inf)
    np.minimum.at(min_length, rod_type, lengths)
    np.maximum.at(max_length, rod_type, lengths)
    boundary_nodes = np.zeros(len(nodes), dtype=bool)
    boundary_nodes[rods[flagged].ravel()] = True
    node_type, node_valence, node_angles, node_count, node_boundary = _node_types(
        angle_signatures(nodes, rods), np.bincount(rods.ravel(), minlength=len(nodes)), boundary_nodes,
        angle_tolerance)
    return RodSchedule(
        tolerance=tolerance, rods=rods, lengths=lengths, rod_type=rod_type, nominal=nominal,
        min_length=min_length, max_length=max_length, count=count, boundary=boundary,
        angle_tolerance=angle_tolerance, node_type=node_type, node_valence=node_valence, node_angles=node_angles,
        node_count=node_count, node_boundary=node_boundary,
    )


def type_nominals(lengths, boundary_rods, tolerance: float, *, max_types: int | None = None,
                  min_count: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The rod types worth aiming at: the nominal lengths of the optimal grouping (:func:`rod_types`)
    whose types hold at least `min_count` rods, or with `max_types` the `max_types` most populous
    of them (ties: the shorter nominal first).

    Returns
    -------
    (interior nominals, boundary nominals) : two sorted float64 arrays [m]
    """
    rod_type, nominal, boundary = rod_types(np.asarray(lengths, dtype=np.float64),
                                            np.asarray(boundary_rods, dtype=bool), tolerance)
    return _kept_nominals(np.bincount(rod_type, minlength=len(nominal)), nominal, boundary, max_types=max_types,
                          min_count=min_count)


def _kept_nominals(count, nominal, boundary, *, max_types: int | None, min_count: int):
    """:func:`type_nominals` of a grouping of `count` (T,) rods a type (:func:`rod_types`)."""
    keep = count >= min_count
    if max_types is not None:
        ranked = np.lexsort((nominal, -count))
        keep &= np.isin(np.arange(len(nominal)), ranked[:int(max_types)])
    return np.sort(nominal[keep & ~boundary]), np.sort(nominal[keep & boundary])


def fit_rod_types(grid, surface, tolerance: float = 0.01, *, max_types: int | None = None, rounds: int = 3,
                  min_count: int = 2):
    """Rod types as a target: move a trimmed grid's boundary nodes along the boundary so that its
    rods fall into fewer types, regroup, and repeat.

    Each round groups the rods (:func:`rod_types`), keeps the types worth aiming at
    (:func:`type_nominals`), and places the boundary nodes (with the inside nodes held) for the
    fewest rods off their target, then the fewest off every kept type
    (:func:`warpgrid.boundary.spacing.space_boundary`). A round that does not lower the number of
    types is undone and ends the fit.

    Parameters
    ----------
    grid : Grid
        A trimmed grid (its ``boundary_rods`` mark the rods along the boundary).
    surface : Surface
        The true surface the grid was trimmed at.
    tolerance : float
        mu [m].
    max_types : int, keyword-only, optional
        Aim at no more than this many types (the most populous).
    rounds : int, keyword-only
        Rounds of grouping and placing at most.
    min_count : int, keyword-only
        Types with fewer rods are not aimed at (their rods are to join bigger ones).

    Returns
    -------
    Grid
        The grid with its boundary nodes moved (or `grid` itself if no round helped).
    list of dict
        Per round kept: ``types_before``, ``types_after``, ``moved`` (rods now of another type:
        their type's nominal changed by more than the tolerance), ``aimed`` (types aimed at).
    """
    from ..boundary.spacing import BoundarySpacing

    (tolerance,) = checks.lengths([tolerance], "tolerance", "fit_rod_types")
    spacing = BoundarySpacing(grid, surface)  # the grid's topology, once for every round
    history = []
    x, rods = np.asarray(grid.nodes, dtype=np.float64), np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
    lengths = rod_lengths(x, rods)
    still = np.sort(lengths[~spacing.touching])  # rods of inside nodes only: never moved
    before = _FitTypes.of(still, lengths[spacing.touching], spacing.kinds, tolerance)
    for _ in range(int(rounds)):
        aimed = _kept_nominals(before.count, before.nominal, before.boundary, max_types=max_types,
                               min_count=min_count)
        moved, _ = spacing.place(x, tolerance=tolerance, types=aimed)
        if moved is None:
            break
        after = _FitTypes.of(still, rod_lengths(moved, spacing.rods), spacing.kinds, tolerance)
        if len(after.nominal) >= len(before.nominal):
            break
        history.append({"types_before": len(before.nominal), "types_after": len(after.nominal),
                        "moved": before.retyped(after, tolerance), "aimed": int(len(aimed[0]) + len(aimed[1]))})
        x, before = moved, after  # the moved nodes' grouping is the next round's
    if not history:
        return grid, history
    return replace(grid, nodes=x, meta=dict(grid.meta)), history  # one grid, made at the end


@dataclass(frozen=True)
class _FitTypes:
    """:func:`rod_types`' grouping of a grid in a fit, kept as what the fit reads of it and found
    from the sorted lengths of the rods that never move (``still``, all interior) and the lengths
    of the rods at the boundary nodes (``moving``), so that a round costs what the boundary holds.

    Attributes: nominal, boundary, count (T,) as :class:`RodSchedule`'s; ``moving_type`` (M,) the
    type of each moving rod; ``still_starts`` (T_interior + 1,) where each interior type starts
    among the still lengths (their types, with no label each)."""

    nominal: np.ndarray
    boundary: np.ndarray
    count: np.ndarray
    moving_type: np.ndarray
    still_starts: np.ndarray

    @classmethod
    def of(cls, still: np.ndarray, moving: np.ndarray, kinds: np.ndarray, tolerance: float) -> _FitTypes:
        """The grouping of the sorted `still` (interior) lengths and the `moving` (M,) ones of
        `kinds` (M,) (0 interior, 1 boundary rod): the interior types, then the boundary ones."""
        moving_type = np.empty(len(moving), dtype=np.int64)
        kinds_types = []  # (nominal, count, starts among the still lengths) of each kind
        for kind, fixed in ((0, still), (1, still[:0])):
            members = np.flatnonzero(kinds == kind)
            members = members[np.argsort(moving[members])]
            values, starts, moving_starts = _greedy(fixed, moving[members], tolerance)
            offset = sum(len(v) for v, _, _ in kinds_types)
            moving_type[members] = np.repeat(np.arange(len(values)) + offset, np.diff(moving_starts))
            kinds_types.append((values, np.diff(starts) + np.diff(moving_starts), starts))
        (inner, inner_count, still_starts), (outer, outer_count, _) = kinds_types
        return cls(np.concatenate([inner, outer]), np.repeat([False, True], [len(inner), len(outer)]),
                   np.concatenate([inner_count, outer_count]), moving_type, still_starts)

    def retyped(self, after: _FitTypes, tolerance: float) -> int:
        """Rods whose type's nominal changes by more than `tolerance` from this grouping to
        `after`: the moving rods one by one, the still ones a stretch of the sorted lengths at a
        time (between any two starts of a type, before or after, every rod has the same two types)."""
        moving = np.abs(after.nominal[after.moving_type] - self.nominal[self.moving_type]) > tolerance
        cuts = distinct(np.concatenate([self.still_starts, after.still_starts]))
        begin, size = cuts[:-1], np.diff(cuts)
        was = self.nominal[np.searchsorted(self.still_starts, begin, side="right") - 1]
        now = after.nominal[np.searchsorted(after.still_starts, begin, side="right") - 1]
        return int(np.count_nonzero(moving) + size[np.abs(now - was) > tolerance].sum())
