"""The one set of entry checks: public functions check their arguments once, here, with a message
naming the function (``where``) and the argument; internals trust what passed."""

from __future__ import annotations

import math

import numpy as np

from .errors import GridError

__all__ = ["finite_array", "integer", "points", "positive", "value_range"]


def positive(value, name: str, where: str, *, allow_inf: bool = False) -> float:
    """``value`` as a float > 0 (and finite unless ``allow_inf``), else GridError."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise GridError(f"{where}: {name} must be a number, got {value!r}") from None
    if not (value > 0 and (allow_inf or math.isfinite(value))):
        raise GridError(f"{where}: {name} must be > 0{'' if allow_inf else ' and finite'}, got {value}")
    return value


def integer(value, name: str, where: str, *, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (bools refused), else GridError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise GridError(f"{where}: {name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_array(value, name: str, where: str) -> np.ndarray:
    """``value`` as a float64 array of finite numbers (a copy), else GridError."""
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise GridError(f"{where}: {name} must be numeric, got {type(value).__name__}") from None
    if not np.all(np.isfinite(array)):
        raise GridError(f"{where}: {name} must be finite")
    return array


def points(value, where: str, *, name: str = "points") -> np.ndarray:
    """Finite points of shape (..., 3) as float64, else GridError."""
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise GridError(f"{where}: {name} must have shape (..., 3), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise GridError(f"{where}: {name} must be finite")
    return array


def value_range(value, name: str, where: str) -> tuple[float, float]:
    """A finite pair (lo, hi) with lo < hi, else GridError."""
    try:
        lo, hi = (float(x) for x in value)
    except (TypeError, ValueError):
        raise GridError(f"{where}: {name} must be a pair (min, max), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise GridError(f"{where}: {name} must be finite with min < max, got {value!r}")
    return lo, hi
