"""The defaults a method takes when given no start (warpgrid.methods.defaults): the centre, the
principal direction at it and the base curves through it."""

import math

import numpy as np
import pytest
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.methods.defaults import default_centre, default_curves, principal_heading


@pytest.mark.parametrize("turn", [0.0, 30.0, 75.0])
def test_principal_heading_of_a_turned_saddle_dome(turn):
    """z = -(u^2 / 40 + v^2 / 10) in axes turned by `turn` degrees: the principal directions are the
    turned axes, whatever the tessellation."""
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))

    def height(x, y):
        u, v = c * x + s * y, -s * x + c * y
        return -(u * u / 40.0 + v * v / 10.0)

    surface = wg.Surface.height_field(height, (-10.0, 10.0), (-10.0, 10.0), chord_tol=0.002)
    assert principal_heading(surface, np.zeros(3)) == pytest.approx(turn % 90.0, abs=0.5)


def test_no_principal_heading_on_a_sphere_cap_or_a_plane():
    for surface in (builders.sphere_cap(), builders.plane()):
        assert principal_heading(surface, default_centre(surface)) is None


def test_default_curves_of_the_blob_are_its_symmetry_planes():
    blob = builders.blob()
    b1, b2 = default_curves(blob)
    # the planes y = 0 and x = 0 over the top (the centre is a mesh vertex near the top, its normal
    # off the vertical by 0.2 degrees)
    np.testing.assert_allclose(b1.points[:, 1], 0.0, atol=0.1)
    np.testing.assert_allclose(b2.points[:, 0], 0.0, atol=0.1)
    assert b1.length > b2.length  # 32 m long, 22 m wide


def test_default_curves_of_the_overhang_follow_its_length_and_its_arc():
    """Normal sections along the lines of curvature: the vertical plane along the shell would cut
    its curl obliquely."""
    shell = builders.overhang()
    b1, b2 = default_curves(shell)
    assert np.ptp(b2.points[:, 0]) < 1e-6  # the circular section x = 0
    assert b2.length == pytest.approx(9.0 * math.radians(225.0 - 30.0), rel=1e-2)
    assert np.ptp(b1.points[:, 0]) == pytest.approx(36.0, rel=1e-6)  # end to end along the shell


def _farthest_vertex(surface):
    """default_centre by its definition, every vertex measured."""
    centroid = surface.centroid_point()
    v = surface.vertices
    x = np.concatenate([v, v[np.argmin(np.linalg.norm(v - centroid, axis=1))][None]])
    reach = surface.distance_to_boundary(x)
    tied = np.flatnonzero(reach >= reach.max() * (1.0 - 1e-3))
    best = tied[np.argmin(np.linalg.norm(x[tied] - centroid, axis=1))]
    return centroid if reach[best] <= reach[-1] * (1.0 + 1e-3) else x[best]


@pytest.mark.parametrize("name", ["fine", "roof", "oculus", "overhang"])
def test_default_centre_measures_few_vertices_yet_finds_the_farthest_one(name):
    """The cell bound measures one vertex per cell and the cells that could win, and gives the
    vertex that measuring every vertex gives (the fine mesh has 20k+ vertices, 10x the cells)."""
    from warpgrid.methods.defaults import CENTRE_CELLS, _may_be_farthest

    if name == "fine":
        surface = wg.Surface.height_field(lambda x, y: 0.05 * x * x + 0.1 * x * y, (0.0, 30.0), (0.0, 12.0),
                                          chord_tol=0.0002)
        assert len(surface.vertices) > 10 * CENTRE_CELLS
        assert _may_be_farthest(surface, surface.vertices).sum() < len(surface.vertices) / 4  # a ridge: many near ties
    else:
        surface = getattr(builders, name)()
    np.testing.assert_array_equal(default_centre(surface), _farthest_vertex(surface))


def test_default_curves_are_computed_once_per_surface_point_and_angle():
    roof = builders.roof()
    pair = default_curves(roof)
    assert default_curves(roof) is pair
    assert default_curves(roof, angle=60.0) is not pair
    again = default_curves(builders.roof())
    np.testing.assert_array_equal(again[0].points, pair[0].points)
    np.testing.assert_array_equal(again[1].points, pair[1].points)
