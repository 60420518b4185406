"""The predetermined topologies: the hexagonal (triangle) lattice of PBPM and the quad lattice of CBPM.

A lattice names nodes by integer coordinates and knows, for each node, its neighbours in a fixed
direction order, its colour (no two neighbours share one, so a colour class moves in parallel
without fighting) and the faces. Prediction and relaxation are written against this interface
only, so both methods share them.
"""

from __future__ import annotations

import numpy as np

from ..arrays import distinct

__all__ = ["HexLattice", "LatticeIndex", "QuadLattice", "cell_steps", "coord_keys", "face_walks", "unique_coords"]

_KEY_OFFSET, _KEY_SPAN = 1 << 30, 1 << 31  # lattice coordinates within +-2^30 map to keys below 2^62


def coord_keys(coords: np.ndarray) -> np.ndarray:
    """(M,) int64 keys of lattice coordinates (M, 2), ordered as the rows are lexicographically:
    one int per node, so sorting and deduplicating are 1-D (``np.unique(axis=0)`` sorts rows
    through a structured view, several times slower)."""
    c = np.asarray(coords, dtype=np.int64).reshape(-1, 2)
    return (c[:, 0] + _KEY_OFFSET) * _KEY_SPAN + (c[:, 1] + _KEY_OFFSET)


def unique_coords(coords: np.ndarray) -> np.ndarray:
    """The distinct rows of lattice coordinates (M, 2), sorted: ``np.unique(coords, axis=0)``."""
    keys = distinct(coord_keys(coords))
    return np.stack([keys // _KEY_SPAN - _KEY_OFFSET, keys % _KEY_SPAN - _KEY_OFFSET], axis=1)


def cell_steps(lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A lattice's cells as link directions (-1: the node itself), for a walk along the links on
    the device (``kernels.folds``). With o_k the corner offsets of a cell's faces (sorted, as
    ``unique_coords`` gives them): ``to_anchor`` (K,) the direction from a node to the anchor of the
    cell whose corner k it is (node - o_k), ``to_corner`` (K,) from an anchor to its corner k, and
    ``faces`` (F, C) from an anchor to the corners of each face of its cell (``cell_faces``).
    Only for lattices whose cell corners are all neighbours of the anchor (the hexagonal one; a
    quad's far corner is not): a ValueError otherwise."""
    direction = {tuple(d): k for k, d in enumerate(lattice.directions.tolist())}
    direction[(0, 0)] = -1
    faces = lattice.cell_faces(np.zeros((1, 2), dtype=np.int64))
    offsets = unique_coords(faces).tolist()
    try:
        return (np.array([direction[(-a, -b)] for a, b in offsets], dtype=np.int32),
                np.array([direction[(a, b)] for a, b in offsets], dtype=np.int32),
                np.array([[direction[tuple(c)] for c in face] for face in faces.tolist()], dtype=np.int32))
    except KeyError:
        raise ValueError(f"{lattice.__name__}: a cell corner is no neighbour of its anchor") from None


def face_walks(lattice) -> np.ndarray:
    """(F, C, 2) each corner of a cell's faces (``cell_faces``) as a walk along the links from
    the anchor: up to two link directions, -1 for no step. A corner no neighbour of the anchor (a
    quad's far one) is reached through another corner of the same face, so a walk that breaks at
    its first step belongs to a face with a missing corner anyway (``Growth.topology``)."""
    direction = {tuple(d): k for k, d in enumerate(lattice.directions.tolist())}
    faces = lattice.cell_faces(np.zeros((1, 2), dtype=np.int64)).tolist()
    walks = np.full((len(faces), len(faces[0]), 2), -1, dtype=np.int64)
    for f, face in enumerate(faces):
        for c, (a, b) in enumerate(face):
            if (a, b) in direction:
                walks[f, c, 0] = direction[(a, b)]
            elif (a, b) != (0, 0):
                via = [(direction[tuple(p)], direction[(a - p[0], b - p[1])]) for p in face
                       if tuple(p) in direction and (a - p[0], b - p[1]) in direction]
                if not via:
                    raise ValueError(f"{lattice.__name__}: a face corner is two steps from no other corner")
                walks[f, c] = via[0]
    return walks


class HexLattice:
    """Axial coordinates (q, r); direction k points at angle 60 k degrees in the lattice plane."""

    directions = np.array([(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)], dtype=np.int64)
    colours = 3

    @staticmethod
    def colour(coords: np.ndarray) -> np.ndarray:
        """(N,) colour in {0, 1, 2}: (q - r) mod 3 differs between any two neighbours."""
        coords = np.asarray(coords).reshape(-1, 2)
        return (coords[:, 0] - coords[:, 1]) % 3

    @classmethod
    def ring_coords(cls, k: int) -> np.ndarray:
        """(6k, 2) coordinates of ring k, walking round it counter-clockwise from (k, 0)."""
        if k == 0:
            return np.zeros((1, 2), dtype=np.int64)
        steps = np.asarray(cls.directions, dtype=np.int64)[(np.arange(6) + 2) % 6]  # (6, 2): one per side
        corners = np.array([k, 0], dtype=np.int64) + np.concatenate([np.zeros((1, 2), np.int64),
                                                                     np.cumsum(k * steps, axis=0)[:-1]])
        return (corners[:, None, :] + np.arange(k)[None, :, None] * steps[:, None, :]).reshape(-1, 2)

    @staticmethod
    def steps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Lattice steps between coordinates a and b (broadcast, (..., 2)): the hex distance."""
        d = np.asarray(a, dtype=np.int64) - np.asarray(b, dtype=np.int64)
        return (np.abs(d[..., 0]) + np.abs(d[..., 1]) + np.abs(d[..., 0] + d[..., 1])) // 2

    @staticmethod
    def planar(coords: np.ndarray) -> np.ndarray:
        """(N, 2) positions of the unit lattice in its plane."""
        q, r = np.asarray(coords, dtype=np.float64).reshape(-1, 2).T
        return np.stack([q + 0.5 * r, (np.sqrt(3.0) / 2.0) * r], axis=1)

    @staticmethod
    def cell_faces(coords: np.ndarray) -> np.ndarray:
        """(2N, 3, 2) the two triangles anchored at each node (up and down), counter-clockwise."""
        c = np.asarray(coords).reshape(-1, 1, 2)
        up = c + np.array([(0, 0), (1, 0), (0, 1)])
        down = c + np.array([(0, 0), (1, -1), (1, 0)])
        return np.concatenate([up, down], axis=0)


class QuadLattice:
    """Coordinates (i, j) along the two base curves; directions +i, +j, -i, -j (counter-clockwise)."""

    directions = np.array([(1, 0), (0, 1), (-1, 0), (0, -1)], dtype=np.int64)
    colours = 2

    @staticmethod
    def colour(coords: np.ndarray) -> np.ndarray:
        """(N,) chequerboard colour (i + j) mod 2."""
        coords = np.asarray(coords).reshape(-1, 2)
        return (coords[:, 0] + coords[:, 1]) % 2

    @staticmethod
    def steps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Lattice steps between coordinates a and b (broadcast, (..., 2)): |di| + |dj|."""
        d = np.asarray(a, dtype=np.int64) - np.asarray(b, dtype=np.int64)
        return np.abs(d[..., 0]) + np.abs(d[..., 1])

    @staticmethod
    def planar(coords: np.ndarray) -> np.ndarray:
        """(N, 2) positions of the unit square lattice."""
        return np.asarray(coords, dtype=np.float64).reshape(-1, 2)

    @staticmethod
    def cell_faces(coords: np.ndarray) -> np.ndarray:
        """(N, 4, 2) the quad anchored at each node, counter-clockwise."""
        c = np.asarray(coords).reshape(-1, 1, 2)
        return c + np.array([(0, 0), (1, 0), (1, 1), (0, 1)])


class LatticeIndex:
    """Node id by lattice coordinate: a dense table that grows with the lattice, -1 for none.

    Look-ups and updates are vectorised over (N, 2) coordinate arrays, so per-round bookkeeping
    costs numpy calls over the front, not Python loops.
    """

    _NO_STEP = np.zeros((), dtype=np.int64)

    def __init__(self, lo=(-8, -8), hi=(8, 8)):
        self.lo = np.asarray(lo, dtype=np.int64)
        self._set_table(np.full(tuple(np.asarray(hi, dtype=np.int64) - self.lo + 1), -1, dtype=np.int64))

    def _set_table(self, table: np.ndarray):
        self.table = table
        self._flat = table.reshape(-1)  # a view: the table by flat position
        self._lo, self._shape = tuple(int(v) for v in self.lo), table.shape

    @classmethod
    def of(cls, coords: np.ndarray, ids: np.ndarray) -> LatticeIndex:
        """An index holding node `ids` (M,) at `coords` (M, 2)."""
        coords = np.asarray(coords, dtype=np.int64).reshape(-1, 2)
        index = cls(coords.min(axis=0), coords.max(axis=0)) if len(coords) else cls()
        index.set(coords, ids)
        return index

    def get(self, coords: np.ndarray) -> np.ndarray:
        """Ids at `coords` (..., 2): shape (...), -1 where there is no node."""
        c = np.asarray(coords, dtype=np.int64)
        return np.asarray(self._lookup(c[..., 0] - self._lo[0], c[..., 1] - self._lo[1]))  # one coordinate: 0-d

    def around(self, coords: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """(K, M) ids at ``coords[m] + offsets[k]`` (coords (M, 2), offsets (K, 2)), as :meth:`get`
        gives them, offset by offset: numpy's loops then run along the M coordinates, not along a
        short trailing axis (2x the look-up of (M, K) on a ring's stencils)."""
        c, o = np.asarray(coords, dtype=np.int64).reshape(-1, 2), np.asarray(offsets, dtype=np.int64)
        return self._lookup(c[:, 0] - self._lo[0], c[:, 1] - self._lo[1], o[:, :1], o[:, 1:])

    def _lookup(self, q: np.ndarray, r: np.ndarray, dq: np.ndarray = _NO_STEP, dr: np.ndarray = _NO_STEP) -> np.ndarray:
        """Ids at table rows ``q + dq`` and columns ``r + dr`` (all four broadcast together), -1
        outside the table. Where the queries' bounding box lies within the table (the common
        case, found from the four arrays' extremes) it is one flat position sum and one take."""
        rows, cols = self._shape
        if (q.size and dq.size and 0 <= q.min() + dq.min() and q.max() + dq.max() < rows
                and 0 <= r.min() + dr.min() and r.max() + dr.max() < cols):
            return self._flat[(q * cols + r) + (dq * cols + dr)]
        q, r = q + dq, r + dr
        within = (q.view(np.uint64) < rows) & (r.view(np.uint64) < cols)  # a negative offset wraps to a huge one
        out = np.full(q.shape, -1, dtype=np.int64)
        out[within] = self._flat[q[within] * cols + r[within]]
        return out

    def insert(self, coords: np.ndarray, ids: np.ndarray) -> int:
        """Store new `ids` (M,) at `coords` (M, 2), all free and distinct: -1; else the index
        unchanged and the row of the first coordinate taken already (or, none taken, of the
        first that comes twice: a later id overwrote it)."""
        at = self._positions(coords)
        taken = self._flat[at] >= 0
        if taken.any():
            return int(np.argmax(taken))
        self._flat[at] = ids
        twice = self._flat[at] != ids
        if not twice.any():
            return -1
        self._flat[at] = -1
        return int(np.argmax(twice))

    def set(self, coords: np.ndarray, ids: np.ndarray):
        """Store `ids` (M,) at `coords` (M, 2), growing the table (doubling) to hold them."""
        at = self._positions(coords)  # first: it may replace the table
        self._flat[at] = ids

    def _positions(self, coords: np.ndarray) -> np.ndarray:
        """(M,) flat table positions of `coords` (M, 2), the table grown (doubling) to hold them."""
        coords = np.asarray(coords, dtype=np.int64).reshape(-1, 2)
        if not len(coords):
            return np.zeros(0, dtype=np.int64)
        q, r = coords[:, 0], coords[:, 1]
        lo, hi = np.array([q.min(), r.min()]), np.array([q.max(), r.max()])  # 4x min(axis=0) on a front
        old_hi = self.lo + self.table.shape - 1
        if (lo < self.lo).any() or (hi > old_hi).any():
            span = np.asarray(self.table.shape)
            new_lo = np.where(lo < self.lo, np.minimum(lo, self.lo - span), self.lo)
            new_hi = np.where(hi > old_hi, np.maximum(hi, old_hi + span), old_hi)
            table = np.full(tuple(new_hi - new_lo + 1), -1, dtype=np.int64)
            at = self.lo - new_lo
            table[at[0]:at[0] + span[0], at[1]:at[1] + span[1]] = self.table
            self.lo = new_lo
            self._set_table(table)
        return (q - self._lo[0]) * self._shape[1] + (r - self._lo[1])
