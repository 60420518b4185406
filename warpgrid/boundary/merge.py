"""Merging the nodes of a cut grid that lie too close to a boundary node (see the notes of
:func:`~warpgrid.boundary.trim`, "Merging").

Pairs closer than ``merge R`` with a boundary node are contracted, shortest first, in rounds: a
contraction that would fold a face is refused (unless the fold is a rod across a concave corner,
which then goes), and what a round changed may let a refused one through in the next.
"""

from __future__ import annotations

import numpy as np

from ..geometry.vectors import norms
from .classify import BoundaryLoops
from .cut import FacePolygons, Nodes
from .faces import (
    Triangulations,
    area_below,
    clearly_convex,
    dedupe,
    dissolve,
    distinct,
    is_thin,
    sliver_chord,
    split_pinched,
)

__all__ = ["MAX_ROUNDS", "Merge"]

MAX_ROUNDS = 64
"""Rounds of contractions at most (each round takes every pair at most once; a few suffice)."""


class _NodeUnion:
    """Union-find over node ids whose roots are the surviving nodes; a merge attaches a root to
    another root, tentatively (a refused merge detaches it again).

    Boundary trimming's own copy (``warpgrid.geometry.merging`` will hold the shared one)."""

    def __init__(self, count: int):
        self.rep = np.arange(count)

    def find(self, v: int) -> int:
        while self.rep[v] != v:
            v = self.rep[v]
        return v

    def attach(self, child: int, root: int) -> None:
        self.rep[child] = root

    def detach(self, child: int) -> None:
        self.rep[child] = child

    def roots(self) -> np.ndarray:
        """(M,) the root of every node (compressing the paths in place; the array itself)."""
        while True:
            nxt = self.rep[self.rep]
            if np.array_equal(nxt, self.rep):
                return self.rep
            self.rep[:] = nxt


class _LazyIncidence:
    """Node -> a mutable collection of the ids (polygons, rods) at it, made on first use from a
    table of (id, node) pairs: merging touches the few nodes near the boundary, so only their
    collections are ever made (the table itself is one vectorised sort)."""

    def __init__(self, ids, nodes, count: int, make):
        order = np.argsort(nodes, kind="stable")
        self._ids = ids[order]
        self._start = np.searchsorted(nodes[order], np.arange(count + 1))
        self._made = {}
        self._make = make

    def __getitem__(self, v):
        got = self._made.get(v)
        if got is None:
            got = self._made[v] = self._make(self._ids[self._start[v] : self._start[v + 1]].tolist())
        return got

    def __setitem__(self, v, value):
        self._made[v] = value


def _polygon_incidence(faces: FacePolygons, count: int) -> _LazyIncidence:
    """Node -> set of the polygons through it."""
    W, width = faces.n_whole, faces.whole.shape[1]
    clipped = faces.polys[W:]
    ids = [np.repeat(np.arange(W), width)] + [np.full(len(poly), W + p) for p, poly in enumerate(clipped)]
    nodes = [faces.whole.ravel()] + [np.asarray(poly, dtype=np.int64) for poly in clipped]
    return _LazyIncidence(np.concatenate(ids), np.concatenate(nodes), count, set)


def _first_takers(pairs) -> np.ndarray:
    """(n,) bool: the pairs a round tries when it refuses none, each pair in turn whose nodes no
    earlier one took."""
    taken, out = set(), np.zeros(len(pairs), dtype=bool)
    for i, (u, v) in enumerate(pairs):
        if u not in taken and v not in taken:
            taken.update((u, v))
            out[i] = True
    return out


class Merge:
    """The merging of a cut grid's close nodes: its state and the contraction rounds.

    Parameters
    ----------
    nodes : Nodes
        The cut grid's nodes; ``pos``, ``bnd`` and ``is_corner`` change in place.
    faces : FacePolygons
        Its face polygons; the lists change in place (merged polygons, pieces appended).
    rods, flags : (K, 2) int64, (K,) bool
        Its rods and boundary-rod flags.
    face_normal : (F, 3) float64 or None
        Unit Newell normals of the input faces (for the whole ones).
    loops : BoundaryLoops
        Where a merged pair of boundary nodes is snapped back to.
    threshold : float
        [m]: pairs nearer than this are merged.
    tol_area : float
        [m^2]: zero area.
    width : int
        Vertices of a whole face (3 or 4).

    Attributes
    ----------
    union : _NodeUnion
        Node -> surviving node.
    removed : (K,) bool
        Rods removed (across a concave corner).
    alive : list of bool
        Polygons still there.
    touched : set of int
        Polygons a merge changed or made (the others are as :func:`~.cut.clip_faces` made them).
    merged : int
        Contractions done.
    triangulate : Triangulations
        The polygon triangulations asked for (with their answers).
    """

    def __init__(self, nodes: Nodes, faces: FacePolygons, rods, flags, face_normal, loops: BoundaryLoops,
                 threshold: float, tol_area: float, width: int):
        self.nodes, self.faces, self.rods, self.flags = nodes, faces, rods, flags
        self.face_normal, self.loops = face_normal, loops
        self.threshold, self.tol_area, self.width = threshold, tol_area, width
        self.triangulate = Triangulations(tol_area)
        M = len(nodes)
        self.union = _NodeUnion(M)
        self.incident = _polygon_incidence(faces, M)
        self.alive = [True] * len(faces.polys)
        self.node_rods = _LazyIncidence(np.repeat(np.arange(len(rods)), 2), rods.ravel(), M, list)
        self.removed = np.zeros(len(rods), dtype=bool)
        self.merged = 0
        self.refused = set()
        self._normal_lists = {}  # polygon -> its reference normal as a list (it never changes)
        # the polygons whose merge candidates are looked for: the clipped ones and the whole
        # faces at a boundary node; a merge adds those it changes (a node turned boundary node is
        # a merge's survivor, so its faces are among them)
        W = faces.n_whole
        at_boundary = nodes.bnd[faces.whole].any(axis=1) if W and width > 3 else np.zeros(W, dtype=bool)
        self.watch = set(np.flatnonzero(at_boundary).tolist()) | set(range(W, len(faces.polys)))
        self.touched = set()  # polygons a merge changed or made

    # ---- look-ups --------------------------------------------------------------------------------

    def ref_normal(self, p: int):
        """Reference normal of polygon p (a whole face: its own, computed on first use)."""
        normals = self.faces.normals
        if normals[p] is None:
            normals[p] = self.face_normal[self.faces.regular[p]]
        return normals[p]

    def ref_normal_list(self, p: int) -> list:
        """:meth:`ref_normal` as a list of floats (for the scalar tests of :meth:`_bad`), kept."""
        got = self._normal_lists.get(p)
        if got is None:
            got = self._normal_lists[p] = self.ref_normal(p).tolist()
        return got

    def rods_between(self, a: int, b: int) -> list[int]:
        """Indices of the live rods joining a and b (their current representatives)."""
        find = self.union.find
        return [k for k in self.node_rods[a] if not self.removed[k]
                and {find(int(self.rods[k, 0])), find(int(self.rods[k, 1]))} == {a, b}]

    def is_boundary_rod(self, a: int, b: int) -> bool:
        return any(self.flags[k] for k in self.rods_between(a, b))

    def candidates(self) -> list:
        """Merge candidates, sorted: (length, u, v) for rods and for two corners of one polygon (a
        corner node beside an inside node has no rod to it), with a boundary node, under the
        threshold."""
        pos, bnd, polys, regular = self.nodes.pos, self.nodes.bnd, self.faces.polys, self.faces.regular
        r = self.union.roots()[self.rods[~self.removed]]
        r = r[(r[:, 0] != r[:, 1]) & (bnd[r[:, 0]] | bnd[r[:, 1]])]  # measured at a boundary node only
        length = norms(pos[r[:, 1]] - pos[r[:, 0]])
        short = length < self.threshold
        out = list(zip(length[short].tolist(), r[short, 0].tolist(), r[short, 1].tolist(), strict=True))
        by_size = {}
        for p in self.watch:
            poly = polys[p]
            if self.alive[p] and len(poly) > 3 and (regular[p] < 0 or bnd[poly].any()):
                by_size.setdefault(len(poly), []).append(poly)
        for k, group in by_size.items():  # polygons of k corners at once
            ids = np.array(group, dtype=np.int64)
            pts = pos[ids]
            d = norms(pts[:, :, None] - pts[:, None, :])
            i, j = np.triu_indices(k, 2)  # corners that are no neighbours along the outline
            keep = ~((i == 0) & (j == k - 1))
            i, j = i[keep], j[keep]
            row, pair = np.nonzero((d[:, i, j] < self.threshold) & (bnd[ids[:, i]] | bnd[ids[:, j]]))
            i, j = i[pair], j[pair]
            out += zip(d[row, i, j].tolist(), ids[row, i].tolist(), ids[row, j].tolist(), strict=True)
        out.sort()
        return out

    def survivors(self, pairs, likely) -> tuple:
        """(survivor, other, target position, pending) of each pair (u, v), arrays: an input node
        survives before a corner before any other (then the lower id); a corner never moves, an
        inside node snaps onto the boundary node, two boundary nodes meet at :meth:`meeting`.

        A round's pairs at once: a pair is only tried while neither of its nodes has merged in the
        round, so their flags and positions are still the round's. Two boundary nodes' meeting
        points are found for the ``likely`` pairs (bool) in one boundary query; for the others
        (``pending``, tried only where a refusal lets them through) when they are tried."""
        orig, corner, bnd, pos = self.nodes.orig, self.nodes.is_corner, self.nodes.bnd, self.nodes.pos
        u, v = (np.array([pair[i] for pair in pairs], dtype=np.int64).reshape(-1) for i in (0, 1))
        keep_u = (orig[u] > orig[v]) | ((orig[u] == orig[v]) & ((corner[u] > corner[v])
                                                               | ((corner[u] == corner[v]) & (u <= v))))
        s, o = np.where(keep_u, u, v), np.where(keep_u, v, u)
        target = np.where((corner[s] | (bnd[s] & ~corner[o]))[:, None], pos[s], pos[o])
        meet = bnd[s] & bnd[o] & ~corner[s] & ~corner[o]
        now = meet & likely
        if now.any():
            target[now] = self.meeting(s[now], o[now])
        return s, o, target, meet & ~likely

    def meeting(self, s, o) -> np.ndarray:
        """(n, 3) where boundary nodes s and o (n,) meet: their midpoint snapped onto the boundary."""
        pos = self.nodes.pos
        return self.loops.nearest(0.5 * (pos[s] + pos[o]))[3]

    # ---- one contraction -------------------------------------------------------------------------

    def _bad(self, p: int, ids, s: int, s_bnd: bool, old) -> bool:
        """Polygon piece ``ids`` of polygon p after merging into s (moved from ``old``) would be wrong."""
        pos, bnd = self.nodes.pos, self.nodes.bnd
        on_boundary = all(s_bnd if w == s else bnd[w] for w in ids)
        plain = len(ids) <= 4 and distinct(ids)
        if plain and not on_boundary:  # a triangle wrong only when folded, a convex quad never: told cheaply
            points, normal = pos.take(ids, axis=0).tolist(), self.ref_normal_list(p)
            told = area_below(points, normal, -self.tol_area) if len(ids) == 3 else \
                (False if clearly_convex(points, normal, 2.0 * self.tol_area) else None)
            if told is not None:
                return told
        seen = self.triangulate.polygon(ids, pos, self.ref_normal(p))
        area = seen.area
        if on_boundary and is_thin(ids, pos, area):
            # a sliver between boundary chords goes at the end, unless it folds back
            return sliver_chord(ids, pos, loose=True) is None
        # folding a face is refused; a sliver (already degenerate, e.g. between a node on the
        # boundary and its coincident crossing) may stay so until it collapses. A triangle of
        # positive area always triangulates, and whether p did before is asked last (rarely).
        return area < -self.tol_area or (area > self.tol_area and not (plain and len(ids) == 3)
                                         and self.triangulate.triangles(seen, ids) is None
                                         and self._triangulated(p, s, old))

    def _triangulated(self, p: int, s: int, old) -> bool:
        """Polygon p triangulated before the merge moved s from ``old``."""
        pos = self.nodes.pos
        now = pos[s].copy()
        pos[s] = old
        got = self.triangulate(self.faces.polys[p], pos, self.ref_normal(p)) is not None
        pos[s] = now
        return got

    def _judge(self, affected, s: int, s_bnd: bool, old, new_polys: dict):
        """The rods to dissolve for the merge into s (repairing ``new_polys`` in place), or None
        when it must be refused."""
        dissolved = []
        for p in affected:
            if not any(self._bad(p, ids, s, s_bnd, old) for ids in new_polys[p]):
                continue
            fix = dissolve(p, new_polys, self.nodes.pos, self.ref_normal(p), self.tol_area,
                           self.is_boundary_rod) if len(new_polys[p]) == 1 else None
            if fix is None:
                return None
            q, union, edge = fix
            new_polys[p], new_polys[q] = [union], []
            dissolved.append(edge)
        return dissolved

    def _commit(self, s: int, o: int, new_polys: dict, dissolved) -> None:
        nodes, faces = self.nodes, self.faces
        for a, b in dissolved:  # the rod across a concave corner goes
            self.removed[self.rods_between(a, b)] = True
        nodes.bnd[s] = nodes.bnd[s] or nodes.bnd[o]
        nodes.is_corner[s] = nodes.is_corner[s] or nodes.is_corner[o]
        self.incident[s] |= self.incident[o]
        self.watch.update(new_polys)
        self.touched.update(new_polys)
        for p, pieces in new_polys.items():
            if not pieces:
                self.alive[p] = False
                continue
            if faces.regular[p] >= 0 and (len(pieces) > 1 or len(pieces[0]) != self.width):
                faces.normals[p] = self.ref_normal(p)
                faces.regular[p] = -1
            faces.polys[p] = pieces[0]
            for extra in pieces[1:]:
                faces.polys.append(extra)
                faces.normals.append(faces.normals[p])
                faces.regular.append(-1)
                self.alive.append(True)
                self.watch.add(len(faces.polys) - 1)
                self.touched.add(len(faces.polys) - 1)
                for w in extra:
                    self.incident[w].add(len(faces.polys) - 1)

    def contract(self, s: int, o: int, target) -> bool:
        """Merge o into s at ``target`` (:meth:`survivors`) if no face folds (or only rods across a
        concave corner must go)."""
        pos, bnd = self.nodes.pos, self.nodes.bnd
        old = pos[s].copy()
        affected = sorted(p for p in self.incident[s] | self.incident[o] if self.alive[p])
        polys = self.faces.polys
        pos[s] = target
        self.union.attach(o, s)  # tentatively, so rod look-ups see the merge; undone if refused
        self.node_rods[s] += self.node_rods[o]
        s_bnd = bool(bnd[s] or bnd[o])
        new_polys = {p: split_pinched(dedupe([s if w == o else w for w in polys[p]]), s) for p in affected}
        dissolved = self._judge(affected, s, s_bnd, old, new_polys)
        if dissolved is None:
            pos[s] = old
            self.union.detach(o)
            del self.node_rods[s][len(self.node_rods[s]) - len(self.node_rods[o]) :]
            return False
        self._commit(s, o, new_polys, dissolved)
        return True

    def run(self) -> None:
        """Contract the candidates, shortest first, round after round until nothing changes."""
        for _ in range(MAX_ROUNDS):
            touched, changed = set(), False
            self.refused.clear()  # what other merges changed may let a refused one through now
            pairs = [(u, v) for _, u, v in self.candidates()]
            s, o, target, pending = self.survivors(pairs, _first_takers(pairs))
            for i, (u, v) in enumerate(pairs):
                if u in touched or v in touched or (min(u, v), max(u, v)) in self.refused:
                    continue
                if pending[i]:
                    target[i] = self.meeting(s[i : i + 1], o[i : i + 1])[0]
                if not self.contract(int(s[i]), int(o[i]), target[i]):
                    self.refused.add((min(u, v), max(u, v)))
                    continue
                touched.update((u, v))
                self.merged += 1
                changed = True
            if not changed:
                break
