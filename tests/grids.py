"""Grids grown once per test session and shared by the test folders, as plain functions and as
fixtures (a folder's conftest imports the fixtures it wants). Tests must not change them."""

from functools import cache

import pytest
from warpgrid.scenes import builders


@cache
def sphere_cap():
    """A shallow sphere cap: radius 30 m over a disc of radius 8 m."""
    return builders.sphere_cap(radius=30.0, footprint_radius=8.0)


@cache
def pbpm_on_cap():
    """PBPM on the cap, R = 2 m, trimmed at the cap's edge (boundary triangles)."""
    import warpgrid

    return warpgrid.pbpm(sphere_cap(), 2.0)


@cache
def mapping_on_cap():
    """The mapping baseline's quad grid on the cap, R = 2 m: trimmed, with boundary rods and faces."""
    from warpgrid.methods.mapping import mapping

    return mapping(sphere_cap(), 2.0, lattice="quad")


@pytest.fixture
def cap():
    return sphere_cap()


@pytest.fixture
def pbpm_grid():
    return pbpm_on_cap()


@pytest.fixture
def mapping_grid():
    return mapping_on_cap()
