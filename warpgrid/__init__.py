"""warpgrid: progressive grid generation on free-form surfaces, on NVIDIA Warp.

    import warpgrid as wg
    surface = wg.Surface.load("roof.obj")
    grid = wg.pbpm(surface, R=2.0, alpha=90.0)
    print(wg.evaluate(grid, surface))
"""

import os as _os

# In a source checkout (not installed), the kernels and scenes sit beside this folder, as the
# top-level kernels/ and scenes/ that install as warpgrid.kernels and warpgrid.scenes: look there
# too, so `import warpgrid` works from a clone. Installed, the parent folder has neither.
_checkout = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if _os.path.isfile(_os.path.join(_checkout, "kernels", "coulomb.py")):
    __path__.append(_checkout)

import logging as _logging

import warp as _wp

# Warp's banner and its "Module ... load" lines are INFO: quiet unless the user set a level of
# their own (or WARPGRID_VERBOSE=1); `warpgrid --verbose` turns them back on.
if _wp.config.log_level == _logging.INFO and not _os.environ.get("WARPGRID_VERBOSE"):
    _wp.config.log_level = _logging.WARNING

from . import sizing
from .curve import Curve
from .errors import FoldError, GridError, GrowthWarning
from .grid import Grid
from .growth import RelaxSettings
from .io import export
from .methods import cbpm, mapping, pbpm
from .quality import QualityReport, RodSchedule, evaluate, fit_rod_types, rod_schedule
from .surface import Surface
from .usd import UsdRecorder

__all__ = [
    "Curve",
    "FoldError",
    "Grid",
    "GridError",
    "GrowthWarning",
    "QualityReport",
    "RelaxSettings",
    "RodSchedule",
    "Surface",
    "UsdRecorder",
    "cbpm",
    "evaluate",
    "export",
    "fit_rod_types",
    "mapping",
    "pbpm",
    "rod_schedule",
    "sizing",
]

__version__ = "0.1.0"
