"""Old import path of :mod:`warpgrid.quality.report` and :mod:`warpgrid.quality.plots`, kept so that
``from warpgrid.report import plot_grid, write_report`` goes on working."""

from .quality.plots import PLOT_EXTRA, plot_grid, plot_rod_lengths
from .quality.report import write_report

__all__ = ["PLOT_EXTRA", "plot_grid", "plot_rod_lengths", "write_report"]
