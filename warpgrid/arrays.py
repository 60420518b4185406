"""Array helpers numpy lacks or makes slow."""

from __future__ import annotations

import numpy as np

__all__ = ["any_of", "ascending", "difference", "distinct"]


def distinct(values) -> np.ndarray:
    """``np.unique(values)``: the sorted distinct values, the same array, found by sorting. NumPy
    2.3+ finds them by hashing when no index, inverse or count is asked for, which on the large
    integer arrays of a grid or mesh (edge keys, node ids) is 10-30x slower than the sort that
    asking for the counts takes."""
    return np.unique(values, return_counts=True)[0]


def difference(a, b) -> np.ndarray:
    """``np.setdiff1d(a, b)``: the sorted distinct values of `a` (1-D) not in `b`. `a` is sorted
    only where it is not sorted and distinct already (a front's node ids are), so a front's
    bookkeeping costs a look-up, not two sorts (4x faster on a ring of 600 ids)."""
    a = ascending(a)
    return a[~np.isin(a, b)] if len(b) else a


def ascending(values) -> np.ndarray:
    """``np.unique(values)`` of a 1-D array, sorted only where it is not strictly ascending already."""
    values = np.asarray(values)
    return values if len(values) < 2 or (values[1:] > values[:-1]).all() else distinct(values)


def any_of(mask, index) -> np.ndarray:
    """(K,) bool: some node of each row of ``index`` (K, W) is in ``mask`` (N,) bool, as
    ``mask[index].any(axis=1)`` (one gather of the rows laid flat, its columns OR'ed: 1.5-2x faster
    on a million-node grid's rods and faces than a gather per column, several times the plain form)."""
    got = np.take(mask, np.asarray(index).ravel()).reshape(np.shape(index))
    out = got[:, 0].copy()
    for k in range(1, got.shape[1]):
        out |= got[:, k]
    return out
