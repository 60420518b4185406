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


def test_default_centre_samples_a_fine_mesh_and_lands_near_its_farthest_point():
    """A curved rectangle meshed with more vertices than CENTRE_SAMPLES: the sampled
    centre is as far from the boundary as the farthest vertex, within a few vertex spacings."""
    from warpgrid.methods.defaults import CENTRE_SAMPLES

    surface = wg.Surface.height_field(lambda x, y: 0.05 * x * x + 0.1 * x * y, (0.0, 30.0), (0.0, 12.0),
                                      chord_tol=0.0002)
    assert len(surface.vertices) > CENTRE_SAMPLES
    reach = surface.distance_to_boundary(surface.vertices)
    spacing = np.sqrt(surface.area / len(surface.vertices))
    centre = default_centre(surface)
    assert surface.distance_to_boundary(centre[None])[0] >= reach.max() - 3 * spacing
