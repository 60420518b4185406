"""The run both methods share: node buffers sized for the grid up front."""

import math

import pytest
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.growth import Growth, HexLattice, QuadLattice
from warpgrid.methods.run import expected_nodes


def test_expected_nodes_follow_the_lattice_cell():
    surface = builders.plane(size=(40.0, 30.0))
    hex_slots, quad_slots = (expected_nodes(surface, 0.25, lattice) for lattice in (HexLattice, QuadLattice))
    assert hex_slots == int(1.25 * surface.area / (math.sqrt(3.0) / 2.0 * 0.25**2))
    assert quad_slots == int(1.25 * surface.area / 0.25**2)
    assert expected_nodes(surface, 1e3, HexLattice) == 1024  # at least the default


@pytest.mark.parametrize("method", [wg.pbpm, wg.cbpm])
def test_a_grid_grows_in_the_buffers_it_started_with(method, monkeypatch):
    """No reallocation (a copy of every buffer, every captured graph lost) while a grid of several
    thousand nodes grows: the buffers were sized for it."""
    allocations = []
    real = Growth._allocate
    monkeypatch.setattr(Growth, "_allocate", lambda self, capacity: (allocations.append(capacity),
                                                                       real(self, capacity))[1])
    grid = method(builders.sphere_cap(radius=25.0, footprint_radius=10.0), 0.5)
    assert len(grid.nodes) > 1024
    assert len(allocations) == 1
