"""Array helpers numpy lacks or makes slow."""

from __future__ import annotations

import numpy as np

__all__ = ["distinct"]


def distinct(values) -> np.ndarray:
    """``np.unique(values)``: the sorted distinct values, the same array, found by sorting. NumPy
    2.3+ finds them by hashing when no index, inverse or count is asked for, which on the large
    integer arrays of a grid or mesh (edge keys, node ids) is 10-30x slower than the sort that
    asking for the counts takes."""
    return np.unique(values, return_counts=True)[0]
