"""What warpgrid raises and warns: user mistakes, surfaces that defeat a method, growth problems."""

from __future__ import annotations

__all__ = ["FoldError", "GridError", "GrowthWarning"]


class GridError(ValueError):
    """A user mistake (a bad argument, file or scene); the message names what is wrong and what to do.

    A ValueError, so ``except ValueError`` still catches it.
    """


class GrowthWarning(UserWarning):
    """Growth stopped or went on past a problem (a fold, an overlap, a branch that left the surface)."""


class FoldError(RuntimeError):
    """A front folded over itself or overlapped the grid; ``ring`` says which round."""

    def __init__(self, message: str, *, ring: int):
        super().__init__(message)
        self.ring = ring
