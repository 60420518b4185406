"""Grids shared by the quality tests: a PBPM grid and a trimmed mapping grid on a sphere cap."""

import pytest
from warpgrid.scenes import builders

import warpgrid
from warpgrid.baselines import mapping


@pytest.fixture(scope="module")
def cap():
    return builders.sphere_cap(radius=30.0, footprint_radius=8.0)


@pytest.fixture(scope="module")
def pbpm_grid(cap):
    return warpgrid.pbpm(cap, 2.0)


@pytest.fixture(scope="module")
def mapping_grid(cap):
    """A trimmed grid (where trimming exists): it has boundary rods."""
    return mapping(cap, 2.0, lattice="quad")
