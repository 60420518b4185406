"""How good a grid is: the paper's quality indices, surface coverage, pictures and the report.

- :mod:`~warpgrid.quality.metrics`: :func:`evaluate` and the per-rod / per-face measures;
- :mod:`~warpgrid.quality.figures`: the result types :class:`QualityReport`, :class:`QualityFigures`;
- :mod:`~warpgrid.quality.coverage`: :func:`coverage`, the share of the surface under the grid;
- :mod:`~warpgrid.quality.plots`: :func:`plot_grid`, :func:`plot_rod_lengths` (matplotlib, optional);
- :mod:`~warpgrid.quality.schedule`: :func:`rod_schedule`, rod length types and node types;
  :func:`fit_rod_types`, the types as a target;
- :mod:`~warpgrid.quality.report`: :func:`write_report`, ``report.md``; :func:`tolerance_table`, the
  paper's Table 2 layout.
"""

from .coverage import coverage
from .figures import TOLERANCE_SLACK, QualityFigures, QualityReport
from .metrics import evaluate, quad_quality, rod_lengths, triangle_quality
from .plots import plot_grid, plot_rod_lengths
from .report import tolerance_table, write_report
from .schedule import RodSchedule, fit_rod_types, rod_schedule

__all__ = [
    "TOLERANCE_SLACK",
    "QualityFigures",
    "QualityReport",
    "RodSchedule",
    "coverage",
    "evaluate",
    "fit_rod_types",
    "plot_grid",
    "plot_rod_lengths",
    "quad_quality",
    "rod_lengths",
    "rod_schedule",
    "tolerance_table",
    "triangle_quality",
    "write_report",
]
