"""Unit vectors and tangent frames, for one vector or many.

Every function takes a single vector of shape (3,) or an array (N, 3) (any leading shape where
said) and returns float64 arrays of the same leading shape.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross", "norms", "tangent_frame", "unit"]

_TINY = np.finfo(float).tiny
_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])


def unit(a) -> np.ndarray:
    """``a`` scaled to unit length along its last axis.

    Parameters
    ----------
    a : array_like, shape (..., 3)
        Vectors (any last-axis length).

    Returns
    -------
    ndarray, shape (..., 3), float64
        ``a / |a|``; a zero vector stays zero (the length is floored at the smallest normal
        float, so nothing divides by zero).
    """
    a = np.asarray(a, dtype=np.float64)
    return a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), _TINY)


def cross(a, b) -> np.ndarray:
    """``np.cross(a, b)`` of vectors (..., 3), bit for bit (its products and differences, in its
    order), without its axis moves and checks: twice as fast on the few hundred vectors of a
    boundary.

    Parameters
    ----------
    a, b : ndarray, shape (..., 3), float64
        The leading shapes broadcast.

    Returns
    -------
    ndarray, shape (..., 3), float64
    """
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2, b0, b1, b2 = a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2]
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def norms(a) -> np.ndarray:
    """``np.linalg.norm(a, axis=-1)`` of vectors ``a`` (..., 3), bit for bit (its squares added in
    order, then the root), component by component: several times faster than numpy's reduction
    along short rows.

    Parameters
    ----------
    a : ndarray, shape (..., 3), float64

    Returns
    -------
    ndarray, shape (...), float64
    """
    s = a[..., 0] * a[..., 0]
    s += a[..., 1] * a[..., 1]
    s += a[..., 2] * a[..., 2]
    return np.sqrt(s, out=s)


def tangent_frame(normal) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangent vectors completing a unit normal to a right-handed frame.

    ``e1 = unit(normal x h)`` with the helper axis h = global +X, or +Y where
    ``|normal_x| >= 0.9`` (so ``normal x h`` never nearly vanishes), and ``e2 = normal x e1``;
    (e1, e2, normal) is right-handed.

    Parameters
    ----------
    normal : array_like, shape (3,) or (N, 3)
        Unit normal(s).

    Returns
    -------
    e1, e2 : ndarray, shape like ``normal``, float64
        Unit tangents, orthogonal to each other and to the normal.

    Notes
    -----
    One normal and many are computed alike, but the length of one vector is taken with a dot
    product and that of many with a reduction, which can round differently in the last bit;
    callers that must stay bit-for-bit keep to the shape they used.
    """
    n = np.asarray(normal, dtype=np.float64)
    if n.ndim == 1:
        e1 = np.cross(n, _X if abs(n[0]) < 0.9 else _Y)
        e1 /= np.linalg.norm(e1)
    else:
        e1 = np.cross(n, np.where(np.abs(n[..., :1]) < 0.9, _X, _Y))
        e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return e1, np.cross(n, e1)
