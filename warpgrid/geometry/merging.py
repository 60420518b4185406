"""Merging: close points into one, and connected components of a graph.

Both label each element with the smallest index of its group, so the labels are unique,
deterministic and usable directly as representatives (``labels[i] == i`` for exactly one element
of each group).
"""

from __future__ import annotations

import numpy as np

__all__ = ["connected_components", "merge_close"]


def merge_close(points, tol: float) -> np.ndarray:
    """Representative of each point, merging points within about ``tol`` of each other.

    Points sharing a cell of either of two grids of pitch ``tol`` (the second offset by half a
    cell) are merged, transitively; the offset grid catches near-duplicates that straddle a cell
    boundary of the first. Points closer than ``tol / 2`` in every coordinate are always merged;
    points farther apart than ``tol`` in some coordinate are merged only through a chain of
    closer ones.

    Parameters
    ----------
    points : ndarray, shape (N, D)
        Coordinates, best centred on the data (large offsets cost float precision in the cells).
    tol : float
        Merge distance, > 0.

    Returns
    -------
    ndarray, shape (N,), int64
        For each point the smallest index of its merged group.
    """
    v = np.asarray(points, dtype=np.float64)
    n = len(v)
    if not n:
        return np.zeros(0, dtype=np.int64)
    groups = [_equal_rows(np.floor(v / tol + off).astype(np.int64)) for off in (0.0, 0.5)]
    rep = np.arange(n)
    while True:
        prev = rep
        for g in groups:
            low = np.full(g.max() + 1, n)
            np.minimum.at(low, g, rep)
            rep = low[g]
        rep = rep[rep]
        if np.array_equal(rep, prev):
            return rep


def _equal_rows(keys: np.ndarray) -> np.ndarray:
    """(N,) int64 group of each row of (N, D) int keys, one group per distinct row: the partition
    of ``np.unique(keys, axis=0, return_inverse=True)``, by a lexsort (several times faster)."""
    order = np.lexsort(keys.T[::-1])
    ordered = keys[order]
    group = np.empty(len(keys), dtype=np.int64)
    group[order] = np.cumsum(np.r_[True, (ordered[1:] != ordered[:-1]).any(axis=1)]) - 1
    return group


def connected_components(n: int, edges) -> np.ndarray:
    """Connected components of the graph on nodes 0..n-1 with the given edges.

    Vectorised union-find: each round hooks the larger root of every edge whose ends disagree
    onto the smaller, then compresses the paths by pointer jumping (a few rounds, not the
    graph's diameter).

    Parameters
    ----------
    n : int
        Number of nodes.
    edges : array_like of int, shape (E, 2)
        Undirected edges (node pairs; self-loops and repeats are harmless).

    Returns
    -------
    ndarray, shape (n,), int64
        For each node the smallest node index of its component.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    a, b = e[:, 0], e[:, 1]
    parent = np.arange(n, dtype=np.int64)
    while True:
        pa, pb = parent[a], parent[b]
        differ = pa != pb
        if not differ.any():
            return parent
        a, b = a[differ], b[differ]  # edges already inside one tree stay there
        np.minimum.at(parent, np.maximum(pa, pb)[differ], np.minimum(pa, pb)[differ])
        while True:  # every parent is at most its node: jump until each node points at its root
            jumped = parent[parent]
            if np.array_equal(jumped, parent):
                break
            parent = jumped
