"""The engine both methods share: the lattice, the node buffers, the relaxation of a front, the
checks on a front and the recording of the growth."""

from .fronts import find_folds, pinned_at_boundary, project_front, surface_normals
from .lattice import HexLattice, QuadLattice
from .nodes import NODE_FIXED, NODE_FREE, NODE_UNBORN, Growth
from .recording import GrowthRecording
from .relax import Relaxer, RelaxResult, RelaxSettings

__all__ = [
    "NODE_FIXED",
    "NODE_FREE",
    "NODE_UNBORN",
    "Growth",
    "GrowthRecording",
    "HexLattice",
    "QuadLattice",
    "RelaxResult",
    "RelaxSettings",
    "Relaxer",
    "find_folds",
    "pinned_at_boundary",
    "project_front",
    "surface_normals",
]
