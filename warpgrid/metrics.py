"""Old import path of :mod:`warpgrid.quality.metrics` (and its figures and coverage), kept so that
``from warpgrid.metrics import evaluate`` and ``from .metrics import ...`` go on working."""

from .quality.coverage import coverage, grid_offsets, grid_triangles
from .quality.figures import TOLERANCE_SLACK, QualityFigures, QualityReport, selection_figures, within_tolerance
from .quality.metrics import evaluate, quad_quality, rod_lengths, triangle_quality

# the old private name, which the boundary tests still call
_grid_offsets = grid_offsets

__all__ = ["TOLERANCE_SLACK", "QualityFigures", "QualityReport", "coverage", "evaluate", "grid_offsets",
           "grid_triangles", "quad_quality", "rod_lengths", "selection_figures", "triangle_quality",
           "within_tolerance"]
