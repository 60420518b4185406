"""The one set of entry checks: public functions check their arguments once, here, with a message
naming the function (``where``) and the argument; internals trust what passed."""

from __future__ import annotations

import math

import numpy as np

from .errors import GridError

__all__ = [
    "boolean",
    "choice",
    "finite_array",
    "index_array",
    "index_range",
    "integer",
    "lengths",
    "number",
    "optional_integer",
    "point_array",
    "points",
    "polygons",
    "positive",
    "shaped",
    "value_range",
]


def positive(value, name: str, where: str, *, allow_inf: bool = False) -> float:
    """``value`` as a float > 0 (and finite unless ``allow_inf``), else GridError."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise GridError(f"{where}: {name} must be a number, got {value!r}") from None
    if not (value > 0 and (allow_inf or math.isfinite(value))):
        raise GridError(f"{where}: {name} must be > 0{'' if allow_inf else ' and finite'}, got {value}")
    return value


def number(value, name: str, where: str, *, minimum: float | None = None) -> float:
    """``value`` as a finite float (>= ``minimum`` when given; bools refused), else GridError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GridError(f"{where}: {name} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or (minimum is not None and value < minimum):
        bound = f" >= {minimum:g}" if minimum is not None else ""
        raise GridError(f"{where}: {name} must be a finite number{bound}, got {value}")
    return value


def boolean(value, name: str, where: str) -> bool:
    """``value`` if it is a bool (numpy's too), else GridError: ``trim = "no"`` must not mean True."""
    if not isinstance(value, (bool, np.bool_)):
        raise GridError(f"{where}: {name} must be true or false, got {value!r}")
    return bool(value)


def choice(value, name: str, where: str, options: tuple) -> str:
    """``value`` if it is one of ``options``, else GridError listing them."""
    if not isinstance(value, str) or value not in options:
        raise GridError(f"{where}: {name} must be one of {', '.join(map(repr, options))}, got {value!r}")
    return value


def optional_integer(value, name: str, where: str, *, minimum: int) -> int | None:
    """None, or ``value`` as an int >= ``minimum`` (see :func:`integer`)."""
    return None if value is None else integer(value, name, where, minimum=minimum)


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


# ---- grid arrays: nodes, rods, faces and per-rod values (the quality, USD and Grid entry points) ----


def _as_numpy(value):
    """Array-like -> numpy; None stays None. A ``wp.array`` (on any device) copies out through
    ``.numpy()``, as does a CPU torch tensor."""
    if value is None:
        return None
    if not isinstance(value, np.ndarray) and hasattr(value, "numpy"):
        value = value.numpy()
    return np.asarray(value)


def point_array(value, where: str, *, name: str = "nodes", dtype=np.float64) -> np.ndarray:
    """(N, 3) finite points as a contiguous ``dtype`` array, else GridError.

    Takes numpy arrays, lists and ``wp.array``s; an empty list is no points, shape (0, 3). The
    finiteness check runs after the cast, so float64 values beyond float32's range fail a float32
    check instead of turning into inf.
    """
    array = _as_numpy(value)
    if array is None:
        raise GridError(f"{where}: {name} must have shape (N, 3), got None")
    if array.size == 0 and array.ndim == 1:
        array = array.reshape(0, 3)
    if array.ndim != 2 or array.shape[1] != 3:
        raise GridError(f"{where}: {name} must have shape (N, 3), got {tuple(array.shape)}")
    if array.dtype.kind not in "fiu":
        raise GridError(f"{where}: {name} must be numeric, got dtype {array.dtype}")
    with np.errstate(over="ignore"):  # an overflowing cast becomes inf, which the next line refuses
        array = np.ascontiguousarray(array, dtype=dtype)
    if not np.all(np.isfinite(array)):
        # a diverged relaxation would otherwise write NaN into files and figures
        raise GridError(f"{where}: {name} contain non-finite values")
    return array


def index_array(value, name: str, where: str, *, count: int, widths: tuple = (), min_width: int = 1) -> np.ndarray:
    """(M, k) node indices into ``count`` nodes as a contiguous int32 array, else GridError.

    ``widths`` lists the allowed k (rods ``(2,)``, quality faces ``(3, 4)``); without it any
    k >= ``min_width`` (USD faces: polygons of 3 or more). None or an empty list gives (0, k) with
    the first allowed k; an empty (0, k) array keeps its k, which must be allowed. int32 because
    the Warp kernels (``wp.vec2i`` ...) and USD (``VtIntArray``) take 32-bit indices; the range check
    keeps the cast exact.
    """
    array = _as_numpy(value)
    if array is None or (array.size == 0 and array.ndim == 1):
        return np.zeros((0, widths[0] if widths else min_width), dtype=np.int32)
    if array.ndim != 2 or not (array.shape[1] in widths if widths else array.shape[1] >= min_width):
        want = " or ".join(f"(M, {w})" for w in widths) if widths else f"(M, k) with k >= {min_width}"
        raise GridError(f"{where}: {name} must have shape {want}, got {tuple(array.shape)}")
    if array.size == 0:
        return np.zeros(array.shape, dtype=np.int32)
    if array.dtype.kind not in "iu":
        raise GridError(f"{where}: {name} must be an integer array of node indices, got dtype {array.dtype}")
    index_range(array, name, where, count=count)
    return np.ascontiguousarray(array, dtype=np.int32)


def index_range(array: np.ndarray, name: str, where: str, *, count: int) -> None:
    """GridError unless every index of the integer ``array`` lies in 0..count - 1."""
    if array.size and (array.min() < 0 or array.max() >= count):
        raise GridError(f"{where}: {name} index nodes outside 0..{count - 1} "
                        f"(found {int(array.min())}..{int(array.max())})")


def polygons(value, name: str, where: str, *, count: int) -> list[np.ndarray]:
    """Polygons of node indices into ``count`` nodes: a list of (k,) int64 arrays, k >= 3 each
    (None, an empty list, or an (M, k) integer array of equal-sized ones also work), else GridError."""
    if value is None:
        return []
    given, out = [], []
    for k, row in enumerate(value):
        ids = np.asarray(row)
        if ids.ndim != 1 or len(ids) < 3 or (ids.size and ids.dtype.kind not in "iu"):
            _first_out_of_range(given, name, where, count)  # an earlier polygon's error comes first
            raise GridError(f"{where}: {name}[{k}] must be 3 or more integer node indices, got {row!r}")
        given.append(ids)
        out.append(ids.astype(np.int64))
    every = np.concatenate(out) if out else np.zeros(0, dtype=np.int64)
    if every.size and (every.min() < 0 or every.max() >= count):  # one test for all: a grid holds thousands
        _first_out_of_range(given, name, where, count)
    return out


def _first_out_of_range(polygons: list, name: str, where: str, count: int) -> None:
    """The GridError of the first of `polygons` (as given) with an index outside 0..count - 1."""
    for ids in polygons:
        index_range(ids, name, where, count=count)


def shaped(value, name: str, where: str, *, shape: tuple, dtype, fill) -> np.ndarray:
    """``value`` as a ``dtype`` array of exactly ``shape`` (one value a rod, a node ...); None gives
    an array full of ``fill``. Else GridError."""
    array = np.full(shape, fill, dtype=dtype) if value is None else np.asarray(value, dtype=dtype)
    if array.shape != tuple(shape):
        raise GridError(f"{where}: {name} must have shape {tuple(shape)}, got {array.shape}")
    return array


def lengths(value, name: str, where: str, *, at_least_one: bool = False) -> tuple[float, ...]:
    """A sequence of finite lengths >= 0 [m] (tolerances mu) as a tuple of floats, else GridError."""
    try:
        values = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise GridError(f"{where}: {name} must be a sequence of lengths >= 0, got {value!r}") from None
    if (at_least_one and not values) or any(not math.isfinite(v) or v < 0.0 for v in values):
        some = "one or more " if at_least_one else ""
        raise GridError(f"{where}: {name} must be {some}finite lengths >= 0, got {values}")
    return values
