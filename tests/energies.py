"""The movers' fixed-point energy total written plainly in numpy (``kernels.convergence.fixed_energy``
summed): what the energy and commit kernels keep, exactly, for tests to compare with."""

import numpy as np
from warpgrid.kernels.convergence import FIXED_CAP, FIXED_ONE


def fixed_total(energies, inv_r2: float) -> int:
    """The int64 total of float32 energies [m^2], each in units of R^2 / 2^40 (1 / R^2 = `inv_r2`),
    clamped at FIXED_CAP and truncated as ``fixed_energy`` does in float32."""
    e = np.minimum(np.asarray(energies, np.float32) * np.float32(inv_r2), np.float32(FIXED_CAP))
    return int(np.sum((e * np.float32(FIXED_ONE)).astype(np.int64)))
