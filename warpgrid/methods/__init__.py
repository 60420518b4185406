"""The grid generation methods: PBPM and CBPM (the paper's two progressive methods, on one shared
run), and the mapping method the paper compares them with."""

from .cbpm import cbpm
from .mapping import mapping
from .pbpm import pbpm

__all__ = ["cbpm", "mapping", "pbpm"]
