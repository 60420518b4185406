"""Seams: where parts of a front met, the gap between them closed by a band of triangles.

A front that wraps round a hole, CBPM quadrants that meet where a section shrinks, or two CBPM
patches meet each other. The growth stops the nodes that would collide (``fronts.meeting``) and
remembers where (the meeting *sites*); :func:`close_seams` then closes the gap left between the
two stopped fronts, locally, the way advancing-front meshers do (Netgen, gmsh's frontal
algorithms): the grid's free edges near the sites are a front, and the corner of smallest angle is
closed first, by a triangle across it (angle under ``CLOSE_ANGLE``), by two triangles to a new node
on its bisector (under ``BISECT_ANGLE``) or by one triangle on its next edge to a node across the
gap (an existing front node within reach, else a new one). A gap zips up from its narrow end, and
a new row of nodes appears only where it is too wide for one rod. New nodes are then relaxed
towards rods of length R with the lattice held fixed: the regular grid stays regular up to the
seam.

A seam is a band, not a filler: a new node goes only into a gap (grid nodes on opposite sides of
it, the nearer within ``SEAM_WIDTH R``) and a triangle only into the uncovered angle at each of its
corners on the front. Where a gap is too wide, it stays open and is reported
(``meta["seam_gaps"]``), for another patch or the user.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from ..arrays import distinct
from ..boundary import inside
from ..geometry.distance import near_any
from ..geometry.merging import connected_components
from ..grid import Grid
from .fronts import surface_normals

__all__ = ["SEAM_ROUND", "SEAM_WIDTH", "close_seams", "gap_report", "seam_report"]

SEAM_ROUND = -2
"""``Grid.rounds`` of the nodes a seam adds (trimming's nodes have -1)."""

SITE_REACH = 3.0
"""Times R: the grid's free edges this near a meeting site belong to its seam's front."""

SEAM_WIDTH = 1.75
"""Times R: a seam's new node lies at most this far from the grid grown before it, so a seam is a
band: a gap up to about 4 R wide closes (up to four rows of triangles); a wider one stays open and
is reported (``meta["seam_gaps"]``) rather than filled with poor triangles."""

GAP_ANGLE = 160.0
"""Degrees: a seam's new node needs grid nodes on opposite sides of it, one within
``SEAM_WIDTH R`` and one within twice that, seen from it more than this apart (along a straight
edge of the grid they are at most 151 degrees apart), so a seam fills gaps, never a fringe along
the grid's edge."""


CLOSE_ANGLE = 80.0
"""Degrees: a front corner sharper than this is closed by one triangle across it."""

BISECT_ANGLE = 145.0
"""Degrees: a corner under this (and over ``CLOSE_ANGLE``) gets a node on its bisector."""

SHORT_CLOSE = 1.35
"""Times R: a corner under ``BISECT_ANGLE`` whose two ends are this close is closed too (a new node
there would make short rods)."""

REUSE = 0.8
"""Times R: a front node this near the ideal new node is used instead of a new one."""

MIN_SPACING = 0.55
"""Times R: a new node keeps this far from every front node."""

MIN_ANGLE = 15.0
"""Degrees: no seam triangle has a smaller angle."""

SECTOR_SLACK = 0.5
"""Degrees: a triangle's side may lie this far outside the uncovered angle at its front corner."""

LONGEST = 1.5
"""Times R: no seam rod is longer."""

OUTSIDE = 1.0
"""Times R: new nodes lie inside the true surface or at most this far beyond its boundary (the
trimming cuts the seam there)."""

RELAX_ITERATIONS = 30


def close_seams(grid: Grid, surface, truth, sites: np.ndarray) -> Grid:
    """``grid`` with the gaps near the meeting ``sites`` closed by seams.

    Parameters
    ----------
    grid : Grid
        The grown grid (world coordinates), faces counter-clockwise seen from the surface normal.
    surface : Surface
        The surface it grew on (new nodes are pulled onto it).
    truth : Surface
        The true surface: new nodes stay inside it or within ``OUTSIDE R`` of its boundary.
    sites : (S, 3) float
        Where parts of the front met [m] (the positions of the nodes stopped there).

    Returns
    -------
    Grid
        The grid with the seams' nodes (``rounds`` ``SEAM_ROUND``, lattice coordinates of the
        nearest old node), rods (rest R) and ``seam_faces``; ``meta["seams"]`` from
        :func:`seam_report`, ``meta["seam_gaps"]`` the places on the true surface where a seam
        would have put a node outside every gap narrow enough to close (:func:`gap_report`; empty
        when every gap closed).
        ``grid`` itself when there is nothing to close.
    """
    sites = np.asarray(sites, dtype=np.float64).reshape(-1, 3)
    if not len(sites) or not len(grid.faces):
        return grid
    front = _Front(grid, surface, truth, sites)
    front.advance()
    gaps = gap_report(np.array(front.refused).reshape(-1, 3), grid.R)
    out = grid
    if front.faces:
        front.relax()
        out = front.grid()
    out.meta["seam_gaps"] = gaps
    return out


def gap_report(points: np.ndarray, R: float) -> list[dict]:
    """The gaps a seam left open: ``points`` (P, 3) [m], where it would have put nodes outside every
    gap narrow enough to close, grouped (points within 2 R are one gap); per gap its ``centre``
    and ``extent`` [m] and how many ``places`` it holds."""
    if not len(points):
        return []
    close = np.linalg.norm(points[:, None] - points[None], axis=2) < 2.0 * R
    label = connected_components(len(points), np.argwhere(np.triu(close, 1)))
    out = []
    for c in distinct(label):
        x = points[label == c]
        out.append({"centre": [float(v) for v in x.mean(axis=0)], "extent": [float(v) for v in np.ptp(x, axis=0)],
                    "places": int(len(x))})
    return out


def seam_report(grid: Grid) -> list[dict]:
    """One entry per seam (a connected set of seam faces): where it is (``centre`` and ``extent``
    [m], world), its ``faces``, ``new_nodes`` (nodes the seam added), ``irregular_nodes`` (seam
    nodes off the boundary whose valence differs from the lattice's interior valence: 6 or 4),
    ``rods`` (the rods along its faces), ``rod_range`` ([shortest, longest] of them [m]) and
    ``rod_range_R`` (the same in units of R)."""
    tris = grid.seam_faces
    if not len(tris):
        return []
    label = _components(tris, len(grid.nodes))
    regular = 4 if grid.faces.ndim == 2 and grid.faces.shape[1] == 4 else 6
    valence = grid.valence()
    on_boundary = np.zeros(len(grid.nodes), dtype=bool)
    on_boundary[grid.rods[grid.boundary_rods].ravel()] = True
    ends = np.sort(grid.rods, axis=1)
    out = []
    for c in distinct(label):
        faces = tris[label == c]
        nodes = distinct(faces)
        x = grid.nodes[nodes]
        sides = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        rods = _rows_in(ends, sides)
        lengths = np.linalg.norm(grid.nodes[ends[rods, 1]] - grid.nodes[ends[rods, 0]], axis=1)
        out.append({
            "centre": [float(v) for v in x.mean(axis=0)],
            "extent": [float(v) for v in np.ptp(x, axis=0)],
            "faces": int(len(faces)),
            "new_nodes": int(np.count_nonzero(grid.rounds[nodes] == SEAM_ROUND)),
            "irregular_nodes": int(np.count_nonzero((valence[nodes] != regular) & ~on_boundary[nodes])),
            "rods": int(len(lengths)),
            "rod_range": [float(lengths.min()), float(lengths.max())] if len(lengths) else [0.0, 0.0],
            "rod_range_R": ([float(lengths.min() / grid.R), float(lengths.max() / grid.R)]
                            if len(lengths) else [0.0, 0.0]),
        })
    return out


def _components(tris: np.ndarray, count: int) -> np.ndarray:
    """(T,) a label per triangle, the same for triangles connected through shared nodes."""
    return connected_components(count, np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]]]))[tris[:, 0]]


def _rows_in(rows: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``rows`` (E, 2) that occur in ``wanted`` (W, 2), both sorted pairs."""
    m = int(max(rows.max(initial=0), wanted.max(initial=0))) + 1
    key, want = rows[:, 0] * m + rows[:, 1], distinct(wanted[:, 0] * m + wanted[:, 1])
    return np.flatnonzero(np.isin(key, want))


class _Front:
    """The advancing front of one :func:`close_seams`: node positions and normals, the free
    (boundary) half-edges with the uncovered side on their right, and the faces added."""

    def __init__(self, grid: Grid, surface, truth, sites: np.ndarray):
        self.grid0, self.surface, self.truth, self.R = grid, surface, truth, float(grid.R)
        self.x = [p for p in grid.nodes]
        self.n_old = len(grid.nodes)
        self.out: dict[int, set] = {}
        self.into: dict[int, set] = {}
        for a, b in _free_edges(grid.faces, self.n_old).tolist():
            self.out.setdefault(a, set()).add(b)
            self.into.setdefault(b, set()).add(a)
        vertices = np.array(sorted(self.out), dtype=np.int64)
        near = near_any(grid.nodes[vertices], sites, SITE_REACH * self.R) if len(vertices) else vertices
        self.active = set(vertices[near].tolist())
        self.normal = dict(zip(vertices.tolist(), surface_normals(surface, grid.nodes[vertices]))) if len(
            vertices) else {}
        self.cell = 2.0 * self.R
        self.cells: dict[tuple, set] = {}
        for v in self.out:
            self._index(v)
        # the grid's nodes a seam node may lean on (those of its faces), in cells of the reach of
        # the gap test
        self.old_cell = 2.0 * SEAM_WIDTH * self.R
        self.old_cells: dict[tuple, list] = {}
        on_faces = distinct(grid.faces)
        reach = (SITE_REACH + 2.0 * SEAM_WIDTH) * self.R
        for v in on_faces[near_any(grid.nodes[on_faces], sites, reach)].tolist():
            self.old_cells.setdefault(_cell(grid.nodes[v], self.old_cell), []).append(v)
        self.refused: list[np.ndarray] = []  # where a node would lie outside every gap (on the true surface)
        self.faces: list[tuple[int, int, int]] = []
        self.version: dict[int, int] = {}
        self.heap: list = []

    # ---- bookkeeping ---------------------------------------------------------------------------

    def _key(self, p) -> tuple:
        return _cell(p, self.cell)

    def _index(self, v: int):
        self.cells.setdefault(self._key(self.x[v]), set()).add(v)

    def _nearby(self, p, radius: float) -> list[int]:
        """Front nodes within ``radius`` (<= cell) of p."""
        return [v for v in _around(self.cells, self._key(p))
                if (self.out.get(v) or self.into.get(v)) and np.linalg.norm(self.x[v] - p) < radius]

    def _in_gap(self, p, normal) -> bool:
        """Whether p lies in a gap of the grid: grid nodes on opposite sides of it (``GAP_ANGLE``
        in the tangent plane of ``normal``), one within ``SEAM_WIDTH R``, the other within twice
        that."""
        ids = np.array(list(_around(self.old_cells, _cell(p, self.old_cell))), dtype=np.int64)
        d = self.grid0.nodes[ids] - p
        d -= np.outer(d @ normal, normal)
        length = np.linalg.norm(d, axis=1)
        near, reach = length < SEAM_WIDTH * self.R, (length < 2.0 * SEAM_WIDTH * self.R) & (length > 0.0)
        if not near.any():
            return False
        u = d[reach] / length[reach, None]
        cos = (d[near] / np.maximum(length[near, None], 1e-300)) @ u.T
        return bool((cos < np.cos(np.radians(GAP_ANGLE))).any())

    def _corner(self, v: int):
        """(u, w) of a front node with one edge in and one out, else None."""
        i, o = self.into.get(v, ()), self.out.get(v, ())
        if len(i) != 1 or len(o) != 1:
            return None
        return next(iter(i)), next(iter(o))

    def _push(self, v: int):
        if v not in self.active:
            return
        self.version[v] = self.version.get(v, 0) + 1
        corner = self._corner(v)
        if corner is not None:
            heapq.heappush(self.heap, (self._angle(corner[0], v, corner[1]), v, self.version[v]))

    def _angle(self, u: int, v: int, w: int) -> float:
        """The uncovered angle at front corner u -> v -> w [degrees], in [0, 360)."""
        n = self.normal[v]
        d1, d2 = self.x[u] - self.x[v], self.x[w] - self.x[v]
        d1, d2 = d1 - (d1 @ n) * n, d2 - (d2 @ n) * n
        return math.degrees(math.atan2(-float(np.cross(d2, d1) @ n), float(d2 @ d1))) % 360.0

    # ---- the advance ---------------------------------------------------------------------------

    def advance(self):
        """Close front corners, smallest angle first, until none near a site can be closed."""
        for v in sorted(self.active):
            self._push(v)
        steps = 0
        while self.heap and steps < 50 * (len(self.active) + 10):
            angle, v, version = heapq.heappop(self.heap)
            if self.version.get(v) != version or self._corner(v) is None:
                continue
            steps += 1
            u, w = self._corner(v)
            if angle < CLOSE_ANGLE or (angle < BISECT_ANGLE and self._dist(u, w) < SHORT_CLOSE * self.R):
                self._try([(v, u, w)])
            elif angle < BISECT_ANGLE:
                self._bisect(u, v, w, angle)
            else:
                self._across(v, w)

    def _dist(self, a: int, b: int) -> float:
        return float(np.linalg.norm(self.x[a] - self.x[b]))

    def _bisect(self, u: int, v: int, w: int, angle: float):
        """Two triangles u-v-p, v-w-p to a node p on the bisector of corner u -> v -> w."""
        n = self.normal[v]
        d2 = self.x[w] - self.x[v]
        d2 = d2 - (d2 @ n) * n
        d2 /= max(np.linalg.norm(d2), 1e-12)
        half = math.radians(angle / 2.0)
        # rotate the outgoing edge clockwise about n by half the angle, into the uncovered side
        direction = math.cos(half) * d2 - math.sin(half) * np.cross(n, d2)
        length = 0.5 * (self._dist(u, v) + self._dist(v, w))
        self._place(self.x[v] + length * direction, lambda p: [(v, u, p), (v, p, w)], (u, v, w))

    def _across(self, v: int, w: int):
        """One triangle on front edge v -> w, to a node across the gap."""
        n = 0.5 * (self.normal[v] + self.normal[w])
        d = self.x[w] - self.x[v]
        length = float(np.linalg.norm(d))
        right = np.cross(d / max(length, 1e-12), n)
        right /= max(np.linalg.norm(right), 1e-12)
        height = math.sqrt(max(self.R ** 2 - 0.25 * length ** 2, 0.25 * self.R ** 2))
        self._place(0.5 * (self.x[v] + self.x[w]) + height * right, lambda p: [(w, v, p)], (v, w))

    def _place(self, ideal: np.ndarray, make, used):
        """Add the faces ``make(p)`` for p a front node near ``ideal`` (the nearest valid one), else
        a new node there, pulled onto the surface; nothing where neither is valid."""
        near = [q for q in self._nearby(ideal, REUSE * self.R) if q not in used]
        for q in sorted(near, key=lambda q: float(np.linalg.norm(self.x[q] - ideal))):
            if q in self.normal and self._try(make(q)):
                return
        p = self._new_node(ideal)
        if p is not None and not self._try(make(p)):
            self._drop_new(p)

    def _new_node(self, ideal: np.ndarray) -> int | None:
        """A new node at ``ideal`` pulled onto the surface, or None where it lands off the surface,
        too far beyond the true boundary or too near a front node."""
        closest, dist, face = self.surface.closest_point(ideal[None])
        p = closest[0]
        if face[0] < 0 or dist[0] > 0.5 * self.R or self.surface.distance_to_boundary(p[None])[0] < 1e-3 * self.R:
            return None
        beyond = not inside(p[None], self.truth, self.R)[0]
        if beyond and self.truth.distance_to_boundary(p[None])[0] > OUTSIDE * self.R:
            return None
        if self._nearby(p, MIN_SPACING * self.R):
            return None
        normal = surface_normals(self.surface, p[None])[0]
        if not self._in_gap(p, normal):
            if not beyond:  # beyond the boundary the trimming cuts the grid anyway
                self.refused.append(p)
            return None
        i = len(self.x)
        self.x.append(p)
        self.normal[i] = normal
        self.active.add(i)
        return i

    def _drop_new(self, p: int):
        """Forget a new node no face took (the last one made)."""
        self.active.discard(p)
        self.normal.pop(p)
        self.x.pop()

    def _try(self, tris) -> bool:
        """Add triangles ``tris`` (counter-clockwise) if all are valid; True if added."""
        if not all(self._valid(t) for t in tris):
            return False
        for t in tris:
            self._add_face(t)
        return True

    def _add_face(self, tri):
        self.faces.append(tuple(tri))
        touched = set(tri)
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            if a in self.out.get(b, ()):  # the twin is a front edge: both are inside now
                self.out[b].discard(a)
                self.into[a].discard(b)
            else:
                self.out.setdefault(a, set()).add(b)
                self.into.setdefault(b, set()).add(a)
        for v in touched:
            self._index(v)
        for v in set(touched) | {u for t in touched for u in self.into.get(t, ())} | \
                {w for t in touched for w in self.out.get(t, ())}:
            self._push(v)

    def _valid(self, tri) -> bool:
        """A triangle is valid if it turns with the surface normal, has no angle under
        ``MIN_ANGLE``, no side over ``LONGEST R``, lies in the uncovered angle at each of its
        corners on the front, and neither crosses a front edge nor covers a front node."""
        p = np.array([self.x[i] for i in tri])
        n = sum(self.normal[i] for i in tri if i in self.normal)
        sides = np.roll(p, -1, axis=0) - p
        lengths = np.linalg.norm(sides, axis=1)
        if lengths.max() > LONGEST * self.R or np.cross(sides[0], -sides[2]) @ n <= 0.0:
            return False
        for k in range(3):
            a, b = -sides[k - 1], sides[k]
            cos = a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300)
            if math.degrees(math.acos(min(1.0, max(-1.0, cos)))) < MIN_ANGLE:
                return False
        if not all(self._in_sector(tri[k], tri[k - 1], tri[(k + 1) % 3]) for k in range(3)):
            return False
        return not self._blocked(tri, p, n / max(np.linalg.norm(n), 1e-300))

    def _in_sector(self, v: int, a: int, b: int) -> bool:
        """Whether the sides v-a and v-b of a triangle at front node v lie in one uncovered angle
        at v (from an outgoing front edge clockwise to the nearest incoming one; a node where the
        front touches itself has several): a triangle reaching past a front edge at one of its
        own corners crosses no front edge, but covers what is covered already."""
        ins, outs = self.into.get(v, ()), self.out.get(v, ())
        if not ins or not outs:
            return True
        for w in outs:
            openings = [self._angle(u, v, w) for u in ins]
            opening = min(o if o > SECTOR_SLACK else 360.0 for o in openings)
            turns = [0.0 if q == w else self._angle(q, v, w) for q in (a, b)]
            if all(t <= opening + SECTOR_SLACK or t >= 360.0 - SECTOR_SLACK for t in turns):
                return True
        return False

    def _blocked(self, tri, p: np.ndarray, n: np.ndarray) -> bool:
        """A front edge crosses a side of the triangle, or a front node lies inside it (in the
        plane of normal n through its centroid)."""
        centre = p.mean(axis=0)
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)

        def flat(q):
            q = np.asarray(q) - centre
            return np.array([q @ e1, q @ e2])

        corners = [flat(q) for q in p]
        for v in self._nearby(centre, self.cell):
            if v in tri:
                continue
            if _inside_triangle(flat(self.x[v]), corners):
                return True
            for w in self.out.get(v, ()):
                if w in tri and v in tri:
                    continue
                a, b = flat(self.x[v]), flat(self.x[w])
                for k in range(3):
                    i, j = tri[k], tri[(k + 1) % 3]
                    if len({i, j, v, w}) == 4 and _cross(corners[k], corners[(k + 1) % 3], a, b):
                        return True
        return False

    # ---- results -------------------------------------------------------------------------------

    def relax(self):
        """Move the new nodes towards rods of length R (each to the mean of the points R from its
        neighbours along their rods), pulled onto the surface; the old nodes stay. A step that
        would turn a seam face over is not taken."""
        new = np.arange(self.n_old, len(self.x))
        if not len(new):
            return
        x = np.array(self.x)
        tris = np.array(self.faces, dtype=np.int64)
        rods = _face_sides(tris)
        for _ in range(RELAX_ITERATIONS):
            target = np.zeros_like(x)
            count = np.zeros(len(x))
            for a, b in ((0, 1), (1, 0)):
                i, j = rods[:, a], rods[:, b]
                d = x[i] - x[j]
                target_i = x[j] + self.R * d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
                np.add.at(target, i, target_i)
                np.add.at(count, i, 1.0)
            moved = x.copy()
            moved[new] = self.surface.closest_point(target[new] / np.maximum(count[new, None], 1.0))[0]
            if _turned(moved, tris, self.normal_array(len(x))).any():
                break
            x = moved
        self.x = list(x)

    def normal_array(self, count: int) -> np.ndarray:
        out = np.zeros((count, 3))
        for i, n in self.normal.items():
            out[i] = n
        return out

    def grid(self) -> Grid:
        """The grid with the seam's nodes, rods and faces."""
        g = self.grid0
        x = np.array(self.x)
        new = np.arange(self.n_old, len(x))
        tris = np.array(self.faces, dtype=np.int64)
        old_keys = set(map(tuple, np.sort(g.rods, axis=1).tolist()))
        sides = [s for s in map(tuple, _face_sides(tris).tolist()) if s not in old_keys]
        rods = np.concatenate([g.rods, np.array(sides, dtype=np.int64).reshape(-1, 2)])
        lattice = g.lattice
        if len(new):
            nearest = np.argmin(np.linalg.norm(x[new, None] - g.nodes[None], axis=2), axis=1)
            lattice = np.concatenate([g.lattice, g.lattice[nearest]])
        out = Grid(nodes=x, rods=rods, faces=g.faces, R=g.R,
                   rod_rest=np.concatenate([g.rod_rest, np.full(len(sides), g.R)]), lattice=lattice,
                   rounds=np.concatenate([g.rounds, np.full(len(new), SEAM_ROUND)]),
                   boundary_rods=np.concatenate([g.boundary_rods, np.zeros(len(sides), bool)]),
                   method=g.method, meta=dict(g.meta), seam_faces=np.concatenate([g.seam_faces, tris]),
                   node_ids=np.concatenate([g.node_ids, g.node_ids.max(initial=-1) + 1 + np.arange(len(new))]))
        out.meta["seams"] = seam_report(out)
        return out


def _cell(p, size: float) -> tuple:
    """The key of the cube of side ``size`` holding point p."""
    return tuple(np.floor(np.asarray(p) / size).astype(int).tolist())


def _around(cells: dict, key: tuple):
    """The ids in the 27 cells of ``cells`` (cell key -> ids) around cell ``key``."""
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                yield from cells.get((key[0] + dx, key[1] + dy, key[2] + dz), ())


def _free_edges(faces: np.ndarray, count: int) -> np.ndarray:
    """(E, 2) the half-edges a -> b of ``faces`` whose twin b -> a is in no face: the grid's free
    edges, the face on their left."""
    faces = np.asarray(faces, dtype=np.int64)
    half = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    key = half[:, 0] * count + half[:, 1]
    twin = half[:, 1] * count + half[:, 0]
    return half[~np.isin(twin, key)]


def _face_sides(tris: np.ndarray) -> np.ndarray:
    """(E, 2) the distinct sides of triangles ``tris``, as sorted pairs."""
    sides = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    return np.unique(np.sort(sides, axis=1), axis=0)


def _turned(x: np.ndarray, tris: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(T,) bool: triangles turned against the mean normal of their corners."""
    p = x[tris]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return np.einsum("ij,ij->i", face, normals[tris].sum(axis=1)) <= 0.0


def _cross(p1, p2, q1, q2) -> bool:
    """Whether segments p1-p2 and q1-q2 (2D) cross properly."""
    def side(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = side(q1, q2, p1), side(q1, q2, p2)
    d3, d4 = side(p1, p2, q1), side(p1, p2, q2)
    return d1 * d2 < 0.0 and d3 * d4 < 0.0


def _inside_triangle(q, corners) -> bool:
    """Whether 2D point q lies strictly inside the counter-clockwise triangle ``corners``."""
    a, b, c = corners

    def side(p1, p2):
        return (p2[0] - p1[0]) * (q[1] - p1[1]) - (p2[1] - p1[1]) * (q[0] - p1[0])

    return side(a, b) > 1e-12 and side(b, c) > 1e-12 and side(c, a) > 1e-12
