"""The engine both methods share: the lattice, the node buffers, the relaxation of a front, the
checks on a front and the recording of the growth."""

from .fronts import find_folds, meeting, pinned_at_boundary, project_front, surface_normals
from .lattice import HexLattice, QuadLattice
from .nodes import NODE_FIXED, NODE_FREE, NODE_UNBORN, Growth
from .recording import GrowthRecording
from .relax import Relaxer, RelaxResult, RelaxSettings
from .seams import SEAM_ROUND, close_seams, seam_report

__all__ = [
    "NODE_FIXED",
    "NODE_FREE",
    "NODE_UNBORN",
    "SEAM_ROUND",
    "Growth",
    "GrowthRecording",
    "HexLattice",
    "QuadLattice",
    "RelaxResult",
    "RelaxSettings",
    "Relaxer",
    "close_seams",
    "find_folds",
    "meeting",
    "pinned_at_boundary",
    "project_front",
    "seam_report",
    "surface_normals",
]
