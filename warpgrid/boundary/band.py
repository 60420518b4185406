"""The band of a grid that trimming works on, and the interior it passes through unchanged.

Trimming changes a grid only near the true boundary (and beyond it). A node is *interior* when two
cheap bounds prove that

- it lies farther than :data:`TRIM_BAND` R from every boundary segment (a lower bound of that
  distance, from cells along the boundary), and
- :func:`~.classify.inside` says it is inside: it is nearer to the surface than to the boundary (an
  upper bound of its distance to the surface: one closest-point query per cell of nodes, plus the
  way from the cell's queried node), so its closest surface point is off the boundary.

The band is every other node; :func:`select_band` takes it with every rod and face touching it,
and the nodes of those, as the sub-grid trimming runs on. An interior node is inside, never near
the boundary, never merged, never moved, and an interior rod or face (one without a band node)
never crosses the boundary or meets a merge: trimming keeps them as they are, so the trimmed
interior is the input's, and trimming costs what the band holds (``assembly.assemble`` puts the
two together).

Both bounds are per cell of a cubic grid of :data:`CELL` R: sorting the nodes into cells is one
vectorised pass, the boundary cells are as many as the boundary is long, and the surface queries
are one per cell of nodes, not one per node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..arrays import any_of
from ..kernels import sides as _kernels
from .classify import SIDE_BAND
from .cut import CANDIDATE_PAD, WINDING_BAND

__all__ = ["CELL", "TRIM_BAND", "Band", "NodeBounds", "node_bounds", "select_band"]

TRIM_BAND = 3.0
"""Times R: nodes farther than this from the boundary (and inside) pass through trimming unchanged.
The farthest any step of trimming looks from the boundary: the winding vote (``cut.WINDING_BAND``,
2 R), the side test (``classify.SIDE_BAND``, R), the crossing search (an edge's length: a rod or
face with a side longer than the band less the search's slack puts its nodes in the band), merging
(``merge R`` < 0.5 R, between nodes next to the boundary); the corner window (0.25 R) runs along
the loops, not into the grid. 3 R is the winding vote's 2 R with a rod length to spare."""

CELL = 3.0
"""Times R: the cells of both bounds. Smaller cells make the bounds tighter (a thinner band) but
cost more surface queries (one per cell of nodes, about N / (CELL^2) of them)."""

PROOF_MARGIN = 0.01
"""Times R (plus 100 ``Tolerances.eps``): how much nearer than the boundary the surface must be to
prove a node inside; far above the float32 rounding of a closest-point query."""

_REACH = 2.0  # times CELL: the boundary cells reach this far, past the cells' diagonal (sqrt 3)
_DENSE = 4  # _distinct tabulates keys below this many times their number (else it sorts)
_SLACK = 1e-9  # relative rounding margin of the cell arithmetic (times 1 + the coordinates' size)

assert TRIM_BAND >= max(WINDING_BAND, SIDE_BAND), "the band must hold every node a step looks at"
assert _REACH > math.sqrt(3.0), "beyond the boundary cells' reach a whole cell of nodes must be provable"


@dataclass
class NodeBounds:
    """Per node, what the cells prove.

    Attributes
    ----------
    lower : (N,) float64
        A lower bound of the distance to the boundary segments [m].
    proven : (N,) bool
        :func:`~.classify.inside` is True for the node (its closest surface point is off the
        boundary), proven without asking.
    """

    lower: np.ndarray
    proven: np.ndarray

    def select(self, index) -> NodeBounds:
        """The bounds of the nodes ``index``."""
        return NodeBounds(lower=self.lower[index], proven=self.proven[index])


class _Cells:
    """The nodes sorted into cubic cells of side ``size`` [m] (cell index 0 at the nodes' minimum).

    Column by column: numpy's reductions and arithmetic along the short rows of (N, 3) arrays cost
    several times as much as on their columns (same values, bit for bit)."""

    def __init__(self, X, size: float):
        self.size, self.origin = size, np.array([X[:, c].min() for c in range(3)])
        q = self.index(X)
        self.dims = np.array([q[:, c].max() for c in range(3)]) + 1
        self.keys, self.first, self.of = _distinct(self.key(q), int(np.prod(self.dims)))

    def index(self, x):
        """(M, 3) int64 cell indices of points (M, 3) (floor of the offset over the size)."""
        q = np.empty(x.shape, dtype=np.int64)
        for c in range(3):
            t = x[:, c] - self.origin[c]
            t /= self.size
            q[:, c] = np.floor(t, out=t)
        return q

    def key(self, q):
        """(M,) int64 keys of cell indices (M, 3) inside ``dims``."""
        key = q[:, 0] * self.dims[1]
        key += q[:, 1]
        key *= self.dims[2]
        key += q[:, 2]
        return key


def _distinct(key, count: int):
    """``np.unique(key, return_index=True, return_inverse=True)`` of keys in [0, ``count``): the
    distinct keys, the first position of each, the slot of each key. Where ``count`` is at most a
    few times the keys, by a table of every key (no sort)."""
    if count > _DENSE * len(key):
        keys, first, of = np.unique(key, return_index=True, return_inverse=True)
        return keys, first, of.ravel()
    seen = np.zeros(count, dtype=bool)
    seen[key] = True
    keys = np.flatnonzero(seen)
    slot = np.zeros(count, dtype=np.int64)
    slot[keys] = np.arange(len(keys))
    of = slot[key]
    first = np.empty(len(keys), dtype=np.int64)
    first[of[::-1]] = np.arange(len(key) - 1, -1, -1)  # written last, the first position of a key wins
    return keys, first, of


def _boundary_pieces(segments, loop, size: float):
    """Bounding boxes (lo, hi) (B, 3) of the boundary cut into pieces of at most ``size`` along it:
    the ``segments`` (S, 2, 3) of the loops ``loop`` (S,) split into parts of at most ``size / 2``,
    consecutive parts of a loop grouped by ``size / 2`` of arc length (so a box spans at most
    ``size``; as many boxes as the boundary is long, however finely it is tessellated)."""
    P, Q = segments[:, 0], segments[:, 1]
    length = np.linalg.norm(Q - P, axis=1)
    parts = np.maximum(1, np.ceil(length / (0.5 * size))).astype(np.int64)
    seg = np.repeat(np.arange(len(P)), parts)
    k = np.arange(len(seg)) - np.repeat(np.cumsum(parts) - parts, parts)
    t0, t1 = (k / parts[seg])[:, None], ((k + 1) / parts[seg])[:, None]
    a, b = P[seg] + t0 * (Q - P)[seg], P[seg] + t1 * (Q - P)[seg]
    arc = np.cumsum(length[seg] / parts[seg]) - length[seg] / parts[seg]
    group = np.floor(arc / (0.5 * size)).astype(np.int64)
    starts = np.flatnonzero(np.r_[True, (group[1:] != group[:-1]) | (loop[seg][1:] != loop[seg][:-1])])
    return (np.minimum.reduceat(np.minimum(a, b), starts, axis=0),
            np.maximum.reduceat(np.maximum(a, b), starts, axis=0))


def _cell_lower(cells: _Cells, segments, loop, reach: float, slack: float) -> np.ndarray:
    """(K,) a lower bound of the distance [m] from every point of each cell of nodes to the
    boundary ``segments`` (of the loops ``loop``): the least distance between the cell's box and
    the boxes of the boundary pieces within ``reach`` of it, ``reach`` where none is (less
    ``slack``)."""
    out = np.full(len(cells.keys), reach - slack)
    if not len(segments):
        return out
    lo, hi = _boundary_pieces(segments, loop, cells.size)
    first, last = cells.index(lo - reach), cells.index(hi + reach)
    span = int((last - first).max()) + 1
    offsets = np.stack(np.meshgrid(*[np.arange(span)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    piece = np.repeat(np.arange(len(lo)), len(offsets))
    q = (first[:, None, :] + offsets[None]).reshape(-1, 3)
    ok = np.ones(len(q), dtype=bool)
    for c in range(3):  # column by column: a reduction along the short rows of (K, 3) is slow
        ok &= (q[:, c] <= last[piece, c]) & (q[:, c] >= 0) & (q[:, c] < cells.dims[c])
    piece, q = piece[ok], q[ok]
    slot = np.clip(np.searchsorted(cells.keys, cells.key(q)), 0, len(cells.keys) - 1)
    hit = cells.keys[slot] == cells.key(q)
    piece, q, slot = piece[hit], q[hit], slot[hit]
    box_lo = cells.origin + q * cells.size
    gap = np.maximum(np.maximum(lo[piece] - (box_lo + cells.size), box_lo - hi[piece]), 0.0)
    np.minimum.at(out, slot, np.linalg.norm(gap, axis=1) - slack)
    return np.maximum(out, 0.0)


def _norms_to(X, Y, of) -> np.ndarray:
    """(N,) ``norms(X - Y[of])``, bit for bit, column by column (no (N, 3) temporaries)."""
    s = np.zeros(len(X))
    for c in range(3):
        d = X[:, c] - Y[:, c][of]
        d *= d
        s += d
    return np.sqrt(s, out=s)


def node_bounds(X, surface, R: float, tol) -> NodeBounds:
    """The :class:`NodeBounds` of the nodes ``X`` (N, 3) [m] on the true ``surface``.

    The lower bound is its cell's (:func:`_cell_lower`). The upper bound of the distance to the
    surface is the distance of the cell's first node to it (a closest-point query) plus the way to
    that node. A node is proven inside when the surface is nearer than the boundary by
    :data:`PROOF_MARGIN`: its closest surface point (what :func:`~.classify.inside` asks for, to
    float32 precision) then lies off the boundary, and that makes it inside."""
    X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
    if not len(X):
        return NodeBounds(lower=np.zeros(0), proven=np.zeros(0, dtype=bool))
    cells = _Cells(X, CELL * R)
    segments = np.asarray(surface.boundary_segments, dtype=np.float64).reshape(-1, 2, 3)
    loop = np.repeat(np.arange(len(surface.boundary_loops)), [len(lp) for lp in surface.boundary_loops])
    slack = _SLACK * (1.0 + max(-float(X.min()), float(X.max()))
                      + (float(np.abs(segments).max()) if len(segments) else 0.0))
    lower = _cell_lower(cells, segments, loop, _REACH * CELL * R, slack)[cells.of]
    _, d_first, _ = surface.closest_point(X[cells.first])
    upper = d_first[cells.of] + _norms_to(X, X[cells.first], cells.of) + slack
    margin = PROOF_MARGIN * R + 100.0 * tol.eps
    proven = (upper + margin < lower) & (upper < 0.5 * float(surface.diagonal))
    return NodeBounds(lower=lower, proven=proven)


# ---- the band ------------------------------------------------------------------------------------


@dataclass
class Band:
    """The part of a grid trimming works on.

    Attributes
    ----------
    nodes : (n,) int64
        The sub-grid's nodes, as input node indices, ascending: the band and the nodes of its rods
        and faces.
    rods, faces : (k,) int64, (f,) int64
        The input rods and faces with all their nodes among ``nodes``, ascending (every rod and face
        touching the band, and any other among those nodes).
    bounds : NodeBounds
        The sub-grid nodes' bounds.
    """

    nodes: np.ndarray
    rods: np.ndarray
    faces: np.ndarray
    bounds: NodeBounds


def _all_in(mask, index) -> np.ndarray:
    """(k,) int64, ascending: the rows of ``index`` (K, W) with every node in ``mask`` (N,), looked
    for among the rows whose first node is (few, where ``mask`` is)."""
    rows = np.flatnonzero(np.take(mask, index[:, 0]))
    return rows[np.take(mask, index[rows, 1:]).all(axis=1)]


def _long_elements(X, rods, faces, limit: float, device) -> np.ndarray:
    """(N,) bool: the nodes of rods and faces that may have a side longer than ``limit`` [m]
    (float64 lengths on ``device``, against the limit less a margin far above their rounding)."""
    extent = float(X.max() - X.min()) if len(X) else 0.0
    bound = max(0.0, limit - 1e-5 * extent) ** 2
    marked = wp.zeros(len(X), dtype=wp.uint8, device=device)
    x = _on_device(X, np.float64, wp.vec3d, device)
    for index, closed in ((rods, 0), (faces, 1)):
        if len(index):
            wp.launch(_kernels.long_sides_kernel, dim=len(index), device=device,
                      inputs=[x, _on_device(index, np.int64, wp.int64, device), closed, bound], outputs=[marked])
    return marked.numpy().view(bool)


def _on_device(a, np_dtype, wp_dtype, device):
    """The array ``a`` as a Warp array on ``device``: the host's memory itself on the CPU (no copy of
    a million rows), a copy on a GPU."""
    return wp.array(np.ascontiguousarray(a, dtype=np_dtype), dtype=wp_dtype, device=device, copy=not device.is_cpu)


def select_band(X, rods, faces, bounds: NodeBounds, R: float, tol, device=None) -> Band:
    """The :class:`Band` of a grid of nodes ``X`` (N, 3) [m], ``rods`` (E, 2) and ``faces``
    (F, W) (seam triangles among them) with the nodes' ``bounds``.

    A node is in the band unless proven inside and farther than :data:`TRIM_BAND` R from the
    boundary, or when it is on a rod or face with a side that could reach the boundary from beyond
    the band (longer than the band less the crossing search's slack, ``cut.distance_reach``);
    those sides are measured on the Warp ``device`` (trimming's: the surface's; Warp's default
    without one)."""
    band = ~(bounds.proven & (bounds.lower > TRIM_BAND * R))
    band |= _long_elements(X, rods, faces, TRIM_BAND * R - (CANDIDATE_PAD + 4.0) * tol.on, wp.get_device(device))
    held = band.copy()
    held[rods[any_of(band, rods)].ravel()] = True
    if len(faces):
        held[faces[any_of(band, faces)].ravel()] = True
    nodes = np.flatnonzero(held)
    sub_rods = _all_in(held, rods)
    sub_faces = _all_in(held, faces) if len(faces) else np.zeros(0, dtype=np.int64)
    return Band(nodes=nodes, rods=sub_rods, faces=sub_faces, bounds=bounds.select(nodes))
