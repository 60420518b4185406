"""Size control: the rod-length factors k_k of eq. 16 (PBPM, per ring) and k_i, k_j of eq. 17
(CBPM, per base-curve point).

A schedule maps a 1-based index (ring k, or point i along a base curve) to a factor; the
curvature-driven one also looks at where on the surface the index is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Schedule", "constant", "arithmetic", "geometric", "curvature", "user", "as_schedule"]


@dataclass(frozen=True)
class Schedule:
    """A rod-size schedule: ``factor(k, points=None) -> float`` with k = 1, 2, ...

    kind : "constant", "arithmetic", "geometric", "curvature" or "user".
    """

    kind: str
    step: float = 0.0
    ratio: float = 1.0
    strength: float = 1.0
    k_min: float = 0.5
    k_max: float = 2.0
    function: Callable[[int], float] | None = None

    @property
    def needs_points(self) -> bool:
        """Whether `factor` looks at where on the surface index k is (only the curvature-driven
        schedule does; the others need no positions read back)."""
        return self.kind == "curvature"

    def factor(self, k: int, *, points: np.ndarray | None = None, surface=None) -> float:
        """Factor of index k (>= 1). `points` (M, 3) world positions near index k and `surface`
        are needed by the curvature-driven schedule only."""
        if self.kind == "constant":
            value = 1.0
        elif self.kind == "arithmetic":
            value = 1.0 + self.step * (k - 1)
        elif self.kind == "geometric":
            value = self.ratio ** (k - 1)
        elif self.kind == "curvature":
            value = self._curvature_factor(points, surface)
        else:
            value = float(self.function(k))
        if not np.isfinite(value) or value <= 0.0:
            raise ValueError(f"size schedule {self.kind}: factor for index {k} is {value}, must be > 0")
        return float(value)

    def _curvature_factor(self, points, surface) -> float:
        # Longer rods where the surface is flatter than its average, shorter where it bends more.
        if points is None or surface is None or not len(points):
            return 1.0
        local = float(np.mean(surface.mean_curvature(np.asarray(points))))
        reference = surface.mean_abs_curvature
        if local <= 0.0 or reference <= 0.0:
            return self.k_max if local <= 0.0 < reference else 1.0
        return float(np.clip((reference / local) ** self.strength, self.k_min, self.k_max))


def constant() -> Schedule:
    """k = 1: the specified rod length everywhere."""
    return Schedule("constant")


def arithmetic(step: float) -> Schedule:
    """k_k = 1 + step (k - 1): an equal-difference series."""
    return Schedule("arithmetic", step=float(step))


def geometric(ratio: float) -> Schedule:
    """k_k = ratio^(k - 1): a geometric series."""
    if ratio <= 0:
        raise ValueError(f"geometric schedule: ratio must be > 0, got {ratio}")
    return Schedule("geometric", ratio=float(ratio))


def curvature(*, strength: float = 1.0, k_min: float = 0.5, k_max: float = 2.0) -> Schedule:
    """k = clip((H_mean / H_local)^strength, k_min, k_max), with H the absolute mean curvature of the
    surface on average and near the index: rods grow where the surface flattens."""
    if not 0 < k_min <= 1 <= k_max:
        raise ValueError(f"curvature schedule: need 0 < k_min <= 1 <= k_max, got {k_min}, {k_max}")
    return Schedule("curvature", strength=float(strength), k_min=float(k_min), k_max=float(k_max))


def user(function: Callable[[int], float]) -> Schedule:
    """Any callable k -> factor."""
    if not callable(function):
        raise ValueError("user schedule: expected a callable k -> factor")
    return Schedule("user", function=function)


def as_schedule(value) -> Schedule:
    """None -> constant, a Schedule as is, a callable -> user schedule, a dict from a scene file
    ({"kind": "arithmetic", "step": 0.05}) -> that schedule."""
    if value is None:
        return constant()
    if isinstance(value, Schedule):
        return value
    if callable(value):
        return user(value)
    if isinstance(value, dict):
        params = dict(value)
        kind = params.pop("kind", None)
        makers = {"constant": constant, "arithmetic": arithmetic, "geometric": geometric, "curvature": curvature}
        if kind not in makers:
            raise ValueError(f"size schedule: kind must be one of {sorted(makers)}, got {kind!r}")
        try:
            return makers[kind](**params)
        except TypeError as err:
            raise ValueError(f"size schedule {kind!r}: bad parameters {sorted(params)} ({err})") from None
    raise ValueError(f"size schedule: cannot make a schedule from {value!r}")
