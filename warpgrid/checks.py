"""Input checks shared by the public entry points: one clear message, raised early."""

from __future__ import annotations

import math

__all__ = ["positive"]


def positive(value, name: str, where: str) -> float:
    """`value` as a finite float > 0, else ValueError naming `where` and `name`."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{where}: {name} must be > 0, got {value}")
    return value
