"""trim()'s merging: boundary nodes closer than merge R to a neighbour are contracted."""

import copy

import numpy as np
from boundary_cases import R, check_trimmed, surface_named
from lattices import quad_lattice, tri_lattice

import warpgrid.boundary.trimming as trimming
from warpgrid.boundary import trim
from warpgrid.boundary.classify import BoundaryLoops
from warpgrid.boundary.faces import dedupe, is_thin, project, sliver_chord, split_pinched, triangulate_ids
from warpgrid.boundary.merge import MAX_ROUNDS, Merge
from warpgrid.geometry.vectors import norms


def test_merge_zero_keeps_short_rods_and_merge_removes_them():
    surface = surface_named("square")
    grid = tri_lattice(8.0, 17.0, (0.13, 0.29))
    raw = trim(grid, surface, merge=0.0)
    merged = trim(grid, surface, merge=0.3)
    short = raw.rod_lengths < 0.3 * R
    assert short.any() and raw.rod_lengths.min() >= 1e-4 * R  # short, not coincident
    assert merged.rod_lengths.min() >= 0.3 * R
    assert raw.meta["trim"]["merged"] < merged.meta["trim"]["merged"]
    assert len(raw.nodes) > len(merged.nodes)
    # both are valid trimmed grids of the same area
    for out, merge in ((raw, 0.0), (merged, 0.3)):
        check_trimmed(out, grid, surface, merge=merge)


def test_merge_snaps_inside_nodes_onto_the_boundary():
    # nodes 0.1 R inside the edge x = 5 of the square: their rods cross the edge 0.1 R away, so
    # the nodes move onto the edge (keeping index order, lattice and round)
    surface = surface_named("square")
    grid = quad_lattice(8.0, 0.0, (-0.1, 0.37))
    out = trim(grid, surface, merge=0.3)
    on_edge = np.abs(out.nodes[:, 0] - 5.0) < 1e-12
    assert on_edge.sum() > 5 and np.all(out.rounds[on_edge & (np.abs(out.nodes[:, 1]) < 4.5)] == 1)
    assert not np.any((out.nodes[:, 0] > 4.85) & ~on_edge)
    check_trimmed(out, grid, surface)


def test_concave_corner():
    # an inside node just below the hole's edge, its rod to a neighbour passing the hole's corner:
    # snapped onto the edge, that rod would cut across the corner, so it goes and its two faces
    # become one polygon
    surface = surface_named("holed")
    grid = tri_lattice(9.0, -8.624018101120484, (-0.211, -0.535))
    out = trim(grid, surface)
    assert out.meta["trim"]["removed_rods"] >= 1
    check_trimmed(out, grid, surface)


class _PlainMerge(Merge):
    """The merge done plainly, pair by pair: each survivor and target found on its own at its
    contraction, and every affected polygon's triangulability before the merge asked for."""

    def run(self):
        self.tried = 0
        for _ in range(MAX_ROUNDS):
            touched, changed = set(), False
            self.refused.clear()
            for _, u, v in self.candidates():
                if u in touched or v in touched or (min(u, v), max(u, v)) in self.refused:
                    continue
                self.tried += 1
                if not self.contract(*self._survivor(u, v)):
                    self.refused.add((min(u, v), max(u, v)))
                    continue
                touched.update((u, v))
                self.merged += 1
                changed = True
            if not changed:
                break

    def _survivor(self, u, v):
        orig, corner, bnd, pos = self.nodes.orig, self.nodes.is_corner, self.nodes.bnd, self.nodes.pos
        s, o = (u, v) if (orig[u], corner[u], -u) >= (orig[v], corner[v], -v) else (v, u)
        if corner[s] or corner[o]:
            return s, o, pos[s] if corner[s] else pos[o]
        if bnd[s] and bnd[o]:
            return s, o, self.loops.nearest(0.5 * (pos[s] + pos[o]))[3][0]
        return s, o, pos[s] if bnd[s] else pos[o]

    def contract(self, s, o, target):
        pos, bnd, polys = self.nodes.pos, self.nodes.bnd, self.faces.polys
        old = pos[s].copy()
        affected = sorted(p for p in self.incident[s] | self.incident[o] if self.alive[p])
        before = {p: triangulate_ids(polys[p], pos, self.ref_normal(p), self.tol_area) is not None for p in affected}
        pos[s] = target
        self.union.attach(o, s)
        self.node_rods[s] += self.node_rods[o]
        new_polys = {p: split_pinched(dedupe([s if w == o else w for w in polys[p]]), s) for p in affected}
        dissolved = self._judge(affected, s, bool(bnd[s] or bnd[o]), before, new_polys)
        if dissolved is None:
            pos[s] = old
            self.union.detach(o)
            del self.node_rods[s][len(self.node_rods[s]) - len(self.node_rods[o]) :]
            return False
        self._commit(s, o, new_polys, dissolved)
        return True

    def _bad(self, p, ids, s, s_bnd, before):
        pos, bnd = self.nodes.pos, self.nodes.bnd
        area = project(ids, pos, self.ref_normal(p))[1]
        if all(s_bnd if w == s else bnd[w] for w in ids) and is_thin(ids, pos, area):
            return sliver_chord(ids, pos, loose=True) is None
        return area < -self.tol_area or (area > self.tol_area and before[p]
                                         and triangulate_ids(ids, pos, self.ref_normal(p), self.tol_area) is None)


def _merge_state(m):
    n, f = m.nodes, m.faces
    return (n.pos.tobytes(), n.bnd.tobytes(), n.is_corner.tobytes(), f.polys, f.regular,
            [None if x is None else np.asarray(x).tobytes() for x in f.normals], m.union.roots().tolist(),
            m.removed.tolist(), m.alive, sorted(m.touched), m.merged)


# (surface, lattice, merge, angle, offset): refusals, rods removed across a concave corner (tri
# and quad faces), and boundary nodes meeting on a curved boundary
MERGE_CASES = [("holed", tri_lattice, 0.45, 62.22, (-0.32, -0.10)), ("holed", tri_lattice, 0.3, 14.81, (-0.12, -0.18)),
               ("holed", quad_lattice, 0.45, 9.88, (-0.3, -0.22)), ("disc", tri_lattice, 0.45, 17.0, (0.1, 0.2)),
               ("disc", quad_lattice, 0.45, 40.0, (0.3, -0.1))]


def _copied(args):
    """A deep copy of a Merge's arguments but their boundary loops, a read-only query object
    (its segment index holds a Warp device, which does not copy): both merges share them."""
    return copy.deepcopy(args, memo={id(a): a for a in args if isinstance(a, BoundaryLoops)})


def test_merge_decides_as_the_plain_pair_by_pair_merge(monkeypatch):
    # the batched survivors (a round's boundary queries at once), triangles and convex quads told
    # from cross products, and the triangulability before asked only where it matters give the
    # same merge as the plain one, refusals and repairs included
    captured = []

    class Recording(Merge):
        def __init__(self, *args):
            captured.append(_copied(args))
            super().__init__(*args)

    monkeypatch.setattr(trimming, "Merge", Recording)
    removed = 0
    for name, lattice, merge, angle, offset in MERGE_CASES:
        removed += trim(lattice(9.0, angle, offset), surface_named(name), merge=merge).meta["trim"]["removed_rods"]
    tried = refused = 0
    for args in captured:
        fast, plain = Merge(*_copied(args)), _PlainMerge(*_copied(args))
        fast.run()
        plain.run()
        assert _merge_state(fast) == _merge_state(plain)
        tried, refused = tried + plain.tried, refused + plain.tried - plain.merged
    assert tried > 200 and refused >= 2 and removed >= 3


def test_survivors_at_once_are_the_plain_ones(monkeypatch):
    # pairs of boundary nodes, corners and inside nodes of a holed square's cut grid, their meeting
    # points found at once (likely) or one by one (pending) as the plain rule finds them
    captured = []
    monkeypatch.setattr(trimming.Merge, "run", lambda self: captured.append(self))
    trim(tri_lattice(9.0, 17.0, (0.1, 0.2)), surface_named("holed"), merge=0.3)
    merge = captured[0]
    rng = np.random.default_rng(5)
    bnd = np.flatnonzero(merge.nodes.bnd)
    pairs = [tuple(int(w) for w in rng.choice(bnd, 2, replace=False)) for _ in range(300)]
    pairs += [tuple(int(w) for w in rng.choice(len(merge.nodes), 2, replace=False)) for _ in range(300)]
    plain = [_PlainMerge._survivor(merge, u, v) for u, v in pairs]
    assert merge.nodes.is_corner[[p[1] for p in plain]].any()
    for likely in (np.ones(len(pairs), dtype=bool), rng.random(len(pairs)) < 0.5):
        s, o, target, pending = merge.survivors(pairs, likely)
        for i in np.flatnonzero(pending):
            target[i] = merge.meeting(s[i : i + 1], o[i : i + 1])[0]
        assert s.tolist() == [p[0] for p in plain] and o.tolist() == [p[1] for p in plain]
        assert target.tobytes() == np.array([p[2] for p in plain]).tobytes()


def test_bad_asks_whether_the_polygon_triangulated_only_where_it_matters(monkeypatch):
    # a contraction's verdict on each piece (folded, sliver, no longer triangulable) as the plain
    # rule gives it from the projections, with the polygon's triangulability before the merge at
    # hand: pieces (quads, triangles) of faces folded at random, before and after a node moves
    captured = []
    monkeypatch.setattr(trimming.Merge, "run", lambda self: captured.append(self))
    trim(quad_lattice(9.0, 9.88, (-0.3, -0.22)), surface_named("holed"), merge=0.45)
    merge = captured[0]
    pos, bnd, polys = merge.nodes.pos, merge.nodes.bnd, merge.faces.polys
    rng = np.random.default_rng(11)
    pos[:, :2] += rng.normal(0.0, 0.15 * R, (len(pos), 2))
    seen = set()
    for p in rng.choice(len(polys), 600):
        p = int(p)
        s, o = (int(w) for w in rng.choice(polys[p], 2, replace=False))
        before = {p: triangulate_ids(polys[p], pos, merge.ref_normal(p), merge.tol_area) is not None}
        old = pos[s].copy()
        pos[s, :2] += rng.normal(0.0, 0.5 * R, 2)
        for ids in split_pinched(dedupe([s if w == o else w for w in polys[p]]), s):
            s_bnd = bool(bnd[s] or bnd[o])
            plain = _PlainMerge._bad(merge, p, ids, s, s_bnd, before)
            assert merge._bad(p, ids, s, s_bnd, old) == plain
            assert pos[s].tobytes() != old.tobytes()  # left as it was
            fails = triangulate_ids(ids, pos, merge.ref_normal(p), merge.tol_area) is None
            seen.add((before[p], fails, plain))
        pos[s] = old
    assert {(True, True, True), (False, True, False), (True, False, False)} <= seen


def _plain_candidates(m):
    """Merge.candidates written plainly: every live rod (b - a), then every pair of corners that
    are no neighbours of a watched polygon (a - b), one at a time, kept under the threshold with a
    boundary node."""
    pos, bnd, roots, polys = m.nodes.pos, m.nodes.bnd, m.union.roots(), m.faces.polys
    out = []
    for k in np.flatnonzero(~m.removed):
        a, b = (int(w) for w in roots[m.rods[k]])
        d = float(norms((pos[b] - pos[a])[None])[0])
        if a != b and d < m.threshold and (bnd[a] or bnd[b]):
            out.append((d, a, b))
    for p in m.watch:
        poly = polys[p]
        if m.alive[p] and len(poly) > 3 and (m.faces.regular[p] < 0 or bnd[poly].any()):
            k = len(poly)
            for a, b in [(poly[i], poly[j]) for i in range(k) for j in range(i + 2, k) if (i, j) != (0, k - 1)]:
                d = float(norms((pos[a] - pos[b])[None])[0])
                if d < m.threshold and (bnd[a] or bnd[b]):
                    out.append((d, a, b))
    return sorted(out)


def test_candidates_are_the_plain_ones(monkeypatch):
    # at every round of the merges of the cases, the rods measured at a boundary node only and the
    # polygons' corner pairs at once give the plain candidates
    calls = []
    candidates = Merge.candidates

    def checked(self):
        got = candidates(self)
        assert got == _plain_candidates(self)
        calls.append(len(got))
        return got

    monkeypatch.setattr(Merge, "candidates", checked)
    for name, lattice, merge, angle, offset in MERGE_CASES:
        trim(lattice(9.0, angle, offset), surface_named(name), merge=merge)
    assert len(calls) > 2 * len(MERGE_CASES) and sum(calls) > 200 and calls.count(0) >= len(MERGE_CASES)
