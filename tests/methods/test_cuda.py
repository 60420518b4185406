"""The GPU path against the CPU path: the shipped scenes grow grids of the same size and quality as
the stored CPU grids (tests/golden.py), and a seed gives the same grid twice.

Skipped where Warp sees no CUDA device (CI); run on the GPU machine before an issue touching the
kernels or the growth ends.
"""

import numpy as np
import pytest
import warp as wp
from golden import DATA, SCENES, arrays, grow, quality

pytestmark = pytest.mark.skipif(wp.get_cuda_device_count() == 0, reason="needs a CUDA device")


@pytest.mark.parametrize("name", sorted(SCENES))
def test_a_cuda_run_matches_the_cpu_run_in_size_and_quality(name):
    cpu = np.load(DATA / f"golden_{name}.npz")
    grid, surface = grow(name, "cuda:0")
    assert abs(len(grid.nodes) - len(cpu["nodes"])) <= 0.01 * len(cpu["nodes"])
    got = quality(grid, surface)
    assert abs(got["interior_alpha"] - cpu["interior_alpha"]) <= 0.2 * cpu["interior_alpha"] + 1e-4
    assert abs(got["coverage"] - cpu["coverage"]) < 0.005


@pytest.mark.parametrize("name", ["roof", "admirant"])
def test_two_cuda_runs_with_one_seed_are_identical(name):
    a, b = arrays(grow(name, "cuda:0")[0]), arrays(grow(name, "cuda:0")[0])
    for key in ("nodes", "rods", "faces"):
        np.testing.assert_array_equal(a[key], b[key])
